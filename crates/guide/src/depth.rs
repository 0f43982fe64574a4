//! The depth pass HumanNorm's depth model expects, with a backward: disparity 1/z
//! (z = distance along the view axis, the clip w), min–max normalised over the covered pixels
//! (near = 1, far = 0), black background, then antialiased like the normal pass so that
//! silhouette edges carry gradients. The backward runs through the antialias, the
//! normalisation (including the pixels that set the minimum and maximum), the division, the
//! interpolation of w and the rasteriser, to world vertex positions.
//!
//! strandhead-render's `passes::depth_map` has the same normalisation without antialiasing
//! and without a backward; this module builds on render's public operations only.

use glam::{Vec3, Vec4};
use strandhead_render::{
    antialias, antialias_backward, interpolate, interpolate_backward, rasterize_backward, AaEvent, Frame, RenderError,
    Topology,
};

/// A rendered depth image and what its backward needs.
#[derive(Clone, Debug)]
pub struct DepthMap {
    /// Antialiased normalised disparity per pixel (one channel).
    pub image: Vec<f32>,
    z: Vec<f32>,
    normalised: Vec<f32>,
    lo_pixel: Option<usize>,
    hi_pixel: Option<usize>,
    span: f32,
    events: Vec<AaEvent>,
}

fn clip_w(frame: &Frame) -> Vec<f32> {
    frame.clip.iter().map(|c| c.w).collect()
}

/// Renders the depth pass of `frame`.
pub fn depth_map(frame: &Frame, faces: &[[u32; 3]], topo: &Topology) -> Result<DepthMap, RenderError> {
    let w = clip_w(frame);
    let z = interpolate(&w, 1, faces, &frame.raster)?;
    let covered = |i: usize| frame.raster.tri[i] != 0 && z[i] > 0.0;
    let (mut lo, mut hi) = (None::<(usize, f32)>, None::<(usize, f32)>);
    for (i, &zi) in z.iter().enumerate() {
        if !covered(i) {
            continue;
        }
        let d = 1.0 / zi;
        if lo.is_none_or(|(_, l)| d < l) {
            lo = Some((i, d));
        }
        if hi.is_none_or(|(_, h)| d > h) {
            hi = Some((i, d));
        }
    }
    let (lo_v, hi_v) = (lo.map_or(0.0, |l| l.1), hi.map_or(0.0, |h| h.1));
    let span = hi_v - lo_v;
    let normalised: Vec<f32> = (0..z.len())
        .map(|i| {
            if !covered(i) {
                0.0
            } else if span > 0.0 {
                (1.0 / z[i] - lo_v) / span
            } else {
                1.0
            }
        })
        .collect();
    let aa = antialias(&normalised, 1, &frame.raster, &frame.clip, faces, topo)?;
    Ok(DepthMap {
        image: aa.color,
        z,
        normalised,
        lo_pixel: lo.map(|l| l.0),
        hi_pixel: hi.map(|h| h.0),
        span,
        events: aa.events,
    })
}

/// Backward of [`depth_map`]: dL/dimage (one channel per pixel) → dL/dworld positions.
pub fn depth_map_backward(
    frame: &Frame,
    faces: &[[u32; 3]],
    map: &DepthMap,
    grad_image: &[f32],
) -> Result<Vec<Vec3>, RenderError> {
    let r = &frame.raster;
    let aa = antialias_backward(&map.normalised, 1, r, &frame.clip, faces, &map.events, grad_image)?;
    let mut g_z = vec![0.0f32; map.z.len()];
    if map.span > 0.0 {
        let covered = |i: usize| r.tri[i] != 0 && map.z[i] > 0.0;
        // d_i = (q_i − lo)/span with q = 1/z: ∂d_i/∂q_i = 1/span, ∂d_i/∂lo = (d_i − 1)/span,
        // ∂d_i/∂hi = −d_i/span.
        let (mut g_lo, mut g_hi) = (0.0f64, 0.0f64);
        let mut g_q = vec![0.0f32; map.z.len()];
        for (i, gq) in g_q.iter_mut().enumerate() {
            if !covered(i) {
                continue;
            }
            let g = aa.color[i];
            let d = map.normalised[i];
            *gq = g / map.span;
            g_lo += (g * (d - 1.0) / map.span) as f64;
            g_hi += (-g * d / map.span) as f64;
        }
        if let (Some(l), Some(h)) = (map.lo_pixel, map.hi_pixel) {
            g_q[l] += g_lo as f32;
            g_q[h] += g_hi as f32;
        }
        for ((gz, &gq), &z) in g_z.iter_mut().zip(&g_q).zip(&map.z) {
            if gq != 0.0 {
                *gz = -gq / (z * z);
            }
        }
    }
    let w = clip_w(frame);
    let ig = interpolate_backward(&w, 1, faces, r, &g_z)?;
    let mut g_clip = rasterize_backward(&frame.clip, faces, r, &ig.bary)?;
    for ((gc, ga), gw) in g_clip.iter_mut().zip(&aa.clip).zip(&ig.attr) {
        *gc += *ga + Vec4::new(0.0, 0.0, 0.0, *gw);
    }
    Ok(frame.clip_backward(&g_clip))
}
