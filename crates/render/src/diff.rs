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
    camera_normals: Vec<f32>,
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
    let rot = frame.camera.view_rotation();
    let camera_normals: Vec<f32> = normals.iter().flat_map(|n| (rot * *n).to_array()).collect();
    let interpolated = interpolate(&camera_normals, 3, faces, &frame.raster)?;
    let mut encoded = vec![0.0f32; interpolated.len()];
    for i in 0..frame.raster.tri.len() {
        if frame.raster.tri[i] == 0 {
            continue;
        }
        let n = Vec3::from_slice(&interpolated[3 * i..3 * i + 3]).normalize_or_zero();
        let e = (n + Vec3::ONE) * 0.5;
        encoded[3 * i..3 * i + 3].copy_from_slice(&e.to_array());
    }
    let aa = antialias(&encoded, 3, &frame.raster, &frame.clip, faces, topo)?;
    Ok(NormalMap { image: aa.color, camera_normals, interpolated, encoded, events: aa.events })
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
    faces: &[[u32; 3]],
    map: &NormalMap,
    grad_image: &[f32],
) -> Result<VertexGrad, RenderError> {
    let r = &frame.raster;
    let aa = antialias_backward(&map.encoded, 3, r, &frame.clip, faces, &map.events, grad_image)?;
    // Through the encoding and the per-pixel normalisation.
    let mut g_interp = vec![0.0f32; aa.color.len()];
    for i in 0..r.tri.len() {
        if r.tri[i] == 0 {
            continue;
        }
        let m = Vec3::from_slice(&map.interpolated[3 * i..3 * i + 3]);
        let l = m.length();
        if l <= 0.0 {
            continue;
        }
        let n = m / l;
        let g = Vec3::from_slice(&aa.color[3 * i..3 * i + 3]) * 0.5;
        let gm = (g - n * n.dot(g)) / l;
        g_interp[3 * i..3 * i + 3].copy_from_slice(&gm.to_array());
    }
    let ig = interpolate_backward(&map.camera_normals, 3, faces, r, &g_interp)?;
    let mut g_clip = rasterize_backward(&frame.clip, faces, r, &ig.bary)?;
    for (a, b) in g_clip.iter_mut().zip(&aa.clip) {
        *a += *b;
    }
    let rot_t = frame.camera.view_rotation().transpose();
    let normals = ig.attr.chunks_exact(3).map(|g| rot_t * Vec3::from_slice(g)).collect();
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
