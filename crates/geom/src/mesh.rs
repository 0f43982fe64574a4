//! [`TriMesh`]: an indexed triangle mesh with optional per-vertex attributes.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// An indexed triangle mesh (counter-clockwise = front face, normals point outward).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A mesh from positions and faces.
    pub fn new(positions: Vec<Vec3>, faces: Vec<[u32; 3]>) -> Self {
        Self { positions, faces }
    }

    /// Area-weighted vertex normals (unit length; zero for vertices with no area around them).
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; self.positions.len()];
        for f in &self.faces {
            let [a, b, c] = f.map(|i| self.positions[i as usize]);
            // The cross product's length is twice the area: this is the area weighting.
            let fnorm = (b - a).cross(c - a);
            for &i in f {
                n[i as usize] += fnorm;
            }
        }
        n.iter_mut().for_each(|v| *v = v.normalize_or_zero());
        n
    }

    /// Total surface area.
    pub fn area(&self) -> f32 {
        self.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| self.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Signed volume (positive for a closed mesh with outward-facing triangles).
    pub fn signed_volume(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| self.positions[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Axis-aligned bounds, `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// True when every undirected edge is shared by exactly two faces that traverse it in
    /// opposite directions: a closed, consistently wound 2-manifold (ignoring vertex
    /// manifoldness).
    pub fn is_closed_consistent(&self) -> bool {
        use std::collections::HashMap;
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for f in &self.faces {
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                if a == b {
                    return false;
                }
                *directed.entry((a, b)).or_default() += 1;
            }
        }
        directed.iter().all(|(&(a, b), &c)| c == 1 && directed.get(&(b, a)) == Some(&1))
    }

    /// Appends another mesh, offsetting its indices.
    pub fn append(&mut self, other: &TriMesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.faces.extend(other.faces.iter().map(|f| f.map(|i| i + base)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn tetra() -> TriMesh {
        TriMesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z], vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    }

    #[test]
    fn tetra_is_closed_with_positive_volume() {
        let t = tetra();
        assert!(t.is_closed_consistent());
        assert!((t.signed_volume() - 1.0 / 6.0).abs() < 1e-9);
        let mut flipped = t.clone();
        flipped.faces[0].swap(1, 2);
        assert!(!flipped.is_closed_consistent());
    }
}
