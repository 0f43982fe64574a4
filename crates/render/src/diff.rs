//! Differentiable passes built from the three operations: the camera-space normal map
//! ((n + 1)/2 on black), the depth pass (1/z min–max normalised inside the mask) and the
//! silhouette mask, each with a backward that returns dL/dpositions (world) and, for
//! normals, dL/dnormals (world), for the caller to carry on through prismatization (or
//! through [`crate::normals::vertex_normals_backward`], see
//! [`VertexGrad::through_vertex_normals`]).
//!
//! Contracts, in nvdiffrast's style:
//!
//! - [`Frame::new`] — input: world positions (V), faces, a camera, an image size. Output:
//!   clip positions (`camera.project`) and the [`Raster`]. Differentiable: clip positions are
//!   linear in world positions ([`Frame::clip_backward`]); the raster's barycentrics through
//!   [`rasterize_backward`], its triangle ids are not (that is antialias's job).
//! - [`normal_map`] — input: a frame, world vertex normals (V), faces, topology. Output: RGB
//!   per pixel, (n̂ + 1)/2 of the interpolated normal rotated to camera space and normalised,
//!   0 on the background, silhouettes antialiased. Differentiable in the normals (through
//!   interpolate and the per-pixel normalisation) and in the positions (through the
//!   barycentrics and through antialias at silhouette edges); [`normal_map_backward`] returns
//!   both. When the normals are themselves area-weighted vertex normals of the positions (as
//!   for `TriMesh::vertex_normals` and prism meshes), [`VertexGrad::through_vertex_normals`]
//!   adds their share to the position gradient.
//! - [`depth_pass`] — input: a frame, faces, topology. Output: 3 equal channels per pixel of
//!   D = (d − d_min)/(d_max − d_min) with d = 1/z (z = interpolated clip w, the distance
//!   along the view axis), min and max taken over the covered pixels (near = 1), 0 on the
//!   background, silhouettes antialiased. Differentiable in the positions: through the
//!   interpolated z (both its per-vertex values and the barycentrics), through antialias at
//!   silhouettes, and through d_min and d_max as functions of the two pixels that attain them
//!   (the min–max is piecewise smooth; its gradient switches pixel when the extreme does).
//!   [`depth_pass_backward`].
//! - [`mask`] — input: a frame, faces, topology. Output: antialiased coverage, one channel.
//!   Differentiable in positions at silhouette edges only ([`mask_backward`]).

use crate::antialias::{antialias, antialias_backward, AaEvent, Topology};
use crate::camera::Camera;
use crate::interpolate::{interpolate, interpolate_backward};
use crate::raster::{check_len, rasterize, rasterize_backward, Raster, RasterOptions};
use crate::RenderError;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Rasterised geometry of one view, shared by the passes of that view.
#[derive(Clone, Debug)]
pub struct Frame {
    pub camera: Camera,
    pub clip: Vec<Vec4>,
    pub raster: Raster,
}

impl Frame {
    /// Projects and rasterises `positions`/`faces` with `camera` at `width × height`.
    pub fn new(
        camera: &Camera,
        positions: &[Vec3],
        faces: &[[u32; 3]],
        width: usize,
        height: usize,
        opts: RasterOptions,
    ) -> Result<Self, RenderError> {
        let mut camera = *camera;
        camera.aspect = width as f32 / height as f32;
        let clip = camera.project(positions);
        let raster = rasterize(&clip, faces, width, height, opts)?;
        Ok(Self { camera, clip, raster })
    }

    /// dL/dclip → dL/dworld positions.
    pub fn clip_backward(&self, grad_clip: &[Vec4]) -> Vec<Vec3> {
        self.camera.project_backward(grad_clip)
    }
}

/// A rendered normal map and what its backward needs.
#[derive(Clone, Debug)]
pub struct NormalMap {
    /// Antialiased (n + 1)/2 per pixel, RGB, black background.
    pub image: Vec<f32>,
    /// Interpolated world-space normals (before rotation and normalisation).
    interpolated: Vec<f32>,
    encoded: Vec<f32>,
    events: Vec<AaEvent>,
}

/// Renders the camera-space normal map of `frame` from world vertex `normals`.
pub fn normal_map(
    frame: &Frame,
    normals: &[Vec3],
    faces: &[[u32; 3]],
    topo: &Topology,
) -> Result<NormalMap, RenderError> {
    check_len("normals", frame.clip.len(), normals.len())?;
    // World normals are interpolated and rotated per pixel (the rotation is linear, so this
    // equals interpolating camera-space normals, without a pass over every vertex).
    let world: &[f32] = vec3_floats(normals);
    let interpolated = interpolate(world, 3, faces, &frame.raster)?;
    let rot = frame.camera.view_rotation();
    let mut encoded = vec![0.0f32; interpolated.len()];
    encoded
        .par_chunks_mut(3)
        .zip(interpolated.par_chunks(3))
        .zip(frame.raster.tri.par_iter())
        .with_min_len(4096)
        .for_each(|((e, m), &t)| {
            if t != 0 {
                let n = (rot * Vec3::from_slice(m)).normalize_or_zero();
                e.copy_from_slice(&((n + Vec3::ONE) * 0.5).to_array());
            }
        });
    let aa = antialias(&encoded, 3, &frame.raster, &frame.clip, faces, topo)?;
    Ok(NormalMap { image: aa.color, interpolated, encoded, events: aa.events })
}

/// A slice of `Vec3` seen as `3n` floats (glam's `Vec3` is `#[repr(C)]` x, y, z).
fn vec3_floats(v: &[Vec3]) -> &[f32] {
    // SAFETY: Vec3 is three f32 with no padding, so n of them are 3n contiguous f32.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const f32, v.len() * 3) }
}

impl NormalMap {
    /// The antialias blends applied.
    pub fn events(&self) -> &[AaEvent] {
        &self.events
    }
}

/// Gradients of a pass with respect to the world-space vertex data.
#[derive(Clone, Debug)]
pub struct VertexGrad {
    pub positions: Vec<Vec3>,
    /// dL/dnormals (world), zero for passes that do not use normals.
    pub normals: Vec<Vec3>,
}

impl VertexGrad {
    /// The total dL/dpositions when the normals were
    /// [`vertex_normals(positions, faces)`](crate::normals::vertex_normals): the direct
    /// position gradient plus the normal gradient carried through the area-weighted vertex
    /// normals. This holds for `TriMesh::vertex_normals`, for a [`Scene`](crate::Scene) built
    /// from meshes and strands (assets do not share vertices), and for prism meshes, whose
    /// normals are area-weighted over each strand's own triangles (tested). Quad strips'
    /// normals are not of this kind.
    pub fn through_vertex_normals(&self, positions: &[Vec3], faces: &[[u32; 3]]) -> Vec<Vec3> {
        let gn = crate::normals::vertex_normals_backward(positions, faces, &self.normals);
        self.positions.iter().zip(gn).map(|(a, b)| *a + b).collect()
    }
}

/// Backward of [`normal_map`] from dL/dimage (RGB per pixel).
pub fn normal_map_backward(
    frame: &Frame,
    normals: &[Vec3],
    faces: &[[u32; 3]],
    map: &NormalMap,
    grad_image: &[f32],
) -> Result<VertexGrad, RenderError> {
    check_len("normals", frame.clip.len(), normals.len())?;
    let r = &frame.raster;
    let aa = antialias_backward(&map.encoded, 3, r, &frame.clip, faces, &map.events, grad_image)?;
    // Through the encoding, the per-pixel normalisation and the rotation, back to the
    // interpolated world normals: g_world = Rᵀ (I − n nᵀ) g / |R m|.
    let rot = frame.camera.view_rotation();
    let rot_t = rot.transpose();
    let mut g_interp = vec![0.0f32; aa.color.len()];
    g_interp.par_chunks_mut(3).enumerate().with_min_len(4096).for_each(|(i, out)| {
        if r.tri[i] == 0 {
            return;
        }
        let m = rot * Vec3::from_slice(&map.interpolated[3 * i..3 * i + 3]);
        let l = m.length();
        if l <= 0.0 {
            return;
        }
        let n = m / l;
        let g = Vec3::from_slice(&aa.color[3 * i..3 * i + 3]) * 0.5;
        out.copy_from_slice(&(rot_t * ((g - n * n.dot(g)) / l)).to_array());
    });
    let world = vec3_floats(normals);
    let ig = interpolate_backward(world, 3, faces, r, &g_interp)?;
    let mut g_clip = rasterize_backward(&frame.clip, faces, r, &ig.bary)?;
    for (a, b) in g_clip.iter_mut().zip(&aa.clip) {
        *a += *b;
    }
    let normals = ig.attr.chunks_exact(3).map(Vec3::from_slice).collect();
    Ok(VertexGrad { positions: frame.clip_backward(&g_clip), normals })
}

/// A rendered depth pass and what its backward needs (see [`depth_pass`]).
#[derive(Clone, Debug)]
pub struct DepthMap {
    /// Antialiased normalised disparity, 3 equal channels per pixel, black background.
    pub image: Vec<f32>,
    /// The disparity range over the covered pixels, `None` when nothing is covered.
    pub range: Option<DepthRange>,
    /// View depth z (interpolated clip w) per pixel, 0 on the background.
    view_depth: Vec<f32>,
    /// Normalised disparity before antialiasing, one channel.
    normalized: Vec<f32>,
    events: Vec<AaEvent>,
}

/// Where the depth pass's min–max normalisation comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthRange {
    /// Pixel with the largest disparity (nearest point; D = 1 there) and its disparity 1/z.
    pub near_pixel: usize,
    pub near_disparity: f32,
    /// Pixel with the smallest disparity (farthest point; D = 0 there) and its disparity.
    pub far_pixel: usize,
    pub far_disparity: f32,
}

impl DepthMap {
    /// The antialias blends applied.
    pub fn events(&self) -> &[AaEvent] {
        &self.events
    }

    /// Normalised disparity per pixel before antialiasing (one channel).
    pub fn normalized(&self) -> &[f32] {
        &self.normalized
    }
}

/// View depth per pixel, the disparity range, and the normalised disparity per pixel.
pub(crate) type Disparity = (Vec<f32>, Option<DepthRange>, Vec<f32>);

/// Per-pixel view depth (interpolated clip w), the disparity range and the normalised
/// disparity (one channel, 0 on the background). Pixels whose depth is not positive count
/// as background. Ties in the extremes resolve to the lowest pixel index.
pub(crate) fn normalized_disparity(frame: &Frame, faces: &[[u32; 3]]) -> Result<Disparity, RenderError> {
    let w: Vec<f32> = frame.clip.iter().map(|c| c.w).collect();
    let z = interpolate(&w, 1, faces, &frame.raster)?;
    let covered = |i: usize| frame.raster.tri[i] != 0 && z[i] > 0.0;
    let mut range: Option<DepthRange> = None;
    for (i, &zi) in z.iter().enumerate() {
        if !covered(i) {
            continue;
        }
        let d = 1.0 / zi;
        match &mut range {
            None => {
                range = Some(DepthRange { near_pixel: i, near_disparity: d, far_pixel: i, far_disparity: d });
            }
            Some(r) => {
                if d > r.near_disparity {
                    (r.near_pixel, r.near_disparity) = (i, d);
                }
                if d < r.far_disparity {
                    (r.far_pixel, r.far_disparity) = (i, d);
                }
            }
        }
    }
    let normalized = match range {
        None => vec![0.0; z.len()],
        Some(r) => {
            let span = r.near_disparity - r.far_disparity;
            (0..z.len())
                .map(|i| {
                    if !covered(i) {
                        0.0
                    } else if span > 0.0 {
                        (1.0 / z[i] - r.far_disparity) / span
                    } else {
                        1.0
                    }
                })
                .collect()
        }
    };
    Ok((z, range, normalized))
}

/// Renders the depth pass HumanNorm's depth model expects (see the module docs for the
/// contract): 1/z min–max normalised over the covered pixels, near = 1, black background,
/// 3 equal channels, silhouettes antialiased.
pub fn depth_pass(frame: &Frame, faces: &[[u32; 3]], topo: &Topology) -> Result<DepthMap, RenderError> {
    let (view_depth, range, normalized) = normalized_disparity(frame, faces)?;
    let aa = antialias(&normalized, 1, &frame.raster, &frame.clip, faces, topo)?;
    let image = aa.color.iter().flat_map(|&v| [v; 3]).collect();
    Ok(DepthMap { image, range, view_depth, normalized, events: aa.events })
}

/// Backward of [`depth_pass`]: dL/dimage (3 channels per pixel) → dL/dpositions (world).
///
/// With D_p = (d_p − lo)/(hi − lo): ∂D_p/∂d_p = 1/(hi − lo), ∂D_p/∂lo = (D_p − 1)/(hi − lo),
/// ∂D_p/∂hi = −D_p/(hi − lo); lo and hi are the disparities of the pixels in
/// [`DepthMap::range`], so their gradients are added to those pixels' disparity gradients
/// (exact wherever the extremes are attained by one pixel each). Then d = 1/z gives
/// ∂d/∂z = −1/z², and z = Σ b_k w_k goes back through interpolate (to each vertex's clip w)
/// and rasterize (through b). A scene with a single covered depth (hi = lo) has D ≡ 1 and
/// only the antialiased silhouette carries gradient.
pub fn depth_pass_backward(
    frame: &Frame,
    faces: &[[u32; 3]],
    map: &DepthMap,
    grad_image: &[f32],
) -> Result<Vec<Vec3>, RenderError> {
    let r = &frame.raster;
    let n = r.tri.len();
    check_len("grad_image", n * 3, grad_image.len())?;
    check_len("depth map", n, map.normalized.len())?;
    let g1: Vec<f32> = grad_image.chunks_exact(3).map(|g| g[0] + g[1] + g[2]).collect();
    let aa = antialias_backward(&map.normalized, 1, r, &frame.clip, faces, &map.events, &g1)?;
    let mut g_clip = aa.clip;
    let Some(range) = map.range else { return Ok(frame.clip_backward(&g_clip)) };
    let span = range.near_disparity - range.far_disparity;
    let covered = |i: usize| r.tri[i] != 0 && map.view_depth[i] > 0.0;
    let mut g_disp = vec![0.0f32; n];
    if span > 0.0 {
        let (mut g_lo, mut g_hi) = (0.0f64, 0.0f64);
        for (i, gd) in g_disp.iter_mut().enumerate() {
            if !covered(i) {
                continue;
            }
            let (g, d) = (aa.color[i], map.normalized[i]);
            *gd = g / span;
            g_lo += (g * (d - 1.0) / span) as f64;
            g_hi -= (g * d / span) as f64;
        }
        g_disp[range.far_pixel] += g_lo as f32;
        g_disp[range.near_pixel] += g_hi as f32;
    }
    let g_z: Vec<f32> =
        (0..n).map(|i| if covered(i) { -g_disp[i] / (map.view_depth[i] * map.view_depth[i]) } else { 0.0 }).collect();
    let w: Vec<f32> = frame.clip.iter().map(|c| c.w).collect();
    let ig = interpolate_backward(&w, 1, faces, r, &g_z)?;
    let g_bary = rasterize_backward(&frame.clip, faces, r, &ig.bary)?;
    for ((g, b), gw) in g_clip.iter_mut().zip(&g_bary).zip(&ig.attr) {
        *g += *b;
        g.w += gw;
    }
    Ok(frame.clip_backward(&g_clip))
}

/// A rendered silhouette mask and what its backward needs.
#[derive(Clone, Debug)]
pub struct Mask {
    /// Antialiased coverage per pixel (one channel).
    pub image: Vec<f32>,
    coverage: Vec<f32>,
    events: Vec<AaEvent>,
}

/// Renders the antialiased mask of `frame`.
pub fn mask(frame: &Frame, faces: &[[u32; 3]], topo: &Topology) -> Result<Mask, RenderError> {
    let coverage = frame.raster.mask();
    let aa = antialias(&coverage, 1, &frame.raster, &frame.clip, faces, topo)?;
    Ok(Mask { image: aa.color, coverage, events: aa.events })
}

impl Mask {
    /// The antialias blends applied.
    pub fn events(&self) -> &[AaEvent] {
        &self.events
    }
}

/// Backward of [`mask`]: dL/dimage → dL/dpositions (from silhouette edges only).
pub fn mask_backward(
    frame: &Frame,
    faces: &[[u32; 3]],
    m: &Mask,
    grad_image: &[f32],
) -> Result<Vec<Vec3>, RenderError> {
    let aa = antialias_backward(&m.coverage, 1, &frame.raster, &frame.clip, faces, &m.events, grad_image)?;
    Ok(frame.clip_backward(&aa.clip))
}
