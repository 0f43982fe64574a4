//! Fast construction of the head's [`SdfGrid`]s, coarse to fine: exact BVH distances on a
//! coarse lattice, then levels that halve the cell until the grid's, each refining only
//! the cells that need it.
//!
//! 1. **Coarsest level** (cell ≤ [`COARSEST_CELL`]): the exact distance (parry3d BVH) and
//!    nearest triangle of every node.
//! 2. **Each halving.** A parent cell is refined when all its corners hold a nearest
//!    triangle and a point in it may lie within the reach (`GridOptions::propagate`) of the
//!    surface (every corner is then within the reach plus the cell diagonal); at the last
//!    halving it must also be a crease: corner gradients differing by more than
//!    `SMOOTH_TOL` (a fold, the lips, the medial axis). Elsewhere new nodes are trilinear
//!    in the parent (the distance is smooth there: off by about cell · tol / 8).
//!    In refined cells, the nodes within the exact band (`band_cells` of this level's
//!    cells) get their nearest triangle by rasterising every triangle over its box grown
//!    by the band (ties to the lower index), signed by the angle-weighted pseudo-normal of
//!    the closest feature (Bærentzen & Aanæs; exact for a closed, consistently wound mesh).
//!    Other new nodes test the parent corners' triangles and walk the mesh from the best
//!    (across the edge, around the vertex the closest point lies on) while it gets closer;
//!    off the band (band ≥ √3 cells) a node is farther from the surface than from its
//!    nearest parent node, so it takes that node's sign.
//!
//! 3. **Repair sweeps** ([`NEAREST_SWEEPS`] Jacobi passes at the grid): every node within
//!    the reach also tries its six neighbours' triangles and walks from a better one (a walk
//!    from the parent's candidates can stop on a farther sheet).
//! 4. **Bricks** (`GridOptions::brick_factor`): cells within the reach whose corner
//!    gradients differ by more than `GridOptions::brick_crease` (ear folds, the lips, the
//!    medial axis close to the surface, where trilinear across a cell is off by up to
//!    about cell / 2) get a finer lattice of closest-triangle distances, exact within a
//!    cell of the surface (see `SdfBricks` in `strandhead_geom::sdf`).
//!
//! Every level is computed in parallel z-planes that read only the level above, the band
//! in parallel z-slabs and the bricks one per task, so the result is the same on any
//! number of threads.

use glam::Vec3;
use rayon::prelude::*;
use strandhead_geom::sdf::{trilinear, SdfBricks, SdfError, SdfGrid, MAX_BRICK_FACTOR, NO_BRICK};
use strandhead_geom::TriMesh;

/// Default exact band of the coarser levels, in their cells.
pub const DEFAULT_BAND_CELLS: f32 = 1.8;

/// Smallest exact band, in cells (√3 ≈ 1.73 for the sign argument in the module notes).
const BAND_MIN_CELLS: f32 = 1.75;

/// "No triangle".
const NONE: u32 = u32::MAX;

/// Most nodes a grid may have (about 1 GB of build state beyond this).
const MAX_NODES: usize = 64 << 20;

/// Where on a triangle its closest point to a query lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feature {
    Face,
    /// Edge k runs from vertex k to vertex (k + 1) % 3.
    Edge(u8),
    Vertex(u8),
}

/// Closest point on triangle `t` to `p`, and the feature it lies on (Ericson, Real-Time
/// Collision Detection, 5.1.5, by Voronoi regions). Degenerate triangles fall back to the
/// nearest of their edges.
fn closest_on_triangle(p: Vec3, t: &[Vec3; 3]) -> (Vec3, Feature) {
    let [a, b, c] = *t;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let sum = va + vb + vc;
    if sum > 0.0 && sum.is_finite() {
        let v = vb / sum;
        let w = vc / sum;
        return (a + ab * v + ac * w, Feature::Face);
    }
    // Degenerate (collinear or coincident corners): nearest point of the three edges.
    let seg = |x: Vec3, y: Vec3| {
        let d = y - x;
        let l2 = d.length_squared();
        let s = if l2 > 0.0 { ((p - x).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
        x + d * s
    };
    let cands = [(seg(a, b), Feature::Edge(0)), (seg(b, c), Feature::Edge(1)), (seg(c, a), Feature::Edge(2))];
    let mut best = cands[0];
    for c in &cands[1..] {
        if c.0.distance_squared(p) < best.0.distance_squared(p) {
            best = *c;
        }
    }
    best
}

/// Triangles and the pseudo-normals of their features, for distances and signs.
struct Triangles {
    corners: Vec<[Vec3; 3]>,
    face_normal: Vec<Vec3>,
    /// Sum of the unit normals of the faces on each edge (local edge k: vertex k → k+1).
    edge_normal: Vec<[Vec3; 3]>,
    /// Mesh vertex of each corner, for `vertex_normal`.
    vertex: Vec<[u32; 3]>,
    /// Angle-weighted sum of face normals around each mesh vertex.
    vertex_normal: Vec<Vec3>,
    /// The triangle across each local edge (`NONE` on a boundary or a non-manifold edge).
    across: Vec<[u32; 3]>,
    /// Triangles around each vertex: `ring[ring_start[v]..ring_start[v + 1]]`.
    ring_start: Vec<u32>,
    ring: Vec<u32>,
}

impl Triangles {
    fn new(mesh: &TriMesh) -> Triangles {
        let corners: Vec<[Vec3; 3]> = mesh.faces.iter().map(|f| f.map(|v| mesh.positions[v as usize])).collect();
        let face_normal: Vec<Vec3> =
            corners.iter().map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize_or_zero()).collect();
        let mut vertex_normal = vec![Vec3::ZERO; mesh.positions.len()];
        for (fi, (f, t)) in mesh.faces.iter().zip(&corners).enumerate() {
            for k in 0..3 {
                let e1 = (t[(k + 1) % 3] - t[k]).normalize_or_zero();
                let e2 = (t[(k + 2) % 3] - t[k]).normalize_or_zero();
                let angle = e1.dot(e2).clamp(-1.0, 1.0).acos();
                vertex_normal[f[k] as usize] += face_normal[fi] * angle;
            }
        }
        // Edges: (min vertex, max vertex, face, local edge), sorted, so faces sharing an edge
        // are adjacent in the list (no hash map: the sums are added in a fixed order).
        let mut edges: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(mesh.faces.len() * 3);
        for (fi, f) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b), fi as u32, k as u8));
            }
        }
        edges.sort_unstable();
        let mut edge_normal = vec![[Vec3::ZERO; 3]; mesh.faces.len()];
        let mut across = vec![[NONE; 3]; mesh.faces.len()];
        let mut s = 0;
        while s < edges.len() {
            let mut e = s;
            let mut sum = Vec3::ZERO;
            while e < edges.len() && edges[e].0 == edges[s].0 && edges[e].1 == edges[s].1 {
                sum += face_normal[edges[e].2 as usize];
                e += 1;
            }
            for &(_, _, f, k) in &edges[s..e] {
                edge_normal[f as usize][k as usize] = sum;
            }
            if e - s == 2 {
                let (f0, k0, f1, k1) = (edges[s].2, edges[s].3, edges[s + 1].2, edges[s + 1].3);
                across[f0 as usize][k0 as usize] = f1;
                across[f1 as usize][k1 as usize] = f0;
            }
            s = e;
        }
        let mut ring_start = vec![0u32; mesh.positions.len() + 1];
        for &v in mesh.faces.iter().flatten() {
            ring_start[v as usize + 1] += 1;
        }
        for v in 0..mesh.positions.len() {
            ring_start[v + 1] += ring_start[v];
        }
        let mut fill = ring_start.clone();
        let mut ring = vec![0u32; mesh.faces.len() * 3];
        for (fi, f) in mesh.faces.iter().enumerate() {
            for &v in f {
                ring[fill[v as usize] as usize] = fi as u32;
                fill[v as usize] += 1;
            }
        }
        Triangles {
            corners,
            face_normal,
            edge_normal,
            vertex: mesh.faces.clone(),
            vertex_normal,
            across,
            ring_start,
            ring,
        }
    }

    /// From triangle `t` at distance `d` from `p`, walks to neighbouring triangles while
    /// they are closer: across the edge, or around the vertex, that the closest point lies
    /// on (a closest point inside the face is already a local minimum). Returns the last
    /// triangle and its distance.
    fn descend(&self, p: Vec3, mut t: u32, mut d: f32) -> (u32, f32) {
        for _ in 0..32 {
            let (_, feature) = closest_on_triangle(p, &self.corners[t as usize]);
            let mut best = (d, t);
            let mut consider = |u: u32| {
                if u != NONE && u != t {
                    let du = self.distance(p, u);
                    if du < best.0 || (du == best.0 && u < best.1) {
                        best = (du, u);
                    }
                }
            };
            match feature {
                Feature::Face => break,
                Feature::Edge(k) => consider(self.across[t as usize][k as usize]),
                Feature::Vertex(k) => {
                    let v = self.vertex[t as usize][k as usize] as usize;
                    for &u in &self.ring[self.ring_start[v] as usize..self.ring_start[v + 1] as usize] {
                        consider(u);
                    }
                }
            }
            if best.1 == t || best.0 >= d {
                break;
            }
            (d, t) = best;
        }
        (t, d)
    }

    fn distance(&self, p: Vec3, t: u32) -> f32 {
        closest_on_triangle(p, &self.corners[t as usize]).0.distance(p)
    }

    /// Signed distance to triangle `t` (sign from its closest feature's pseudo-normal) and
    /// the gradient of that distance: the unit direction from the closest point, or the
    /// feature's normal on the surface itself.
    fn signed_with_gradient(&self, p: Vec3, t: u32) -> (f32, Vec3) {
        let ti = t as usize;
        let (q, feature) = closest_on_triangle(p, &self.corners[ti]);
        let n = match feature {
            Feature::Face => self.face_normal[ti],
            Feature::Edge(k) => self.edge_normal[ti][k as usize],
            Feature::Vertex(k) => self.vertex_normal[self.vertex[ti][k as usize] as usize],
        };
        let d = q.distance(p);
        let sign = if (p - q).dot(n) < 0.0 { -1.0 } else { 1.0 };
        let g = if d > 1e-9 { (p - q) * (sign / d) } else { n.normalize_or_zero() };
        (sign * d, g)
    }

    /// The gradient of the distance to triangle `t` at `p`, with the given sign.
    fn gradient(&self, p: Vec3, t: u32, sign: f32) -> Vec3 {
        let q = closest_on_triangle(p, &self.corners[t as usize]).0;
        let d = q.distance(p);
        if d > 1e-9 {
            (p - q) * (sign / d)
        } else {
            self.face_normal[t as usize]
        }
    }
}

/// How [`from_mesh`] samples a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridOptions {
    /// Nodes along the longest axis of the box.
    pub resolution: usize,
    /// How far the box reaches beyond the mesh's bounds (m).
    pub margin: f32,
    /// Exact band half-width of the coarser levels, in their cells (raised to 1.75): nodes
    /// this close to the surface get their nearest triangle by rasterising every triangle.
    pub band_cells: f32,
    /// Reach (m): nodes up to about this far from the surface get closest-triangle
    /// distances at full resolution; farther nodes are trilinear in the finest coarser
    /// level that reached them (see the module notes).
    pub propagate: f32,
    /// Sub-cells along each edge of the brick a crease cell gets (0 or 1: no bricks).
    pub brick_factor: usize,
    /// A cell within the reach gets a brick when the unit distance gradients at two of its
    /// corners differ by more than this (a crease, the medial axis or a tight curve runs
    /// through it; trilinear across the cell is then off by up to about cell · this / 4).
    pub brick_crease: f32,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions {
            resolution: 128,
            margin: 0.05,
            band_cells: DEFAULT_BAND_CELLS,
            propagate: DEFAULT_PROPAGATE,
            brick_factor: DEFAULT_BRICK_FACTOR,
            brick_crease: DEFAULT_BRICK_CREASE,
        }
    }
}

/// Default reach of the full-resolution closest-triangle distances (m): the grid's error
/// is stated within 2 cm of the surface, where hair layers and collision pushes look.
pub const DEFAULT_PROPAGATE: f32 = 0.02;

/// Default [`GridOptions::brick_factor`].
pub const DEFAULT_BRICK_FACTOR: usize = 2;

/// Default [`GridOptions::brick_crease`].
pub const DEFAULT_BRICK_CREASE: f32 = 1.0;

/// The coarsest level's cell is at most this (m); its nodes are exact BVH queries.
pub const COARSEST_CELL: f32 = 0.03;

/// Most halvings between the coarsest level and the grid.
const MAX_LEVELS: usize = 6;

/// One level of the hierarchy: values and the triangle each value is the distance to
/// (`NONE` where the value is interpolated from the level above).
struct Level {
    dims: [usize; 3],
    vals: Vec<f32>,
    tri: Vec<u32>,
    /// Unit gradient at the nodes on triangles (zero elsewhere; empty at the grid).
    grad: Vec<Vec3>,
}

/// The last halvings refine only cells whose corner gradients differ by more than
/// [`SMOOTH_TOL`] (in the others the distance is smooth enough for trilinear).
const SMOOTH_LEVELS: usize = 1;

/// Largest difference of unit gradients across a cell that counts as smooth: trilinear
/// interpolation is then off by about cell · tol / 8.
const SMOOTH_TOL: f32 = 0.1;

/// Exact band: for every node within `band` of the surface, the nearest triangle (ties to
/// the lower index) and its unsigned distance, written into `dist` / `tri` (x fastest over
/// `dims`, initialised to ∞ / `NONE`). A node within `band` of its nearest triangle lies
/// in that triangle's box grown by `band`, so no band node is missed. Parallel over z-slabs
/// with the triangles bucketed by slab, so the result does not depend on the threads.
#[allow(clippy::too_many_arguments)]
fn rasterise_band(
    tris: &Triangles,
    lo: Vec3,
    cell: f32,
    dims: [usize; 3],
    band: f32,
    keep: &(dyn Fn(usize, usize, usize) -> bool + Sync),
    dist: &mut [f32],
    tri: &mut [u32],
) {
    const SLAB: usize = 4;
    let [nx, ny, nz] = dims;
    let index_range = |a: f32, b: f32, n: usize| -> (usize, usize) {
        let i0 = ((a / cell).ceil().max(0.0) as usize).min(n);
        let i1 = ((b / cell).floor().max(-1.0) + 1.0) as usize;
        (i0, i1.min(n))
    };
    let mut boxes = Vec::with_capacity(tris.corners.len());
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nz.div_ceil(SLAB)];
    for (t, c) in tris.corners.iter().enumerate() {
        let tlo = c[0].min(c[1]).min(c[2]) - lo - Vec3::splat(band);
        let thi = c[0].max(c[1]).max(c[2]) - lo + Vec3::splat(band);
        let r = [index_range(tlo.x, thi.x, nx), index_range(tlo.y, thi.y, ny), index_range(tlo.z, thi.z, nz)];
        if r.iter().all(|(a, b)| a < b) {
            for bucket in &mut buckets[r[2].0 / SLAB..=(r[2].1 - 1) / SLAB] {
                bucket.push(t as u32);
            }
        }
        boxes.push(r);
    }
    let slab = nx * ny * SLAB;
    dist.par_chunks_mut(slab).zip(tri.par_chunks_mut(slab)).zip(&buckets).enumerate().for_each(
        |(s, ((dc, tc), bucket))| {
            let (k0, k1) = (s * SLAB, ((s + 1) * SLAB).min(nz));
            for &t in bucket {
                let [ri, rj, rk] = boxes[t as usize];
                let corners = &tris.corners[t as usize];
                let n = tris.face_normal[t as usize];
                for k in rk.0.max(k0)..rk.1.min(k1) {
                    for j in rj.0..rj.1 {
                        let row = lo + Vec3::new(0.0, j as f32, k as f32) * cell;
                        let base = nx * (j + ny * (k - k0));
                        for i in ri.0..ri.1 {
                            let p = row + Vec3::new(i as f32 * cell, 0.0, 0.0);
                            // Cheap rejection by the triangle's plane.
                            if (p - corners[0]).dot(n).abs() > band || !keep(i, j, k) {
                                continue;
                            }
                            let d = closest_on_triangle(p, corners).0.distance(p);
                            let o = base + i;
                            if d <= band && (d < dc[o] || (d == dc[o] && t < tc[o])) {
                                dc[o] = d;
                                tc[o] = t;
                            }
                        }
                    }
                }
            }
        },
    );
}

/// The box a grid of `mesh` covers before rounding up to whole coarsest cells: its bounds
/// grown by the margin. `None` for a mesh without vertices.
fn grid_box(mesh: &TriMesh, opts: &GridOptions) -> Option<(Vec3, Vec3)> {
    let (lo, hi) = mesh.bounds()?;
    let margin = if opts.margin.is_finite() { opts.margin.max(0.0) } else { 0.0 };
    let lo = lo - Vec3::splat(margin);
    Some((lo, (hi + Vec3::splat(margin)).max(lo + Vec3::splat(1e-6))))
}

/// The cell (m) of the grid [`from_mesh`] builds for `mesh` with `opts` (0 for an empty mesh).
pub fn cell_size(mesh: &TriMesh, opts: &GridOptions) -> f32 {
    grid_box(mesh, opts).map_or(0.0, |(lo, hi)| (hi - lo).max_element() / (opts.resolution.max(2) - 1) as f32)
}

/// Signed distance grid of a closed, consistently wound `mesh` over its bounding box grown by
/// `opts.margin`, with `opts.resolution` nodes along the box's longest axis (see the module
/// notes for how it is built and how exact it is).
///
/// ```
/// use glam::Vec3;
/// use strandhead_geom::TriMesh;
/// use strandhead_head::sdf_grid::{from_mesh, GridOptions};
/// // A cube of side 0.2 m about the origin, outward-facing.
/// let p = [[-1., -1., -1.], [1., -1., -1.], [1., 1., -1.], [-1., 1., -1.], [-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]];
/// let positions = p.iter().map(|v| Vec3::from_array(*v) * 0.1).collect();
/// let faces = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]];
/// let g = from_mesh(&TriMesh::new(positions, faces), &GridOptions { resolution: 64, ..Default::default() }).unwrap();
/// assert!((g.value(Vec3::new(0.15, 0.0, 0.0)) - 0.05).abs() < 1e-4);
/// assert!((g.value(Vec3::new(0.075, 0.01, 0.0)) + 0.025).abs() < 1e-4);
/// assert!(g.value(Vec3::ZERO) < -0.08); // far field: trilinear in a coarser level
/// ```
pub fn from_mesh(mesh: &TriMesh, opts: &GridOptions) -> Result<SdfGrid, SdfError> {
    let resolution = opts.resolution;
    if !(2..=1024).contains(&resolution) {
        return Err(SdfError::Resolution(resolution));
    }
    if mesh.faces.is_empty() {
        return Err(SdfError::Empty);
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(SdfError::NonFinite(i));
    }
    let nv = mesh.positions.len();
    if let Some(&index) = mesh.faces.iter().flatten().find(|&&i| i as usize >= nv) {
        return Err(SdfError::BadIndex { index, vertices: nv });
    }
    let (lo, hi) = grid_box(mesh, opts).ok_or(SdfError::Empty)?;
    let ext = hi - lo;
    let cell = ext.max_element() / (resolution - 1) as f32;
    let mut levels = 0;
    while levels < MAX_LEVELS && cell * (2usize << levels) as f32 <= COARSEST_CELL {
        levels += 1;
    }
    // Whole coarsest cells along every axis, so each level halves the one above exactly.
    let stride = 1usize << levels;
    let dim = |e: f32| ((e / cell).ceil() as usize).div_ceil(stride).max(1) * stride + 1;
    let dims = [dim(ext.x), dim(ext.y), dim(ext.z)];
    if dims.iter().product::<usize>() > MAX_NODES {
        return Err(SdfError::Resolution(resolution));
    }
    let band_cells = if opts.band_cells.is_finite() { opts.band_cells.max(BAND_MIN_CELLS) } else { DEFAULT_BAND_CELLS };
    let reach = if opts.propagate.is_finite() { opts.propagate.max(0.0) } else { 0.0 };
    let timing = std::env::var_os("STRANDHEAD_TIMING").is_some();
    let t0 = std::time::Instant::now();
    let lap = |what: &str| {
        if timing {
            eprintln!("sdf grid: {what} at {:.3} s", t0.elapsed().as_secs_f64());
        }
    };
    let tris = Triangles::new(mesh);

    // 1. Coarsest level: exact BVH queries at every node.
    let exact = strandhead_geom::sdf::MeshSdf::try_new(mesh)?;
    let cdims = dims.map(|n| (n - 1) / stride + 1);
    let coarse_cell = cell * stride as f32;
    let coarse: Vec<(f32, u32, Vec3)> = (0..cdims.iter().product::<usize>())
        .into_par_iter()
        .map(|q| {
            let (i, j, k) = (q % cdims[0], (q / cdims[0]) % cdims[1], q / (cdims[0] * cdims[1]));
            let p = lo + Vec3::new(i as f32, j as f32, k as f32) * coarse_cell;
            let t = exact.closest(p).triangle;
            let (v, g) = tris.signed_with_gradient(p, t);
            (v, t, g)
        })
        .collect();
    let mut cur = Level {
        dims: cdims,
        vals: coarse.iter().map(|c| c.0).collect(),
        tri: coarse.iter().map(|c| c.1).collect(),
        grad: coarse.iter().map(|c| c.2).collect(),
    };
    drop(coarse);
    lap("coarsest level");

    // 2. Halve the cell level by level (see the module notes).
    for l in (0..levels).rev() {
        let h = cell * (1usize << l) as f32;
        // A node this far may still be needed: at the grid, for lookups within `reach`;
        // above it, for the corners that finer nodes within reach take candidates from.
        let need = reach + if l == 0 { 1.0 } else { 2.0 } * h * 3f32.sqrt();
        let pd = cur.dims;
        let nd = pd.map(|n| 2 * (n - 1) + 1);
        let plane = nd[0] * nd[1];
        let parent = &cur;
        let pv = |ci: usize, cj: usize, ck: usize| ci + pd[0] * (cj + pd[1] * ck);
        // Parent cells to refine: every corner on a triangle, a point within `need` of the
        // surface possible (then every corner is within `need` plus the cell diagonal),
        // and in the last halvings, corner gradients that disagree (a crease or the medial
        // axis runs through the cell; elsewhere trilinear is already far below 0.1 mm).
        let [cx, cy, cz] = pd.map(|n| n - 1);
        let diag = 2.0 * h * 3f32.sqrt();
        let smooth_test = l < SMOOTH_LEVELS;
        let active: Vec<bool> = (0..cx * cy * cz)
            .into_par_iter()
            .map(|c| {
                let (ci, cj, ck) = (c % cx, (c / cx) % cy, c / (cx * cy));
                let q: [usize; 8] = std::array::from_fn(|n| pv(ci + (n & 1), cj + ((n >> 1) & 1), ck + (n >> 2)));
                if !q.iter().all(|&q| parent.tri[q] != NONE && parent.vals[q].abs() <= need + diag) {
                    return false;
                }
                !smooth_test || {
                    let g0 = parent.grad[q[0]];
                    q[1..].iter().any(|&q| parent.grad[q].distance_squared(g0) > SMOOTH_TOL * SMOOTH_TOL)
                }
            })
            .collect();
        let start = |x: usize, n: usize| (x / 2).min(n - 2);
        let cell_of = |i: usize, j: usize, k: usize| start(i, pd[0]) + cx * (start(j, pd[1]) + cy * start(k, pd[2]));
        let mut vals = vec![f32::INFINITY; plane * nd[2]];
        let mut tri = vec![NONE; plane * nd[2]];
        // Gradients only where a finer level will read them.
        let store_grad = true;
        let mut grad = vec![Vec3::ZERO; if store_grad { plane * nd[2] } else { nd[2] }];
        // Exact band (in refined cells): at least √3 cells, so a node off the band is
        // farther from the surface than from its nearest parent node and has its sign.
        let band_l = band_cells * h;
        let keep = |i: usize, j: usize, k: usize| active[cell_of(i, j, k)];
        rasterise_band(&tris, lo, h, nd, band_l, &keep, &mut vals, &mut tri);
        if timing {
            let n_active = active.iter().filter(|&&a| a).count();
            lap(&format!("level {l} ({n_active} of {} cells refined) band", active.len()));
        }
        vals.par_chunks_mut(plane)
            .zip(tri.par_chunks_mut(plane))
            .zip(grad.par_chunks_mut(if store_grad { plane } else { 1 }))
            .enumerate()
            .for_each(|(k, ((vs, ts), gs))| {
                for j in 0..nd[1] {
                    for i in 0..nd[0] {
                        let o = i + nd[0] * j;
                        if ts[o] != NONE {
                            // Band node: exact nearest triangle, signed by its pseudo-normal.
                            let p = lo + Vec3::new(i as f32, j as f32, k as f32) * h;
                            let (v, g) = tris.signed_with_gradient(p, ts[o]);
                            vs[o] = v;
                            if store_grad {
                                gs[o] = g;
                            }
                            continue;
                        }
                        if i % 2 == 0 && j % 2 == 0 && k % 2 == 0 {
                            let q = pv(i / 2, j / 2, k / 2);
                            vs[o] = parent.vals[q];
                            ts[o] = parent.tri[q];
                            if store_grad {
                                gs[o] = parent.grad[q];
                            }
                            continue;
                        }
                        // The parent cell holding this node (the lower one where it lies on
                        // a cell face), and where in it the node lies (0, ½ or 1 per axis).
                        let b = [start(i, pd[0]), start(j, pd[1]), start(k, pd[2])];
                        let frac = |x: usize, s: usize| x as f32 * 0.5 - s as f32;
                        let t3 = [frac(i, b[0]), frac(j, b[1]), frac(k, b[2])];
                        let corner = |n: usize| pv(b[0] + (n & 1), b[1] + ((n >> 1) & 1), b[2] + (n >> 2));
                        if !active[b[0] + cx * (b[1] + cy * b[2])] {
                            let corner_vals: [f32; 8] = std::array::from_fn(|n| parent.vals[corner(n)]);
                            vs[o] = trilinear(&corner_vals, t3[0], t3[1], t3[2]);
                            continue;
                        }
                        let mut cands = [NONE; 8];
                        let mut n_c = 0;
                        for n in 0..8 {
                            let t = parent.tri[corner(n)];
                            if !cands[..n_c].contains(&t) {
                                cands[n_c] = t;
                                n_c += 1;
                            }
                        }
                        let p = lo + Vec3::new(i as f32, j as f32, k as f32) * h;
                        let mut best = (f32::INFINITY, NONE);
                        for &t in &cands[..n_c] {
                            let d = tris.distance(p, t);
                            if d < best.0 || (d == best.0 && t < best.1) {
                                best = (d, t);
                            }
                        }
                        let (t, d) = tris.descend(p, best.1, best.0);
                        ts[o] = t;
                        // Off the band, the node is farther from the surface than from its
                        // nearest parent node (at most √3 cells away), so it has that sign.
                        let nearest =
                            (t3[0] == 1.0) as usize | ((t3[1] == 1.0) as usize) << 1 | ((t3[2] == 1.0) as usize) << 2;
                        let sign = if parent.vals[corner(nearest)] < 0.0 { -1.0 } else { 1.0 };
                        vs[o] = sign * d;
                        if store_grad {
                            gs[o] = tris.gradient(p, t, sign);
                        }
                    }
                }
            });
        cur = Level { dims: nd, vals, tri, grad };
        lap(&format!("level {l}"));
    }
    debug_assert_eq!(cur.dims, dims);
    // Exact BVH values when there is one level only; otherwise exact in the band of the
    // refined cells, trilinear within about 0.1 mm in the smooth ones (see the notes).
    let exact_band = if levels == 0 { f32::INFINITY } else { 0.0 };
    for _ in 0..NEAREST_SWEEPS {
        cur = improve_nearest(&tris, cur, lo, cell, reach + cell * 3f32.sqrt());
    }
    lap("nearest-triangle sweeps");
    let bricks = if opts.brick_factor >= 2 {
        let factor = opts.brick_factor.min(MAX_BRICK_FACTOR);
        let crease = if opts.brick_crease.is_finite() { opts.brick_crease.max(0.0) } else { DEFAULT_BRICK_CREASE };
        let b = build_bricks(&tris, &cur, lo, cell, factor, crease, reach);
        if timing {
            lap(&format!("{} bricks of {factor}³ cells", b.len()));
        }
        b
    } else {
        SdfBricks::default()
    };
    Ok(SdfGrid { origin: lo, cell, dims, values: cur.vals, exact_band, bricks })
}

/// Sweeps of [`improve_nearest`] over the finished grid.
const NEAREST_SWEEPS: usize = 2;

/// One Jacobi sweep of nearest-triangle propagation over the finished level: every node
/// within `reach` that has a nearest triangle also tries the triangles of its six
/// neighbours, and walks the mesh from a better one. It repairs nodes whose walk from the
/// parent's candidates stopped at a local minimum (a farther sheet). Values keep their
/// sign; parallel over z-planes reading only the input, so the result is thread-independent.
fn improve_nearest(tris: &Triangles, level: Level, lo: Vec3, h: f32, reach: f32) -> Level {
    let [nx, ny, nz] = level.dims;
    let plane = nx * ny;
    let mut vals = level.vals.clone();
    let mut tri = level.tri.clone();
    let mut grad = level.grad.clone();
    vals.par_chunks_mut(plane).zip(tri.par_chunks_mut(plane)).zip(grad.par_chunks_mut(plane)).enumerate().for_each(
        |(k, ((vs, ts), gs))| {
            for j in 0..ny {
                for i in 0..nx {
                    let o = i + nx * j;
                    let q = o + plane * k;
                    let t0 = level.tri[q];
                    let v0 = level.vals[q];
                    if t0 == NONE || v0.abs() > reach {
                        continue;
                    }
                    let p = lo + Vec3::new(i as f32, j as f32, k as f32) * h;
                    let mut best = (v0.abs(), t0);
                    let neighbours = [
                        (i > 0).then(|| q - 1),
                        (i + 1 < nx).then(|| q + 1),
                        (j > 0).then(|| q - nx),
                        (j + 1 < ny).then(|| q + nx),
                        (k > 0).then(|| q - plane),
                        (k + 1 < nz).then(|| q + plane),
                    ];
                    for n in neighbours.into_iter().flatten() {
                        let t = level.tri[n];
                        if t != NONE && t != best.1 {
                            let d = tris.distance(p, t);
                            if d < best.0 || (d == best.0 && t < best.1) {
                                best = (d, t);
                            }
                        }
                    }
                    if best.1 == t0 {
                        continue;
                    }
                    let (t, d) = tris.descend(p, best.1, best.0);
                    let sign = if v0 < 0.0 { -1.0 } else { 1.0 };
                    ts[o] = t;
                    vs[o] = sign * d;
                    gs[o] = tris.gradient(p, t, sign);
                }
            }
        },
    );
    Level { dims: level.dims, vals, tri, grad }
}

/// Bricks of `factor`³ sub-cells for the cells of the finished level `grid` (cell `h`) that
/// may hold a point within `reach` of the surface and where the unit gradients of two
/// corners with a nearest triangle differ by more than `crease`.
///
/// A brick node on the boundary of a cell without a brick takes the coarse trilinear value
/// (so the field stays continuous). The others are exact within one coarse cell `h` of the
/// surface: every triangle whose box grown by `h` meets the brick's cell is tested (a thin
/// fold the corners do not see is not missed), signed by the closest feature's
/// pseudo-normal. Farther nodes take the best of those triangles and the corners' nearest
/// triangles, walk the mesh while it gets closer, and take the nearest corner's sign (they
/// are farther from the surface than from that corner).
fn build_bricks(tris: &Triangles, grid: &Level, lo: Vec3, h: f32, factor: usize, crease: f32, reach: f32) -> SdfBricks {
    let [nx, ny, nz] = grid.dims;
    let (cx, cy, cz) = (nx - 1, ny - 1, nz - 1);
    let node = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let corners = |c: usize| -> [usize; 8] {
        let (i, j, k) = (c % cx, (c / cx) % cy, c / (cx * cy));
        std::array::from_fn(|n| node(i + (n & 1), j + ((n >> 1) & 1), k + (n >> 2)))
    };
    let reach_cell = reach + h * 3f32.sqrt();
    let c2 = crease * crease;
    let flagged: Vec<bool> = (0..cx * cy * cz)
        .into_par_iter()
        .map(|c| {
            let q = corners(c);
            if !q.iter().any(|&q| grid.vals[q].abs() <= reach_cell) {
                return false;
            }
            // Corners without a triangle were interpolated on a face of a smooth parent cell;
            // the others tell whether a crease runs through.
            let mut on = [0usize; 8];
            let mut n_on = 0;
            for &qq in &q {
                if grid.tri[qq] != NONE {
                    on[n_on] = qq;
                    n_on += 1;
                }
            }
            let on = &on[..n_on];
            (0..on.len()).any(|a| (a + 1..on.len()).any(|b| grid.grad[on[a]].distance_squared(grid.grad[on[b]]) > c2))
        })
        .collect();
    let mut cell_brick = vec![NO_BRICK; flagged.len()];
    let mut cells = Vec::new();
    for (c, &f) in flagged.iter().enumerate() {
        if f {
            cell_brick[c] = cells.len() as u32;
            cells.push(c);
        }
    }
    if cells.is_empty() {
        return SdfBricks::default();
    }
    // The triangles near each brick: (brick, triangle) for every triangle whose box grown
    // by `band` meets the brick's cell, sorted.
    let band = h;
    let range = |a: f32, b: f32, n: usize| {
        let i0 = ((a / h).floor().max(0.0) as usize).min(n - 1);
        let i1 = ((b / h).floor().max(0.0) as usize).min(n - 1);
        i0..=i1
    };
    let mut near: Vec<(u32, u32)> = (0..tris.corners.len())
        .into_par_iter()
        .flat_map_iter(|t| {
            let c = &tris.corners[t];
            let tlo = c[0].min(c[1]).min(c[2]) - lo - Vec3::splat(band);
            let thi = c[0].max(c[1]).max(c[2]) - lo + Vec3::splat(band);
            let mut out = Vec::new();
            for k in range(tlo.z, thi.z, cz) {
                for j in range(tlo.y, thi.y, cy) {
                    for i in range(tlo.x, thi.x, cx) {
                        let b = cell_brick[i + cx * (j + cy * k)];
                        if b != NO_BRICK {
                            out.push((b, t as u32));
                        }
                    }
                }
            }
            out
        })
        .collect();
    near.par_sort_unstable();
    let mut near_start = vec![0u32; cells.len() + 1];
    for &(b, _) in &near {
        near_start[b as usize + 1] += 1;
    }
    for b in 0..cells.len() {
        near_start[b + 1] += near_start[b];
    }
    let m = factor + 1;
    let per = m * m * m;
    let mut values = vec![0f32; cells.len() * per];
    values.par_chunks_mut(per).enumerate().for_each(|(brick, out)| {
        let c = cells[brick];
        let (i, j, k) = (c % cx, (c / cx) % cy, c / (cx * cy));
        let q = corners(c);
        let corner_vals: [f32; 8] = q.map(|q| grid.vals[q]);
        let local = &near[near_start[brick] as usize..near_start[brick + 1] as usize];
        let mut cands = [NONE; 8];
        let mut n_c = 0;
        for &qq in &q {
            let t = grid.tri[qq];
            if t != NONE && !cands[..n_c].contains(&t) {
                cands[n_c] = t;
                n_c += 1;
            }
        }
        // Whether brick index `a` along an axis of cell `base` (of `n` cells) touches a cell
        // without a brick: the offsets of the cells sharing that boundary.
        let sides = |a: usize, base: usize, n: usize| -> ([isize; 2], usize) {
            if a == 0 && base > 0 {
                ([-1, 0], 2)
            } else if a == factor && base + 1 < n {
                ([0, 1], 2)
            } else {
                ([0, 0], 1)
            }
        };
        for ck in 0..m {
            for cj in 0..m {
                for ci in 0..m {
                    let o = ci + m * (cj + m * ck);
                    let t3 = [ci, cj, ck].map(|a| a as f32 / factor as f32);
                    let (sx, nsx) = sides(ci, i, cx);
                    let (sy, nsy) = sides(cj, j, cy);
                    let (sz, nsz) = sides(ck, k, cz);
                    let mut coarse = false;
                    for dz in &sz[..nsz] {
                        for dy in &sy[..nsy] {
                            for dx in &sx[..nsx] {
                                let nb = (i as isize + dx) as usize
                                    + cx * ((j as isize + dy) as usize + cy * (k as isize + dz) as usize);
                                coarse |= !flagged[nb];
                            }
                        }
                    }
                    if coarse {
                        out[o] = trilinear(&corner_vals, t3[0], t3[1], t3[2]);
                        continue;
                    }
                    let p = lo + (Vec3::new(i as f32, j as f32, k as f32) + Vec3::from_array(t3)) * h;
                    // The corners' triangles first: a close bound lets the plane test below
                    // skip most of the local list.
                    let mut best = (f32::INFINITY, NONE);
                    let consider = |t: u32, best: &mut (f32, u32)| {
                        let d = tris.distance(p, t);
                        if d < best.0 || (d == best.0 && t < best.1) {
                            *best = (d, t);
                        }
                    };
                    for &t in &cands[..n_c] {
                        consider(t, &mut best);
                    }
                    for &(_, t) in local {
                        let ti = t as usize;
                        // The distance to a triangle is at least the distance to its plane.
                        if (p - tris.corners[ti][0]).dot(tris.face_normal[ti]).abs() <= best.0 {
                            consider(t, &mut best);
                        }
                    }
                    if best.0 <= band {
                        out[o] = tris.signed_with_gradient(p, best.1).0;
                        continue;
                    }
                    if best.1 == NONE {
                        out[o] = trilinear(&corner_vals, t3[0], t3[1], t3[2]);
                        continue;
                    }
                    let (_, d) = tris.descend(p, best.1, best.0);
                    let nearest =
                        (t3[0] > 0.5) as usize | ((t3[1] > 0.5) as usize) << 1 | ((t3[2] > 0.5) as usize) << 2;
                    out[o] = if corner_vals[nearest] < 0.0 { -d } else { d };
                }
            }
        }
    });
    SdfBricks { factor, cell_brick, values }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use strandhead_geom::sdf::MeshSdf;

    /// An ellipsoid-ish closed mesh with a dent, so the medial axis is not a point.
    fn blob(rings: usize, segs: usize) -> TriMesh {
        let r = |th: f32, ph: f32| {
            let dent = 1.0 - 0.25 * (-((th - 1.2).powi(2) + (ph - 1.0).powi(2)) * 8.0).exp();
            Vec3::new(0.09 * th.sin() * ph.cos(), 0.12 * th.cos(), 0.1 * th.sin() * ph.sin()) * dent
        };
        let mut pos = vec![r(0.0, 0.0)];
        for i in 1..rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segs {
                pos.push(r(th, 2.0 * std::f32::consts::PI * j as f32 / segs as f32));
            }
        }
        pos.push(r(std::f32::consts::PI, 0.0));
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
    fn closest_point_matches_brute_force_on_the_triangle() {
        let t = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.1, 0.0), Vec3::new(0.2, 0.9, 0.3)];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..300 {
            let p = Vec3::new(rng.gen_range(-1.0..2.0), rng.gen_range(-1.0..2.0), rng.gen_range(-1.0..1.0));
            let (q, _) = closest_on_triangle(p, &t);
            let mut best = f32::INFINITY;
            for a in 0..=60 {
                for b in 0..=(60 - a) {
                    let (u, v) = (a as f32 / 60.0, b as f32 / 60.0);
                    best = best.min((t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v).distance(p));
                }
            }
            let d = q.distance(p);
            assert!(d <= best + 1e-5 && d > best - 0.02, "{p}: {d} vs sampled {best}");
        }
        // Degenerate triangles still answer.
        let line = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let (q, _) = closest_on_triangle(Vec3::new(1.5, 1.0, 0.0), &line);
        assert!(q.distance(Vec3::new(1.5, 0.0, 0.0)) < 1e-6);
    }

    #[test]
    fn levels_are_close_to_exact_with_the_right_sign() {
        let m = blob(40, 80);
        assert!(m.is_closed_consistent());
        let exact = MeshSdf::new(&m);
        let opts = GridOptions { resolution: 64, propagate: 0.02, ..Default::default() };
        let g = from_mesh(&m, &opts).unwrap();
        let [nx, ny, _] = g.dims;
        let (mut worst_near, mut worst_far, mut n_near) = (0f32, 0f32, 0);
        for (q, &v) in g.values.iter().enumerate() {
            let p = g.origin + Vec3::new((q % nx) as f32, ((q / nx) % ny) as f32, (q / (nx * ny)) as f32) * g.cell;
            let e = exact.distance(p);
            // Trilinear nodes in smooth cells may cross zero within their error.
            assert!(v.signum() == e.signum() || e.abs() < 0.1 * g.cell, "sign at {p}: grid {v} exact {e}");
            let err = (v - e).abs();
            if e.abs() <= 0.02 {
                worst_near = worst_near.max(err);
                n_near += 1;
            } else {
                worst_far = worst_far.max(err);
            }
        }
        assert!(n_near > 10_000, "{n_near} nodes within 2 cm");
        // Within reach: closest-triangle distances, or trilinear where the distance is smooth.
        assert!(worst_near < 0.1 * g.cell, "error within reach {worst_near} (cell {})", g.cell);
        // Beyond: trilinear in coarser levels, off by less than a coarsest cell.
        assert!(worst_far < COARSEST_CELL, "far-field error {worst_far}");
        assert_eq!(g, from_mesh(&m, &opts).unwrap(), "deterministic");
    }

    /// A closed box of half extents `e`, outward-facing.
    fn cuboid(e: Vec3) -> TriMesh {
        let p = [
            [-1., -1., -1.],
            [1., -1., -1.],
            [1., 1., -1.],
            [-1., 1., -1.],
            [-1., -1., 1.],
            [1., -1., 1.],
            [1., 1., 1.],
            [-1., 1., 1.],
        ];
        let positions = p.iter().map(|v| Vec3::from_array(*v) * e).collect();
        let faces = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [2, 3, 7],
            [2, 7, 6],
            [1, 2, 6],
            [1, 6, 5],
            [0, 4, 7],
            [0, 7, 3],
        ];
        TriMesh::new(positions, faces)
    }

    #[test]
    fn bricks_refine_creases_continuously_and_deterministically() {
        // A 4 mm thick plate: its medial plane and its edges are creases of the distance.
        let m = cuboid(Vec3::new(0.05, 0.002, 0.04));
        let exact = MeshSdf::new(&m);
        let opts = GridOptions { resolution: 48, margin: 0.02, ..Default::default() };
        let plain = from_mesh(&m, &GridOptions { brick_factor: 0, ..opts }).unwrap();
        let g = from_mesh(&m, &opts).unwrap();
        assert!(plain.bricks.is_empty() && !g.bricks.is_empty(), "{} bricks", g.bricks.len());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut worst_plain, mut worst, mut at) = (0f32, 0f32, Vec3::ZERO);
        for _ in 0..3000 {
            let p = Vec3::new(rng.gen_range(-0.06..0.06), rng.gen_range(-0.012..0.012), rng.gen_range(-0.05..0.05));
            let e = exact.distance(p);
            if e.abs() < 0.01 {
                worst_plain = worst_plain.max((plain.value(p) - e).abs());
                if (g.value(p) - e).abs() > worst {
                    worst = (g.value(p) - e).abs();
                    at = p;
                }
            }
        }
        assert!(worst < 0.6 * worst_plain, "bricks {worst} at {at} vs plain {worst_plain} (cell {})", g.cell);
        // Continuous across brick and cell faces: tiny steps along lines never jump.
        for _ in 0..40 {
            let a = Vec3::new(rng.gen_range(-0.06..0.06), rng.gen_range(-0.01..0.01), rng.gen_range(-0.05..0.05));
            let dir =
                Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)).normalize();
            let step = 2e-5;
            let mut prev = g.value(a);
            for s in 1..1000 {
                let v = g.value(a + dir * (s as f32 * step));
                assert!((v - prev).abs() < 2.0 * step + 1e-6, "jump {} at step {s}", v - prev);
                prev = v;
            }
        }
        // Same bytes on one thread and on several.
        let one =
            rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| from_mesh(&m, &opts).unwrap());
        let three =
            rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| from_mesh(&m, &opts).unwrap());
        assert_eq!(one, g);
        assert_eq!(three, g);
    }

    #[test]
    fn bad_input_is_an_error() {
        let m = blob(8, 8);
        let o = GridOptions { resolution: 32, ..Default::default() };
        assert!(matches!(from_mesh(&TriMesh::default(), &o), Err(SdfError::Empty)));
        assert!(matches!(from_mesh(&m, &GridOptions { resolution: 1, ..o }), Err(SdfError::Resolution(1))));
        let mut bad = m.clone();
        bad.positions[2].y = f32::INFINITY;
        assert!(matches!(from_mesh(&bad, &o), Err(SdfError::NonFinite(2))));
        let mut bad = m;
        bad.faces[1][2] = 999;
        assert!(matches!(from_mesh(&bad, &o), Err(SdfError::BadIndex { index: 999, .. })));
    }
}
