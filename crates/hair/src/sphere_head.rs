//! A sphere-and-neck test head for the braid, twist, loc and tie tests: fast, analytic and
//! independent of the MakeHuman assets. Centre (0, 1.6, 0), radius 9 cm, a neck cylinder of
//! radius 5 cm below it; the scalp is the sphere above 10° below its equator, without the
//! forehead.

use crate::surface::{HeadLandmarks, HeadSurface};
use glam::{Vec2, Vec3};
use strandhead_geom::TriMesh;

pub(crate) const C: Vec3 = Vec3::new(0.0, 1.6, 0.0);
pub(crate) const R: f32 = 0.09;
const NECK_R: f32 = 0.05;

pub(crate) struct SphereHead {
    mesh: TriMesh,
    uv: Vec<Vec2>,
    normals: Vec<Vec3>,
}

fn on_scalp(d: Vec3) -> bool {
    d.y > -0.17 && !(d.z > 0.5 && d.y < 0.45)
}

impl SphereHead {
    pub(crate) fn new() -> SphereHead {
        let (nu, nv) = (96usize, 48usize);
        let mut positions = Vec::new();
        let mut uv = Vec::new();
        for j in 0..=nv {
            for i in 0..=nu {
                let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
                let (th, ph) = (u * std::f32::consts::TAU, v * std::f32::consts::PI);
                let d = Vec3::new(ph.sin() * th.sin(), ph.cos(), ph.sin() * th.cos());
                positions.push(C + d * R);
                uv.push(Vec2::new(u, v));
            }
        }
        let mut faces = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let a = (j * (nu + 1) + i) as u32;
                let b = a + 1;
                let c = a + (nu + 1) as u32;
                let d = c + 1;
                let centre = (positions[a as usize] + positions[d as usize]) * 0.5 - C;
                if on_scalp(centre.normalize()) {
                    faces.push([a, c, b]);
                    faces.push([b, c, d]);
                }
            }
        }
        let normals = positions.iter().map(|p| (*p - C).normalize()).collect();
        SphereHead { mesh: TriMesh::new(positions, faces), uv, normals }
    }
}

fn sdf(p: Vec3) -> f32 {
    let sphere = (p - C).length() - R;
    // Neck: a vertical cylinder from the sphere's centre down.
    let q = p - C;
    let radial = Vec2::new(q.x, q.z).length() - NECK_R;
    let neck = if q.y < 0.0 { radial } else { (radial.max(0.0).powi(2) + q.y * q.y).sqrt().max(radial) };
    sphere.min(neck)
}

impl HeadSurface for SphereHead {
    fn scalp_mesh(&self) -> &TriMesh {
        &self.mesh
    }
    fn scalp_uv(&self) -> &[Vec2] {
        &self.uv
    }
    fn scalp_normals(&self) -> &[Vec3] {
        &self.normals
    }
    fn hairline(&self) -> &[u32] {
        &[]
    }
    fn landmarks(&self) -> HeadLandmarks {
        HeadLandmarks {
            crown: C + Vec3::Y * R,
            chin: C + Vec3::new(0.0, -0.11, 0.05),
            ear_left: C + Vec3::X * R,
            ear_right: C - Vec3::X * R,
            eye_left: C + Vec3::new(0.03, 0.0, 0.08),
            eye_right: C + Vec3::new(-0.03, 0.0, 0.08),
        }
    }
    fn head_sdf(&self, p: Vec3) -> (f32, Vec3) {
        let e = 1e-4;
        let v = sdf(p);
        let g = Vec3::new(
            sdf(p + Vec3::X * e) - sdf(p - Vec3::X * e),
            sdf(p + Vec3::Y * e) - sdf(p - Vec3::Y * e),
            sdf(p + Vec3::Z * e) - sdf(p - Vec3::Z * e),
        ) / (2.0 * e);
        (v, g.normalize_or(Vec3::Y))
    }
    fn face_sdf(&self, p: Vec3) -> (f32, Vec3) {
        // A slab in front of the face.
        let q = p - C;
        let v = (0.06 - q.z).max(q.y - 0.03).max(-0.1 - q.y).max(q.x.abs() - 0.06);
        (v, Vec3::Z)
    }
    fn head_bounds(&self) -> (Vec3, Vec3) {
        (C - Vec3::new(R, 0.2, R), C + Vec3::splat(R))
    }
    fn scalp_distance(&self, p: Vec3) -> f32 {
        let d = (p - C).normalize_or(Vec3::Y);
        if on_scalp(d) {
            return ((p - C).length() - R).abs();
        }
        // Off the scalp's directions: the nearest scalp vertex (coarse, but conservative).
        self.mesh.faces.iter().map(|f| self.mesh.positions[f[0] as usize].distance(p)).fold(f32::INFINITY, f32::min)
    }
}
