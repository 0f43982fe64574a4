//! The edit operations on a [`Groom`].

use crate::constrain::{relax, RelaxTargets};
use crate::util::{resample, truncate};
use crate::{EditError, Groom, Region};
use glam::{Quat, Vec2, Vec3};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use strandhead_geom::StrandSet;
use strandhead_head::Head;
use strandhead_spec::hair_words::HairColor;

/// Shortest length a cut may leave (metres).
pub const MIN_CUT_M: f32 = 0.002;
/// The paper's C_target for straight hair, what `--straighten` aims at.
pub const STRAIGHT_C: f32 = 0.02;

/// One edit operation.
#[derive(Clone, Debug, PartialEq)]
pub enum Op {
    /// Trim every strand to at most this length (metres).
    Cut { max_length_m: f32 },
    /// Trim each strand where it first crosses the plane to the side `normal` points away
    /// from (e.g. a horizontal bob line: `normal = +y` keeps what is above `point`).
    CutPlane { point: Vec3, normal: Vec3 },
    /// Multiply every strand's length: shorter strands are trimmed, longer ones grow on
    /// from the tip, continuing their last turning and falling under gravity.
    ScaleLength { factor: f32 },
    /// Re-optimise the curvature towards a per-strand mean curvature (paper C_target:
    /// 0.02 straight, 0.05 normal, 0.1 wavy, 0.2 curly) with roots pinned.
    Curl { c_target: f32 },
    /// `Curl` to the paper's straight target.
    Straighten,
    /// New colour; geometry is not touched.
    Recolor(HairColor),
    /// Remove this fraction of the strands (seeded, evenly spread).
    Thin { fraction: f32 },
    /// Add this many strands, rooted between neighbouring ones (midpoints of Delaunay edges
    /// in scalp UV) and shaped like the mean of the two in their root frames.
    Densify { count: usize },
    /// Bend the strands near their roots towards `direction` (world), fading out over
    /// `length_m` of arc length; the rest of the strand follows rigidly.
    Comb { direction: Vec3, length_m: f32 },
}

impl Op {
    pub fn name(&self) -> &'static str {
        match self {
            Op::Cut { .. } => "cut",
            Op::CutPlane { .. } => "cut-plane",
            Op::ScaleLength { .. } => "scale-length",
            Op::Curl { .. } => "curl",
            Op::Straighten => "straighten",
            Op::Recolor(_) => "recolor",
            Op::Thin { .. } => "thin",
            Op::Densify { .. } => "densify",
            Op::Comb { .. } => "comb",
        }
    }
}

/// An operation restricted to a region.
#[derive(Clone, Debug, PartialEq)]
pub struct Edit {
    pub op: Op,
    pub region: Region,
}

/// Settings shared by the operations.
#[derive(Clone, Debug)]
pub struct EditOptions {
    pub seed: u64,
    /// The style has a fringe: hair may cover the face volume.
    pub fringe: bool,
    /// Adam steps (L_colli + L_face + L_ori) after geometric edits before the final
    /// length-preserving projection ([`crate::settle`]). Default 0: the projection alone
    /// re-enforces the constraints exactly, and Adam's scale-free steps would add
    /// point-level noise to strands the edit did not bend.
    pub relax_steps: usize,
    /// Adam steps of `--curl` / `--straighten`.
    pub curl_steps: usize,
}

impl Default for EditOptions {
    fn default() -> Self {
        EditOptions { seed: 0, fringe: false, relax_steps: 0, curl_steps: 400 }
    }
}

/// What one edit did.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EditReport {
    pub op: &'static str,
    pub region: Region,
    /// Strands the region selected.
    pub selected: usize,
    pub strands_before: usize,
    pub strands_after: usize,
    pub c_mean_before: f32,
    pub c_mean_after: f32,
    pub mean_length_before_m: f32,
    pub mean_length_after_m: f32,
    /// Points the final hard projection moved out of the head / face volume.
    pub projected_points: usize,
}

fn validate(op: &Op) -> Result<(), EditError> {
    let bad = |what: &str, why: String| Err(EditError::BadArgument { op: what.to_string(), why });
    match op {
        Op::Cut { max_length_m: l } if !(l.is_finite() && *l >= MIN_CUT_M) => {
            bad("cut", format!("length {l} m: use at least {MIN_CUT_M} m"))
        }
        Op::CutPlane { point, normal } if !(point.is_finite() && normal.is_finite() && normal.length() > 1e-6) => {
            bad("cut-plane", "plane point and normal must be finite, normal non-zero".into())
        }
        Op::ScaleLength { factor: f } if !(f.is_finite() && *f > 0.0 && *f <= 10.0) => {
            bad("scale-length", format!("factor {f}: use 0 < F ≤ 10"))
        }
        Op::Curl { c_target: c } if !(c.is_finite() && *c > 0.0 && *c < 1.5) => {
            bad("curl", format!("C_target {c}: use 0 < C < 1.5 (paper: 0.02 straight … 0.2 curly)"))
        }
        Op::Thin { fraction: f } if !(f.is_finite() && *f >= 0.0 && *f < 1.0) => {
            bad("thin", format!("fraction {f}: use 0 ≤ F < 1"))
        }
        Op::Densify { count } if *count > 200_000 => bad("densify", format!("{count} strands: use at most 200000")),
        Op::Comb { direction, length_m } if !(direction.is_finite() && direction.length() > 1e-6) => {
            let _ = length_m;
            bad("comb", "direction must be finite and non-zero".into())
        }
        Op::Comb { length_m, .. } if !(length_m.is_finite() && *length_m > 0.0) => {
            bad("comb", format!("fade length {length_m} m must be positive"))
        }
        _ => Ok(()),
    }
}

/// Applies one edit to `groom` on `head`, then re-enforces the collision and face
/// constraints on the strands it changed (recolor changes nothing but the colour).
pub fn apply(head: &Head, groom: &mut Groom, edit: &Edit, opts: &EditOptions) -> Result<EditReport, EditError> {
    validate(&edit.op)?;
    let before = groom.strands.clone();
    let selected = groom.select(head, edit.region);
    let mut report = EditReport {
        op: edit.op.name(),
        region: edit.region,
        selected: selected.len(),
        strands_before: before.num_strands(),
        strands_after: 0,
        c_mean_before: strandhead_geom::c_mean(&before),
        c_mean_after: 0.0,
        mean_length_before_m: mean_length(&before),
        mean_length_after_m: 0.0,
        projected_points: 0,
    };
    let avoid_face = !opts.fringe;
    let relax_t = |steps: usize| RelaxTargets {
        c_target: None,
        avoid_face,
        steps,
        lr_per_segment: 0.03,
        ori_weight: 1e4,
        bbox: None,
    };
    let mut changed: Vec<usize> = selected.clone();
    match &edit.op {
        Op::Recolor(c) => {
            groom.color = c.clone();
            changed.clear();
        }
        Op::Cut { max_length_m } => {
            for &i in &selected {
                reshape(&mut groom.strands, i, |p| truncate(p, *max_length_m));
            }
        }
        Op::CutPlane { point, normal } => {
            let n = normal.normalize();
            for &i in &selected {
                reshape(&mut groom.strands, i, |p| cut_at_plane(p, *point, n));
            }
        }
        Op::ScaleLength { factor } => {
            for &i in &selected {
                reshape(&mut groom.strands, i, |p| scale_length(p, *factor));
            }
        }
        Op::Comb { direction, length_m } => {
            let d = direction.normalize();
            for &i in &selected {
                let r = groom.strands.root(i).unwrap_or(Vec3::ZERO);
                let n = head.scalp.project(r).normal;
                comb(groom.strands.strand_mut(i), d, n, *length_m);
            }
        }
        Op::Curl { .. } | Op::Straighten => {
            let c = match edit.op {
                Op::Curl { c_target } => c_target,
                _ => STRAIGHT_C,
            };
            seed_curl(&mut groom.strands, &selected, c, opts.seed);
            let t = RelaxTargets {
                c_target: Some(c as f64),
                avoid_face,
                steps: opts.curl_steps,
                lr_per_segment: 0.04,
                ori_weight: 1e3,
                bbox: None,
            };
            report.projected_points = relax(head, &mut groom.strands, &groom.root_uv, &selected, &t);
            changed.clear();
        }
        Op::Thin { fraction } => {
            let remove = ((selected.len() as f32) * fraction).round() as usize;
            let mut order = selected.clone();
            order.shuffle(&mut ChaCha8Rng::seed_from_u64(opts.seed ^ 0x7417));
            let mut drop = vec![false; groom.strands.num_strands()];
            for &i in order.iter().take(remove) {
                drop[i] = true;
            }
            groom.retain(|i| !drop[i]);
            changed.clear();
        }
        Op::Densify { count } => {
            let added = densify(head, groom, &selected, *count, opts.seed)?;
            changed = added;
        }
    }
    if !changed.is_empty() && opts.relax_steps > 0 {
        report.projected_points +=
            relax(head, &mut groom.strands, &groom.root_uv, &changed, &relax_t(opts.relax_steps));
    } else if !changed.is_empty() {
        for &i in &changed {
            let rest = crate::constrain::segment_lengths(groom.strands.strand(i));
            report.projected_points += crate::constrain::settle(head, groom.strands.strand_mut(i), &rest, avoid_face);
        }
    }
    if let Op::Cut { max_length_m } = edit.op {
        // The projection may lengthen a strand by a fraction of a millimetre; the cut is a promise.
        for &i in &selected {
            if groom.strands.strand_length(i) > max_length_m {
                reshape(&mut groom.strands, i, |p| truncate(p, max_length_m));
            }
        }
    }
    report.strands_after = groom.strands.num_strands();
    report.c_mean_after = strandhead_geom::c_mean(&groom.strands);
    report.mean_length_after_m = mean_length(&groom.strands);
    Ok(report)
}

fn mean_length(s: &StrandSet) -> f32 {
    let l = s.lengths();
    if l.is_empty() {
        0.0
    } else {
        l.iter().sum::<f32>() / l.len() as f32
    }
}

/// Replaces strand `i` by `f(strand)` resampled to its old point count (so guide sets stay
/// uniform, which dense interpolation needs).
fn reshape(s: &mut StrandSet, i: usize, f: impl Fn(&[Vec3]) -> Vec<Vec3>) {
    let old = s.strand(i);
    let n = old.len();
    if n < 2 {
        return;
    }
    let new = resample(&f(old), n);
    s.strand_mut(i).copy_from_slice(&new);
}

fn cut_at_plane(p: &[Vec3], point: Vec3, n: Vec3) -> Vec<Vec3> {
    let side = |q: Vec3| (q - point).dot(n);
    let mut out = vec![p[0]];
    if side(p[0]) < 0.0 {
        // Root already beyond the plane: keep a stub.
        return truncate(p, MIN_CUT_M);
    }
    for w in p.windows(2) {
        let (a, b) = (side(w[0]), side(w[1]));
        if b < 0.0 {
            let t = if a - b > 0.0 { a / (a - b) } else { 0.0 };
            out.push(w[0].lerp(w[1], t));
            return out;
        }
        out.push(w[1]);
    }
    out
}

/// Trims to `f·L`, or grows the tip on to `f·L`: new segments keep the strand's spacing and
/// repeat the turning of its last segments (so curls go on curling), pulled towards −y.
fn scale_length(p: &[Vec3], f: f32) -> Vec<Vec3> {
    let total = strandhead_geom::strands::polyline_length(p);
    if f <= 1.0 || p.len() < 3 || total <= 0.0 {
        return truncate(p, (total * f).max(MIN_CUT_M.min(total)));
    }
    let mut out = p.to_vec();
    let seg = total / (p.len() - 1) as f32;
    let o: Vec<Vec3> = p.windows(2).map(|w| (w[1] - w[0]).normalize_or_zero()).collect();
    // Turning rotations of the last third of the strand, replayed cyclically.
    let start = o.len() * 2 / 3;
    let turns: Vec<Quat> = o[start..]
        .windows(2)
        .map(|w| Quat::from_rotation_arc(w[0].normalize_or(Vec3::NEG_Y), w[1].normalize_or(Vec3::NEG_Y)))
        .collect();
    let mut dir = o.last().copied().unwrap_or(Vec3::NEG_Y).normalize_or(Vec3::NEG_Y);
    let mut grown = 0.0;
    let mut k = 0usize;
    while grown < total * (f - 1.0) {
        if !turns.is_empty() {
            dir = turns[k % turns.len()] * dir;
        }
        dir = (dir + Vec3::NEG_Y * 0.05).normalize_or(Vec3::NEG_Y);
        let step = seg.min(total * (f - 1.0) - grown).max(1e-6);
        let last = *out.last().unwrap();
        out.push(last + dir * step);
        grown += step;
        k += 1;
    }
    out
}

/// Rotates strand segments towards `d` (kept out of the scalp: the part along the normal
/// into the head is removed), by an angle fading from full at the root to none at
/// `fade` metres; later points are carried along rigidly.
fn comb(p: &mut [Vec3], d: Vec3, normal: Vec3, fade: f32) {
    if p.len() < 2 {
        return;
    }
    let mut target = d;
    if target.dot(normal) < 0.0 {
        target -= normal * target.dot(normal);
    }
    let target = target.normalize_or_zero();
    if target == Vec3::ZERO {
        return;
    }
    let orig = p.to_vec();
    let mut acc = 0.0f32;
    let mut prev_new = orig[0];
    for j in 1..orig.len() {
        let seg = orig[j] - orig[j - 1];
        let len = seg.length();
        acc += len;
        let w = 1.0 - (acc / fade).clamp(0.0, 1.0);
        let o = seg.normalize_or_zero();
        let new_seg = if o == Vec3::ZERO || w == 0.0 {
            seg
        } else {
            let full = Quat::from_rotation_arc(o, target);
            Quat::IDENTITY.slerp(full, w * 0.8) * seg
        };
        prev_new += new_seg;
        p[j] = prev_new;
    }
}

/// A straight strand has zero curvature gradient (the subgradient at c = 0); give strands
/// far below the target a seeded sub-millimetre helical wobble to start from.
fn seed_curl(s: &mut StrandSet, idx: &[usize], c_target: f32, seed: u64) {
    for &i in idx {
        let st = s.strand(i);
        let (sum, n) = strandhead_loss::strand_curvature_sum(st);
        if n == 0 || (sum / n as f64) as f32 > 0.25 * c_target {
            continue;
        }
        let len = s.strand_length(i);
        let pts = s.strand_mut(i);
        let axis = (pts[pts.len() - 1] - pts[0]).normalize_or(Vec3::NEG_Y);
        let e1 = axis.any_orthonormal_vector();
        let e2 = axis.cross(e1);
        let phase = (seed.wrapping_add(i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f32
            / (1u64 << 24) as f32
            * std::f32::consts::TAU;
        let amp = (0.01 * len).min(5e-4);
        let wavelength = (len / 6.0).max(1e-3);
        let mut acc = 0.0;
        let first = pts[0];
        let mut prev = first;
        for p in pts.iter_mut().skip(1) {
            acc += p.distance(prev);
            prev = *p;
            let a = std::f32::consts::TAU * acc / wavelength + phase;
            let ramp = (acc / (0.1 * len).max(1e-4)).min(1.0);
            *p += (e1 * a.cos() + e2 * a.sin()) * amp * ramp;
        }
    }
}

/// Adds up to `count` strands at the midpoints (in scalp UV) of Delaunay edges between
/// selected strands, each the mean of its two parents expressed in their root frames.
/// Returns the indices of the new strands.
fn densify(
    head: &Head,
    groom: &mut Groom,
    selected: &[usize],
    count: usize,
    seed: u64,
) -> Result<Vec<usize>, EditError> {
    if count == 0 || selected.len() < 2 {
        return Ok(Vec::new());
    }
    let uv: Vec<Vec2> = selected.iter().map(|&i| groom.root_uv[i]).collect();
    let mut edges = strandhead_hair::metrics::delaunay_pairs(&uv);
    // Prefer long edges (the sparsest places), ties broken by a seeded shuffle.
    edges.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0xde75));
    edges.sort_by(|a, b| {
        let la = uv[a.0].distance(uv[a.1]);
        let lb = uv[b.0].distance(uv[b.1]);
        lb.total_cmp(&la)
    });
    let mut added = Vec::new();
    for &(a, b) in edges.iter().take(count) {
        let (ia, ib) = (selected[a], selected[b]);
        let (sa, sb) = (groom.strands.strand(ia), groom.strands.strand(ib));
        if sa.len() != sb.len() || sa.is_empty() {
            continue;
        }
        let mid_uv = (uv[a] + uv[b]) * 0.5;
        let Some(at) = head.scalp.locate(mid_uv) else { continue };
        let fa = head.scalp.project(sa[0]);
        let fb = head.scalp.project(sb[0]);
        let local = |f: &strandhead_head::scalp::ScalpPoint, q: Vec3| {
            let d = q - f.position;
            Vec3::new(d.dot(f.tangent), d.dot(f.bitangent), d.dot(f.normal))
        };
        // Roots included: the new root sits as far out from the scalp as its two parents'
        // (`strandhead_hair::roots::ROOT_STANDOFF`).
        let pts: Vec<Vec3> = sa
            .iter()
            .zip(sb)
            .map(|(&pa, &pb)| {
                let l = (local(&fa, pa) + local(&fb, pb)) * 0.5;
                at.position + at.tangent * l.x + at.bitangent * l.y + at.normal * l.z
            })
            .collect();
        groom.strands.push_strand(&pts);
        groom.root_uv.push(at.uv);
        added.push(groom.strands.num_strands() - 1);
    }
    Ok(added)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wavy(n: usize, len: f32) -> Vec<Vec3> {
        (0..n)
            .map(|j| {
                let t = j as f32 / (n - 1) as f32;
                Vec3::new(0.01 * (t * 40.0).sin(), -len * t, 0.01 * (t * 40.0).cos())
            })
            .collect()
    }

    #[test]
    fn scale_length_hits_the_factor() {
        let p = wavy(100, 0.4);
        let l = strandhead_geom::strands::polyline_length(&p);
        for f in [0.25f32, 0.5, 1.5, 2.0] {
            let q = resample(&scale_length(&p, f), 100);
            let lq = strandhead_geom::strands::polyline_length(&q);
            assert!((lq - f * l).abs() < 0.03 * f * l, "f {f}: {l} → {lq}");
            assert_eq!(q[0], p[0]);
        }
    }

    #[test]
    fn cut_plane_keeps_the_root_side() {
        let p = wavy(100, 0.4);
        let q = cut_at_plane(&p, Vec3::new(0.0, -0.1, 0.0), Vec3::Y);
        assert!(q.iter().all(|v| v.y >= -0.1 - 1e-6));
        assert!((q.last().unwrap().y + 0.1).abs() < 1e-5);
    }
}
