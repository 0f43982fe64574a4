//! Parted locks: the scalp divided into square sections (a brick pattern of rows about the
//! skull centre, the way box braids are parted), each section's hair gathered into one free
//! lock — a box braid, a two-strand twist or a loc — that hangs from its section.
//!
//! Locks hang one by one under gravity over the head ([`crate::tie::hang`]); locks from
//! higher up keep further out (they lie over the ones below, which is what gives a head of
//! braids its volume), and a few relaxation rounds push overlapping locks apart, so braids
//! lie side by side instead of passing through each other.

use crate::braid::{follow, Section};
use crate::scalp_braid::Locks;
use crate::surface::HeadSurface;
use crate::tie::{cut_at, hang, keep_out, surface_point, Hang, HeadFrame};
use glam::{Vec2, Vec3};
use rand::Rng;
use rayon::prelude::*;
use std::collections::HashMap;

/// How the scalp is parted and what each section becomes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Parting {
    /// Side of a square section (metres, along the scalp).
    pub cell: f32,
    /// Every other row shifted by half a section.
    pub brick: bool,
    /// The lock each section becomes (its radius is the lock's).
    pub section: Section,
    /// Arc length over which a lock turns to fall (its stiffness, metres).
    pub stiffness: f32,
}

/// Step between centreline points (metres).
const STEP: f32 = 0.003;

/// Section index of every root, and the number of sections.
fn sections(hf: &HeadFrame, roots: &[(Vec3, Vec3)], p: &Parting) -> (Vec<usize>, usize) {
    let mut ids: HashMap<(i32, i32), usize> = HashMap::new();
    let mut keys: Vec<(i32, i32)> = Vec::with_capacity(roots.len());
    for (pos, _) in roots {
        let d = (*pos - hf.c).normalize_or(Vec3::Y);
        let polar = d.y.clamp(-1.0, 1.0).acos();
        let row_h = p.cell / hf.r;
        let row = (polar / row_h).floor() as i32;
        let polar_c = (row as f32 + 0.5) * row_h;
        let cols = ((std::f32::consts::TAU * polar_c.sin() * hf.r / p.cell).round() as i32).max(1);
        let az = (d.x.atan2(-d.z) / std::f32::consts::TAU).rem_euclid(1.0);
        let shift = if p.brick && row % 2 == 1 { 0.5 } else { 0.0 };
        let col = ((az * cols as f32 + shift).floor() as i32).rem_euclid(cols);
        keys.push((row, col));
    }
    // Number sections in first-seen order of their key's sort, so ids do not depend on the
    // root order's accidents.
    let mut sorted = keys.clone();
    sorted.sort_unstable();
    sorted.dedup();
    for (i, k) in sorted.iter().enumerate() {
        ids.insert(*k, i);
    }
    (keys.iter().map(|k| ids[k]).collect(), sorted.len())
}

/// Gathers every section of the scalp into a lock and hangs it.
pub fn parted_locks(head: &dyn HeadSurface, roots: &[(Vec3, Vec3)], lengths: &[f32], p: &Parting, seed: u64) -> Locks {
    let hf = HeadFrame::of(head);
    let n = roots.len();
    let (cell_of, cells) = sections(&hf, roots, p);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); cells];
    for (i, &c) in cell_of.iter().enumerate() {
        members[c].push(i);
    }
    let r = p.section.radius;
    // Each lock's anchor on its section, and its centreline.
    let locks: Vec<(Vec3, Vec3, f32)> = members
        .iter()
        .map(|m| {
            let d = m.iter().map(|&i| roots[i].0 - hf.c).sum::<Vec3>();
            let (at, normal) = surface_point(head, &hf, d);
            let len = m.iter().map(|&i| lengths[i]).fold(0.0f32, f32::max);
            (at, normal, len)
        })
        .collect();
    // Higher locks keep further out: up to three lock thicknesses at the crown.
    let height = |at: Vec3| ((at.y - (hf.c.y - 0.6 * hf.r)) / (1.6 * hf.r)).clamp(0.0, 1.0);
    let clearance: Vec<f32> = locks.iter().map(|(at, _, _)| r + 0.002 + 3.0 * r * height(*at)).collect();
    let mut lines: Vec<Vec<Vec3>> = locks
        .par_iter()
        .zip(&clearance)
        .map(|((at, normal, len), &clear)| {
            let start = *at + *normal * (r + 0.002);
            let dir0 = (*normal + Vec3::NEG_Y * 0.4).normalize();
            let h = Hang { bend: p.stiffness, clearance: clear, step: STEP };
            hang(head, start, dir0, (*len - 0.005).max(0.01), &h)
        })
        .collect();
    separate(head, &mut lines, r, &clearance);
    let mut out = Locks { strands: vec![Vec::new(); n], lock: vec![0; n], stem: vec![0; n], centrelines: Vec::new() };
    let results: Vec<Vec<(usize, Vec<Vec3>, usize)>> = members
        .par_iter()
        .enumerate()
        .map(|(c, m)| {
            let frames = crate::braid::transport_frames(&lines[c], locks[c].1.cross(Vec3::Y));
            let radius_at = |s: f32| match p.section.pattern {
                crate::braid::Pattern::Loc { .. } => crate::loc::loc_radius(r, frames.length(), c as u32)(s),
                _ => crate::braid::free_radius(&p.section, frames.length())(s),
            };
            let stems = p.section.stems();
            m.iter()
                .enumerate()
                .map(|(j, &i)| {
                    let mut rng = crate::grow::strand_rng(seed, i, 0x9a7);
                    // The stem from the side of the section the root is on.
                    let rel = roots[i].0 - locks[c].0;
                    let dir = Vec2::new(rel.dot(frames.n[0]), rel.dot(frames.b[0]));
                    let mut member = crate::braid::member_from_direction(&p.section, dir, rng.gen(), rng.gen());
                    if dir.length_squared() < 1e-10 {
                        member.stem = j % stems;
                    }
                    let lock_pts = follow(&p.section, &frames, &radius_at, &member);
                    // Root → its place in the lock a few millimetres down.
                    let k0 = 2.min(lock_pts.len() - 1);
                    let mut strand = vec![roots[i].0];
                    let bridge = 4;
                    for b in 1..bridge {
                        let t = b as f32 / bridge as f32;
                        let q =
                            roots[i].0.lerp(lock_pts[k0], t) + roots[i].1 * (0.002 * (std::f32::consts::PI * t).sin());
                        strand.push(q);
                    }
                    strand.extend_from_slice(&lock_pts[k0..]);
                    let mut strand = cut_at(&strand, lengths[i]);
                    keep_out(head, &mut strand, 0.0015);
                    (i, strand, member.stem)
                })
                .collect()
        })
        .collect();
    for (c, res) in results.into_iter().enumerate() {
        for (i, s, stem) in res {
            out.strands[i] = s;
            out.lock[i] = c as u32;
            out.stem[i] = stem as u32;
        }
    }
    out.centrelines = lines;
    out
}

/// Pushes overlapping lock centrelines apart (a few Jacobi rounds on a spatial hash), keeps
/// each out of the head by its clearance, and smooths a little; the first point stays.
fn separate(head: &dyn HeadSurface, lines: &mut [Vec<Vec3>], r: f32, clearance: &[f32]) {
    let want = 1.8 * r;
    let cell = want;
    let key = |p: Vec3| ((p.x / cell).floor() as i32, (p.y / cell).floor() as i32, (p.z / cell).floor() as i32);
    for _round in 0..6 {
        let mut grid: HashMap<(i32, i32, i32), Vec<(u32, u32)>> = HashMap::new();
        for (l, line) in lines.iter().enumerate() {
            for (k, p) in line.iter().enumerate() {
                grid.entry(key(*p)).or_default().push((l as u32, k as u32));
            }
        }
        let pushes: Vec<Vec<Vec3>> = lines
            .par_iter()
            .enumerate()
            .map(|(l, line)| {
                line.iter()
                    .enumerate()
                    .map(|(k, p)| {
                        if k == 0 {
                            return Vec3::ZERO;
                        }
                        let (x, y, z) = key(*p);
                        let mut push = Vec3::ZERO;
                        for dx in -1..=1 {
                            for dy in -1..=1 {
                                for dz in -1..=1 {
                                    let Some(v) = grid.get(&(x + dx, y + dy, z + dz)) else { continue };
                                    for &(ol, ok) in v {
                                        if ol as usize == l {
                                            continue;
                                        }
                                        let q = lines[ol as usize][ok as usize];
                                        let d = *p - q;
                                        let dist = d.length();
                                        if dist < want && dist > 1e-7 {
                                            push += d / dist * (0.5 * (want - dist));
                                        }
                                    }
                                }
                            }
                        }
                        // Root region: gentle, so locks stay on their sections.
                        push.clamp_length_max(0.5 * r) * (k as f32 / 4.0).min(1.0)
                    })
                    .collect()
            })
            .collect();
        lines.par_iter_mut().zip(pushes).zip(clearance).for_each(|((line, push), &clear)| {
            for (p, d) in line.iter_mut().zip(&push) {
                *p += *d;
            }
            smooth_keep_out(head, line, clear);
        });
    }
}

fn smooth_keep_out(head: &dyn HeadSurface, line: &mut [Vec3], clear: f32) {
    let m = line.len();
    if m < 3 {
        return;
    }
    let prev = line.to_vec();
    for k in 1..m - 1 {
        line[k] = prev[k] * 0.5 + (prev[k - 1] + prev[k + 1]) * 0.25;
    }
    line[m - 1] = prev[m - 1] * 0.5 + prev[m - 2] * 0.5 + (prev[m - 1] - prev[m - 2]) * 0.5;
    let first = line[0];
    keep_out(head, line, clear);
    line[0] = first;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::braid::Pattern;
    use crate::sphere_head::SphereHead;

    fn setup(n: usize) -> (SphereHead, Vec<(Vec3, Vec3)>) {
        let head = SphereHead::new();
        let r = crate::roots::sample_roots(&head, n, &|_, _| 1.0, 4).iter().map(|r| (r.position, r.normal)).collect();
        (head, r)
    }

    #[test]
    fn locs_keep_every_strand_within_the_loc_radius_of_its_centreline() {
        let (head, roots) = setup(1500);
        let lengths = vec![0.3; roots.len()];
        let p = Parting { cell: 0.022, brick: true, section: crate::loc::loc(0.005, 0.3), stiffness: 0.03 };
        let l = parted_locks(&head, &roots, &lengths, &p, 1);
        assert!(l.centrelines.len() > 40, "{} locs", l.centrelines.len());
        for (i, s) in l.strands.iter().enumerate() {
            let line = &l.centrelines[l.lock[i] as usize];
            // After the bridge from the root into the loc (the first 2.5 cm: a root can be 1.5 cm across its section from the loc), every point is
            // within the loc's radius of the loc's centreline (nearest centreline point,
            // 3 mm apart: allow for the chord).
            let mut arc = 0.0;
            for w in s.windows(2) {
                arc += w[0].distance(w[1]);
                if arc < 0.025 {
                    continue;
                }
                let d = line.iter().map(|q| q.distance(w[1])).fold(f32::INFINITY, f32::min);
                assert!(d <= 0.005 + 0.0004, "strand {i}: {d} m from its loc");
            }
            assert!(head.head_sdf(*s.last().unwrap()).0 > 0.0);
        }
    }

    #[test]
    fn box_braids_lie_side_by_side() {
        let (head, roots) = setup(1500);
        let lengths = vec![0.35; roots.len()];
        let section = Section { pattern: Pattern::Plait { stems: 3 }, ..Section::plait(0.0045) };
        let p = Parting { cell: 0.02, brick: true, section, stiffness: 0.03 };
        let l = parted_locks(&head, &roots, &lengths, &p, 2);
        // Centrelines of different braids, past their roots, keep at least a braid radius apart
        // almost everywhere.
        let mut close = 0usize;
        let mut total = 0usize;
        for (a, la) in l.centrelines.iter().enumerate() {
            for pa in la.iter().skip(5).step_by(3) {
                total += 1;
                let near = l
                    .centrelines
                    .iter()
                    .enumerate()
                    .filter(|(b, _)| *b != a)
                    .any(|(_, lb)| lb.iter().skip(5).any(|pb| pa.distance(*pb) < 0.0045));
                close += near as usize;
            }
        }
        assert!((close as f32) < 0.05 * total as f32, "{close} of {total} centreline points crowd another braid");
        // All three stems of every braid have hair.
        for b in 0..l.centrelines.len() as u32 {
            let stems: std::collections::BTreeSet<u32> =
                (0..roots.len()).filter(|&i| l.lock[i] == b).map(|i| l.stem[i]).collect();
            assert!(
                stems.len() == 3 || (0..roots.len()).filter(|&i| l.lock[i] == b).count() < 6,
                "braid {b}: stems {stems:?}"
            );
        }
    }
}
