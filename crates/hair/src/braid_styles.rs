//! Braided, twisted, locked and tied styles as one operator, [`Braiding`], with a named
//! preset per style ([`preset`]): one plait, two plaits, a braided ponytail, French and
//! Dutch braids (one or two), a fishtail, box and micro braids, cornrows (straight back,
//! curved, zig-zag), two-strand twists, locs and microlocs, ponytails (high, low, side),
//! pigtails, a bun, a chignon, a top knot, a man bun, space buns, one or two afro puffs and
//! half-up.
//!
//! The operator takes guide roots and their lengths and returns the strands it re-routes
//! (a half-up style leaves the lower roots to the rest of the stack) with a group id per
//! strand: strands of one lock and stem share it, and dense interpolation must blend only
//! guides of the same group so children follow their stem instead of cutting across it.

use crate::braid::{Pattern, Section};
use crate::parted::{parted_locks, Parting};
use crate::roots::Root;
use crate::scalp_braid::{cornrow_paths, row_path, scalp_braids, Locks, RowShape, ScalpBraid};
use crate::surface::HeadSurface;
use crate::tie::{gather, keep_out, HeadFrame, Tail, TieSpec};
use glam::Vec3;
use strandhead_geom::strands::resample_polyline_into;
use strandhead_geom::StrandSet;
use strandhead_spec::braid_words::BraidStyle;

/// What the operator does.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Braiding {
    /// Gather to ties (ponytails, pigtails, plaits, buns, puffs). With `upper_only`, only
    /// roots whose direction from the skull centre has y above it (half-up).
    Gather { ties: Vec<TieSpec>, upper_only: Option<f32> },
    /// Braids on the scalp (French, Dutch, cornrows).
    Scalp { braids: Vec<ScalpBraid> },
    /// A parted grid of free locks (box braids, twists, locs).
    Parted(Parting),
}

fn hang(section: Section, stiffness: f32) -> Tail {
    Tail::Hang { section, stiffness }
}

/// A tied-off plait of `radius`: a loose flare below the tie at its end.
fn tied_plait(radius: f32, pattern: Pattern) -> Section {
    Section { taper: 0.65, flare: 0.04, flare_opening: 1.8, ..Section::plait(radius).with_pattern(pattern) }
}

fn lock(radius: f32, curl: f32) -> Section {
    let (curl_radius, curl_pitch) = crate::braid::curl_helix(curl);
    Section { taper: 0.55, curl_radius, curl_pitch, ..Section::plait(radius).with_pattern(Pattern::Lock) }
}

fn tie(dir: Vec3, radius: f32, tail: Tail) -> TieSpec {
    TieSpec { dir: dir.normalize(), radius, tail }
}

/// The operator for a style: `curl` in 0..1 (straight .. coily) sizes the puffs (curlier
/// hair makes a larger puff) and thickens ponytails a little; `thickness` scales braid,
/// loc and tail radii (and the parting grid with them).
pub fn preset(style: BraidStyle, curl: f32, thickness: f32) -> Braiding {
    let curl = curl.clamp(0.0, 1.0);
    let k = thickness.clamp(0.3, 3.0);
    let gather1 = |t: TieSpec| Braiding::Gather { ties: vec![t], upper_only: None };
    let gather2 = |a: TieSpec, b: TieSpec| Braiding::Gather { ties: vec![a, b], upper_only: None };
    let mirror = |v: Vec3| Vec3::new(-v.x, v.y, v.z);
    let tail_r = (0.022 + 0.015 * curl) * k;
    let puff_r = (0.055 + 0.045 * curl) * k;
    let scalp = |braids: Vec<ScalpBraid>| Braiding::Scalp { braids };
    let french = |beta: f32, under: bool, r: f32, tail: f32| ScalpBraid {
        section: Section { under, taper: 0.6, flare: 0.03, ..Section::plait(r * k) },
        path: row_path(beta, RowShape::Straight, 0.0),
        tail,
    };
    let rows = |shape| {
        cornrow_paths(11, shape)
            .into_iter()
            .map(|path| ScalpBraid { section: Section { taper: 1.0, ..Section::plait(0.0045 * k) }, path, tail: 0.0 })
            .collect()
    };
    let parted = |cell: f32, section: Section| {
        let section = Section { radius: section.radius * k, wavelength: section.wavelength * k, ..section };
        Braiding::Parted(Parting { cell: cell * k, brick: true, section, stiffness: 0.03 })
    };
    let tied_plait = |r: f32, pattern| tied_plait(r * k, pattern);
    let nape = Vec3::new(0.0, -0.3, -1.0);
    let pig = Vec3::new(0.95, 0.0, -0.35);
    match style {
        BraidStyle::OnePlait => gather1(tie(nape, 0.011, hang(tied_plait(0.017, Pattern::Plait { stems: 3 }), 0.05))),
        BraidStyle::TwoPlaits => {
            let t = |d| tie(d, 0.009, hang(tied_plait(0.013, Pattern::Plait { stems: 3 }), 0.04));
            gather2(t(pig), t(mirror(pig)))
        }
        BraidStyle::BraidedPonytail => {
            gather1(tie(Vec3::new(0.0, 0.7, -0.7), 0.011, hang(tied_plait(0.017, Pattern::Plait { stems: 3 }), 0.06)))
        }
        BraidStyle::Fishtail => gather1(tie(nape, 0.011, hang(tied_plait(0.018, Pattern::Fishtail), 0.05))),
        BraidStyle::FrenchBraid => scalp(vec![french(0.0, false, 0.017, 0.3)]),
        BraidStyle::DutchBraid => scalp(vec![french(0.0, true, 0.017, 0.3)]),
        BraidStyle::TwoFrenchBraids => scalp(vec![french(0.5, false, 0.013, 0.25), french(-0.5, false, 0.013, 0.25)]),
        BraidStyle::TwoDutchBraids => scalp(vec![french(0.5, true, 0.013, 0.25), french(-0.5, true, 0.013, 0.25)]),
        BraidStyle::BoxBraids => parted(0.022, Section { taper: 0.8, ..Section::plait(0.0045) }),
        BraidStyle::MicroBraids => parted(0.012, Section { taper: 0.8, ..Section::plait(0.0022) }),
        BraidStyle::Cornrows => scalp(rows(RowShape::Straight)),
        BraidStyle::CurvedCornrows => scalp(rows(RowShape::Curved)),
        BraidStyle::ZigzagCornrows => scalp(rows(RowShape::ZigZag)),
        BraidStyle::Twists => parted(0.02, crate::twist::two_strand_twist(0.0045)),
        BraidStyle::Locs => parted(0.024, crate::loc::loc(0.0055, 0.3)),
        BraidStyle::Microlocs => parted(0.012, crate::loc::loc(0.0025, 0.25)),
        BraidStyle::HighPonytail => gather1(tie(Vec3::new(0.0, 0.75, -0.65), 0.011, hang(lock(tail_r, curl), 0.06))),
        BraidStyle::LowPonytail => gather1(tie(nape, 0.011, hang(lock(tail_r, curl), 0.05))),
        BraidStyle::SidePonytail => gather1(tie(Vec3::new(0.85, -0.25, -0.45), 0.011, hang(lock(tail_r, curl), 0.05))),
        BraidStyle::Pigtails => {
            let t = |d| tie(d, 0.009, hang(lock(0.8 * tail_r, curl), 0.05));
            gather2(t(pig), t(mirror(pig)))
        }
        BraidStyle::Bun => gather1(tie(Vec3::new(0.0, 0.55, -0.85), 0.012, Tail::Bun { radius: 0.042 })),
        BraidStyle::Chignon => gather1(tie(Vec3::new(0.0, -0.15, -1.0), 0.012, Tail::Bun { radius: 0.04 })),
        BraidStyle::TopKnot => gather1(tie(Vec3::new(0.0, 1.0, -0.1), 0.011, Tail::Bun { radius: 0.038 })),
        BraidStyle::ManBun => gather1(tie(Vec3::new(0.0, 0.8, -0.6), 0.01, Tail::Bun { radius: 0.032 })),
        BraidStyle::SpaceBuns => {
            let t = |d| tie(d, 0.009, Tail::Bun { radius: 0.03 });
            let d = Vec3::new(0.6, 0.8, -0.1);
            gather2(t(d), t(mirror(d)))
        }
        BraidStyle::AfroPuffs => {
            let t = |d| tie(d, 0.011, Tail::Puff { radius: puff_r * 0.85, curl });
            let d = Vec3::new(0.7, 0.65, -0.3);
            gather2(t(d), t(mirror(d)))
        }
        BraidStyle::AfroPuff => gather1(tie(Vec3::new(0.0, 0.7, -0.7), 0.012, Tail::Puff { radius: puff_r, curl })),
        BraidStyle::HalfUp => Braiding::Gather {
            ties: vec![tie(Vec3::new(0.0, 0.45, -0.9), 0.009, hang(lock(0.022 * k, curl), 0.05))],
            upper_only: Some(0.3),
        },
    }
}

/// What the operator made: the re-routed strands (`None` where a root was left to the rest
/// of the stack) and a group id per strand (0 = not grouped).
#[derive(Clone, Debug, Default)]
pub struct Braided {
    pub strands: Vec<Option<Vec<Vec3>>>,
    pub group: Vec<u32>,
    /// Centrelines of the locks (braids, twists, locs, tails) for checks and pictures.
    pub centrelines: Vec<Vec<Vec3>>,
}

/// Stems per lock in the group id (the largest stem count is the fishtail's 8).
const GROUP_STEMS: u32 = 8;

fn from_locks(l: Locks) -> Braided {
    let group = l.lock.iter().zip(&l.stem).map(|(a, b)| 1 + a * GROUP_STEMS + b).collect();
    Braided { strands: l.strands.into_iter().map(Some).collect(), group, centrelines: l.centrelines }
}

/// Applies the operator to guides rooted at `roots`, each `lengths[i]` long.
pub fn apply(head: &dyn HeadSurface, roots: &[Root], lengths: &[f32], op: &Braiding, seed: u64) -> Braided {
    let pr: Vec<(Vec3, Vec3)> = roots.iter().map(|r| (r.position, r.normal)).collect();
    match op {
        Braiding::Scalp { braids } => from_locks(scalp_braids(head, &pr, lengths, braids, seed)),
        Braiding::Parted(p) => from_locks(parted_locks(head, &pr, lengths, p, seed)),
        Braiding::Gather { ties, upper_only } => {
            let hf = HeadFrame::of(head);
            let take: Vec<usize> = (0..roots.len())
                .filter(|&i| upper_only.is_none_or(|y| (pr[i].0 - hf.c).normalize_or(Vec3::Y).y > y))
                .collect();
            let sub: Vec<(Vec3, Vec3)> = take.iter().map(|&i| pr[i]).collect();
            let sub_len: Vec<f32> = take.iter().map(|&i| lengths[i]).collect();
            let g = gather(head, &sub, &sub_len, ties, seed);
            let mut out =
                Braided { strands: vec![None; roots.len()], group: vec![0; roots.len()], centrelines: Vec::new() };
            for (k, &i) in take.iter().enumerate() {
                out.strands[i] = Some(g.strands[k].clone());
                out.group[i] = 1 + g.tie_of[k] * GROUP_STEMS + g.stem[k];
            }
            out
        }
    }
}

/// The re-routed strands resampled to `points` each and kept 1.5 mm out of the head
/// (roots stay); strands the operator left alone come from `rest`.
pub fn finish(head: &dyn HeadSurface, b: &Braided, rest: &StrandSet, points: usize) -> StrandSet {
    let mut out = StrandSet::with_capacity(b.strands.len(), b.strands.len() * points);
    let mut buf = Vec::with_capacity(points);
    for (i, s) in b.strands.iter().enumerate() {
        match s {
            Some(s) if s.len() >= 2 => {
                buf.clear();
                resample_polyline_into(s, points, &mut buf);
                let root = buf[0];
                keep_out(head, &mut buf, crate::grow::HEAD_CLEARANCE);
                buf[0] = root;
                out.push_strand(&buf);
            }
            _ => out.push_strand(rest.strand(i)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere_head::SphereHead;

    #[test]
    fn every_preset_routes_strands_that_stay_out_of_the_head() {
        let head = SphereHead::new();
        let roots = crate::roots::sample_roots(&head, 400, &|_, _| 1.0, 3);
        let lengths = vec![0.35; roots.len()];
        for style in BraidStyle::ALL {
            let name = style.name();
            let op = preset(style, 0.5, 1.0);
            let b = apply(&head, &roots, &lengths, &op, 1);
            let routed = b.strands.iter().filter(|s| s.is_some()).count();
            if name == "half_up" {
                assert!(routed > roots.len() / 5 && routed < roots.len() * 4 / 5, "half_up routes {routed}");
            } else {
                assert_eq!(routed, roots.len(), "{name}");
            }
            let rest = StrandSet::from_uniform(roots.iter().flat_map(|r| [r.position; 10]).collect(), 10).unwrap();
            let s = finish(&head, &b, &rest, 50);
            assert_eq!(s.num_strands(), roots.len());
            s.check_finite().unwrap();
            for (i, st) in s.iter().enumerate() {
                assert_eq!(st[0], roots[i].position, "{name}: root moved");
                for p in &st[1..] {
                    assert!(head.head_sdf(*p).0 > 0.0014, "{name}: a point inside the head");
                }
            }
        }
    }
}
