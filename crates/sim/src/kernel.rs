//! The per-substep strand kernel, run on [`LANES`] strands at once.
//!
//! Every constraint sweep of a strand is a Gauss–Seidel chain (point `j` waits for point
//! `j − 1`), so one strand at a time is bound by the latency of that chain (a square root
//! and a division per point). Lanes of [`LANES`] strands in structure-of-arrays form
//! ([`V3L`]) run the same chain for several strands in one vector instruction stream. A
//! lane's strand never reads another lane, so the result is the same whatever strands
//! share its group and however groups are spread over threads.
//!
//! Strands shorter than the longest in their group are padded with inactive points
//! (`active = 0`): they receive no correction, move nowhere and are never collided.

use crate::motion::Pose;
use glam::{Mat3, Vec3};
use rayon::prelude::*;
use std::ops::{Add, AddAssign, Mul, Sub, SubAssign};
use strandhead_geom::sdf::SdfGrid;

/// Strands per group.
pub(crate) const LANES: usize = 8;

/// One value per lane.
pub(crate) type Lanes = [f32; LANES];

#[inline(always)]
fn map(f: impl Fn(usize) -> f32) -> Lanes {
    std::array::from_fn(f)
}

/// Per lane: `then[l]` where `a[l] > t`, else `other`. The chains compute every lane's
/// quotient or root first and select after (a lane that is not taken may hold NaN or ∞,
/// harmlessly): a branch per lane would keep the compiler from vectorising them.
#[inline(always)]
fn select_gt(a: Lanes, t: f32, then: Lanes, other: f32) -> Lanes {
    map(|l| if a[l] > t { then[l] } else { other })
}

/// [`LANES`] 3-vectors, one per lane, stored by component.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct V3L {
    pub x: Lanes,
    pub y: Lanes,
    pub z: Lanes,
}

impl V3L {
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x[l], self.y[l], self.z[l])
    }
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, v: Vec3) {
        self.x[l] = v.x;
        self.y[l] = v.y;
        self.z[l] = v.z;
    }
    #[inline(always)]
    fn dot(self, o: V3L) -> Lanes {
        map(|l| self.x[l] * o.x[l] + self.y[l] * o.y[l] + self.z[l] * o.z[l])
    }
    /// `m · v` in every lane.
    #[inline(always)]
    fn rotated(self, m: &Mat3) -> V3L {
        let (a, b, c) = (m.x_axis, m.y_axis, m.z_axis);
        V3L {
            x: map(|l| a.x * self.x[l] + b.x * self.y[l] + c.x * self.z[l]),
            y: map(|l| a.y * self.x[l] + b.y * self.y[l] + c.y * self.z[l]),
            z: map(|l| a.z * self.x[l] + b.z * self.y[l] + c.z * self.z[l]),
        }
    }
    #[inline(always)]
    fn plus(self, t: Vec3) -> V3L {
        V3L { x: map(|l| self.x[l] + t.x), y: map(|l| self.y[l] + t.y), z: map(|l| self.z[l] + t.z) }
    }
}

impl Add for V3L {
    type Output = V3L;
    #[inline(always)]
    fn add(self, o: V3L) -> V3L {
        V3L { x: map(|l| self.x[l] + o.x[l]), y: map(|l| self.y[l] + o.y[l]), z: map(|l| self.z[l] + o.z[l]) }
    }
}
impl Sub for V3L {
    type Output = V3L;
    #[inline(always)]
    fn sub(self, o: V3L) -> V3L {
        V3L { x: map(|l| self.x[l] - o.x[l]), y: map(|l| self.y[l] - o.y[l]), z: map(|l| self.z[l] - o.z[l]) }
    }
}
impl Mul<Lanes> for V3L {
    type Output = V3L;
    #[inline(always)]
    fn mul(self, s: Lanes) -> V3L {
        V3L { x: map(|l| self.x[l] * s[l]), y: map(|l| self.y[l] * s[l]), z: map(|l| self.z[l] * s[l]) }
    }
}
impl Mul<f32> for V3L {
    type Output = V3L;
    #[inline(always)]
    fn mul(self, s: f32) -> V3L {
        V3L { x: map(|l| self.x[l] * s), y: map(|l| self.y[l] * s), z: map(|l| self.z[l] * s) }
    }
}
impl AddAssign for V3L {
    #[inline(always)]
    fn add_assign(&mut self, o: V3L) {
        *self = *self + o;
    }
}
impl SubAssign for V3L {
    #[inline(always)]
    fn sub_assign(&mut self, o: V3L) {
        *self = *self - o;
    }
}

/// Rest data of one group of strands (head rest frame), point-major: entry `j` holds
/// point `j` of every lane.
#[derive(Clone, Debug, Default)]
pub(crate) struct Group {
    /// Points of each lane's strand (0 for an unused lane).
    pub len: [usize; LANES],
    pub rest: Vec<V3L>,
    /// `rest[j] − rest[j − 1]` (zero for the root and padding).
    pub rest_seg: Vec<V3L>,
    pub rest_len: Vec<Lanes>,
    /// Root-shape pull per point; points `root_end..` have none in any lane.
    pub global_k: Vec<Lanes>,
    pub root_end: usize,
    /// Collision margin per point.
    pub min_sdf: Vec<Lanes>,
    /// 1 for a real non-root point, 0 for the root and padding.
    pub active: Vec<Lanes>,
}

/// Mutable state of one group: positions, velocities (world), and per point the
/// head-frame position of its last SDF query and the radius about it within which the
/// point is provably outside its collision margin (see [`SdfSkip`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct GroupState {
    pub x: Vec<V3L>,
    pub v: Vec<V3L>,
    pub sdf_q: Vec<V3L>,
    pub sdf_r: Vec<Lanes>,
}

/// Per-substep world quantities shared by every strand.
pub(crate) struct StepCtx<'a> {
    pub pose: Pose,
    /// The pose at the start of the substep (for friction against the moving head).
    pub prev_pose: Pose,
    pub friction: f32,
    /// World-space gravity plus the gravity pre-load.
    pub force: Vec3,
    pub rot: Mat3,
    pub inv_rot: Mat3,
    pub wind: Vec3,
    pub drag: f32,
    pub decay: f32,
    pub bend: f32,
    pub ftl_damping: f32,
    pub iterations: usize,
    pub dt: f32,
    pub sdf: &'a SdfGrid,
    /// The collision early-out (see [`collide`]); `None` queries the grid every time.
    pub skip: Option<&'a SdfSkip>,
    /// Use the AVX build of the kernel where the CPU has it (see [`substep_group`]).
    pub simd: bool,
}

/// Per-thread scratch space (reused, so a substep allocates nothing).
#[derive(Default)]
pub(crate) struct Scratch {
    old: Vec<V3L>,
    ftl: Vec<V3L>,
    seg: Vec<V3L>,
    goal: Vec<V3L>,
}

/// One substep of one group of strands.
///
/// On x86-64 CPUs with AVX the same code is compiled a second time with AVX enabled
/// (chosen at run time): eight lanes are then one 256-bit register instead of two 128-bit
/// ones, which halves the instructions of the latency-bound chains. Rust never contracts a
/// multiply and an add into an FMA, and AVX's add, multiply, divide and square root round
/// exactly like SSE's, so both versions give the same bits (a test runs the generic one).
pub(crate) fn substep_group(g: &Group, s: &mut GroupState, c: &StepCtx, w: &mut Scratch) {
    #[cfg(target_arch = "x86_64")]
    if c.simd && std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the running CPU supports AVX (checked just above), the only requirement
        // of calling a function compiled with it.
        return unsafe { substep_group_avx(g, s, c, w) };
    }
    substep_group_generic(g, s, c, w)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn substep_group_avx(g: &Group, s: &mut GroupState, c: &StepCtx, w: &mut Scratch) {
    substep_group_generic(g, s, c, w)
}

#[inline(always)]
fn substep_group_generic(g: &Group, s: &mut GroupState, c: &StepCtx, w: &mut Scratch) {
    let n = g.rest.len();
    if n == 0 {
        return;
    }
    let dt = c.dt;
    let x = &mut s.x;
    let v = &mut s.v;
    w.old.clear();
    w.old.extend_from_slice(x);
    // The groomed segments and the root-shape targets carried by the head's pose, once
    // per substep rather than once per iteration.
    w.seg.clear();
    w.seg.extend(g.rest_seg.iter().map(|d| d.rotated(&c.rot)));
    w.goal.clear();
    w.goal.extend(g.rest[..g.root_end].iter().map(|p| p.rotated(&c.rot).plus(c.pose.translation)));
    w.ftl.clear();
    w.ftl.resize(n + 1, V3L::default());
    // Entry j: how far the final pass moved point j to restore its segment's length
    // (entry n stays 0).
    let (seg, goal, old, ftl) = (&w.seg, &w.goal, &w.old, &mut w.ftl);
    x[0] = goal[0];
    // Predict: gravity (and pre-load), drag against the wind perpendicular to the strand,
    // inertia.
    let zero = V3L::default();
    let force = zero.plus(c.force * dt);
    let wind = zero.plus(c.wind);
    for j in 1..n {
        let t = x[j] - x[j - 1];
        let tl2 = t.dot(t);
        let inv = select_gt(tl2, 1e-24, map(|l| 1.0 / tl2[l]), 0.0);
        let rel = wind - v[j];
        let along = rel.dot(t);
        let perp = rel - t * map(|l| along[l] * inv[l]);
        let nv = (v[j] + force + perp * (c.drag * dt)) * g.active[j];
        v[j] = nv;
        x[j] += nv * dt;
    }
    let half_bend = 0.5 * c.bend;
    for _ in 0..c.iterations {
        // Rest shape near the root, carried rigidly by the head.
        for j in 1..g.root_end {
            let d = (goal[j] - x[j]) * g.global_k[j];
            x[j] += d;
        }
        // Bend and twist: each segment toward its groomed vector carried by the head.
        // Both ends move (equal masses; the root never), so the correction exerts no net
        // force on the pair: moving only the child made the chain gain energy.
        if n > 1 {
            let d = (x[0] + seg[1] - x[1]) * map(|l| c.bend * g.active[1][l]);
            x[1] += d;
        }
        for j in 2..n {
            let d = (x[j - 1] + seg[j] - x[j]) * map(|l| half_bend * g.active[j][l]);
            x[j] += d;
            x[j - 1] -= d;
        }
        // Stretch, Gauss–Seidel from the root.
        for j in 1..n {
            let d = x[j] - x[j - 1];
            let l2 = d.dot(d);
            let rl = &g.rest_len[j];
            let a = &g.active[j];
            let len = map(|l| l2[l].sqrt());
            let f = select_gt(l2, 1e-24, map(|l| (len[l] - rl[l]) / len[l] * a[l]), 0.0);
            let corr = d * f;
            if j == 1 {
                x[1] -= corr;
            } else {
                let h = corr * 0.5;
                x[j - 1] += h;
                x[j] -= h;
            }
        }
    }
    // Exact inextensibility (follow the leader) fused with the collision pass: when point
    // j is final, every segment before it has its rest length and every point before it
    // is outside the head.
    for j in 1..n {
        let d = x[j] - x[j - 1];
        let l2 = d.dot(d);
        let rl = &g.rest_len[j];
        let f = select_gt(l2, 1e-24, map(|l| rl[l] / l2[l].sqrt()), 0.0);
        let ok = select_gt(l2, 1e-24, [0.0; LANES], 1.0);
        let before = x[j];
        x[j] = x[j - 1] + d * f + seg[j] * ok;
        ftl[j] = (x[j] - before) * g.active[j];
        // The early-out test of `collide` for all lanes at once (the same arithmetic in
        // the same order, so the same outcome); only lanes that fail it go point by point.
        let q = (x[j] - zero.plus(c.pose.translation)).rotated(&c.inv_rot);
        let dq = q - s.sdf_q[j];
        let moved2 = dq.dot(dq);
        let r = s.sdf_r[j];
        for l in 0..LANES {
            // NaN fails the test, as in `collide`.
            let within_safe_radius = moved2[l] < r[l] * r[l];
            if j < g.len[l] && !within_safe_radius {
                let (q, dd) = (&mut s.sdf_q[j], &mut s.sdf_r[j]);
                let mut p = x[j].lane(l);
                let mut cq = q.lane(l);
                let prev = x[j - 1].lane(l);
                if collide_keep_length(&mut p, prev, rl[l], g.min_sdf[j][l], &mut cq, &mut dd[l], old[j].lane(l), c) {
                    x[j].set_lane(l, p);
                }
                q.set_lane(l, cq);
            }
        }
    }
    let k = c.decay / dt;
    // Velocities from the position change, less `ftl_damping` × the follow-the-leader
    // correction of the next point (Müller et al. 2012, "dynamic follow-the-leader"):
    // that correction pulled this point's child without moving this point, i.e. it
    // stands for a force on the pair that the plain update leaves out. Without the term
    // the corrections feed energy into the chain: long curly and wavy guides were thrown
    // about under a shake (C_mean +97 % curly, +240 % wavy), the worse the more substeps.
    for j in 0..n {
        v[j] = (x[j] - old[j] - ftl[j + 1] * c.ftl_damping) * k;
    }
}

/// Collision of one point `p` whose predecessor (already final, outside) is `prev` at
/// distance `len`. The moving head can sweep several mm into the hair per substep; a
/// plain push along the normal would stretch the segment, so a pushed point is put on the
/// circle where the sphere of radius `len` about `prev` meets the pushed-to tangent plane
/// (exact for a flat surface); for the curvature that is left, push and restore the
/// length again. Returns whether `p` moved.
#[allow(clippy::too_many_arguments)] // one point's state, its cache and the context
#[inline]
fn collide_keep_length(
    p: &mut Vec3,
    prev: Vec3,
    len: f32,
    margin: f32,
    cache_q: &mut Vec3,
    cache_r: &mut f32,
    old: Vec3,
    c: &StepCtx,
) -> bool {
    let Some(nrm) = collide(p, margin, cache_q, cache_r, old, c) else {
        return false;
    };
    let h = nrm.dot(prev - *p);
    if len > h.abs() {
        let centre = prev - nrm * h;
        let u = (*p - centre).normalize_or_zero();
        if u != Vec3::ZERO {
            *p = centre + u * (len * len - h * h).sqrt();
        }
    } else {
        *p = prev + (*p - prev).normalize_or_zero() * len;
    }
    for _ in 0..8 {
        if collide(p, margin, cache_q, cache_r, old, c).is_none() {
            return true;
        }
        *p = prev + (*p - prev).normalize_or_zero() * len;
    }
    // Still within the margin after eight rounds (a fold of the surface, e.g. at the
    // ear): the segment is turned from where it points toward the outward normal at
    // `prev` (which is outside) until the point is out of the head, keeping its length.
    *cache_r = 0.0;
    let to_head = |w: Vec3| c.inv_rot * (w - c.pose.translation);
    if c.sdf.value(to_head(*p)) >= 0.0 {
        return true;
    }
    let (_, g) = c.sdf.value_grad(to_head(prev));
    let out = (c.rot * g).normalize_or_zero();
    let from = (*p - prev).normalize_or_zero();
    for t in [0.125, 0.25, 0.5, 0.75, 1.0] {
        let dir = from.lerp(out, t).normalize_or_zero();
        if dir != Vec3::ZERO {
            *p = prev + dir * len;
            if c.sdf.value(to_head(*p)) >= 0.0 {
                break;
            }
        }
    }
    true
}

/// Pushes `p` out of the head along the SDF gradient (queried in the head frame) to keep
/// it `margin` outside; returns the world-space unit normal it was pushed along, if it was.
///
/// Early-out: `cache_q` is the point's last query (head frame) and `cache_r` a radius about
/// it within which the point is provably outside its margin ([`SdfSkip::safe_radius`]);
/// while it stays inside that ball the look-up is skipped: the same answer without
/// touching the grid. Most of a long groom hangs centimetres from the head, so most tests
/// end here.
#[inline]
fn collide(p: &mut Vec3, margin: f32, cache_q: &mut Vec3, cache_r: &mut f32, old: Vec3, c: &StepCtx) -> Option<Vec3> {
    let q = c.inv_rot * (*p - c.pose.translation);
    if q.distance_squared(*cache_q) < *cache_r * *cache_r {
        return None;
    }
    let (d, grad) = c.sdf.value_grad(q);
    *cache_q = q;
    // 1 µm of slack for the rounding of the interpolation itself.
    *cache_r = c.skip.map_or(0.0, |k| k.safe_radius(q, d - margin - 1e-6));
    if d >= margin {
        return None;
    }
    let gl = grad.length();
    if gl <= 1e-6 {
        return None;
    }
    let n = c.rot * (grad / gl);
    // 10 µm beyond the margin so trilinear curvature cannot leave it just inside.
    let push = margin - d + 1e-5;
    *p += n * push;
    // Friction: the slip relative to the head surface since the substep began (where the
    // head would have carried the old position) is cancelled up to friction × push
    // (static), else reduced by that much (kinetic).
    if c.friction > 0.0 {
        let carried = c.pose.apply(c.prev_pose.inverse_apply(old));
        let slip = *p - carried;
        let tangential = slip - n * slip.dot(n);
        let tl = tangential.length();
        let limit = c.friction * push;
        *p -= if tl <= limit { tangential } else { tangential * (limit / tl) };
    }
    Some(n)
}

/// Radii within which a point is provably outside the head, from Lipschitz bounds of the
/// head SDF grid's interpolant in blocks of cells, at several block sizes.
///
/// In one cell the trilinear interpolant's partial derivative along an axis is a convex
/// combination of that axis' four node differences, so `|∇| ≤ |(max Δx, max Δy, max Δz)|
/// / cell` there. A path that starts outside the head and stays above a margin ≥ 0 only
/// crosses cells with a corner above 0 (a cell whose corners are all ≤ 0 has no value
/// above 0), so only those cells' bounds count. A block's bound is the largest over the
/// cells of it and of its 26 neighbour blocks, so it holds along any path shorter than one
/// block that starts in it. Outside the grid's box `value = v(clamp p) + |p − clamp p|`,
/// whose clamped and excess parts move along different axes: blocks on the box's border
/// and points outside it use `√(L² + 1)`. A point with clearance `c` above its margin at
/// `q` is then outside the margin within `min(c / L, block)` of `q`.
///
/// Cells with a refinement brick (`SdfGrid::bricks`) count with their sub-cells' bounds.
///
/// Every level's radius is proven on its own, so the largest of them holds. Small blocks
/// give tight bounds near sharp features (ears reach 2.7 per cell, the scalp is close to 1;
/// a single global bound was useless); large blocks let hair hanging centimetres away
/// skip its look-ups for centimetres (with only 4-cell blocks, 1.1 cm on the head grid,
/// 70 % of the look-ups left were of points more than 2 cm from the head, stopped by the
/// block size rather than their clearance).
#[derive(Clone, Debug)]
pub(crate) struct SdfSkip {
    origin: Vec3,
    /// Finest first; block edge [`SdfSkip::BLOCK`] `· 2^level` cells.
    levels: Vec<SkipLevel>,
    /// For points outside the grid's box.
    lip_outside: f32,
    lo: Vec3,
    hi: Vec3,
}

/// One block size of [`SdfSkip`].
#[derive(Clone, Debug)]
struct SkipLevel {
    block_m: f32,
    blocks: [usize; 3],
    /// Bound per block (over it and its neighbours, border rule applied).
    lip: Vec<f32>,
}

impl SdfSkip {
    /// Cells per block edge at the finest level.
    pub const BLOCK: usize = 4;
    /// Block sizes: `BLOCK`, `2 BLOCK`, … (each level halves the block count per axis).
    pub const LEVELS: usize = 4;

    /// `None` when the grid is degenerate or holds a non-finite value (no early-out).
    pub fn new(g: &SdfGrid) -> Option<SdfSkip> {
        let [nx, ny, nz] = g.dims;
        if nx < 2 || ny < 2 || nz < 2 || g.values.len() != nx * ny * nz || g.cell.is_nan() || g.cell <= 0.0 {
            return None;
        }
        if g.values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let b = Self::BLOCK;
        let blocks = [(nx - 1).div_ceil(b), (ny - 1).div_ceil(b), (nz - 1).div_ceil(b)];
        let at = |i: usize, j: usize, k: usize| g.values[i + nx * (j + ny * k)];
        // Refinement bricks (see `SdfGrid::bricks`): a cell with one is interpolated in
        // its sub-cells, so its bound is the sub-cells' (per cell width: × factor). The
        // validity rules are the grid's own: a malformed brick set is not used by it.
        let br = &g.bricks;
        let m = br.factor + 1;
        let bricks_used = !br.cell_brick.is_empty()
            && br.cell_brick.len() == (nx - 1) * (ny - 1) * (nz - 1)
            && (2..=strandhead_geom::sdf::MAX_BRICK_FACTOR).contains(&br.factor);
        if bricks_used && br.values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let brick_of = |i: usize, j: usize, k: usize| -> Option<&[f32]> {
            if !bricks_used {
                return None;
            }
            let b = br.cell_brick[i + (nx - 1) * (j + (ny - 1) * k)];
            if b == strandhead_geom::sdf::NO_BRICK || (b as usize + 1) * m * m * m > br.values.len() {
                return None;
            }
            Some(&br.values[b as usize * m * m * m..(b as usize + 1) * m * m * m])
        };
        // Per finest block: the largest cell bound (cells with a corner above 0).
        let own: Vec<f32> = (0..blocks[0] * blocks[1] * blocks[2])
            .into_par_iter()
            .map(|bi| {
                let (bx, by, bz) = (bi % blocks[0], (bi / blocks[0]) % blocks[1], bi / (blocks[0] * blocks[1]));
                let mut worst = 0f32;
                for k in bz * b..((bz + 1) * b).min(nz - 1) {
                    for j in by * b..((by + 1) * b).min(ny - 1) {
                        for i in bx * b..((bx + 1) * b).min(nx - 1) {
                            if let Some(v) = brick_of(i, j, k) {
                                let r = m - 1;
                                for (sk, sj, si) in
                                    (0..r).flat_map(|z| (0..r).flat_map(move |y| (0..r).map(move |x| (z, y, x))))
                                {
                                    let c: [f32; 8] = std::array::from_fn(|e| {
                                        v[si + (e & 1) + m * (sj + ((e >> 1) & 1) + m * (sk + (e >> 2)))]
                                    });
                                    worst = worst.max(cell_bound(&c) * r as f32);
                                }
                            } else {
                                let c: [f32; 8] =
                                    std::array::from_fn(|e| at(i + (e & 1), j + ((e >> 1) & 1), k + (e >> 2)));
                                worst = worst.max(cell_bound(&c));
                            }
                        }
                    }
                }
                // Inflated slightly for rounding.
                worst / g.cell * 1.001 + 1e-3
            })
            .collect();
        let global = own.iter().copied().fold(0.0, f32::max);
        let mut levels = Vec::with_capacity(Self::LEVELS);
        let (mut own, mut blocks, mut block_m) = (own, blocks, b as f32 * g.cell);
        for level in 0..Self::LEVELS {
            if level > 0 {
                // Block (x, y, z) of this level covers blocks 2x..2x+1 (and y, z) of the last.
                let coarse = blocks.map(|n| n.div_ceil(2));
                let fine = |x: usize, y: usize, z: usize| own[x + blocks[0] * (y + blocks[1] * z)];
                let mut pooled = vec![0f32; coarse[0] * coarse[1] * coarse[2]];
                for z in 0..coarse[2] {
                    for y in 0..coarse[1] {
                        for x in 0..coarse[0] {
                            let mut m = 0f32;
                            for zz in 2 * z..(2 * z + 2).min(blocks[2]) {
                                for yy in 2 * y..(2 * y + 2).min(blocks[1]) {
                                    for xx in 2 * x..(2 * x + 2).min(blocks[0]) {
                                        m = m.max(fine(xx, yy, zz));
                                    }
                                }
                            }
                            pooled[x + coarse[0] * (y + coarse[1] * z)] = m;
                        }
                    }
                }
                (own, blocks, block_m) = (pooled, coarse, 2.0 * block_m);
            }
            levels.push(SkipLevel { block_m, blocks, lip: neighbourhood_bounds(&own, blocks) });
        }
        let (lo, hi) = g.bounds();
        Some(SdfSkip { origin: g.origin, levels, lip_outside: (global * global + 1.0).sqrt(), lo, hi })
    }

    /// Radius about `q` (head frame) within which the grid's value stays above
    /// `value(q) − clearance`, i.e. the point stays outside its margin when `clearance`
    /// is its value minus the margin; 0 when `clearance ≤ 0`.
    #[inline]
    pub fn safe_radius(&self, q: Vec3, clearance: f32) -> f32 {
        if clearance.is_nan() || clearance <= 0.0 {
            return 0.0;
        }
        if !(q.cmpge(self.lo).all() && q.cmple(self.hi).all()) {
            return clearance / self.lip_outside;
        }
        let mut best = 0f32;
        for lv in &self.levels {
            let g = (q - self.origin) / lv.block_m;
            let b = |a: usize| (g[a] as usize).min(lv.blocks[a] - 1);
            let r = clearance / lv.lip[b(0) + lv.blocks[0] * (b(1) + lv.blocks[1] * b(2))];
            if r < lv.block_m {
                // A coarser level's bound is a max over more cells (and its border rule
                // covers this one's), so it cannot give more than `r`.
                return best.max(r);
            }
            best = lv.block_m;
        }
        best
    }
}

/// Gradient bound of the trilinear interpolant in one cell of corners `c` (ordered by
/// (x, y, z) bits), per unit of cell width; 0 for a cell with no corner above 0 (a path
/// that stays outside a margin ≥ 0 never crosses one).
fn cell_bound(c: &[f32; 8]) -> f32 {
    if !c.iter().any(|&v| v > 0.0) {
        return 0.0;
    }
    let dx = (0..4).map(|e| (c[2 * e + 1] - c[2 * e]).abs()).fold(0.0, f32::max);
    let dy = [0, 1, 4, 5].iter().map(|&e| (c[e + 2] - c[e]).abs()).fold(0.0, f32::max);
    let dz = (0..4).map(|e| (c[e + 4] - c[e]).abs()).fold(0.0, f32::max);
    (dx * dx + dy * dy + dz * dz).sqrt()
}

/// Per block: the largest of `own` over the block and its 26 neighbours, with the
/// border rule of [`SdfSkip`] (blocks within one block of the box's border may see a path
/// leave the box: `√(L² + 1)`).
fn neighbourhood_bounds(own: &[f32], blocks: [usize; 3]) -> Vec<f32> {
    let idx = |x: usize, y: usize, z: usize| x + blocks[0] * (y + blocks[1] * z);
    let mut lip = vec![0f32; own.len()];
    for z in 0..blocks[2] {
        for y in 0..blocks[1] {
            for x in 0..blocks[0] {
                let mut m = 0f32;
                for zz in z.saturating_sub(1)..(z + 2).min(blocks[2]) {
                    for yy in y.saturating_sub(1)..(y + 2).min(blocks[1]) {
                        for xx in x.saturating_sub(1)..(x + 2).min(blocks[0]) {
                            m = m.max(own[idx(xx, yy, zz)]);
                        }
                    }
                }
                let near_border = |c: usize, n: usize| c <= 1 || c + 2 >= n;
                let border = near_border(x, blocks[0]) || near_border(y, blocks[1]) || near_border(z, blocks[2]);
                lip[idx(x, y, z)] = if border { (m * m + 1.0).sqrt() } else { m };
            }
        }
    }
    lip
}
