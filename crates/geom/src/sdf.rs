//! Signed distance to a closed triangle mesh: [`MeshSdf`] answers exact queries through a
//! BVH (parry3d), [`SdfGrid`] samples it on a regular grid for fast trilinear value and
//! gradient look-ups inside losses.
//!
//! Convention: negative inside, positive outside, metres. The mesh must be closed and
//! consistently wound with outward normals (see [`TriMesh::is_closed_consistent`]); the
//! sign comes from angle-weighted pseudo-normals, which is exact for such meshes.
//!
//! Grid construction (why it is fast): exact distances are needed only near the surface,
//! where collisions happen. We query the exact SDF on a coarse lattice (every
//! [`COARSE_STRIDE`]-th node), then query every fine node exactly inside each coarse cell
//! whose corners come within `exact_band + cell diagonal` of the surface (the SDF is
//! 1-Lipschitz, so no node within `exact_band` of the surface can be missed). The other
//! fine nodes are trilinear in the coarse values. Every lookup within `exact_band` minus
//! one fine cell diagonal of the surface therefore interpolates exact nodes only.
//!
//! A grid may also carry [`SdfBricks`]: finer lattices inside cells where the distance has
//! a crease (built by the head crate's builder); lookups in such a cell interpolate in the
//! brick, and value and gradient stay one piecewise-trilinear function.
//!
//! ```
//! use strandhead_geom::{TriMesh, sdf::{MeshSdf, SdfGrid}};
//! use glam::Vec3;
//! // A unit cube centred at the origin, outward-facing.
//! let p = [[-1., -1., -1.], [1., -1., -1.], [1., 1., -1.], [-1., 1., -1.], [-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]];
//! let positions = p.iter().map(|v| Vec3::from_array(*v) * 0.5).collect();
//! let faces = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]];
//! let cube = TriMesh::new(positions, faces);
//! let exact = MeshSdf::new(&cube);
//! assert!((exact.distance(Vec3::ZERO) + 0.5).abs() < 1e-6);
//! assert!((exact.distance(Vec3::new(1.0, 0.0, 0.0)) - 0.5).abs() < 1e-6);
//! let grid = SdfGrid::from_mesh(&cube, 32, 0.2);
//! assert!((grid.value(Vec3::new(0.7, 0.1, 0.0)) - 0.2).abs() < 1e-3);
//! ```

use crate::TriMesh;
use glam::Vec3;
use parry3d::math::Point;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::{TriMesh as ParryTriMesh, TriMeshFlags};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Fine nodes per coarse cell edge when building a [`SdfGrid`].
pub const COARSE_STRIDE: usize = 4;

/// Default distance from the surface within which grid nodes are exact (metres).
pub const DEFAULT_EXACT_BAND: f32 = 0.026;

/// Why an SDF could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SdfError {
    #[error("mesh for the SDF has no triangles")]
    Empty,
    #[error("mesh for the SDF has a non-finite vertex position (index {0})")]
    NonFinite(usize),
    #[error("mesh for the SDF has a face index {index} out of range ({vertices} vertices)")]
    BadIndex { index: u32, vertices: usize },
    #[error("SDF grid resolution {0} is out of range (2..=1024)")]
    Resolution(usize),
}

/// The closest point of a mesh to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    pub point: Vec3,
    /// Index of the triangle it lies on.
    pub triangle: u32,
    /// Barycentric coordinates of `point` in that triangle.
    pub barycentric: [f32; 3],
    /// Signed distance from the query to the mesh (negative inside).
    pub signed_distance: f32,
}

/// Exact signed distance to a closed, consistently wound triangle mesh.
#[derive(Clone)]
pub struct MeshSdf {
    shape: ParryTriMesh,
}

impl std::fmt::Debug for MeshSdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshSdf").field("triangles", &self.shape.indices().len()).finish()
    }
}

impl MeshSdf {
    /// Builds the BVH. Panics on an empty or malformed mesh; use [`MeshSdf::try_new`] for
    /// meshes from untrusted input.
    pub fn new(mesh: &TriMesh) -> MeshSdf {
        match Self::try_new(mesh) {
            Ok(s) => s,
            Err(e) => panic!("MeshSdf::new: {e}"),
        }
    }

    /// Builds the BVH, refusing empty meshes, bad indices and non-finite positions.
    pub fn try_new(mesh: &TriMesh) -> Result<MeshSdf, SdfError> {
        if mesh.faces.is_empty() {
            return Err(SdfError::Empty);
        }
        if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
            return Err(SdfError::NonFinite(i));
        }
        let n = mesh.positions.len();
        if let Some(&index) = mesh.faces.iter().flatten().find(|&&i| i as usize >= n) {
            return Err(SdfError::BadIndex { index, vertices: n });
        }
        let verts = mesh.positions.iter().map(|p| Point::new(p.x, p.y, p.z)).collect();
        let shape =
            ParryTriMesh::with_flags(verts, mesh.faces.clone(), TriMeshFlags::ORIENTED).map_err(|_| SdfError::Empty)?;
        Ok(MeshSdf { shape })
    }

    /// Signed distance from `p` to the mesh (negative inside).
    pub fn distance(&self, p: Vec3) -> f32 {
        self.closest(p).signed_distance
    }

    /// Signed distance when the surface is within `max_dist` of `p`, else `None`. Much
    /// faster than [`distance`](Self::distance) far from the surface: the BVH walk skips
    /// everything farther than `max_dist`.
    pub fn distance_within(&self, p: Vec3, max_dist: f32) -> Option<f32> {
        let q = Point::new(p.x, p.y, p.z);
        let (proj, _) = self.shape.project_local_point_and_get_location_with_max_dist(&q, false, max_dist)?;
        let d = (p - Vec3::new(proj.point.x, proj.point.y, proj.point.z)).length();
        Some(if proj.is_inside { -d } else { d })
    }

    /// The closest point on the mesh, its triangle, barycentrics and the signed distance.
    pub fn closest(&self, p: Vec3) -> Closest {
        let q = Point::new(p.x, p.y, p.z);
        let (proj, (tri, loc)) = self.shape.project_local_point_and_get_location(&q, false);
        let point = Vec3::new(proj.point.x, proj.point.y, proj.point.z);
        let d = (p - point).length();
        let barycentric = loc.barycentric_coordinates().unwrap_or([1.0 / 3.0; 3]);
        Closest { point, triangle: tri, barycentric, signed_distance: if proj.is_inside { -d } else { d } }
    }
}

/// A signed distance field sampled on a regular grid of nodes, with trilinear
/// interpolation. Outside the grid's box the value is the distance to the box plus the
/// value at the clamped point, so it keeps growing away from the head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SdfGrid {
    /// Position of node (0, 0, 0).
    pub origin: Vec3,
    /// Node spacing (metres), the same along all axes.
    pub cell: f32,
    /// Number of nodes along x, y, z.
    pub dims: [usize; 3],
    /// Node values, x fastest: index = i + nx * (j + ny * k).
    pub values: Vec<f32>,
    /// Nodes closer than this to the surface hold exact distances.
    pub exact_band: f32,
    /// Finer node lattices inside some cells (where the distance has a crease that trilinear
    /// interpolation across a whole cell would round off); empty for a plain grid.
    #[serde(default)]
    pub bricks: SdfBricks,
}

/// Largest [`SdfBricks::factor`] a lookup accepts (bricks with a larger one are ignored).
pub const MAX_BRICK_FACTOR: usize = 64;

/// "This cell has no brick" in [`SdfBricks::cell_brick`].
pub const NO_BRICK: u32 = u32::MAX;

/// Refinement of an [`SdfGrid`]: some cells carry a brick, a lattice of `(factor + 1)³`
/// nodes spanning the cell (its corners are the cell's own nodes), and lookups in such a
/// cell interpolate trilinearly in the brick's sub-cell instead of across the whole cell.
///
/// A builder keeps the field continuous: a brick node on the boundary of a cell without a
/// brick holds the coarse trilinear value there (a brick reproduces a trilinear function
/// exactly, so the two sides agree on the shared face, edge or corner).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SdfBricks {
    /// Sub-cells along each edge of a brick (≥ 2 when there are bricks).
    pub factor: usize,
    /// For every grid cell (x fastest over `dims − 1`; cell (i, j, k) has node (i, j, k) as
    /// its lowest corner), the index of its brick or [`NO_BRICK`]. Empty when there are no
    /// bricks; any other length than the cell count disables them.
    pub cell_brick: Vec<u32>,
    /// Brick node values, `(factor + 1)³` per brick, x fastest within a brick.
    pub values: Vec<f32>,
}

impl SdfBricks {
    /// Number of bricks.
    pub fn len(&self) -> usize {
        if !(2..=MAX_BRICK_FACTOR).contains(&self.factor) {
            return 0;
        }
        self.values.len() / (self.factor + 1).pow(3)
    }

    /// True when no cell is refined.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl SdfGrid {
    /// Exact SDF of `mesh` sampled on a grid over its bounding box grown by `margin`, with
    /// `resolution` nodes along the box's longest axis. Panics on an empty mesh or a
    /// resolution outside 2..=1024; see [`SdfGrid::try_from_mesh`].
    pub fn from_mesh(mesh: &TriMesh, resolution: usize, margin: f32) -> SdfGrid {
        match Self::try_from_mesh(mesh, resolution, margin) {
            Ok(g) => g,
            Err(e) => panic!("SdfGrid::from_mesh: {e}"),
        }
    }

    /// Like [`SdfGrid::from_mesh`], returning an error for bad input.
    pub fn try_from_mesh(mesh: &TriMesh, resolution: usize, margin: f32) -> Result<SdfGrid, SdfError> {
        let sdf = MeshSdf::try_new(mesh)?;
        let (lo, hi) = mesh.bounds().ok_or(SdfError::Empty)?;
        Self::from_sdf(&sdf, lo - Vec3::splat(margin), hi + Vec3::splat(margin), resolution, DEFAULT_EXACT_BAND)
    }

    /// Samples `sdf` over the box `lo..hi` (`resolution` nodes along its longest axis),
    /// exact within `exact_band` of the surface (see the module notes).
    pub fn from_sdf(
        sdf: &MeshSdf,
        lo: Vec3,
        hi: Vec3,
        resolution: usize,
        exact_band: f32,
    ) -> Result<SdfGrid, SdfError> {
        if !(2..=1024).contains(&resolution) {
            return Err(SdfError::Resolution(resolution));
        }
        let ext = (hi - lo).max(Vec3::splat(1e-6));
        let cell = ext.max_element() / (resolution - 1) as f32;
        // Round each axis up to whole coarse cells so the coarse lattice covers the grid.
        let dim = |e: f32| {
            let n = (e / cell).ceil() as usize + 1;
            let cells = (n - 1).div_ceil(COARSE_STRIDE).max(1);
            cells * COARSE_STRIDE + 1
        };
        let dims = [dim(ext.x), dim(ext.y), dim(ext.z)];
        let [nx, ny, nz] = dims;
        let node = |i: usize, j: usize, k: usize| lo + Vec3::new(i as f32, j as f32, k as f32) * cell;

        // 1. Coarse lattice, exact.
        let s = COARSE_STRIDE;
        let cdims = [(nx - 1) / s + 1, (ny - 1) / s + 1, (nz - 1) / s + 1];
        let coarse: Vec<f32> = (0..cdims[0] * cdims[1] * cdims[2])
            .into_par_iter()
            .map(|idx| {
                let i = idx % cdims[0];
                let j = (idx / cdims[0]) % cdims[1];
                let k = idx / (cdims[0] * cdims[1]);
                sdf.distance(node(i * s, j * s, k * s))
            })
            .collect();
        let cval = |i: usize, j: usize, k: usize| coarse[i + cdims[0] * (j + cdims[1] * k)];

        // 2. Fine nodes, one z-slab of coarse cells per task so writes never overlap.
        let slab = nx * ny * s;
        let mut values = vec![0f32; nx * ny * nz];
        values.par_chunks_mut(slab).enumerate().for_each(|(ck, chunk)| {
            let k0 = ck * s;
            for kk in 0..s.min(nz - k0) {
                let k = k0 + kk;
                // The last slab row (k = nz - 1) belongs to the cell below it.
                let ckc = (k / s).min(cdims[2] - 2);
                let tz = (k - ckc * s) as f32 / s as f32;
                for j in 0..ny {
                    let cj = (j / s).min(cdims[1] - 2);
                    let ty = (j - cj * s) as f32 / s as f32;
                    for i in 0..nx {
                        let ci = (i / s).min(cdims[0] - 2);
                        let tx = (i - ci * s) as f32 / s as f32;
                        let c = [
                            cval(ci, cj, ckc),
                            cval(ci + 1, cj, ckc),
                            cval(ci, cj + 1, ckc),
                            cval(ci + 1, cj + 1, ckc),
                            cval(ci, cj, ckc + 1),
                            cval(ci + 1, cj, ckc + 1),
                            cval(ci, cj + 1, ckc + 1),
                            cval(ci + 1, cj + 1, ckc + 1),
                        ];
                        // 1-Lipschitz lower bound on |d| at this node from the corners;
                        // only nodes that may lie within the band get an exact query.
                        let mut lower = 0f32;
                        for (ci_, cv) in c.iter().enumerate() {
                            let off = Vec3::new(
                                (if ci_ & 1 == 1 { 1.0 - tx } else { tx }) * s as f32,
                                (if ci_ & 2 == 2 { 1.0 - ty } else { ty }) * s as f32,
                                (if ci_ & 4 == 4 { 1.0 - tz } else { tz }) * s as f32,
                            );
                            lower = lower.max(cv.abs() - off.length() * cell);
                        }
                        let near = lower < exact_band;
                        let coarse_v = trilinear(&c, tx, ty, tz);
                        let v = if near {
                            // Beyond the band the coarse value is kept, never closer
                            // than the band (its sign cannot be wrong that far out).
                            sdf.distance_within(node(i, j, k), exact_band)
                                .unwrap_or_else(|| coarse_v.signum() * coarse_v.abs().max(exact_band))
                        } else {
                            coarse_v
                        };
                        chunk[i + nx * (j + ny * kk)] = v;
                    }
                }
            }
        });
        Ok(SdfGrid { origin: lo, cell, dims, values, exact_band, bricks: SdfBricks::default() })
    }

    /// The grid's box (first and last node positions).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let n = Vec3::new(self.dims[0] as f32 - 1.0, self.dims[1] as f32 - 1.0, self.dims[2] as f32 - 1.0);
        (self.origin, self.origin + n * self.cell)
    }

    fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.values[i + self.dims[0] * (j + self.dims[1] * k)]
    }

    /// Trilinear value at a point inside the box, and its exact gradient.
    fn inside(&self, q: Vec3) -> (f32, Vec3) {
        let g = (q - self.origin) / self.cell;
        let mut idx = [0usize; 3];
        let mut t = [0f32; 3];
        for a in 0..3 {
            let n = self.dims[a];
            let c = g[a].clamp(0.0, (n - 1) as f32);
            // c >= 0 (or NaN, which casts to 0), so truncation is the floor; `floor` is a
            // libm call without SSE4.1 and showed up at 5 % of dense-hair growth.
            let i = (c as usize).min(n - 2);
            idx[a] = i;
            t[a] = c - i as f32;
        }
        let [i, j, k] = idx;
        if let Some(b) = self.brick_at(i, j, k) {
            return self.inside_brick(b, t);
        }
        let c = [
            self.at(i, j, k),
            self.at(i + 1, j, k),
            self.at(i, j + 1, k),
            self.at(i + 1, j + 1, k),
            self.at(i, j, k + 1),
            self.at(i + 1, j, k + 1),
            self.at(i, j + 1, k + 1),
            self.at(i + 1, j + 1, k + 1),
        ];
        let (v, d) = trilinear_grad(&c, t);
        (v, d / self.cell)
    }

    /// The brick of cell (i, j, k), if it has one (and the bricks are well formed).
    #[inline]
    fn brick_at(&self, i: usize, j: usize, k: usize) -> Option<usize> {
        let b = &self.bricks;
        if b.cell_brick.is_empty() {
            return None;
        }
        let [nx, ny, nz] = self.dims;
        if b.cell_brick.len() != (nx - 1) * (ny - 1) * (nz - 1) {
            return None;
        }
        let brick = b.cell_brick[i + (nx - 1) * (j + (ny - 1) * k)];
        if brick == NO_BRICK || !(2..=MAX_BRICK_FACTOR).contains(&b.factor) {
            return None;
        }
        ((brick as usize + 1) * (b.factor + 1).pow(3) <= b.values.len()).then_some(brick as usize)
    }

    /// Trilinear value and gradient in brick `brick` at fractions `t` of its cell.
    fn inside_brick(&self, brick: usize, t: [f32; 3]) -> (f32, Vec3) {
        let r = self.bricks.factor;
        let m = r + 1;
        let mut sub = [0usize; 3];
        let mut f = [0f32; 3];
        for a in 0..3 {
            let s = t[a] * r as f32;
            let i = (s as usize).min(r - 1);
            sub[a] = i;
            f[a] = s - i as f32;
        }
        let vals = &self.bricks.values[brick * m * m * m..(brick + 1) * m * m * m];
        let at = |di: usize, dj: usize, dk: usize| vals[sub[0] + di + m * (sub[1] + dj + m * (sub[2] + dk))];
        let c =
            [at(0, 0, 0), at(1, 0, 0), at(0, 1, 0), at(1, 1, 0), at(0, 0, 1), at(1, 0, 1), at(0, 1, 1), at(1, 1, 1)];
        let (v, d) = trilinear_grad(&c, f);
        (v, d * (r as f32 / self.cell))
    }

    /// Trilinear value; outside the box, the distance to the box plus the value at the
    /// clamped point.
    pub fn value(&self, p: Vec3) -> f32 {
        self.value_grad(p).0
    }

    /// Trilinear value and its exact gradient (of the same piecewise formula as
    /// [`value`](Self::value), so finite differences of `value` match it).
    pub fn value_grad(&self, p: Vec3) -> (f32, Vec3) {
        let (lo, hi) = self.bounds();
        let q = p.clamp(lo, hi);
        let (v, g) = self.inside(q);
        let off = p - q;
        let dist = off.length();
        if dist == 0.0 {
            return (v, g);
        }
        // Clamped axes do not move q, so their part of g drops out.
        let mask = Vec3::new((off.x == 0.0) as u8 as f32, (off.y == 0.0) as u8 as f32, (off.z == 0.0) as u8 as f32);
        (v + dist, g * mask + off / dist)
    }
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// Trilinear value at fractions `t` of a cell and its partial derivatives per unit of `t`.
fn trilinear_grad(c: &[f32; 8], t: [f32; 3]) -> (f32, Vec3) {
    let [tx, ty, tz] = t;
    let v = trilinear(c, tx, ty, tz);
    let dx = lerp(lerp(c[1] - c[0], c[3] - c[2], ty), lerp(c[5] - c[4], c[7] - c[6], ty), tz);
    let dy = lerp(lerp(c[2] - c[0], c[3] - c[1], tx), lerp(c[6] - c[4], c[7] - c[5], tx), tz);
    let dz = lerp(lerp(c[4] - c[0], c[5] - c[1], tx), lerp(c[6] - c[2], c[7] - c[3], tx), ty);
    (v, Vec3::new(dx, dy, dz))
}

/// Trilinear interpolation of a cell's corner values at fractions `tx, ty, tz` (0..1)
/// along x, y, z; corners ordered by (x, y, z) bits: `c[ix + 2 iy + 4 iz]`. The lookup of
/// [`SdfGrid`] and its builders share it.
pub fn trilinear(c: &[f32; 8], tx: f32, ty: f32, tz: f32) -> f32 {
    lerp(lerp(lerp(c[0], c[1], tx), lerp(c[2], c[3], tx), ty), lerp(lerp(c[4], c[5], tx), lerp(c[6], c[7], tx), ty), tz)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A UV sphere, outward-facing, closed.
    fn sphere(r: f32, rings: usize, segs: usize) -> TriMesh {
        let mut pos = vec![Vec3::new(0.0, r, 0.0)];
        for i in 1..rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segs {
                let ph = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
                pos.push(Vec3::new(r * th.sin() * ph.cos(), r * th.cos(), r * th.sin() * ph.sin()));
            }
        }
        pos.push(Vec3::new(0.0, -r, 0.0));
        let last = pos.len() as u32 - 1;
        let ring = |i: usize, j: usize| (1 + (i - 1) * segs + j % segs) as u32;
        let mut f = Vec::new();
        for j in 0..segs {
            f.push([0, ring(1, j + 1), ring(1, j)]);
            f.push([last, ring(rings - 1, j), ring(rings - 1, j + 1)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segs {
                f.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
                f.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
            }
        }
        TriMesh::new(pos, f)
    }

    #[test]
    fn exact_sdf_sign_and_magnitude_on_sphere() {
        let m = sphere(0.1, 48, 96);
        assert!(m.is_closed_consistent());
        let s = MeshSdf::new(&m);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..200 {
            let dir = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                .normalize_or(Vec3::X);
            let r: f32 = rng.gen_range(0.02..0.2);
            let d = s.distance(dir * r);
            // The polygonal sphere lies within 0.3 mm of the true one at this tessellation.
            assert!((d - (r - 0.1)).abs() < 5e-4, "r {r} d {d}");
        }
    }

    #[test]
    fn grid_matches_exact_near_surface_and_gradient_matches_fd() {
        let m = sphere(0.1, 32, 64);
        let exact = MeshSdf::new(&m);
        let g = SdfGrid::from_mesh(&m, 96, 0.05);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut worst = 0f32;
        for _ in 0..500 {
            let dir = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                .normalize_or(Vec3::X);
            let p = dir * rng.gen_range(0.08..0.12);
            worst = worst.max((g.value(p) - exact.distance(p)).abs());
        }
        assert!(worst < 1e-3, "grid error {worst}");
        // Gradient vs central differences, inside, outside and beyond the box.
        for p in [Vec3::new(0.031, 0.052, -0.017), Vec3::new(0.123, 0.01, 0.02), Vec3::new(0.4, -0.3, 0.05)] {
            let (_, gr) = g.value_grad(p);
            let h = 1e-4;
            for a in 0..3 {
                let mut e = Vec3::ZERO;
                e[a] = h;
                let fd = (g.value(p + e) - g.value(p - e)) / (2.0 * h);
                assert!((fd - gr[a]).abs() < 2e-2, "axis {a} at {p}: fd {fd} vs {}", gr[a]);
            }
            assert!((gr.length() - 1.0).abs() < 0.1, "|grad| {} at {p}", gr.length());
        }
        // Far outside: grows with the distance to the box.
        let far = Vec3::new(2.0, 0.0, 0.0);
        assert!((g.value(far) - exact.distance(far)).abs() < 0.01);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(MeshSdf::try_new(&TriMesh::default()), Err(SdfError::Empty)));
        let mut m = sphere(0.1, 8, 8);
        m.faces[0][0] = 10_000;
        assert!(matches!(MeshSdf::try_new(&m), Err(SdfError::BadIndex { .. })));
        let mut m = sphere(0.1, 8, 8);
        m.positions[3].x = f32::NAN;
        assert!(matches!(MeshSdf::try_new(&m), Err(SdfError::NonFinite(3))));
        assert!(matches!(SdfGrid::try_from_mesh(&sphere(0.1, 8, 8), 1, 0.0), Err(SdfError::Resolution(1))));
    }
}
