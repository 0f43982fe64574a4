//! Re-enforcing the head-collision and face constraints after an edit: a short optimisation
//! with the paper's losses, then a hard projection of whatever is still inside.

use crate::util::subset;
use glam::{Vec2, Vec3};
use strandhead_geom::StrandSet;
use strandhead_hair::metrics::delaunay_pairs;
use strandhead_head::Head;
use strandhead_loss::{l_bbox, l_cur_per_strand, l_cur_targets, l_ori, l_sdf_inside, weights, BBox, PointAdam};

/// Hair is kept this far outside the head surface (metres); the metrics count a point as
/// inside below −0.5 mm, so this leaves room for the SDF grid's interpolation error.
pub const HEAD_CLEARANCE: f32 = 0.001;

/// What the optimisation inside [`relax`] pulls towards.
#[derive(Clone, Copy, Debug)]
pub struct RelaxTargets {
    /// Per-strand mean curvature target (L_cur per strand); `None` keeps each strand's own
    /// current C_mean (L_cur with per-strand targets), so fitting does not frizz the hair.
    pub c_target: Option<f64>,
    /// Keep out of the face volume (false for styles with a fringe).
    pub avoid_face: bool,
    /// Adam steps.
    pub steps: usize,
    /// Initial step size as a fraction of the selected strands' mean segment length
    /// (point-space steps larger than a segment zigzag the strand); decays linearly to 10 %.
    pub lr_per_segment: f64,
    /// Weight of L_ori (the paper's 1e4 keeps the flow; lower lets curls form faster).
    pub ori_weight: f64,
    /// Keep inside this box with L_bbox (weight `weights::BBOX`), e.g. the generate
    /// pipeline's box around the initial hair; `None` for edits, which may change the extent.
    pub bbox: Option<BBox>,
}

/// Optimises the strands `selected` of `strands` (roots pinned, other strands untouched)
/// with L_colli + L_face (+ L_cur per strand) + L_ori over the Delaunay neighbours of their
/// root UVs, then projects remaining points out of the head and face volume. Returns the
/// number of points the final projection moved.
pub fn relax(head: &Head, strands: &mut StrandSet, root_uv: &[Vec2], selected: &[usize], t: &RelaxTargets) -> usize {
    if selected.is_empty() {
        return 0;
    }
    let mut sub = subset(strands, selected);
    let rest: Vec<Vec<f32>> = sub.iter().map(segment_lengths).collect();
    let uv: Vec<Vec2> = selected.iter().map(|&i| root_uv[i]).collect();
    let pairs = delaunay_pairs(&uv);
    let (len, segs) = sub.iter().fold((0.0f64, 0usize), |(a, b), s| {
        (a + strandhead_geom::strands::polyline_length(s) as f64, b + s.len().saturating_sub(1))
    });
    let lr = t.lr_per_segment * if segs > 0 { len / segs as f64 } else { 0.0 };
    let own_c = strandhead_loss::strand_c_means(&sub);
    let mut adam = PointAdam::new(sub.num_points(), lr);
    for step in 0..t.steps {
        adam.lr = lr * (1.0 - 0.9 * step as f64 / t.steps.max(1) as f64);
        let mut g = vec![Vec3::ZERO; sub.num_points()];
        l_ori(&sub, &pairs, t.ori_weight, &mut g);
        match t.c_target {
            Some(c) => l_cur_per_strand(&sub, c, weights::CUR, &mut g),
            None => l_cur_targets(&sub, &own_c, weights::CUR, &mut g),
        };
        l_sdf_inside(&sub, &head.sdf, HEAD_CLEARANCE, weights::COLLI, &mut g);
        if t.avoid_face {
            l_sdf_inside(&sub, &head.face_sdf, 0.0, weights::FACE, &mut g);
        }
        if let Some(b) = &t.bbox {
            l_bbox(&sub, b, weights::BBOX, &mut g);
        }
        adam.step(&mut sub, &g);
    }
    let mut moved = 0;
    let c = Clearance { bbox: t.bbox, ..Clearance::edit(t.avoid_face) };
    for (k, r) in rest.iter().enumerate() {
        moved += settle_within(head, sub.strand_mut(k), r, &c);
    }
    for (k, &i) in selected.iter().enumerate() {
        strands.strand_mut(i).copy_from_slice(sub.strand(k));
    }
    moved
}

/// The hard constraints [`settle_within`] enforces on every non-root point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearance {
    /// Keep the head SDF at least this large (metres).
    pub head: f32,
    /// Keep the face-volume SDF at least this large (`None`: the face is not avoided, e.g.
    /// styles with a fringe).
    pub face: Option<f32>,
    /// Keep inside this box.
    pub bbox: Option<BBox>,
}

impl Clearance {
    /// The edits' constraints: [`HEAD_CLEARANCE`] off the head, out of the face volume when
    /// `avoid_face`, no box.
    pub fn edit(avoid_face: bool) -> Clearance {
        Clearance { head: HEAD_CLEARANCE, face: avoid_face.then_some(0.0), bbox: None }
    }

    /// The displacement that takes `q` out of every violated constraint (zero when none is):
    /// a Newton step along each SDF's gradient to just past its clearance, and the step to
    /// the nearest point of the box.
    pub fn violation(&self, head: &Head, q: Vec3) -> Vec3 {
        let mut dq = Vec3::ZERO;
        let (v, g) = head.sdf.value_grad(q);
        if v < self.head && g.length_squared() > 0.0 {
            dq += g.normalize() * (self.head - v + 1e-4);
        }
        if let Some(c) = self.face {
            let (f, gf) = head.face_sdf.value_grad(q);
            if f < c && gf.length_squared() > 0.0 {
                dq += gf.normalize() * (c - f + 5e-4);
            }
        }
        if let Some(b) = &self.bbox {
            dq += (q + dq).clamp(b.min, b.max) - (q + dq);
        }
        dq
    }
}

/// [`settle_within`] on every strand of `strands` that has a non-root point violating `c`,
/// with the strand's own segment lengths as rest lengths; strands that satisfy `c` are left
/// bit-for-bit as they are. Returns the number of points that needed a push.
pub fn project_out_within(head: &Head, strands: &mut StrandSet, c: &Clearance) -> usize {
    let mut moved = 0;
    for i in 0..strands.num_strands() {
        let s = strands.strand_mut(i);
        if s.iter().skip(1).any(|&q| c.violation(head, q) != Vec3::ZERO) {
            let rest = segment_lengths(s);
            moved += settle_within(head, s, &rest, c);
        }
    }
    moved
}

/// [`project_out_within`] with the edits' constraints ([`Clearance::edit`]): moves every
/// strand with a point inside the head (closer than [`HEAD_CLEARANCE`]) or, with
/// `avoid_face`, inside the face volume out, keeping segment lengths and the directions of
/// the segments that were not pushed. Returns the number of points moved.
pub fn project_out(head: &Head, strands: &mut StrandSet, avoid_face: bool) -> usize {
    project_out_within(head, strands, &Clearance::edit(avoid_face))
}

/// Segment lengths of a polyline.
pub fn segment_lengths(p: &[Vec3]) -> Vec<f32> {
    p.windows(2).map(|w| w[0].distance(w[1])).collect()
}

/// [`settle_within`] with the edits' constraints ([`Clearance::edit`]).
pub fn settle(head: &Head, p: &mut [Vec3], rest: &[f32], avoid_face: bool) -> usize {
    settle_within(head, p, rest, &Clearance::edit(avoid_face))
}

/// Walks the strand from the root, giving every segment its rest length `rest[j]` again
/// along its current direction (Adam moves points freely, which stretches strands) and
/// moving each point out of every constraint of `c` it violates before re-fixing its
/// distance to the previous point. Strand lengths come out as `rest` except where a point
/// cannot satisfy `c` at its rest distance. Returns how many points needed a push.
pub fn settle_within(head: &Head, p: &mut [Vec3], rest: &[f32], c: &Clearance) -> usize {
    let violation = |q: Vec3| c.violation(head, q);
    let mut pushed = 0;
    // Directions of the input segments: rebuilding along them keeps every orientation (so
    // the curvature the optimiser reached survives). Re-aiming at the old point from the
    // moved previous one (plain follow-the-leader) would add a turn at every joint.
    let dirs: Vec<Vec3> = p.windows(2).map(|w| (w[1] - w[0]).normalize_or(Vec3::NEG_Y)).collect();
    for j in 1..p.len() {
        let prev = p[j - 1];
        let place = |q: Vec3| prev + (q - prev).normalize_or(Vec3::NEG_Y) * rest[j - 1];
        let mut q = prev + dirs[j - 1] * rest[j - 1];
        let mut hit = false;
        for round in 0..8 {
            let dq = violation(q);
            if dq == Vec3::ZERO {
                break;
            }
            hit = true;
            if round < 4 {
                q = place(q + dq);
            } else {
                // The segment points into the skull from a point at its surface: turn it
                // into the tangent plane with a growing outward tilt.
                let n = dq.normalize();
                let d = (q - prev).normalize_or(Vec3::NEG_Y);
                let t = (d - n * d.dot(n)).normalize_or(n.any_orthonormal_vector());
                q = prev + (t + n * 0.5 * (round - 3) as f32).normalize() * rest[j - 1];
            }
        }
        // Last resort: out of the head matters more than this segment's exact length (a
        // few Newton steps, as the SDF is not exactly linear over the push).
        for _ in 0..4 {
            let dq = violation(q);
            if dq == Vec3::ZERO {
                break;
            }
            q += dq;
        }
        pushed += hit as usize;
        p[j] = q;
    }
    pushed
}
