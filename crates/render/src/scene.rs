//! [`Scene`]: several meshes (a head, hair prisms, eyes, …) concatenated into one vertex and
//! face buffer for the rasteriser, with the asset each triangle belongs to, and the per-vertex
//! attributes the passes interpolate (normal, linear albedo, strand tangent, position along
//! the strand).

use glam::Vec3;
use std::ops::Range;
use strandhead_geom::{StrandMesh, TriMesh};

/// How an asset is shaded in the preview.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    /// Skin: wrapped Lambert plus a faint specular.
    Skin,
    /// Hair: strand-tangent (Kajiya–Kay) shading with two shifted lobes.
    Hair,
    /// Anything else: plain Lambert.
    Plain,
}

/// One mesh in a [`Scene`].
#[derive(Clone, Debug, PartialEq)]
pub struct Asset {
    pub name: String,
    pub material: Material,
    pub vertices: Range<usize>,
    pub faces: Range<usize>,
}

/// Concatenated meshes with per-vertex attributes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Linear RGB albedo.
    pub albedo: Vec<Vec3>,
    /// Unit strand tangent (root → tip) for hair vertices, zero elsewhere.
    pub tangents: Vec<Vec3>,
    /// Position along the strand, 0 at the root and 1 at the tip (0 for non-hair).
    pub along: Vec<f32>,
    pub faces: Vec<[u32; 3]>,
    pub assets: Vec<Asset>,
}

impl Scene {
    /// An empty scene.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of triangles.
    pub fn num_faces(&self) -> usize {
        self.faces.len()
    }

    fn push_asset(&mut self, name: &str, material: Material, nv: usize, faces: &[[u32; 3]]) -> usize {
        let base = self.positions.len() - nv;
        let f0 = self.faces.len();
        self.faces.extend(faces.iter().map(|f| f.map(|i| i + base as u32)));
        self.assets.push(Asset {
            name: name.to_string(),
            material,
            vertices: base..self.positions.len(),
            faces: f0..self.faces.len(),
        });
        self.assets.len() - 1
    }

    /// Adds a triangle mesh of one colour (linear RGB) with area-weighted normals; returns
    /// its asset index.
    pub fn add_mesh(&mut self, name: &str, material: Material, mesh: &TriMesh, albedo: Vec3) -> usize {
        let n = mesh.positions.len();
        self.positions.extend_from_slice(&mesh.positions);
        self.normals.extend(mesh.vertex_normals());
        self.albedo.extend(std::iter::repeat_n(albedo, n));
        self.tangents.extend(std::iter::repeat_n(Vec3::ZERO, n));
        self.along.extend(std::iter::repeat_n(0.0, n));
        self.push_asset(name, material, n, &mesh.faces)
    }

    /// Adds a strand mesh (prisms or quad strips) built from `points` (strand after strand,
    /// the layout the mesh was built from). `strand_albedo` gives each strand's linear
    /// colour (one entry: used for every strand). Tangents come from the strand polyline at
    /// each vertex's point, so shading follows the hair, not the prism facets.
    pub fn add_strands(&mut self, name: &str, mesh: &StrandMesh, points: &[Vec3], strand_albedo: &[Vec3]) -> usize {
        let p = mesh.points_per_strand().max(1);
        let n = mesh.positions().len();
        self.positions.extend_from_slice(mesh.positions());
        self.normals.extend_from_slice(mesh.normals());
        for (&s, &j) in mesh.strand_ids().iter().zip(mesh.point_indices()) {
            let (s, j) = (s as usize, j as usize);
            let base = s * p;
            let (a, b) = if j + 1 < p { (j, j + 1) } else { (j.saturating_sub(1), j) };
            let t = points
                .get(base + b)
                .zip(points.get(base + a))
                .map_or(Vec3::ZERO, |(b, a)| (*b - *a).normalize_or_zero());
            self.tangents.push(t);
            self.along.push(if p > 1 { j as f32 / (p - 1) as f32 } else { 0.0 });
            let c = match strand_albedo.len() {
                0 => Vec3::splat(0.1),
                1 => strand_albedo[0],
                k => strand_albedo[s % k],
            };
            self.albedo.push(c);
        }
        self.push_asset(name, Material::Hair, n, mesh.faces())
    }

    /// Index of the asset that triangle `t` belongs to.
    pub fn asset_of_face(&self, t: usize) -> Option<usize> {
        let k = self.assets.partition_point(|a| a.faces.end <= t);
        (k < self.assets.len() && self.assets[k].faces.contains(&t)).then_some(k)
    }

    /// Centre and radius of the bounding sphere of all vertices (`None` when empty).
    pub fn bounding_sphere(&self) -> Option<(Vec3, f32)> {
        let first = *self.positions.first()?;
        let (lo, hi) = self.positions.iter().fold((first, first), |(l, h), p| (l.min(*p), h.max(*p)));
        let c = 0.5 * (lo + hi);
        let r = self.positions.iter().map(|p| p.distance(c)).fold(0.0f32, f32::max);
        Some((c, r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assets_map_faces_back() {
        let mut s = Scene::new();
        let a = crate::shapes::cuboid(Vec3::ZERO, Vec3::ONE);
        s.add_mesh("a", Material::Plain, &a, Vec3::ONE);
        s.add_mesh("b", Material::Skin, &a, Vec3::ONE);
        assert_eq!(s.num_faces(), 24);
        assert_eq!(s.asset_of_face(0), Some(0));
        assert_eq!(s.asset_of_face(11), Some(0));
        assert_eq!(s.asset_of_face(12), Some(1));
        assert_eq!(s.asset_of_face(24), None);
        assert!(s.faces[12..].iter().all(|f| f.iter().all(|&i| (8..16).contains(&i))));
    }
}
