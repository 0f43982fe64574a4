//! The groom model at run time: a [`Groom`] composition (layout + operator stack, built by
//! the spec crate) grown into guide strands.
//!
//! # Stages
//!
//! 1. **Prepare**: the layout resolves into growth parameters ([`StyleParams`]); then every
//!    operator's [`GroomOp::prepare`] may adjust them (a fringe lets front hair fall over the
//!    forehead, a cut's hem stops hanging hair on a plane, a clump fixes the clump size the
//!    layout's noise is shared by).
//! 2. **Layout**: roots are sampled with the hairline density field and the zones'
//!    densities; each root gets its zone, a target length (zone length × vertical profile ×
//!    jitter) and a clump; centrelines are integrated along the zones' flows and pushed out
//!    of the head (see [`crate::grow`]). The result is a [`GroomState`].
//! 3. **Operators**: [`GroomOp::apply`] of each operator, in stack order, on the state.
//! 4. **Finish**: every strand is resampled to the asked point count, pushed out of the head
//!    and the face volume (keeping `HEAD_CLEARANCE` / `FACE_CLEARANCE`), flyaways are combed
//!    back into their neighbours, and the guides are returned.
//!
//! # The state operators work on
//!
//! [`GroomState`] holds the guides as one flat point buffer with offsets
//! ([`StrandSet`]: strands may have any point count while the stack runs) and, per strand,
//! its [`Root`] (position, normal, scalp UV, hairline distance), its clump id, its zone, its
//! target length, and named per-strand and per-point `f32` channels ([`Channel`]) for
//! anything further operators carry along (colour parameters, a braid's sub-strand index,
//! a flare parameter). Per-point channels follow their strand: [`GroomState::map_strands`]
//! resamples them when a strand's point count changes.
//!
//! Operators may
//! - reshape strands in place ([`GroomState::map_strands`], parallel, deterministic);
//! - re-route strands along the scalp or gather them to a point (a tie): move points, keep
//!   the root; [`GroomContext::push_out`] keeps them out of the head;
//! - replace strands, e.g. a clump by sub-strands around its centreline (braids, locs):
//!   [`GroomState::replace`] drops the marked strands and appends new ones with their own
//!   roots, clumps and channel values; the final guide count is whatever the stack leaves.
//!
//! # Adding an operator (for braids, twists, locs, ties)
//!
//! 1. a parameter struct and one variant in `strandhead_spec::groom::Operator`;
//! 2. a new file here in the hair crate with `impl GroomOp for TheParams`;
//! 3. one arm in [`op_impl`].
//!
//! Operators must be deterministic for a seed (use [`GroomContext::rng`] with a salt of
//! their own), independent of the thread count, and must not parse text.

mod clump;
mod curl;
mod cut;
mod fringe;
mod frizz;
pub mod layout;
pub mod measure;

pub use curl::{ringlet_phase_correlation, PhaseCorrelation};
pub use layout::{zone_of, ZoneFrame};

use crate::roots::Root;
use crate::style::StyleParams;
use crate::surface::{HeadLandmarks, HeadSurface};
use crate::HairError;
use glam::Vec3;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use strandhead_geom::strands::resample_polyline_into;
use strandhead_geom::StrandSet;
pub use strandhead_spec::groom::{Groom, Operator, Zone};

/// A named `f32` channel: one value per strand or one per point.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub name: &'static str,
    pub values: Vec<f32>,
}

/// Guides while the operator stack runs.
#[derive(Clone, Debug)]
pub struct GroomState {
    /// The strands, root first; any point count per strand.
    pub strands: StrandSet,
    /// Per strand: where it grows from.
    pub roots: Vec<Root>,
    /// Per strand: its clump id.
    pub clump: Vec<u32>,
    /// Per clump id: the strand at the clump's centre (the one members gather to).
    pub clump_centre: Vec<u32>,
    /// Per strand: the scalp zone of its root.
    pub zone: Vec<Zone>,
    /// Per strand: the polyline length it should end with, when the cut fixes it (a curl
    /// then winds within that length); `None` for hair whose hem (a plane, the afro's ball)
    /// decides where it ends.
    pub target_len: Vec<Option<f32>>,
    /// Per-strand channels.
    pub strand_channels: Vec<Channel>,
    /// Per-point channels (parallel to `strands.points()`).
    pub point_channels: Vec<Channel>,
}

/// A strand an operator adds with [`GroomState::replace`].
#[derive(Clone, Debug)]
pub struct NewStrand {
    pub points: Vec<Vec3>,
    pub root: Root,
    pub clump: u32,
    pub zone: Zone,
    pub target_len: Option<f32>,
    /// Values for the state's per-strand channels, in their order (missing ones are 0).
    pub strand_values: Vec<f32>,
    /// Per-point values for the state's per-point channels, in their order, each as long as
    /// `points` (missing ones are 0).
    pub point_values: Vec<Vec<f32>>,
}

impl GroomState {
    pub fn num_strands(&self) -> usize {
        self.strands.num_strands()
    }

    /// A per-strand channel by name, created (zeros) if absent.
    pub fn strand_channel_mut(&mut self, name: &'static str) -> &mut Vec<f32> {
        let n = self.num_strands();
        let k = match self.strand_channels.iter().position(|c| c.name == name) {
            Some(k) => k,
            None => {
                self.strand_channels.push(Channel { name, values: vec![0.0; n] });
                self.strand_channels.len() - 1
            }
        };
        &mut self.strand_channels[k].values
    }

    pub fn strand_channel(&self, name: &str) -> Option<&[f32]> {
        self.strand_channels.iter().find(|c| c.name == name).map(|c| c.values.as_slice())
    }

    pub fn point_channel(&self, name: &str) -> Option<&[f32]> {
        self.point_channels.iter().find(|c| c.name == name).map(|c| c.values.as_slice())
    }

    /// Replaces every strand by `f(i, points)` (run in parallel; `f` must depend only on its
    /// arguments for determinism). Per-point channels are resampled by point index to the
    /// new counts.
    pub fn map_strands<F>(&mut self, f: F)
    where
        F: Fn(usize, &[Vec3]) -> Vec<Vec3> + Sync,
    {
        let new: Vec<Vec<Vec3>> =
            (0..self.num_strands()).into_par_iter().map(|i| f(i, self.strands.strand(i))).collect();
        self.set_strands(new);
    }

    /// Sets all strands at once (one per existing strand, in order).
    pub fn set_strands(&mut self, new: Vec<Vec<Vec3>>) {
        assert_eq!(new.len(), self.num_strands(), "set_strands keeps the strand count");
        let total: usize = new.iter().map(Vec::len).sum();
        for ch in &mut self.point_channels {
            let mut values = Vec::with_capacity(total);
            for (i, s) in new.iter().enumerate() {
                let old = &ch.values[self.strands.range(i)];
                values.extend(resample_values(old, s.len()));
            }
            ch.values = values;
        }
        let mut set = StrandSet::with_capacity(new.len(), total);
        for s in &new {
            set.push_strand(s);
        }
        self.strands = set;
    }

    /// Drops the strands with `remove[i]` and appends `add` (sub-strands, tails).
    pub fn replace(&mut self, remove: &[bool], add: Vec<NewStrand>) {
        assert_eq!(remove.len(), self.num_strands(), "one remove flag per strand");
        let keep: Vec<usize> = (0..remove.len()).filter(|&i| !remove[i]).collect();
        let mut set = StrandSet::new();
        for &i in &keep {
            set.push_strand(self.strands.strand(i));
        }
        for ch in &mut self.point_channels {
            let mut v = Vec::new();
            for &i in &keep {
                v.extend_from_slice(&ch.values[self.strands.range(i)]);
            }
            ch.values = v;
        }
        for ch in &mut self.strand_channels {
            ch.values = keep.iter().map(|&i| ch.values[i]).collect();
        }
        self.roots = keep.iter().map(|&i| self.roots[i]).collect();
        self.clump = keep.iter().map(|&i| self.clump[i]).collect();
        self.zone = keep.iter().map(|&i| self.zone[i]).collect();
        self.target_len = keep.iter().map(|&i| self.target_len[i]).collect();
        for s in add {
            set.push_strand(&s.points);
            self.roots.push(s.root);
            self.clump.push(s.clump);
            self.zone.push(s.zone);
            self.target_len.push(s.target_len);
            for (k, ch) in self.strand_channels.iter_mut().enumerate() {
                ch.values.push(s.strand_values.get(k).copied().unwrap_or(0.0));
            }
            for (k, ch) in self.point_channels.iter_mut().enumerate() {
                match s.point_values.get(k) {
                    Some(v) if v.len() == s.points.len() => ch.values.extend_from_slice(v),
                    _ => ch.values.extend(std::iter::repeat_n(0.0, s.points.len())),
                }
            }
        }
        self.strands = set;
        // Clump centres follow their strands to the new indices; a clump whose centre was
        // removed (or a new clump id) takes its first strand; an empty clump keeps u32::MAX.
        let mut new_index = vec![u32::MAX; remove.len()];
        for (k, &i) in keep.iter().enumerate() {
            new_index[i] = k as u32;
        }
        for c in &mut self.clump_centre {
            *c = new_index.get(*c as usize).copied().unwrap_or(u32::MAX);
        }
        let n_clumps = self.clump.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        if self.clump_centre.len() < n_clumps {
            self.clump_centre.resize(n_clumps, u32::MAX);
        }
        for c in 0..self.clump_centre.len() {
            let centre = self.clump_centre[c] as usize;
            if centre >= self.clump.len() || self.clump[centre] as usize != c {
                self.clump_centre[c] =
                    self.clump.iter().position(|&k| k as usize == c).map_or(u32::MAX, |first| first as u32);
            }
        }
    }
}

/// Linear resampling of a per-point channel by point index.
fn resample_values(old: &[f32], n: usize) -> Vec<f32> {
    match (old.len(), n) {
        (_, 0) => Vec::new(),
        (0, _) => vec![0.0; n],
        (1, _) => vec![old[0]; n],
        (m, _) if m == n => old.to_vec(),
        (m, _) => (0..n)
            .map(|j| {
                let x = if n == 1 { 0.0 } else { j as f32 * (m - 1) as f32 / (n - 1) as f32 };
                let k = (x.floor() as usize).min(m - 2);
                let f = x - k as f32;
                old[k] * (1.0 - f) + old[k + 1] * f
            })
            .collect(),
    }
}

/// What an operator may read while it runs.
pub struct GroomContext<'a> {
    pub head: &'a dyn HeadSurface,
    /// The growth parameters after every operator's `prepare`.
    pub params: &'a StyleParams,
    /// The whole composition (an operator may read its neighbours' settings).
    pub groom: &'a Groom,
    /// Skull centre / radius and landmarks, as zones are laid out by.
    pub frame: ZoneFrame,
    pub seed: u64,
    /// Points per strand of the finished guides.
    pub points: usize,
    pub(crate) grower: &'a crate::grow::Grower<'a>,
}

impl GroomContext<'_> {
    pub fn landmarks(&self) -> HeadLandmarks {
        self.frame.lm
    }

    /// A deterministic random stream for item `i` of an operator (`salt` names the
    /// operator and its use).
    pub fn rng(&self, i: usize, salt: u64) -> ChaCha8Rng {
        crate::grow::strand_rng(self.seed, i, salt)
    }

    /// Pushes a strand's points (after the root) out of the head and, unless the strand is
    /// allowed over the forehead, out of the face volume.
    pub fn push_out(&self, pts: &mut [Vec3], root: &Root) {
        self.grower.clean(pts, root);
    }
}

/// One operator of the stack.
pub trait GroomOp: Sync {
    /// Adjusts the growth parameters before the layout grows the centrelines.
    fn prepare(&self, _params: &mut StyleParams) {}
    /// Changes the guides.
    fn apply(&self, state: &mut GroomState, ctx: &GroomContext) -> Result<(), HairError>;
}

/// The implementation of an operator of the stack.
pub fn op_impl(op: &Operator) -> &dyn GroomOp {
    match op {
        Operator::Cut(o) => o,
        Operator::Fringe(o) => o,
        Operator::Clump(o) => o,
        Operator::Curl(o) => o,
        Operator::Frizz(o) => o,
    }
}

/// One line describing an operator and its main parameters (for `strandhead styles`).
pub fn describe(op: &Operator) -> String {
    use strandhead_spec::groom::{Hem, LengthField};
    match op {
        Operator::Cut(c) => {
            let mut s = match c.hem {
                Hem::Length => "cut(length".to_string(),
                Hem::Plane { above_chin, .. } => format!("cut(hem {:+.0} cm at chin", above_chin * 100.0),
            };
            match c.field {
                LengthField::None => {}
                LengthField::Clipper { guard_m } => s += &format!(", clipper {:.0} mm", guard_m * 1e3),
                LengthField::Fade { bottom_m, band_lo, band_hi } => {
                    s += &format!(", fade {:.1} mm {band_lo:.2}..{band_hi:.2} r", bottom_m * 1e3)
                }
                LengthField::Undercut { side_m, above_ear } => {
                    s += &format!(", undercut {:.0} mm below {above_ear:.2} r", side_m * 1e3)
                }
            }
            for (v, name) in [(c.layers, "layers"), (c.point_cut, "point"), (c.asymmetry, "asym")] {
                if v != 0.0 {
                    s += &format!(", {name} {v:.2}");
                }
            }
            s + ")"
        }
        Operator::Fringe(f) => format!("fringe({:?}, {:.0} mm)", f.kind, f.above_eyes_m * 1e3).to_lowercase(),
        Operator::Clump(c) => format!("clump({}, {:.2})", c.size, c.tightness),
        Operator::Curl(c) => {
            format!("curl(r {:.1} mm, round {:.2}, {:?})", c.radius_m * 1e3, c.roundness, c.phase).to_lowercase()
        }
        Operator::Frizz(f) => format!("frizz({:.1} mm)", f.amount_m * 1e3),
    }
}

/// Resamples every strand of the state to `points` points and pushes it clear of the head.
pub(crate) fn finish(state: &GroomState, ctx: &GroomContext) -> Vec<Vec<Vec3>> {
    (0..state.num_strands())
        .into_par_iter()
        .map(|i| {
            let mut out = Vec::with_capacity(ctx.points);
            resample_polyline_into(state.strands.strand(i), ctx.points, &mut out);
            ctx.push_out(&mut out, &state.roots[i]);
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn state(n: usize, pts: usize) -> GroomState {
        let mut strands = StrandSet::new();
        let mut roots = Vec::new();
        for i in 0..n {
            let line: Vec<Vec3> = (0..pts).map(|j| Vec3::new(i as f32, -(j as f32), 0.0)).collect();
            strands.push_strand(&line);
            roots.push(Root { position: line[0], normal: Vec3::Y, uv: Vec2::ZERO, hairline_distance: 0.1 });
        }
        GroomState {
            strands,
            roots,
            clump: (0..n as u32).map(|i| i / 2).collect(),
            clump_centre: (0..n.div_ceil(2) as u32).map(|c| 2 * c).collect(),
            zone: vec![Zone::Top; n],
            target_len: vec![None; n],
            strand_channels: Vec::new(),
            point_channels: vec![Channel {
                name: "t",
                values: (0..n).flat_map(|_| (0..pts).map(move |j| j as f32 / (pts - 1) as f32)).collect(),
            }],
        }
    }

    #[test]
    fn point_channels_follow_a_change_of_point_count() {
        let mut s = state(3, 5);
        s.map_strands(|_, p| {
            let mut out = Vec::new();
            resample_polyline_into(p, 9, &mut out);
            out
        });
        assert_eq!(s.strands.num_points(), 27);
        let t = s.point_channel("t").unwrap();
        assert_eq!(t.len(), 27);
        for k in 0..9 {
            assert!((t[9 + k] - k as f32 / 8.0).abs() < 1e-6);
        }
    }

    #[test]
    fn replace_drops_and_appends_with_their_attributes() {
        let mut s = state(4, 3);
        s.strand_channel_mut("lift")[1] = 5.0;
        s.strand_channel_mut("lift")[3] = 7.0;
        let root = s.roots[0];
        let add = vec![NewStrand {
            points: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            root,
            clump: 2,
            zone: Zone::Nape,
            target_len: Some(0.2),
            strand_values: vec![9.0],
            point_values: vec![vec![0.5; 4]],
        }];
        // Remove strand 0 (the centre of clump 0) and 2.
        s.replace(&[true, false, true, false], add);
        assert_eq!(s.num_strands(), 3);
        assert_eq!(s.strands.num_points(), 3 + 3 + 4);
        assert_eq!(s.strand_channel("lift").unwrap(), &[5.0, 7.0, 9.0]);
        assert_eq!(s.point_channel("t").unwrap().len(), 10);
        assert_eq!(&s.point_channel("t").unwrap()[6..], &[0.5; 4]);
        assert_eq!(s.zone[2], Zone::Nape);
        assert_eq!(s.clump, vec![0, 1, 2]);
        // Every clump's centre is one of its strands.
        for (c, &centre) in s.clump_centre.iter().enumerate() {
            assert_eq!(s.clump[centre as usize] as usize, c);
        }
    }

    #[test]
    fn channel_resampling_keeps_the_ends() {
        let v = resample_values(&[0.0, 1.0, 4.0], 5);
        assert_eq!(v, vec![0.0, 0.5, 1.0, 2.5, 4.0]);
        assert_eq!(resample_values(&[2.0], 3), vec![2.0; 3]);
        assert!(resample_values(&[1.0, 2.0], 0).is_empty());
    }
}
