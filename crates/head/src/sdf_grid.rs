//! Fast construction of the head's [`SdfGrid`]s: an exact narrow band rasterised from the
//! triangles, then closest-triangle propagation outward, layer by layer.
//!
//! 1. **Band.** Every triangle visits the grid nodes in its bounding box grown by the band
//!    width `w` and keeps, per node, the nearest triangle (ties to the lower index, so the
//!    result does not depend on the order of the work). A node whose true distance is at most
//!    `w` lies in the grown box of its nearest triangle, so every node within `w` of the
//!    surface gets its exact distance. Its sign comes from the angle-weighted pseudo-normal of
//!    the closest feature (face, edge or vertex; Bærentzen & Aanæs), exact for a closed,
//!    consistently wound mesh.
//! 2. **Propagation.** The other nodes are reached in breadth-first layers over the 26-node
//!    neighbourhood. A node tests the nearest triangles of its already finished neighbours
//!    and keeps the closest (the closest-feature propagation of fast sweeping, done once in
//!    distance order instead of in repeated sweeps). This is exact whenever the node's nearest
//!    triangle is also nearest to one of its neighbours, which fails only near the medial
//!    axis; the value is always the distance to a real triangle, never below the true one.
//! 3. **Sign off the band.** With `w ≥ √3 · cell`, a node outside the band is farther from the
//!    surface than the longest neighbour step, so the step cannot cross the surface: it takes
//!    the sign of the neighbour it was reached from.
//!
//! Layers are computed in parallel (each reads only finished layers), and the band is
//! rasterised in parallel z-slabs, so the result is the same on any number of threads.

use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU8, Ordering};
use strandhead_geom::sdf::{SdfError, SdfGrid};
use strandhead_geom::TriMesh;

/// Default exact band, in grid cells (at least √3 ≈ 1.73 for the sign argument).
pub const DEFAULT_BAND_CELLS: f32 = 2.0;

/// "No triangle".
const NONE: u32 = u32::MAX;

/// Most refinement passes after the propagation (each moves a correction one node).
const REFINE_PASSES: usize = 8;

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

    /// Signed distance to triangle `t`, the sign from its closest feature's pseudo-normal.
    fn signed_distance(&self, p: Vec3, t: u32) -> f32 {
        let ti = t as usize;
        let (q, feature) = closest_on_triangle(p, &self.corners[ti]);
        let n = match feature {
            Feature::Face => self.face_normal[ti],
            Feature::Edge(k) => self.edge_normal[ti][k as usize],
            Feature::Vertex(k) => self.vertex_normal[self.vertex[ti][k as usize] as usize],
        };
        let d = q.distance(p);
        if (p - q).dot(n) < 0.0 {
            -d
        } else {
            d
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
    /// Exact band half-width in cells (raised to 1.75 if smaller, see the module notes).
    pub band_cells: f32,
    /// Closest-triangle propagation reaches nodes up to about this far from the surface (m);
    /// beyond it a node is trilinear in exact values on a lattice of every
    /// [`COARSE_STRIDE`]-th node, for a fraction of the cost.
    pub propagate: f32,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions { resolution: 128, margin: 0.05, band_cells: DEFAULT_BAND_CELLS, propagate: DEFAULT_PROPAGATE }
    }
}

/// Default reach of the closest-triangle propagation beyond the band (m): hair layers and
/// collision pushes look at most a few centimetres out.
pub const DEFAULT_PROPAGATE: f32 = 0.03;

/// Fine nodes per coarse-lattice cell edge for the far field.
pub const COARSE_STRIDE: usize = 4;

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
/// assert!(g.value(Vec3::ZERO) < -0.08); // far field: trilinear in a coarse exact lattice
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
    let (lo, hi) = mesh.bounds().ok_or(SdfError::Empty)?;
    let margin = if opts.margin.is_finite() { opts.margin.max(0.0) } else { 0.0 };
    let lo = lo - Vec3::splat(margin);
    let hi = hi + Vec3::splat(margin);
    let ext = (hi - lo).max(Vec3::splat(1e-6));
    let cell = ext.max_element() / (resolution - 1) as f32;
    let dim = |e: f32| ((e / cell).ceil() as usize + 1).max(2);
    let dims = [dim(ext.x), dim(ext.y), dim(ext.z)];
    let [nx, ny, nz] = dims;
    if nx * ny * nz > MAX_NODES {
        return Err(SdfError::Resolution(resolution));
    }
    let band_cells = if opts.band_cells.is_finite() { opts.band_cells.max(1.75) } else { DEFAULT_BAND_CELLS };
    let band = band_cells * cell;
    let exact_layers = if opts.propagate.is_finite() { (opts.propagate.max(0.0) / cell).ceil() as usize } else { 0 };
    let timing = std::env::var_os("STRANDHEAD_TIMING").is_some();
    let t0 = std::time::Instant::now();
    let lap = |what: &str| {
        if timing {
            eprintln!("sdf grid: {what} at {:.3} s", t0.elapsed().as_secs_f64());
        }
    };
    let tris = Triangles::new(mesh);

    // Work on a grid padded by one node on every side, so the 26 neighbours of a real node
    // are fixed index offsets; padding nodes are never claimed and hold no triangle.
    let [px, py, pz] = [nx + 2, ny + 2, nz + 2];
    let pad = |i: usize, j: usize, k: usize| (i + 1) + px * ((j + 1) + py * (k + 1));
    let node_of = |q: usize| {
        let (i, j, k) = (q % px, (q / px) % py, q / (px * py));
        lo + Vec3::new(i as f32 - 1.0, j as f32 - 1.0, k as f32 - 1.0) * cell
    };
    let is_real = |q: usize| {
        let (i, j, k) = (q % px, (q / px) % py, q / (px * py));
        (1..=nx).contains(&i) && (1..=ny).contains(&j) && (1..=nz).contains(&k)
    };

    // 1. Band: triangles bucketed by slabs of (padded) z-planes; each slab is one task.
    const SLAB: usize = 4;
    let nslabs = pz.div_ceil(SLAB);
    let index_range = |a: f32, b: f32, n: usize| -> (usize, usize) {
        let i0 = ((a / cell).ceil().max(0.0) as usize).min(n);
        let i1 = ((b / cell).floor().max(-1.0) + 1.0) as usize;
        (i0, i1.min(n))
    };
    let mut boxes = Vec::with_capacity(tris.corners.len());
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nslabs];
    for (t, c) in tris.corners.iter().enumerate() {
        let tlo = c[0].min(c[1]).min(c[2]) - lo - Vec3::splat(band);
        let thi = c[0].max(c[1]).max(c[2]) - lo + Vec3::splat(band);
        let r = [index_range(tlo.x, thi.x, nx), index_range(tlo.y, thi.y, ny), index_range(tlo.z, thi.z, nz)];
        if r.iter().all(|(a, b)| a < b) {
            for bucket in &mut buckets[(r[2].0 + 1) / SLAB..=r[2].1 / SLAB] {
                bucket.push(t as u32);
            }
        }
        boxes.push(r);
    }
    let mut near: Vec<(f32, u32)> = vec![(f32::INFINITY, NONE); px * py * pz];
    near.par_chunks_mut(px * py * SLAB).zip(&buckets).enumerate().for_each(|(s, (chunk, bucket))| {
        // Real k of this slab's padded planes.
        let k_lo = (s * SLAB).max(1) - 1;
        let k_hi = ((s + 1) * SLAB).min(nz + 1).saturating_sub(1);
        let base = s * SLAB * px * py;
        for &t in bucket {
            let [ri, rj, rk] = boxes[t as usize];
            let tri = &tris.corners[t as usize];
            let n = tris.face_normal[t as usize];
            for k in rk.0.max(k_lo)..rk.1.min(k_hi) {
                for j in rj.0..rj.1 {
                    let row = lo + Vec3::new(0.0, j as f32, k as f32) * cell;
                    for i in ri.0..ri.1 {
                        let p = row + Vec3::new(i as f32 * cell, 0.0, 0.0);
                        // Cheap rejection by the triangle's plane.
                        if (p - tri[0]).dot(n).abs() > band {
                            continue;
                        }
                        let d = closest_on_triangle(p, tri).0.distance(p);
                        let slot = &mut chunk[pad(i, j, k) - base];
                        if d <= band && (d < slot.0 || (d == slot.0 && t < slot.1)) {
                            *slot = (d, t);
                        }
                    }
                }
            }
        }
    });
    drop(buckets);
    lap("band");

    // Band nodes: exact signed values. State: 0 open, 1 claimed by the layer being
    // computed, 2 finished, 3 padding.
    let mut tri: Vec<u32> = near.iter().map(|&(_, t)| t).collect();
    drop(near);
    let mut vals = vec![0f32; px * py * pz];
    vals.par_chunks_mut(px).zip(tri.par_chunks(px)).enumerate().for_each(|(row, (v, ts))| {
        for (i, (v, &t)) in v.iter_mut().zip(ts).enumerate() {
            if t != NONE {
                *v = tris.signed_distance(node_of(row * px + i), t);
            }
        }
    });
    let state: Vec<AtomicU8> = (0..px * py * pz)
        .into_par_iter()
        .map(|q| {
            AtomicU8::new(if !is_real(q) {
                3
            } else if tri[q] != NONE {
                2
            } else {
                0
            })
        })
        .collect();

    lap("band signs");
    // 2. Breadth-first layers over the 26-neighbourhood.
    let mut offsets = [(0isize, 0f32); 26];
    let mut n_off = 0;
    for dk in -1isize..=1 {
        for dj in -1isize..=1 {
            for di in -1isize..=1 {
                if (di, dj, dk) != (0, 0, 0) {
                    let len = ((di * di + dj * dj + dk * dk) as f32).sqrt() * cell;
                    offsets[n_off] = (di + px as isize * (dj + py as isize * dk), len);
                    n_off += 1;
                }
            }
        }
    }
    let mut front: Vec<usize> = (0..tri.len()).into_par_iter().filter(|&q| tri[q] != NONE).collect();
    if front.is_empty() {
        // No node within the band (a grid far coarser than the mesh): seed with the node
        // nearest to a vertex so the propagation still covers the grid.
        let p = mesh.positions[mesh.faces[0][0] as usize] - lo;
        let [i, j, k] = [0, 1, 2].map(|a| ((p[a] / cell).round().max(0.0) as usize).min(dims[a] - 1));
        let q = pad(i, j, k);
        tri[q] = 0;
        vals[q] = tris.signed_distance(node_of(q), 0);
        state[q].store(2, Ordering::Relaxed);
        front.push(q);
    }
    let mut layer = 0;
    while !front.is_empty() && layer < exact_layers {
        layer += 1;
        // Claim the open neighbours of the front; which thread claims a node does not
        // matter, its value depends only on finished layers.
        let next: Vec<usize> = front
            .par_chunks(4096)
            .map(|part| {
                let mut acc = Vec::new();
                for &q in part {
                    for &(off, _) in &offsets {
                        let r = q.wrapping_add_signed(off);
                        if state[r].load(Ordering::Relaxed) == 0
                            && state[r].compare_exchange(0, 1, Ordering::Relaxed, Ordering::Relaxed).is_ok()
                        {
                            acc.push(r);
                        }
                    }
                }
                acc
            })
            .flatten()
            .collect();
        let results: Vec<(u32, f32)> = next
            .par_iter()
            .map(|&q| {
                let mut cands = [NONE; 26];
                let mut n_c = 0;
                let mut sign = 0.0f32;
                for &(off, _) in &offsets {
                    let r = q.wrapping_add_signed(off);
                    if state[r].load(Ordering::Relaxed) != 2 {
                        continue;
                    }
                    if sign == 0.0 {
                        sign = if vals[r] < 0.0 { -1.0 } else { 1.0 };
                    }
                    let t = tri[r];
                    if t != NONE && !cands[..n_c].contains(&t) {
                        cands[n_c] = t;
                        n_c += 1;
                    }
                }
                let p = node_of(q);
                let mut best = (f32::INFINITY, NONE);
                for &t in &cands[..n_c] {
                    let d = tris.distance(p, t);
                    if d < best.0 || (d == best.0 && t < best.1) {
                        best = (d, t);
                    }
                }
                let (t, d) = tris.descend(p, best.1, best.0);
                (t, sign * d)
            })
            .collect();
        for (&q, &(t, v)) in next.iter().zip(&results) {
            tri[q] = t;
            vals[q] = v;
        }
        next.par_iter().for_each(|&q| state[q].store(2, Ordering::Relaxed));
        front = next;
    }
    lap("layers");
    // 3. Refinement: the layers are in grid steps, not in distance order, so a node's
    // nearest triangle may reach its neighbours only after it was finished. Jacobi passes
    // over the propagated nodes within reach re-test every neighbour's triangle until
    // nothing changes.
    let reach = exact_layers as f32 * cell + band;
    let within = |tri: &[u32], vals: &[f32], q: usize| tri[q] != NONE && vals[q].abs() > band && vals[q].abs() <= reach;
    let mut todo: Vec<usize> = (0..tri.len()).into_par_iter().filter(|&q| within(&tri, &vals, q)).collect();
    for _pass in 0..REFINE_PASSES {
        let updates: Vec<(usize, u32, f32)> = todo
            .par_iter()
            .filter_map(|&q| {
                let own = tri[q];
                let p = node_of(q);
                let mut best = (vals[q].abs(), own);
                let mut seen = [NONE; 27];
                seen[0] = own;
                let mut n_s = 1;
                for &(off, _) in &offsets {
                    let t = tri[q.wrapping_add_signed(off)];
                    if t == NONE || seen[..n_s].contains(&t) {
                        continue;
                    }
                    seen[n_s] = t;
                    n_s += 1;
                    let d = tris.distance(p, t);
                    if d < best.0 || (d == best.0 && t < best.1) {
                        best = (d, t);
                    }
                }
                if best.1 == own {
                    return None;
                }
                let (t, d) = tris.descend(p, best.1, best.0);
                Some((q, t, d.copysign(vals[q])))
            })
            .collect();
        if updates.is_empty() {
            break;
        }
        for &(q, t, v) in &updates {
            tri[q] = t;
            vals[q] = v;
        }
        // Next pass: only the neighbours of what changed (sorted, deduplicated).
        let mut next: Vec<usize> = updates
            .iter()
            .flat_map(|&(q, _, _)| offsets.iter().map(move |&(off, _)| q.wrapping_add_signed(off)))
            .filter(|&r| within(&tri, &vals, r))
            .collect();
        next.par_sort_unstable();
        next.dedup();
        todo = next;
        lap("refine pass");
    }
    lap("refined");

    // 4. Far field: nodes the propagation did not reach are trilinear in exact distances
    // on a coarse lattice. They are farther than `reach` from the surface and the lattice
    // corners around them are within a coarse cell diagonal, which is less, so all corners
    // have the node's sign.
    let s_ = COARSE_STRIDE;
    let cd = |n: usize| (n - 1).div_ceil(s_) + 1;
    let cdims = [cd(nx), cd(ny), cd(nz)];
    let far_any = (0..tri.len()).into_par_iter().any(|q| state[q].load(Ordering::Relaxed) == 0);
    let coarse: Vec<f32> = if far_any {
        let exact = strandhead_geom::sdf::MeshSdf::try_new(mesh)?;
        (0..cdims[0] * cdims[1] * cdims[2])
            .into_par_iter()
            .map(|c| {
                let (i, j, k) = (c % cdims[0], (c / cdims[0]) % cdims[1], c / (cdims[0] * cdims[1]));
                exact.distance(lo + Vec3::new((i * s_) as f32, (j * s_) as f32, (k * s_) as f32) * cell)
            })
            .collect()
    } else {
        Vec::new()
    };
    let split = |i: usize, n: usize| {
        let c = (i / s_).min(n - 2);
        (c, (i - c * s_) as f32 / s_ as f32)
    };
    let mut values = vec![0f32; nx * ny * nz];
    values.par_chunks_mut(nx).enumerate().for_each(|(row, out)| {
        let (j, k) = (row % ny, row / ny);
        let start = pad(0, j, k);
        out.copy_from_slice(&vals[start..start + nx]);
        let (cj, ty) = split(j, cdims[1]);
        let (ck, tz) = split(k, cdims[2]);
        for (i, v) in out.iter_mut().enumerate() {
            if state[start + i].load(Ordering::Relaxed) != 0 {
                continue;
            }
            let (ci, tx) = split(i, cdims[0]);
            let at = |a: usize, b: usize, c: usize| coarse[a + cdims[0] * (b + cdims[1] * c)];
            let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
            let x00 = lerp(at(ci, cj, ck), at(ci + 1, cj, ck), tx);
            let x10 = lerp(at(ci, cj + 1, ck), at(ci + 1, cj + 1, ck), tx);
            let x01 = lerp(at(ci, cj, ck + 1), at(ci + 1, cj, ck + 1), tx);
            let x11 = lerp(at(ci, cj + 1, ck + 1), at(ci + 1, cj + 1, ck + 1), tx);
            *v = lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz);
        }
    });
    Ok(SdfGrid { origin: lo, cell, dims, values, exact_band: band })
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
    fn band_is_exact_and_propagation_is_close_with_the_right_sign() {
        let m = blob(40, 80);
        assert!(m.is_closed_consistent());
        let exact = MeshSdf::new(&m);
        let opts = GridOptions { resolution: 64, propagate: 0.03, ..Default::default() };
        let g = from_mesh(&m, &opts).unwrap();
        let [nx, ny, _] = g.dims;
        let mut worst_band = 0f32;
        let mut worst_near = 0f32;
        let mut worst_far = 0f32;
        for (q, &v) in g.values.iter().enumerate() {
            let p = g.origin + Vec3::new((q % nx) as f32, ((q / nx) % ny) as f32, (q / (nx * ny)) as f32) * g.cell;
            let e = exact.distance(p);
            assert!(v.signum() == e.signum() || e.abs() < 1e-6, "sign at {p}: grid {v} exact {e}");
            let err = (v - e).abs();
            if e.abs() <= g.exact_band {
                worst_band = worst_band.max(err);
            } else if e.abs() <= 0.03 {
                // Propagated values are distances to real triangles, never below the truth.
                assert!(v.abs() >= e.abs() - 1e-6, "{p}: {v} below exact {e}");
                worst_near = worst_near.max(err);
            } else {
                worst_far = worst_far.max(err);
            }
        }
        assert!(worst_band < 2e-6, "band error {worst_band}");
        assert!(worst_near < 0.05 * g.cell, "propagated error {worst_near} (cell {})", g.cell);
        // The far field is trilinear in an exact coarse lattice: off by less than a coarse
        // cell even across the blob's medial axis.
        let coarse_cell = COARSE_STRIDE as f32 * g.cell;
        assert!(worst_far < 0.75 * coarse_cell, "far-field error {worst_far} (coarse cell {coarse_cell})");
        assert_eq!(g, from_mesh(&m, &opts).unwrap(), "deterministic");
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
