//! Braids laid on the scalp: French and Dutch braids and cornrows. The braid's centreline
//! runs along a path over the head, just off the scalp, and takes in hair as it goes: each
//! root joins the braid at the nearest point of its path (a little downstream), into the
//! stem that is on its side there (a braider adds hair to the outer stem before crossing it
//! over), so the braid thickens from a few strands at the hairline to its full radius. On
//! the scalp the braid's depth direction is the scalp normal and its width lies along the
//! scalp; past the path's end it can go on as a free braid that hangs.
//!
//! Paths are directions from the skull centre: rows at a lateral angle β, running from the
//! forehead (α ≈ 0.45 rad above the front) over the top to the nape (α ≈ π + 0.6), straight,
//! curved or zig-zag; only the part over the scalp is kept.

use crate::braid::{member_offset, phases, transport_frames, Frames, Member, Section};
use crate::surface::HeadSurface;
use crate::tie::{cut_at, hang, keep_out, scalp_route, surface_point, Hang, HeadFrame};
use glam::{Vec2, Vec3};
use rand::Rng;
use rayon::prelude::*;

/// Strands that follow locks (braids, twists, locs): one polyline per root (unevenly
/// sampled), the lock each belongs to and its stem there (dense interpolation blends only
/// strands of the same lock and stem), and the locks' centrelines.
#[derive(Clone, Debug, Default)]
pub struct Locks {
    pub strands: Vec<Vec<Vec3>>,
    pub lock: Vec<u32>,
    pub stem: Vec<u32>,
    pub centrelines: Vec<Vec<Vec3>>,
}

/// How cornrow rows run over the head.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RowShape {
    Straight,
    /// Every row sweeps in one curve to the side.
    Curved,
    /// Rows zig-zag (the parts between them zig-zag).
    ZigZag,
}

/// One braid on the scalp.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScalpBraid {
    /// Full radius and pattern (reached once all its hair is taken in).
    pub section: Section,
    /// The path as directions from the skull centre, front to back.
    #[serde(skip)]
    pub path: Vec<Vec3>,
    /// Length of the free braid after the path (metres; 0 = ends at the nape).
    pub tail: f32,
}

/// Direction of a row at lateral angle `beta`, `alpha` along (front → over the top → back).
pub fn row_dir(beta: f32, alpha: f32) -> Vec3 {
    Vec3::new(beta.sin(), beta.cos() * alpha.sin(), beta.cos() * alpha.cos())
}

/// A path at lateral angle `beta` shaped by `shape` (`amount` in radians for curves and
/// zig-zags), 160 samples from the forehead to the nape.
pub fn row_path(beta: f32, shape: RowShape, amount: f32) -> Vec<Vec3> {
    let (a0, a1) = (0.3f32, std::f32::consts::PI + 0.75);
    (0..160)
        .map(|k| {
            let v = k as f32 / 159.0;
            let b = match shape {
                RowShape::Straight => beta,
                RowShape::Curved => beta + amount * (std::f32::consts::PI * v).sin(),
                RowShape::ZigZag => {
                    let tri = 2.0 * ((5.0 * v).fract() - 0.5).abs() * 2.0 - 1.0;
                    beta + amount * tri
                }
            };
            row_dir(b, a0 + (a1 - a0) * v)
        })
        .collect()
}

/// `rows` cornrow paths spread over ±1.2 rad of lateral angle.
pub fn cornrow_paths(rows: usize, shape: RowShape) -> Vec<Vec<Vec3>> {
    let rows = rows.max(1);
    let amount = match shape {
        RowShape::Straight => 0.0,
        RowShape::Curved => 0.35,
        RowShape::ZigZag => 0.5 * 1.2 / rows as f32,
    };
    (0..rows)
        .map(|i| {
            let beta = if rows == 1 { 0.0 } else { -1.2 + 2.4 * i as f32 / (rows - 1) as f32 };
            row_path(beta, shape, amount)
        })
        .collect()
}

/// The part of a path over the scalp, as surface points and normals about 2 mm apart.
fn surface_path(head: &dyn HeadSurface, hf: &HeadFrame, dirs: &[Vec3]) -> (Vec<Vec3>, Vec<Vec3>) {
    let on: Vec<(Vec3, Vec3, bool)> = dirs
        .iter()
        .map(|d| {
            let (p, n) = surface_point(head, hf, *d);
            (p, n, head.scalp_distance(p) < 0.004)
        })
        .collect();
    // The longest run on the scalp.
    let (mut best, mut cur) = ((0, 0), (0, 0));
    for (k, s) in on.iter().enumerate() {
        if s.2 {
            if cur.1 == cur.0 {
                cur = (k, k);
            }
            cur.1 = k + 1;
            if cur.1 - cur.0 > best.1 - best.0 {
                best = cur;
            }
        } else {
            cur = (k + 1, k + 1);
        }
    }
    let run = &on[best.0..best.1];
    if run.len() < 2 {
        return (Vec::new(), Vec::new());
    }
    let pts: Vec<Vec3> = run.iter().map(|s| s.0).collect();
    let len = strandhead_geom::strands::polyline_length(&pts);
    let count = ((len / 0.002) as usize).clamp(2, 1000);
    let mut even = Vec::with_capacity(count);
    strandhead_geom::strands::resample_polyline_into(&pts, count, &mut even);
    even.iter().map(|p| surface_point(head, hf, *p - hf.c)).unzip()
}

/// Frames whose depth direction is the scalp normal (width along the scalp).
fn surface_frames(points: &[Vec3], normals: &[Vec3]) -> Frames {
    let mut f = transport_frames(points, Vec3::X);
    for (k, nk) in normals.iter().enumerate().take(points.len()) {
        let t = f.t[k];
        let b = (*nk - t * nk.dot(t)).normalize_or(f.b[k]);
        f.b[k] = b;
        f.n[k] = b.cross(t);
    }
    f
}

/// Frames for the scalp part followed by a free part (parallel transport from the last
/// scalp frame).
fn join_frames(a: Frames, free: &[Vec3]) -> Frames {
    if free.len() < 2 {
        return a;
    }
    let last = a.points.len() - 1;
    let mut b = transport_frames(free, a.n[last]);
    let s0 = a.s[last];
    let mut out = a;
    for k in 1..b.points.len() {
        out.points.push(b.points[k]);
        out.t.push(b.t[k]);
        out.n.push(b.n[k]);
        out.b.push(b.b[k]);
        out.s.push(s0 + b.s[k]);
    }
    b.points.clear();
    out
}

/// Depth of the plait pattern on either side of its centreline, as a fraction of the radius.
const DEPTH: f32 = 0.67;

/// Lays `braids` on the head and braids the hair of `roots` (position, normal), each
/// `lengths[i]` long, into the nearest one.
pub fn scalp_braids(
    head: &dyn HeadSurface,
    roots: &[(Vec3, Vec3)],
    lengths: &[f32],
    braids: &[ScalpBraid],
    seed: u64,
) -> Locks {
    let hf = HeadFrame::of(head);
    let paths: Vec<(Vec<Vec3>, Vec<Vec3>)> = braids.iter().map(|b| surface_path(head, &hf, &b.path)).collect();
    let mut all: Vec<[f32; 3]> = Vec::new();
    let mut owner: Vec<(usize, usize)> = Vec::new();
    for (b, (pts, _)) in paths.iter().enumerate() {
        for (k, p) in pts.iter().enumerate() {
            all.push(p.to_array());
            owner.push((b, k));
        }
    }
    let n = roots.len();
    let mut out = Locks { strands: vec![Vec::new(); n], lock: vec![0; n], stem: vec![0; n], ..Default::default() };
    if all.is_empty() {
        return out;
    }
    let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&all);
    // Join points: the nearest path point, 4 mm downstream.
    let joins: Vec<(usize, usize)> = roots
        .iter()
        .map(|(p, _)| {
            let (b, k) = owner[tree.nearest_one::<kiddo::SquaredEuclidean>(&p.to_array()).item as usize];
            (b, (k + 2).min(paths[b].0.len() - 1))
        })
        .collect();
    for (b, braid) in braids.iter().enumerate() {
        let (pts, normals) = &paths[b];
        let idx: Vec<usize> = (0..n).filter(|&i| joins[i].0 == b).collect();
        if pts.len() < 2 {
            out.centrelines.push(Vec::new());
            continue;
        }
        let m = pts.len();
        // Radius along the path: grows with the share of its hair taken in so far.
        let mut joined = vec![0usize; m];
        for &i in &idx {
            joined[joins[i].1] += 1;
        }
        let total = idx.len().max(1) as f32;
        let mut acc = 0usize;
        let r_path: Vec<f32> = joined
            .iter()
            .map(|&c| {
                acc += c;
                braid.section.radius * (acc as f32 / total).sqrt().max(0.4)
            })
            .collect();
        let line: Vec<Vec3> = (0..m).map(|k| pts[k] + normals[k] * (DEPTH * r_path[k] + 0.0025)).collect();
        let scalp_frames = surface_frames(&line, normals);
        let r_end = r_path[m - 1];
        let free = if braid.tail > 0.0 {
            let d0 = (line[m - 1] - line[m - 2]).normalize_or(Vec3::NEG_Y);
            hang(head, line[m - 1], d0, braid.tail, &Hang { bend: 0.04, clearance: r_end + 0.002, step: 0.002 })
        } else {
            Vec::new()
        };
        let frames = join_frames(scalp_frames, &free);
        let s_path = frames.s[m - 1];
        let len = frames.length();
        let section = braid.section;
        let radius_at = |s: f32| {
            if s <= s_path {
                let k = frames.s.partition_point(|&x| x < s).min(m - 1);
                r_path[k]
            } else {
                let u = ((s - s_path) / (len - s_path).max(1e-4)).min(1.0);
                r_end * (1.0 + (section.taper - 1.0) * u)
            }
        };
        let theta = phases(&section, &frames, &radius_at);
        let one = |i: usize| -> (Vec<Vec3>, usize) {
            let (root, _) = roots[i];
            let kj = joins[i].1;
            let mut rng = crate::grow::strand_rng(seed, i, 0xb4a);
            // The stem on the root's side of the braid where it joins.
            let side = (root - frames.points[kj]).dot(frames.n[kj]);
            let stems = section.stems();
            let xs: Vec<f32> = (0..stems).map(|st| section.stem_centre(st, theta[kj]).0.x).collect();
            let pick =
                (0..stems).max_by(|&a, &b| (xs[a] * side.signum()).total_cmp(&(xs[b] * side.signum()))).unwrap_or(0);
            let offset = Vec2::from_angle(rng.gen_range(0.0..std::f32::consts::TAU)) * rng.gen::<f32>().sqrt();
            let member = Member { stem: pick, offset, seed: rng.gen() };
            let braid_pts: Vec<Vec3> = (kj..frames.points.len())
                .map(|k| frames.points[k] + member_offset(&section, &frames, &theta, &radius_at, &member, k))
                .collect();
            let arrive = braid_pts[0];
            let route_len = root.distance(arrive);
            let lv_arrive = head.head_sdf(arrive).0;
            let lv = crate::roots::ROOT_STANDOFF + 0.0008;
            let samples = ((route_len / 0.003) as usize).clamp(3, 80);
            let mut strand = scalp_route(head, &hf, root, arrive, samples, &|t: f32| lv + (lv_arrive - lv) * t * t);
            strand.extend_from_slice(&braid_pts[1..]);
            let mut strand = cut_at(&strand, lengths[i].max(route_len + 0.01));
            keep_out(head, &mut strand, 0.0015);
            (strand, pick)
        };
        let res: Vec<(Vec<Vec3>, usize)> = idx.par_iter().map(|&i| one(i)).collect();
        for (&i, (strand, pick)) in idx.iter().zip(res) {
            out.strands[i] = strand;
            out.lock[i] = b as u32;
            out.stem[i] = pick as u32;
        }
        out.centrelines.push(frames.points.clone());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere_head::SphereHead;

    fn roots(head: &SphereHead, n: usize) -> Vec<(Vec3, Vec3)> {
        crate::roots::sample_roots(head, n, &|_, _| 1.0, 9).iter().map(|r| (r.position, r.normal)).collect()
    }

    #[test]
    fn cornrows_lie_within_a_centimetre_and_a_half_of_the_scalp() {
        let head = SphereHead::new();
        let r = roots(&head, 800);
        let lengths = vec![0.3; r.len()];
        for shape in [RowShape::Straight, RowShape::Curved, RowShape::ZigZag] {
            let rows: Vec<ScalpBraid> = cornrow_paths(9, shape)
                .into_iter()
                .map(|path| ScalpBraid { section: Section { taper: 1.0, ..Section::plait(0.005) }, path, tail: 0.0 })
                .collect();
            let l = scalp_braids(&head, &r, &lengths, &rows, 1);
            let mut worst = 0.0f32;
            for s in &l.strands {
                assert!(s.len() >= 2);
                for p in s {
                    worst = worst.max(head.scalp_distance(*p));
                    assert!(head.head_sdf(*p).0 > 0.0);
                }
            }
            assert!(worst <= 0.015, "{shape:?}: a point {worst} m from the scalp");
            // Every row takes in hair.
            for b in 0..rows.len() as u32 {
                assert!(l.lock.iter().filter(|&&x| x == b).count() > 10, "{shape:?}: row {b} is empty");
            }
        }
    }

    #[test]
    fn a_french_braid_takes_in_hair_by_side_and_hangs_free_after_the_nape() {
        let head = SphereHead::new();
        let r = roots(&head, 900);
        let lengths = vec![0.45; r.len()];
        for under in [false, true] {
            let braid = ScalpBraid {
                section: Section { under, ..Section::plait(0.016) },
                path: row_path(0.0, RowShape::Straight, 0.0),
                tail: 0.25,
            };
            let l = scalp_braids(&head, &r, &lengths, &[braid], 2);
            // All three stems get hair, in roughly equal shares.
            for st in 0..3 {
                let c = l.stem.iter().filter(|&&x| x == st).count();
                assert!(c > r.len() / 5, "stem {st}: {c} strands");
            }
            // The free braid hangs below the head, within its radius of the centreline.
            let line = &l.centrelines[0];
            assert!(line.last().unwrap().y < crate::sphere_head::C.y - 0.15);
            let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(
                &line.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
            );
            for s in &l.strands {
                for p in s.iter().filter(|p| p.y < crate::sphere_head::C.y - 0.12) {
                    let d = tree.nearest_one::<kiddo::SquaredEuclidean>(&p.to_array()).distance.sqrt();
                    assert!(d < 0.0165, "{d} m from the braid's centreline");
                }
            }
        }
    }
}
