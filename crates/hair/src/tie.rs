//! Tie / gather: hair routed over the scalp to a tie point and held there, then a tail
//! that hangs under gravity (a ponytail, pigtails, a braided or loc'd ponytail), wraps into
//! a bun (bun, top knot, man bun, space buns) or puffs out into a ball (afro puffs); the
//! half-up styles gather only some of the roots.
//!
//! Routing: a strand goes from its root to the tie along the great circle about the skull
//! centre (the way a brush pulls hair toward the tie), at a stand-off that grows with the
//! distance it has come (hair from further away lies on top), and arrives at its own place
//! in the tail's cross-section, chosen from the side it comes from (neighbours stay
//! neighbours; a braided tail divides the hair into stems by sector). The tie is visible:
//! a few strands wrap round the base of the tail, the way a strand of hair hides an elastic.
//! Hair length is kept: what the route uses up is missing from the tail.
//!
//! Also here, because braids and locs use them too: [`surface_point`] (the head surface in a
//! direction from the skull centre), [`scalp_route`] and [`hang`] (a lock falling under
//! gravity, sliding over the head and neck).

use crate::braid::{follow, member_from_direction, transport_frames, Frames, Member, Pattern, Section};
use crate::surface::HeadSurface;
use glam::{Vec2, Vec3};
use rand::Rng;
use rayon::prelude::*;

/// Skull centre and radius the routes are laid out around.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadFrame {
    pub c: Vec3,
    pub r: f32,
}

impl HeadFrame {
    pub fn of(head: &dyn HeadSurface) -> HeadFrame {
        let lay = crate::grow::Layout::new(head, strandhead_spec::hair_words::Parting::None);
        HeadFrame { c: lay.c, r: lay.r }
    }
}

/// The head surface in direction `dir` from the skull centre, and its outward normal: a
/// bisection along the ray (the centre is inside the head), so the point is on the ray.
pub fn surface_point(head: &dyn HeadSurface, hf: &HeadFrame, dir: Vec3) -> (Vec3, Vec3) {
    let dir = dir.normalize_or(Vec3::Y);
    let (mut lo, mut hi) = (0.0f32, 3.0 * hf.r);
    if head.head_sdf(hf.c).0 > 0.0 {
        lo = 0.3 * hf.r;
    }
    for _ in 0..24 {
        let mid = 0.5 * (lo + hi);
        if head.head_sdf(hf.c + dir * mid).0 < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = hf.c + dir * hi;
    let (_, g) = head.head_sdf(p);
    (p, g.normalize_or(dir))
}

/// `p` moved along the SDF gradient to signed distance `level` (a few Newton steps).
pub fn to_level(head: &dyn HeadSurface, p: Vec3, level: f32) -> Vec3 {
    let mut q = p;
    for _ in 0..4 {
        let (v, g) = head.head_sdf(q);
        if (v - level).abs() < 1e-5 {
            break;
        }
        q -= g.normalize_or(Vec3::Y) * (v - level);
    }
    q
}

fn slerp(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    let d = a.dot(b).clamp(-1.0, 1.0);
    let w = d.acos();
    if w < 1e-4 {
        return a.lerp(b, t).normalize_or(a);
    }
    if w > std::f32::consts::PI - 1e-3 {
        // Antipodal: go over the top.
        let mid = (Vec3::Y - a * a.y).normalize_or(a.any_orthonormal_vector());
        return if t < 0.5 { slerp(a, mid, 2.0 * t) } else { slerp(mid, b, 2.0 * t - 1.0) };
    }
    (a * ((1.0 - t) * w).sin() + b * (t * w).sin()) / w.sin()
}

/// A path over the head from `a` to `b` (both near the surface): `samples` points along the
/// great circle about the skull centre, each at signed distance `level(t)` from the head
/// (t in 0..1), bent at the ends so that it starts at `a` and ends at `b` exactly.
pub fn scalp_route(
    head: &dyn HeadSurface,
    hf: &HeadFrame,
    a: Vec3,
    b: Vec3,
    samples: usize,
    level: &dyn Fn(f32) -> f32,
) -> Vec<Vec3> {
    let samples = samples.max(2);
    let (da, db) = ((a - hf.c).normalize_or(Vec3::Y), (b - hf.c).normalize_or(Vec3::Y));
    let mut pts: Vec<Vec3> = (0..samples)
        .map(|k| {
            let t = k as f32 / (samples - 1) as f32;
            let (p, n) = surface_point(head, hf, slerp(da, db, t));
            p + n * level(t)
        })
        .collect();
    let (ea, eb) = (a - pts[0], b - pts[samples - 1]);
    for (k, p) in pts.iter_mut().enumerate() {
        let t = k as f32 / (samples - 1) as f32;
        let w = t * t * (3.0 - 2.0 * t);
        *p += ea * (1.0 - w) + eb * w;
    }
    pts
}

/// How a lock hangs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hang {
    /// Arc length over which the lock turns to fall (metres): its stiffness.
    pub bend: f32,
    /// Signed distance the centreline keeps from the head (the lock's radius plus room).
    pub clearance: f32,
    /// Step length (metres).
    pub step: f32,
}

/// A lock's centreline from `start` leaving in `dir0`, `length` long, falling under
/// gravity and sliding over the head and neck, never closer than the clearance.
pub fn hang(head: &dyn HeadSurface, start: Vec3, dir0: Vec3, length: f32, h: &Hang) -> Vec<Vec3> {
    let steps = ((length / h.step).ceil() as usize).clamp(1, 4000);
    let step = length / steps as f32;
    let mut pts = Vec::with_capacity(steps + 1);
    let mut p = start;
    let mut d = dir0.normalize_or(Vec3::NEG_Y);
    pts.push(p);
    let rate = (step / h.bend.max(step)).min(1.0);
    for _ in 0..steps {
        d = (d + (Vec3::NEG_Y - d) * rate).normalize_or(Vec3::NEG_Y);
        let mut next = p + d * step;
        let (v, g) = head.head_sdf(next);
        if v < h.clearance {
            next += g.normalize_or(Vec3::Y) * (h.clearance - v);
            // Keep the step length: sliding, not stretching.
            next = p + (next - p).normalize_or(d) * step;
            let (v2, g2) = head.head_sdf(next);
            if v2 < h.clearance {
                next += g2.normalize_or(Vec3::Y) * (h.clearance - v2);
            }
        }
        d = (next - p).normalize_or(d);
        p = next;
        pts.push(p);
    }
    pts
}

/// What happens to the hair after the tie.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Tail {
    /// A lock that hangs (ponytail, pigtail); its section can be a braid, twist or loc.
    Hang { section: Section, stiffness: f32 },
    /// Wound into a bun of this radius (metres).
    Bun { radius: f32 },
    /// Puffs out into a ball of this radius (metres) of hair this curly (0..1).
    Puff { radius: f32, curl: f32 },
}

/// One tie: where (a direction from the skull centre), how thick the bundle is there.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TieSpec {
    pub dir: Vec3,
    /// Radius of the gathered bundle at the tie (metres).
    pub radius: f32,
    pub tail: Tail,
}

/// A tie point on this head.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tie {
    /// Centre of the bundle at the tie, out of the head by its radius.
    pub at: Vec3,
    /// Outward head normal under the tie.
    pub normal: Vec3,
    pub radius: f32,
}

/// Places a tie on the head.
pub fn place_tie(head: &dyn HeadSurface, hf: &HeadFrame, spec: &TieSpec) -> Tie {
    let (p, n) = surface_point(head, hf, spec.dir);
    Tie { at: p + n * (spec.radius + 0.003), normal: n, radius: spec.radius }
}

/// Gathered strands: one polyline per root (unevenly sampled; resample before use), the
/// tie each went to and its stem in the tail (for dense interpolation: blend only strands
/// of the same tie and stem).
#[derive(Clone, Debug, Default)]
pub struct Gathered {
    pub strands: Vec<Vec<Vec3>>,
    pub tie_of: Vec<u32>,
    pub stem: Vec<u32>,
    pub ties: Vec<Tie>,
    /// Strands that wrap the base of the tail (the visible tie).
    pub wraps: Vec<bool>,
}

/// Stand-off of a route after `arc` metres: the root's own, growing with the distance
/// travelled (hair from further away lies on top), at most `max`.
fn route_level(arc: f32, max: f32) -> f32 {
    crate::roots::ROOT_STANDOFF + 0.001 + (0.025 * arc).min(max)
}

/// One strand in every 40 wraps the base of its tail.
const WRAP_EVERY: usize = 40;

/// Gathers the strands rooted at `roots` (position, outward normal), each `lengths[i]`
/// long, to the nearest of `ties` (by direction from the skull centre).
pub fn gather(
    head: &dyn HeadSurface,
    roots: &[(Vec3, Vec3)],
    lengths: &[f32],
    ties: &[TieSpec],
    seed: u64,
) -> Gathered {
    let hf = HeadFrame::of(head);
    let placed: Vec<Tie> = ties.iter().map(|t| place_tie(head, &hf, t)).collect();
    let mut out = Gathered { ties: placed.clone(), ..Default::default() };
    if ties.is_empty() {
        return out;
    }
    let choose = |p: Vec3| {
        let d = (p - hf.c).normalize_or(Vec3::Y);
        (0..ties.len())
            .max_by(|&a, &b| d.dot(ties[a].dir.normalize()).total_cmp(&d.dot(ties[b].dir.normalize())))
            .unwrap_or(0)
    };
    let tie_of: Vec<usize> = roots.iter().map(|(p, _)| choose(*p)).collect();
    let n = roots.len();
    out.strands = vec![Vec::new(); n];
    out.tie_of = tie_of.iter().map(|&t| t as u32).collect();
    out.stem = vec![0; n];
    out.wraps = vec![false; n];
    for (t, (spec, tie)) in ties.iter().zip(&placed).enumerate() {
        let idx: Vec<usize> = (0..n).filter(|&i| tie_of[i] == t).collect();
        let (strands, stems, wraps) = gather_one(head, &hf, roots, lengths, &idx, spec, tie, seed ^ ((t as u64) << 32));
        for (k, s) in strands.into_iter().enumerate() {
            out.strands[idx[k]] = s;
            out.stem[idx[k]] = stems[k];
            out.wraps[idx[k]] = wraps[k];
        }
    }
    out
}

/// The tail's centreline for a hanging tail: out from the head along the tie normal, then
/// down.
fn tail_centreline(head: &dyn HeadSurface, tie: &Tie, length: f32, radius: f32, stiffness: f32) -> Vec<Vec3> {
    let dir0 = (tie.normal * 1.0 + Vec3::NEG_Y * 0.3).normalize();
    hang(head, tie.at, dir0, length, &Hang { bend: stiffness, clearance: radius + 0.002, step: 0.002 })
}

/// The bun's centreline: a coil round the tie normal, from the tie outward in a flat spiral
/// that climbs as it winds, `length` long.
fn bun_centreline(tie: &Tie, radius: f32, length: f32) -> Vec<Vec3> {
    let n = tie.normal;
    let e1 = n.cross(Vec3::Y).normalize_or(n.any_orthonormal_vector());
    let e2 = n.cross(e1);
    let steps = ((length / 0.002).ceil() as usize).clamp(8, 2000);
    let mut pts = Vec::with_capacity(steps + 1);
    let mut psi = 0.0f32;
    for k in 0..=steps {
        let u = k as f32 / steps as f32;
        // The coil tightens inward and climbs: a wound lock, seen from above a spiral.
        let rho = radius * (0.75 - 0.4 * u) * (1.0 - (-12.0 * u).exp());
        let h = radius * (0.15 + 0.6 * u);
        pts.push(tie.at + n * h + (e1 * psi.cos() + e2 * psi.sin()) * rho);
        psi += (length / steps as f32) / (radius * (0.75 - 0.4 * u)).max(0.004);
    }
    pts
}

type Gather1 = (Vec<Vec<Vec3>>, Vec<u32>, Vec<bool>);

#[allow(clippy::too_many_arguments)]
fn gather_one(
    head: &dyn HeadSurface,
    hf: &HeadFrame,
    roots: &[(Vec3, Vec3)],
    lengths: &[f32],
    idx: &[usize],
    spec: &TieSpec,
    tie: &Tie,
    seed: u64,
) -> Gather1 {
    // Route lengths first: they set who lies outside in the bundle and how much is left
    // for the tail.
    let route_len: Vec<f32> = idx.iter().map(|&i| great_circle_len(hf, roots[i].0, tie.at)).collect();
    let max_route = route_len.iter().copied().fold(1e-3f32, f32::max);
    let tail_len: Vec<f32> = idx.iter().zip(&route_len).map(|(&i, r)| (lengths[i] - r).max(0.03)).collect();
    let longest = tail_len.iter().copied().fold(0.03f32, f32::max);
    let (section, centre): (Section, Vec<Vec3>) = match spec.tail {
        Tail::Hang { section, stiffness } => (section, tail_centreline(head, tie, longest, section.radius, stiffness)),
        Tail::Bun { radius } => {
            let s = Section { radius: 0.45 * radius, taper: 0.6, ..Section::plait(radius).with_pattern(Pattern::Lock) };
            (s, bun_centreline(tie, radius, longest.min(6.0 * radius * std::f32::consts::TAU)))
        }
        Tail::Puff { radius, .. } => {
            let s = Section { radius, ..Section::plait(radius).with_pattern(Pattern::Lock) };
            (s, vec![tie.at, tie.at + tie.normal * radius])
        }
    };
    // The tail's frame: its width lies along the head (across the tie normal).
    let t0 = (centre.get(1).copied().unwrap_or(tie.at + tie.normal) - centre[0]).normalize_or(tie.normal);
    let width_hint = tie.normal.cross(t0).normalize_or(t0.any_orthonormal_vector());
    let frames = transport_frames(&centre, width_hint);
    let r0 = tie.radius;
    let r_tail = section.radius;
    let len = frames.length();
    let radius_at = move |s: f32| {
        // From the tie's bundle to the tail's radius over the first 6 cm, tapering after.
        let open = smooth(0.0, 0.06, s);
        let r = r0 + (r_tail - r0) * open;
        r * (1.0 + (section.taper - 1.0) * (s / len.max(1e-4)))
    };
    let one = |k: usize, i: usize| -> (Vec<Vec3>, u32, bool) {
        let root = roots[i].0;
        let mut rng = crate::grow::strand_rng(seed, i, 0x71e);
        // Arrival side, in the tail frame at the tie.
        let rel = root - tie.at;
        let dir = Vec2::new(rel.dot(frames.n[0]), rel.dot(frames.b[0]));
        let rho = (route_len[k] / max_route).clamp(0.0, 1.0);
        let member = member_from_direction(&section, dir, rho, rng.gen());
        let wrap = (i % WRAP_EVERY == WRAP_EVERY - 1) && matches!(spec.tail, Tail::Hang { .. });
        let tail_pts: Vec<Vec3> = match spec.tail {
            Tail::Puff { radius, curl } => puff_path(tie, radius, curl, &member, tail_len[k], &mut rng),
            _ if wrap => wrap_path(&frames, r0),
            _ => cut_at(&follow(&section, &frames, &radius_at, &member), tail_len[k]),
        };
        let arrive = tail_pts[0];
        let arrive_level = head.head_sdf(arrive).0;
        let max_layer = 0.5 * tie.radius;
        let samples = ((route_len[k] / 0.004) as usize).clamp(4, 200);
        let mut pts = scalp_route(head, hf, root, arrive, samples, &|t: f32| {
            let lv = route_level(t * route_len[k], max_layer);
            // The last stretch rises from the layer into the bundle.
            let rise = smooth(0.75, 1.0, t);
            lv * (1.0 - rise) + arrive_level * rise
        });
        pts[0] = root;
        pts.extend_from_slice(&tail_pts[1..]);
        keep_out(head, &mut pts, 0.0015);
        (pts, member.stem as u32, wrap)
    };
    let res: Vec<(Vec<Vec3>, u32, bool)> = idx.par_iter().enumerate().map(|(k, &i)| one(k, i)).collect();
    let mut out: Gather1 =
        (Vec::with_capacity(res.len()), Vec::with_capacity(res.len()), Vec::with_capacity(res.len()));
    for (p, st, w) in res {
        out.0.push(p);
        out.1.push(st);
        out.2.push(w);
    }
    out
}

fn smooth(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn great_circle_len(hf: &HeadFrame, a: Vec3, b: Vec3) -> f32 {
    let (da, db) = ((a - hf.c).normalize_or(Vec3::Y), (b - hf.c).normalize_or(Vec3::Y));
    let ang = da.dot(db).clamp(-1.0, 1.0).acos();
    ang * 0.5 * ((a - hf.c).length() + (b - hf.c).length())
}

/// The first `len` metres of a polyline.
pub fn cut_at(pts: &[Vec3], len: f32) -> Vec<Vec3> {
    let mut out = vec![pts[0]];
    let mut acc = 0.0;
    for w in pts.windows(2) {
        let d = w[0].distance(w[1]);
        if acc + d >= len {
            out.push(w[0].lerp(w[1], ((len - acc) / d.max(1e-9)).clamp(0.0, 1.0)));
            return out;
        }
        acc += d;
        out.push(w[1]);
    }
    out
}

/// A strand that winds three times round the base of the tail just outside the bundle,
/// and ends tucked in (the visible tie).
fn wrap_path(frames: &Frames, r0: f32) -> Vec<Vec3> {
    let turns = 3.0;
    let n = 90;
    let k_end = frames.s.iter().position(|&s| s > 0.012).unwrap_or(frames.s.len() - 1).max(1);
    (0..=n)
        .map(|j| {
            let u = j as f32 / n as f32;
            let k = ((u * k_end as f32) as usize).min(frames.s.len() - 1);
            let a = u * turns * std::f32::consts::TAU;
            let r = r0 * 1.12 + 0.0008;
            frames.points[k] + (frames.n[k] * a.cos() + frames.b[k] * a.sin()) * r
        })
        .collect()
}

/// A puff strand: out of the tie, then arcing out to the ball's surface in its own
/// direction (the member's place in the bundle maps to a direction on the ball).
fn puff_path(tie: &Tie, radius: f32, curl: f32, m: &Member, len: f32, rng: &mut impl Rng) -> Vec<Vec3> {
    let n = tie.normal;
    let e1 = n.cross(Vec3::Y).normalize_or(n.any_orthonormal_vector());
    let e2 = n.cross(e1);
    let o = m.offset.normalize_or(Vec2::X) * (m.offset.length().sqrt());
    let spread = 1.7;
    let (curl_r, curl_pitch) = crate::braid::curl_helix(curl);
    let dir = (n + (e1 * o.x + e2 * o.y) * spread).normalize();
    let centre = tie.at + n * (0.8 * radius);
    let reach = (radius * rng.gen_range(0.82f32..1.0)).min(len.max(0.02));
    let end = centre + dir * reach;
    let start = tie.at + (e1 * m.offset.x + e2 * m.offset.y) * tie.radius * 0.9;
    let ctrl = start + n * (0.7 * radius);
    let steps = 80;
    let path: Vec<Vec3> = (0..=steps)
        .map(|k| {
            let t = k as f32 / steps as f32;
            start * (1.0 - t) * (1.0 - t) + ctrl * 2.0 * t * (1.0 - t) + end * t * t
        })
        .collect();
    if curl_r <= 0.0 {
        return path;
    }
    // Coils round the path: a puff is coily hair; each strand its own phase.
    let f = transport_frames(&path, e1);
    let phase = rng.gen_range(0.0..std::f32::consts::TAU);
    (0..path.len())
        .map(|k| {
            let a = std::f32::consts::TAU * f.s[k] / curl_pitch + phase;
            let ramp = (f.s[k] / 0.015).clamp(0.0, 1.0);
            path[k] + (f.n[k] * a.cos() + f.b[k] * a.sin()) * (curl_r * ramp)
        })
        .collect()
}

/// Pushes every point after the first out of the head to at least `clearance`.
pub fn keep_out(head: &dyn HeadSurface, pts: &mut [Vec3], clearance: f32) {
    for p in pts.iter_mut().skip(1) {
        for _ in 0..4 {
            let (v, g) = head.head_sdf(*p);
            if v >= clearance {
                break;
            }
            *p += g.normalize_or(Vec3::Y) * (clearance - v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere_head::{SphereHead, C, R};

    fn scalp_roots(head: &SphereHead, n: usize) -> Vec<(Vec3, Vec3)> {
        let roots = crate::roots::sample_roots(head, n, &|_, _| 1.0, 5);
        roots.iter().map(|r| (r.position, r.normal)).collect()
    }

    fn ponytail(dir: Vec3) -> TieSpec {
        TieSpec {
            dir,
            radius: 0.012,
            tail: Tail::Hang { section: Section::plait(0.03).with_pattern(Pattern::Lock), stiffness: 0.05 },
        }
    }

    fn check_tie(head: &SphereHead, g: &Gathered) {
        for (t, tie) in g.ties.iter().enumerate() {
            let members: Vec<usize> = (0..g.strands.len()).filter(|&i| g.tie_of[i] == t as u32).collect();
            assert!(!members.is_empty());
            let near = members.iter().filter(|&&i| g.strands[i].iter().any(|p| p.distance(tie.at) < 0.025)).count();
            assert!(near as f32 >= 0.9 * members.len() as f32, "tie {t}: {near} of {} pass the tie", members.len());
        }
        for s in &g.strands {
            for p in &s[1..] {
                assert!(head.head_sdf(*p).0 > 0.0, "a point inside the head: {p}");
            }
        }
    }

    #[test]
    fn ponytail_passes_the_tie_hangs_and_stays_out_of_the_head() {
        let head = SphereHead::new();
        let roots = scalp_roots(&head, 600);
        let lengths = vec![0.4; roots.len()];
        for dir in [Vec3::new(0.0, 0.6, -1.0), Vec3::new(0.0, -0.1, -1.0), Vec3::new(0.8, 0.3, -0.6)] {
            let g = gather(&head, &roots, &lengths, &[ponytail(dir)], 1);
            assert_eq!(g.strands.len(), roots.len());
            check_tie(&head, &g);
            // The tail hangs: tips are well below the tie.
            let below = g.strands.iter().filter(|s| s.last().unwrap().y < g.ties[0].at.y - 0.1).count();
            assert!(below as f32 > 0.8 * roots.len() as f32, "{below} tips below the tie");
            // Length kept within a few per cent where the tail is long enough.
            let l: f32 = g.strands.iter().map(|s| strandhead_geom::strands::polyline_length(s)).sum::<f32>()
                / roots.len() as f32;
            assert!((l - 0.4).abs() < 0.06, "mean length {l}");
        }
    }

    #[test]
    fn pigtails_split_by_side_and_buns_and_puffs_stay_at_their_ties() {
        let head = SphereHead::new();
        let roots = scalp_roots(&head, 500);
        let lengths = vec![0.3; roots.len()];
        let pig = [ponytail(Vec3::new(1.0, 0.0, -0.4)), ponytail(Vec3::new(-1.0, 0.0, -0.4))];
        let g = gather(&head, &roots, &lengths, &pig, 2);
        check_tie(&head, &g);
        for (i, (p, _)) in roots.iter().enumerate() {
            if p.x.abs() > 0.01 {
                assert_eq!(g.tie_of[i], if p.x > 0.0 { 0 } else { 1 });
            }
        }
        let bun = TieSpec { dir: Vec3::new(0.0, 1.0, -0.5), radius: 0.012, tail: Tail::Bun { radius: 0.04 } };
        let g = gather(&head, &roots, &lengths, &[bun], 3);
        check_tie(&head, &g);
        // Every tip within the bun.
        for s in &g.strands {
            assert!(s.last().unwrap().distance(g.ties[0].at) < 0.09);
        }
        let puff =
            |r| TieSpec { dir: Vec3::new(0.0, 1.0, -0.3), radius: 0.012, tail: Tail::Puff { radius: r, curl: 0.8 } };
        let size = |r| {
            let g = gather(&head, &roots, &lengths, &[puff(r)], 4);
            check_tie(&head, &g);
            g.strands.iter().map(|s| s.last().unwrap().distance(C)).sum::<f32>() / g.strands.len() as f32
        };
        assert!(size(0.08) > size(0.05) + 0.015, "a larger puff reaches further");
    }

    #[test]
    fn routes_follow_the_head_and_hang_slides_over_it() {
        let head = SphereHead::new();
        let hf = HeadFrame::of(&head);
        let a = to_level(&head, C + Vec3::new(0.0, 0.05, 0.08), 0.002);
        let b = to_level(&head, C + Vec3::new(0.0, 0.02, -0.09), 0.004);
        let r = scalp_route(&head, &hf, a, b, 60, &|_| 0.003);
        assert_eq!(r[0], a);
        assert_eq!(r[59], b);
        for p in &r[1..59] {
            let v = head.head_sdf(*p).0;
            assert!(v > 0.0015 && v < 0.006, "route at {v} from the head");
        }
        // A lock dropped onto the top of the head slides off and falls.
        let top = C + Vec3::Y * (R + 0.01);
        let h = hang(&head, top, Vec3::new(0.0, 0.0, -1.0), 0.3, &Hang { bend: 0.05, clearance: 0.01, step: 0.002 });
        assert!(h.iter().all(|p| head.head_sdf(*p).0 > 0.0099));
        assert!(h.last().unwrap().y < C.y - 0.1);
    }
}
