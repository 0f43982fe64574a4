//! What the hair crate needs from a head, as a trait, so that growth, interpolation and the
//! metrics can run on the parametric head ([`strandhead_head::Head`]) or on any other head
//! model that provides a scalp and signed distances.

use glam::{Vec2, Vec3};
use strandhead_geom::TriMesh;

/// A head as the hair sees it: where hair may grow (the scalp mesh with a UV per vertex), the
/// head's signed distance (negative inside) and the face volume's signed distance (negative
/// inside the face region extruded forward).
pub trait HeadSurface: Sync {
    /// The scalp surface; hair roots are sampled on its triangles.
    fn scalp_mesh(&self) -> &TriMesh;
    /// Scalp UV per scalp vertex, in `[0, 1]^2`.
    fn scalp_uv(&self) -> &[Vec2];
    /// Unit outward normal per scalp vertex.
    fn scalp_normals(&self) -> &[Vec3];
    /// Scalp vertex indices of the hairline (the scalp's boundary), in order.
    fn hairline(&self) -> &[u32];
    /// Points the styles are placed by.
    fn landmarks(&self) -> HeadLandmarks;
    /// Signed distance to the head and its gradient (unit outward normal near the surface).
    fn head_sdf(&self, p: Vec3) -> (f32, Vec3);
    /// Signed distance to the face volume and its gradient.
    fn face_sdf(&self, p: Vec3) -> (f32, Vec3);
    /// Bounds of the head mesh (min, max).
    fn head_bounds(&self) -> (Vec3, Vec3);
    /// Distance from `p` to the closest point of the scalp surface.
    fn scalp_distance(&self, p: Vec3) -> f32;
}

/// Head landmarks the styles are laid out by (metres, world space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadLandmarks {
    /// Highest point of the head.
    pub crown: Vec3,
    /// Lowest point of the chin.
    pub chin: Vec3,
    /// Centroids of the ears (left = +x).
    pub ear_left: Vec3,
    pub ear_right: Vec3,
    /// Eyeball centres.
    pub eye_left: Vec3,
    pub eye_right: Vec3,
}

impl HeadSurface for strandhead_head::Head {
    fn scalp_normals(&self) -> &[Vec3] {
        &self.scalp.normals
    }
    fn hairline(&self) -> &[u32] {
        &self.scalp.boundary
    }
    fn landmarks(&self) -> HeadLandmarks {
        let l = &self.landmarks;
        HeadLandmarks {
            crown: l.crown,
            chin: l.chin,
            ear_left: l.ear_left,
            ear_right: l.ear_right,
            eye_left: l.eye_left,
            eye_right: l.eye_right,
        }
    }
    fn scalp_mesh(&self) -> &TriMesh {
        &self.scalp.mesh
    }
    fn scalp_uv(&self) -> &[Vec2] {
        &self.scalp.uv
    }
    fn head_sdf(&self, p: Vec3) -> (f32, Vec3) {
        self.sdf.value_grad(p)
    }
    fn face_sdf(&self, p: Vec3) -> (f32, Vec3) {
        self.face_sdf.value_grad(p)
    }
    fn head_bounds(&self) -> (Vec3, Vec3) {
        self.mesh.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO))
    }
    fn scalp_distance(&self, p: Vec3) -> f32 {
        self.scalp.project(p).position.distance(p)
    }
}
