//! Hair roots: blue-noise (Poisson-disk) samples on the scalp surface with a density
//! control.
//!
//! Candidates are drawn uniformly by area on the scalp triangles and thinned by the
//! density (a value in 0..1 per point: 0 = bald there), then accepted greedily when no
//! accepted root lies closer than the disk radius. The radius starts from the hexagonal
//! packing of the requested count over the effective area and shrinks by 15 % per pass
//! until the count is met, so the result is as even as the count allows. Distances are
//! measured on the surface's embedding (3D), which for root spacings of millimetres equals
//! the geodesic distance and has none of the UV chart's stretch.

use crate::surface::HeadSurface;
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::HashMap;

/// One hair root on the scalp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Root {
    /// Where the strand starts: [`ROOT_STANDOFF`] out from the scalp surface.
    pub position: Vec3,
    /// Unit outward scalp normal.
    pub normal: Vec3,
    /// Scalp UV.
    pub uv: Vec2,
    /// Distance to the hairline (the scalp boundary), metres.
    pub hairline_distance: f32,
}

/// Samples up to `count` blue-noise roots on the scalp. `density(p, hairline_distance)`
/// in 0..1 scales the local density (1 = full). Deterministic for a given seed.
pub fn sample_roots(
    head: &dyn HeadSurface,
    count: usize,
    density: &(dyn Fn(Vec3, f32) -> f32 + Sync),
    seed: u64,
) -> Vec<Root> {
    let mesh = head.scalp_mesh();
    let uvs = head.scalp_uv();
    let normals = head.scalp_normals();
    if count == 0 || mesh.faces.is_empty() {
        return Vec::new();
    }
    // Area CDF over triangles.
    let mut cdf = Vec::with_capacity(mesh.faces.len());
    let mut total = 0.0f64;
    for f in &mesh.faces {
        let [a, b, c] = f.map(|i| mesh.positions[i as usize]);
        total += 0.5 * (b - a).cross(c - a).length() as f64;
        cdf.push(total);
    }
    let hairline = Hairline::new(head);
    let candidates_wanted = count.saturating_mul(8).max(64);
    let max_tries = candidates_wanted * 20;
    // One try draws exactly TRY_WORDS 32-bit words from the stream (an f64 and three f32),
    // so try t starts at word TRY_WORDS·t: chunks of tries run in parallel, each seeking its
    // own place in the one stream, and the merge below walks them in order. The result is
    // the same, bit for bit, as drawing the tries one after another.
    const TRY_WORDS: u128 = 5;
    const CHUNK: usize = 4096;
    let base_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_f007);
    let draw = |t0: usize| -> Drawn {
        let mut rng = base_rng.clone();
        rng.set_word_pos(TRY_WORDS * t0 as u128);
        let n = CHUNK.min(max_tries - t0);
        let mut weights = Vec::with_capacity(n);
        let mut found = Vec::new();
        for k in 0..n {
            let x = rng.gen::<f64>() * total;
            let t = cdf.partition_point(|&c| c < x).min(mesh.faces.len() - 1);
            let (r1, r2) = (rng.gen::<f32>().sqrt(), rng.gen::<f32>());
            let bary = [1.0 - r1, r1 * (1.0 - r2), r1 * r2];
            let f = mesh.faces[t];
            let position = (0..3).map(|k| mesh.positions[f[k] as usize] * bary[k]).sum::<Vec3>();
            let hd = hairline.distance(position);
            let w = density(position, hd).clamp(0.0, 1.0);
            weights.push(w);
            if rng.gen::<f32>() < w {
                let normal = (0..3).map(|k| normals[f[k] as usize] * bary[k]).sum::<Vec3>().normalize_or_zero();
                let uv = (0..3).map(|k| uvs[f[k] as usize] * bary[k]).sum::<Vec2>();
                found.push((k, Root { position, normal, uv, hairline_distance: hd }));
            }
        }
        (weights, found)
    };
    let mut cands: Vec<Root> = Vec::with_capacity(candidates_wanted);
    let mut weight_sum = 0.0f64;
    let mut tries = 0usize;
    // Batches of chunks sized to what is still missing (the acceptance rate is near 1
    // except for strip styles), drawn in parallel, merged in order.
    'outer: while cands.len() < candidates_wanted && tries < max_tries {
        let missing = candidates_wanted - cands.len();
        let chunks = missing.div_ceil(CHUNK).clamp(1, 64);
        let starts: Vec<usize> = (0..chunks).map(|c| tries + c * CHUNK).filter(|&t| t < max_tries).collect();
        let drawn: Vec<Drawn> = starts.par_iter().map(|&t0| draw(t0)).collect();
        for (weights, found) in drawn {
            let mut next = found.into_iter().peekable();
            for (k, w) in weights.into_iter().enumerate() {
                if cands.len() >= candidates_wanted || tries >= max_tries {
                    break 'outer;
                }
                tries += 1;
                weight_sum += w as f64;
                if next.peek().is_some_and(|(kk, _)| *kk == k) {
                    cands.push(next.next().expect("peeked").1);
                }
            }
        }
    }
    if cands.is_empty() {
        return Vec::new();
    }
    let effective_area = total * weight_sum / tries as f64;
    // Hexagonal packing: each point takes (√3/2) d² of area.
    let mut radius = (2.0 * effective_area / (3f64.sqrt() * count as f64)).sqrt() as f32 * 0.8;
    let mut accepted: Vec<Root> = Vec::with_capacity(count);
    let mut taken = vec![false; cands.len()];
    while accepted.len() < count && radius > 1e-6 {
        let mut grid = Grid::new(radius);
        for (i, r) in accepted.iter().enumerate() {
            grid.insert(r.position, i);
        }
        for (i, c) in cands.iter().enumerate() {
            if accepted.len() >= count {
                break;
            }
            if taken[i] || grid.any_within(c.position, radius, &accepted) {
                continue;
            }
            taken[i] = true;
            grid.insert(c.position, accepted.len());
            accepted.push(*c);
        }
        if taken.iter().all(|&t| t) {
            break;
        }
        radius *= 0.85;
    }
    accepted.par_iter_mut().for_each(|r| lift_root(head, r));
    accepted
}

/// How far a root sits out from the skin (metres, head SDF): above the pipeline's 1 mm
/// collision margin, so that a strand leaving it has every point after the root clear of
/// the margin from the start. With the root on the skin, the first points of a short strand
/// (a 2 cm buzz cut has 0.2 mm between points) cannot be clear of the margin without a kink,
/// and the optimiser would make that kink.
pub const ROOT_STANDOFF: f32 = 0.0015;

/// Moves a root from the scalp surface out to [`ROOT_STANDOFF`] of the head SDF: along the
/// scalp normal, then a few Newton steps along the SDF gradient (the grid's value, which is
/// what every later test and loss reads, differs from the mesh by a fraction of a millimetre).
fn lift_root(head: &dyn HeadSurface, r: &mut Root) {
    let mut p = r.position + r.normal * ROOT_STANDOFF;
    for _ in 0..4 {
        let (v, g) = head.head_sdf(p);
        if (v - ROOT_STANDOFF).abs() < 2e-5 {
            break;
        }
        p += g.normalize_or(r.normal) * (ROOT_STANDOFF - v);
    }
    r.position = p;
}

/// One chunk of candidate tries: every try's density weight, and the accepted candidates
/// with their try index within the chunk.
type Drawn = (Vec<f32>, Vec<(usize, Root)>);

/// Hashed uniform grid for the disk test.
struct Grid {
    cell: f32,
    cells: HashMap<(i32, i32, i32), Vec<usize>>,
}

impl Grid {
    fn new(cell: f32) -> Self {
        Grid { cell, cells: HashMap::new() }
    }
    fn key(&self, p: Vec3) -> (i32, i32, i32) {
        let q = (p / self.cell).floor();
        (q.x as i32, q.y as i32, q.z as i32)
    }
    fn insert(&mut self, p: Vec3, i: usize) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push(i);
    }
    fn any_within(&self, p: Vec3, r: f32, pts: &[Root]) -> bool {
        let (x, y, z) = self.key(p);
        let r2 = r * r;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.cells.get(&(x + dx, y + dy, z + dz)) {
                        if v.iter().any(|&i| pts[i].position.distance_squared(p) < r2) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// Distance to the hairline, from points sampled every millimetre along the boundary.
pub(crate) struct Hairline {
    tree: kiddo::ImmutableKdTree<f32, 3>,
    empty: bool,
}

impl Hairline {
    pub(crate) fn new(head: &dyn HeadSurface) -> Self {
        let mesh = head.scalp_mesh();
        let ids = head.hairline();
        let mut pts: Vec<[f32; 3]> = Vec::new();
        for k in 0..ids.len() {
            let a = mesh.positions[ids[k] as usize];
            let b = mesh.positions[ids[(k + 1) % ids.len()] as usize];
            let n = ((a.distance(b) / 0.001).ceil() as usize).clamp(1, 1000);
            for s in 0..n {
                pts.push(a.lerp(b, s as f32 / n as f32).to_array());
            }
        }
        let empty = pts.is_empty();
        if empty {
            pts.push([f32::MAX / 4.0; 3]);
        }
        Hairline { tree: kiddo::ImmutableKdTree::new_from_slice(&pts), empty }
    }

    pub(crate) fn distance(&self, p: Vec3) -> f32 {
        if self.empty {
            return f32::INFINITY;
        }
        self.tree.nearest_one::<kiddo::SquaredEuclidean>(&p.to_array()).distance.sqrt()
    }
}
