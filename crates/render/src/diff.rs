//! Differentiable passes built from the three operations: the camera-space normal map
//! ((n + 1)/2 on black) and the silhouette mask, each with a backward that returns
//! dL/dpositions (world) and, for normals, dL/dnormals (world), for the caller to carry on
//! through prismatization (or through [`crate::normals::vertex_normals_backward`]).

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
