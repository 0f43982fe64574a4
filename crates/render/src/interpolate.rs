//! `interpolate`: per-vertex attributes → per-pixel values through the rasteriser's
//! perspective-correct barycentrics, and its backward (to the attributes and to the
//! barycentrics, which [`rasterize_backward`](crate::raster::rasterize_backward) carries on
//! to vertex positions).
//!
//! Contract (nvdiffrast's `interpolate`): input: per-vertex attributes (V × C floats),
//! faces, the raster. Output: per pixel the barycentric blend of the covering triangle's
//! attributes (C floats), 0 where empty. Differentiable in the attributes (linear) and in the
//! barycentrics ([`interpolate_backward`] returns both; pass the latter to
//! [`rasterize_backward`](crate::raster::rasterize_backward)).

use crate::raster::{check_len, Raster};
use crate::RenderError;
use rayon::prelude::*;

/// Interpolates `attr` (`channels` floats per vertex, vertex-major) over the image:
/// out[p] = b0·a[f0] + b1·a[f1] + (1 − b0 − b1)·a[f2], zero where no triangle covers p.
/// Output is pixel-major with `channels` floats per pixel.
///
/// ```
/// use glam::Vec4;
/// use strandhead_render::{interpolate::interpolate, raster::{rasterize, RasterOptions}};
/// let clip = [Vec4::new(-1.0, -1.0, 0.0, 1.0), Vec4::new(3.0, -1.0, 0.0, 1.0), Vec4::new(-1.0, 3.0, 0.0, 1.0)];
/// let r = rasterize(&clip, &[[0, 1, 2]], 4, 4, RasterOptions::default()).unwrap();
/// let out = interpolate(&[2.0, 2.0, 2.0], 1, &[[0, 1, 2]], &r).unwrap();
/// assert!(out.iter().all(|&v| (v - 2.0).abs() < 1e-6));
/// ```
pub fn interpolate(
    attr: &[f32],
    channels: usize,
    faces: &[[u32; 3]],
    raster: &Raster,
) -> Result<Vec<f32>, RenderError> {
    check_attr(attr, channels)?;
    let nv = attr.len() / channels.max(1);
    crate::raster::validate_raster(raster, nv, faces)?;
    let mut out = vec![0.0f32; raster.tri.len() * channels];
    out.par_chunks_mut(channels * raster.width).enumerate().for_each(|(row, o)| {
        for col in 0..raster.width {
            let i = row * raster.width + col;
            let Some(t) = raster.triangle(i) else { continue };
            let f = faces[t];
            let [b0, b1] = raster.bary[i];
            let b2 = 1.0 - b0 - b1;
            let (a0, a1, a2) = (f[0] as usize * channels, f[1] as usize * channels, f[2] as usize * channels);
            for c in 0..channels {
                o[col * channels + c] = b0 * attr[a0 + c] + b1 * attr[a1 + c] + b2 * attr[a2 + c];
            }
        }
    });
    Ok(out)
}

fn check_attr(attr: &[f32], channels: usize) -> Result<(), RenderError> {
    if channels == 0 || !attr.len().is_multiple_of(channels) {
        return Err(RenderError::Channels { len: attr.len(), channels });
    }
    Ok(())
}

/// Gradients returned by [`interpolate_backward`].
#[derive(Clone, Debug)]
pub struct InterpolateGrad {
    /// dL/dattr, same layout as the attributes.
    pub attr: Vec<f32>,
    /// dL/d(b0, b1) per pixel (zero where empty).
    pub bary: Vec<[f32; 2]>,
}

/// Backward of [`interpolate`] given dL/dout (pixel-major, `channels` per pixel).
pub fn interpolate_backward(
    attr: &[f32],
    channels: usize,
    faces: &[[u32; 3]],
    raster: &Raster,
    grad_out: &[f32],
) -> Result<InterpolateGrad, RenderError> {
    check_attr(attr, channels)?;
    let nv = attr.len() / channels;
    crate::raster::validate_raster(raster, nv, faces)?;
    check_len("grad_out", raster.tri.len() * channels, grad_out.len())?;
    // Barycentric gradients are per pixel (parallel); attribute gradients are a scatter,
    // done serially in pixel order so that float sums are reproducible.
    let bary: Vec<[f32; 2]> = (0..raster.tri.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let Some(t) = raster.triangle(i) else { return [0.0; 2] };
            let f = faces[t];
            let g = &grad_out[i * channels..(i + 1) * channels];
            let (a0, a1, a2) = (f[0] as usize * channels, f[1] as usize * channels, f[2] as usize * channels);
            let (mut g0, mut g1) = (0.0f32, 0.0f32);
            for c in 0..channels {
                g0 += g[c] * (attr[a0 + c] - attr[a2 + c]);
                g1 += g[c] * (attr[a1 + c] - attr[a2 + c]);
            }
            [g0, g1]
        })
        .collect();
    let mut ga = vec![0.0f32; attr.len()];
    for i in 0..raster.tri.len() {
        let Some(t) = raster.triangle(i) else { continue };
        let g = &grad_out[i * channels..(i + 1) * channels];
        if g.iter().all(|&v| v == 0.0) {
            continue;
        }
        let f = faces[t];
        let [b0, b1] = raster.bary[i];
        let b = [b0, b1, 1.0 - b0 - b1];
        for k in 0..3 {
            let a = f[k] as usize * channels;
            for c in 0..channels {
                ga[a + c] += b[k] * g[c];
            }
        }
    }
    Ok(InterpolateGrad { attr: ga, bary })
}
