//! strandhead-render owns cameras (look-at perspective, the HumanNorm head-camera sampler,
//! view words, `camera.json`), a differentiable CPU rasteriser shaped like nvdiffrast
//! (separate [`raster::rasterize`], [`interpolate::interpolate`] and [`antialias::antialias`]
//! operations, each with a backward that takes the upstream image gradient as a plain array
//! and returns per-vertex gradients), the render passes the diffusion models expect (normal,
//! depth, mask, albedo), a hair-looking shaded preview ([`preview`]: the scene of a head
//! with strands and its views, used by every preview of the project), contact sheets, and
//! image/GIF output.
//!
//! It knows triangles, per-vertex attributes and cameras only: nothing about prompts, head
//! models, strand optimisation or file formats of hair (callers turn strands into prism
//! meshes with `strandhead_geom` and hand the triangles over).
//!
//! Conventions are OpenGL-like (see [`camera`]): camera looks down −z, NDC in [−1, 1]³,
//! pixel row 0 at the top.

pub mod antialias;
pub mod camera;
pub mod diff;
pub mod image;
pub mod interpolate;
pub mod normals;
pub mod passes;
pub mod preview;
pub mod raster;
pub mod scene;
pub mod shapes;
pub mod sheet;

pub use antialias::{antialias, antialias_backward, AaEvent, AntialiasGrad, Antialiased, Topology};
pub use camera::{Camera, HeadCameraSampler, HeadNormalization, HeadView, ViewWord};
pub use diff::{
    depth_pass, depth_pass_backward, mask, mask_backward, normal_map, normal_map_backward, DepthMap, DepthRange, Frame,
    VertexGrad,
};
pub use image::Image;
pub use interpolate::{interpolate, interpolate_backward, InterpolateGrad};
pub use passes::{render_pass, Pass};
pub use raster::{rasterize, rasterize_backward, Cull, Raster, RasterOptions};
pub use scene::{Material, Scene};

/// Errors of the rendering operations.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    #[error("image size {width}x{height} is not allowed (each side must be 1..={max})", max = raster::MAX_SIDE)]
    BadSize { width: usize, height: usize },
    #[error("face {face} refers to vertex {index}, but there are only {vertices} vertices")]
    FaceIndex { face: usize, index: u32, vertices: usize },
    #[error("{0} triangles is more than the rasteriser can index")]
    TooManyTriangles(usize),
    #[error("{what} has length {found}, expected {expected}")]
    Length { what: &'static str, expected: usize, found: usize },
    #[error("attribute buffer of length {len} cannot hold {channels} channels per vertex")]
    Channels { len: usize, channels: usize },
    #[error("{0}")]
    Invalid(String),
}
