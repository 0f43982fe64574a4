//! Geometry core of strandhead: polyline strand sets stored as one flat point buffer with
//! per-strand offsets, triangle meshes, arc-length resampling, per-point orientation and
//! curvature, the paper's strand statistics (CS_ori, C_mean), and the geometric kernels
//! with hand-written backward passes (differentiable prismatization, camera-facing quad
//! strips).
//!
//! This crate knows nothing about heads, prompts, file formats, rendering or neural
//! networks; everything above it speaks in these types. (It also holds the workspace's one
//! atomic file write, [`fs::write_atomic`], so that every crate can share it.)
//!
//! Conventions (shared by the whole workspace): metres, y up, +z is the face's forward
//! direction, x to the avatar's left; a strand is an ordered polyline, root first.
//!
//! ```
//! use strandhead_geom::StrandSet;
//! use glam::Vec3;
//! let mut hair = StrandSet::new();
//! hair.push_strand(&[Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.6, 0.0), Vec3::new(0.0, 1.5, 0.0)]);
//! assert_eq!(hair.num_strands(), 1);
//! assert!((hair.strand_length(0) - 0.2).abs() < 1e-6);
//! ```

pub mod fs;
pub mod mesh;
pub mod prism;
pub mod prism_bench;
mod prism_kernel;
pub mod prism_math;
mod prism_mesh;
pub mod quad_strip;
pub mod sdf;
pub mod stats;
pub mod strands;

pub use mesh::TriMesh;
pub use prism::{PrismConfig, PrismGrad, Radius, StrandMesh, StrandMeshError, StrandMeshKind};
pub use stats::{c_mean, cs_ori, curvatures, orientations};
pub use strands::{StrandError, StrandSet};
