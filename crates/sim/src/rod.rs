//! The guide-strand solver: position-based elastic rods (see the crate docs for the model).
#![allow(clippy::needless_range_loop)] // index loops over j − 1, j read best in these kernels
//!
//! Indexing: point `j` of a strand owns the segment `(j − 1, j)` (its rest length
//! `rest_len[j]`); point 0 is the root and owns nothing. Frames (used by the skinning)
//! are unit quaternions whose local +x axis is the direction of the segment they belong to.

use crate::kernel::{substep_group, Group, GroupState, Scratch, SdfSkip, StepCtx, LANES, V3L};
use crate::motion::{HeadMotion, Pose};
use crate::SimError;
use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;
use strandhead_geom::sdf::SdfGrid;
use strandhead_geom::StrandSet;

/// Solver parameters. Stiffnesses are per-iteration PBD fractions in `0..=1`; rates are
/// per second.
#[derive(Clone, Debug, PartialEq)]
pub struct SimParams {
    /// Output frames per second (one [`Simulator::step_frame`] advances `1 / fps`).
    pub fps: f32,
    /// Solver substeps per frame.
    pub substeps: usize,
    /// Constraint iterations per substep (bend, stretch, collision).
    pub iterations: usize,
    /// Gravity (m/s², world frame); zero for none.
    pub gravity: Vec3,
    /// Air velocity (m/s, world frame).
    pub wind: Vec3,
    /// Air drag on the velocity relative to the wind, perpendicular to the strand (1/s).
    pub drag: f32,
    /// Velocity decay (1/s): internal friction of the rod and hair–air losses.
    pub damping: f32,
    /// Bend/twist stiffness: how far per iteration each segment moves toward its rest
    /// direction in the frame of the segment before it.
    pub bend_stiffness: f32,
    /// Share of the final follow-the-leader length correction of point `j + 1` taken off
    /// the velocity of point `j` (0 = plain position-based update, 1 = all of it; Müller
    /// et al. 2012). It removes the energy the correction would inject; 0.9 keeps long
    /// curls and waves in shape under a head shake (with 0 they are thrown about).
    pub ftl_damping: f32,
    /// Stiffness of the pull toward the groomed shape (carried rigidly by the head) at the
    /// root; it fades to zero over the first `root_range` of each strand.
    pub root_stiffness: f32,
    /// Fraction of each strand's length over which `root_stiffness` fades out.
    pub root_range: f32,
    /// Points are kept at least this far outside the head (metres), or at their groomed
    /// distance when the groom is closer.
    pub collision_margin: f32,
    /// Coulomb friction coefficient against the head: a pushed-out point keeps its place
    /// on the (moving) head while the tangential slip is below `friction ×` the push.
    pub friction: f32,
    /// Compute a rest state whose static equilibrium under `gravity` is the groomed shape
    /// (see [`Settle`]); without it the groom sags when gravity is switched on.
    pub compensate_gravity: bool,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            fps: 24.0,
            substeps: 4,
            iterations: 4,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            wind: Vec3::ZERO,
            drag: 1.0,
            damping: 4.0,
            bend_stiffness: 0.9,
            ftl_damping: 0.9,
            root_stiffness: 0.2,
            root_range: 0.25,
            collision_margin: 0.001,
            friction: 0.4,
            compensate_gravity: true,
        }
    }
}

impl SimParams {
    /// Checks every field; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Params(m));
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return bad(format!("fps {} must be in (0, 1000]", self.fps));
        }
        if !(1..=64).contains(&self.substeps) {
            return bad(format!("substeps {} must be in 1..=64", self.substeps));
        }
        if !(1..=32).contains(&self.iterations) {
            return bad(format!("iterations {} must be in 1..=32", self.iterations));
        }
        if !self.gravity.is_finite() || self.gravity.length() > 1000.0 {
            return bad(format!("gravity {:?} must be finite and below 1000 m/s²", self.gravity));
        }
        if !self.wind.is_finite() || self.wind.length() > 100.0 {
            return bad(format!("wind {:?} must be finite and below 100 m/s", self.wind));
        }
        let dt = 1.0 / (self.fps * self.substeps as f32);
        for (name, v) in [("drag", self.drag), ("damping", self.damping)] {
            if !(v.is_finite() && v >= 0.0 && v * dt < 1.0) {
                return bad(format!("{name} {v} must be ≥ 0 and below 1/dt = {:.1} per second", 1.0 / dt));
            }
        }
        for (name, v) in [
            ("bend_stiffness", self.bend_stiffness),
            ("ftl_damping", self.ftl_damping),
            ("root_stiffness", self.root_stiffness),
            ("root_range", self.root_range),
            ("friction", self.friction / 4.0),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(format!("{name} {v} must be in 0..=1"));
            }
        }
        if !(0.0..=0.05).contains(&self.collision_margin) {
            return bad(format!("collision_margin {} must be in 0..=0.05 m", self.collision_margin));
        }
        Ok(())
    }

    /// Substep length in seconds.
    pub fn dt(&self) -> f32 {
        1.0 / (self.fps * self.substeps as f32)
    }
}

/// What building the rest state did: the clean-up of groomed points inside the head and
/// the gravity pre-compensation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settle {
    /// Groomed points that were inside the head and were moved out before simulating.
    pub points_pushed_out: usize,
    /// Largest such move (m).
    pub max_push_m: f32,
    /// Largest displacement of any point by one substep from the rest state (m) with the
    /// gravity pre-load (see [`Simulator::new`]).
    pub residual_m: f32,
    /// The same without the pre-load: the sag per substep gravity alone would cause.
    pub initial_residual_m: f32,
}

/// Kinetic and gravitational energy of the guides (unit linear density: 1 kg per metre
/// of rest length, so the numbers are J per kg/m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    /// Relative to the initial (rest) state: Σ m (−g)·(x − x_rest(t)), with the rest
    /// positions carried by the current head pose.
    pub gravitational: f64,
}

/// The guide-strand simulator. Positions are world coordinates; the groom, the head SDF
/// and [`HeadMotion`] poses are in the head's rest frame.
pub struct Simulator {
    params: SimParams,
    sdf: SdfGrid,
    /// Safe radii for the collision early-out; `None` turns it off.
    sdf_skip: Option<SdfSkip>,
    /// Run the kernel's AVX build where the CPU has one (see [`Simulator::set_simd`]).
    simd: bool,
    motion: HeadMotion,
    offsets: Vec<usize>,
    rest: Vec<Vec3>,
    mass: Vec<f32>,
    root_frame: Vec<Quat>,
    /// Strands in groups of [`LANES`] (consecutive strands), for the kernel.
    groups: Vec<Group>,
    /// Head-frame body force balancing gravity at rest (see `compensate`).
    preload_head: Vec3,
    /// The kernel's state, one per group.
    state: Vec<GroupState>,
    /// Positions and velocities strand after strand (copied out of `state` every frame).
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    substep: u64,
    settle: Settle,
}

/// Unit quaternion turning +x into `dir` (any unit `dir`).
fn frame_for(dir: Vec3) -> Quat {
    if dir.length_squared() < 1e-20 {
        Quat::IDENTITY
    } else {
        Quat::from_rotation_arc(Vec3::X, dir.normalize())
    }
}

/// Parallel transport: the frame of a segment along `dir`, from the frame `prev` of the
/// segment before it (minimal rotation of its +x axis onto `dir`).
#[inline]
fn transport(prev: Quat, dir: Vec3) -> Quat {
    let l2 = dir.length_squared();
    if l2 < 1e-24 {
        return prev;
    }
    let from = prev * Vec3::X;
    let to = dir / l2.sqrt();
    // from_rotation_arc is exact for unit inputs; renormalise so rounding cannot build up.
    (Quat::from_rotation_arc(from, to) * prev).normalize()
}

/// Frames of every segment of `strand` (entry `j` for segment `(j − 1, j)`; entry 0 is
/// the root frame `root`), by parallel transport from the root frame.
pub fn transported_frames(strand: &[Vec3], root: Quat) -> Vec<Quat> {
    let mut out = Vec::with_capacity(strand.len());
    let mut f = root;
    out.push(f);
    for w in strand.windows(2) {
        f = transport(f, w[1] - w[0]);
        out.push(f);
    }
    out
}

/// The rest root frame of a strand: +x along its first segment (identity for strands of
/// fewer than two points).
pub fn root_frame_of(strand: &[Vec3]) -> Quat {
    match strand {
        [a, b, ..] => frame_for(*b - *a),
        _ => Quat::IDENTITY,
    }
}

impl Simulator {
    /// Builds the simulator for the groom `rest` (head rest frame), colliding with
    /// `head_sdf` (head rest frame, negative inside), moving with `motion`.
    ///
    /// Groomed points found inside the head are first moved out (reported in
    /// [`settle`](Self::settle)); then, with [`SimParams::compensate_gravity`], the rest
    /// state is pre-compensated so the groom is the static equilibrium under gravity: a
    /// constant head-fixed body force (the rod's pre-stress) balances gravity as the head
    /// felt it at the start pose.
    pub fn new(rest: &StrandSet, head_sdf: &SdfGrid, motion: HeadMotion, params: SimParams) -> Result<Self, SimError> {
        params.validate()?;
        motion.validate()?;
        rest.check_finite().map_err(|e| SimError::Input(e.to_string()))?;
        if rest.num_points() > 50_000_000 {
            return Err(SimError::Input(format!(
                "{} points is more than the 50M this solver takes",
                rest.num_points()
            )));
        }
        let offsets = rest.offsets().to_vec();
        let mut pts = rest.points().to_vec();
        let n = pts.len();
        let mut rest_len = vec![0f32; n];
        for s in 0..offsets.len() - 1 {
            for j in offsets[s] + 1..offsets[s + 1] {
                rest_len[j] = pts[j].distance(pts[j - 1]);
            }
        }
        // 1. Groomed points inside the head are moved to its surface (keeping lengths).
        let mut settle = Settle::default();
        let orig = pts.clone();
        for _ in 0..4 {
            let mut moved = false;
            for s in 0..offsets.len() - 1 {
                let r = offsets[s]..offsets[s + 1];
                let st = &mut pts[r.clone()];
                for j in 1..st.len() {
                    let (d, g) = head_sdf.value_grad(st[j]);
                    if d < 0.0 && g.length_squared() > 1e-12 {
                        st[j] += g.normalize() * (-d + 1e-5);
                        moved = true;
                    }
                }
                for j in 1..st.len() {
                    let d = st[j] - st[j - 1];
                    let l = d.length();
                    if l > 1e-12 {
                        st[j] = st[j - 1] + d * (rest_len[r.start + j] / l);
                    }
                }
            }
            if !moved {
                break;
            }
        }
        for (a, b) in pts.iter().zip(&orig) {
            let d = a.distance(*b);
            if d > 0.0 {
                settle.points_pushed_out += 1;
                settle.max_push_m = settle.max_push_m.max(d);
            }
        }
        // 2. Per-point rest data.
        let mut global_k = vec![0f32; n];
        let mut min_sdf = vec![0f32; n];
        let mut mass = vec![0f32; n];
        let mut rest_seg = vec![Vec3::ZERO; n];
        let mut root_frame = Vec::with_capacity(offsets.len() - 1);
        let mut root_end = Vec::with_capacity(offsets.len() - 1);
        for s in 0..offsets.len() - 1 {
            let r = offsets[s]..offsets[s + 1];
            let st = &pts[r.clone()];
            let rf = root_frame_of(st);
            root_frame.push(rf);
            let mut end = 1;
            let total: f32 = rest_len[r.clone()].iter().sum();
            let mut arc = 0.0f32;
            for j in 1..st.len() {
                let i = r.start + j;
                arc += rest_len[i];
                let u = if total > 0.0 && params.root_range > 0.0 { arc / (params.root_range * total) } else { 1.0 };
                global_k[i] = params.root_stiffness * (1.0 - u).max(0.0).powi(2);
                if global_k[i] > 0.0 {
                    end = j + 1;
                }
                rest_seg[i] = st[j] - st[j - 1];
                let d0 = head_sdf.value(st[j]);
                min_sdf[i] = d0.clamp(0.0, params.collision_margin);
                mass[i] += 0.5 * rest_len[i];
                mass[i - 1] += 0.5 * rest_len[i];
            }
            root_end.push(end);
        }
        let groups = build_groups(&offsets, &pts, &rest_seg, &rest_len, &global_k, &min_sdf, &root_end);
        let start = motion.pose(0.0);
        let mut sim = Simulator {
            state: Vec::new(),
            x: pts.iter().map(|p| start.apply(*p)).collect(),
            v: vec![Vec3::ZERO; n],
            params,
            sdf: head_sdf.clone(),
            sdf_skip: SdfSkip::new(head_sdf),
            simd: true,
            motion,
            offsets,
            rest: pts,
            mass,
            root_frame,
            groups,
            preload_head: Vec3::ZERO,
            substep: 0,
            settle,
        };
        sim.state = sim.initial_state(start);
        sim.compensate(start);
        Ok(sim)
    }

    /// The groom at `pose`, at rest, with an empty SDF query cache (safe radius 0: the
    /// first collision test of every point queries the grid).
    fn initial_state(&self, pose: Pose) -> Vec<GroupState> {
        self.groups
            .iter()
            .map(|g| {
                let x: Vec<V3L> = g
                    .rest
                    .iter()
                    .map(|p| {
                        let mut w = V3L::default();
                        for l in 0..LANES {
                            w.set_lane(l, pose.apply(p.lane(l)));
                        }
                        w
                    })
                    .collect();
                GroupState {
                    v: vec![V3L::default(); x.len()],
                    x,
                    sdf_q: g.rest.clone(),
                    sdf_r: vec![[0.0; LANES]; g.rest.len()],
                }
            })
            .collect()
    }

    /// Gravity pre-compensation. The groom is the shape of the hair *under gravity*, so at
    /// rest its elastic pre-load balances gravity exactly. That pre-load is applied as a
    /// constant body force fixed in the head's frame, equal and opposite to gravity as
    /// the head felt it at the start pose (the rod's pre-stress): at rest nothing moves,
    /// whatever the stiffness, and when the head turns, the difference between world
    /// gravity and the head-fixed pre-load is what the hair feels. (A fixed-point search
    /// for pre-bent rest vectors was tried first; with 100-point strands it diverged.)
    fn compensate(&mut self, start: Pose) {
        let g_head = start.rotation.conjugate() * self.params.gravity;
        let probe = |sim: &Simulator| -> f32 {
            let mut st = sim.initial_state(Pose::IDENTITY);
            let mut x = sim.rest.clone();
            let mut v = vec![Vec3::ZERO; x.len()];
            let ctx = sim.ctx(Pose::IDENTITY, Pose::IDENTITY, g_head, Vec3::ZERO);
            sim.advance(&mut st, &mut x, &mut v, std::slice::from_ref(&ctx));
            x.iter().zip(&sim.rest).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max)
        };
        self.preload_head = Vec3::ZERO;
        self.settle.initial_residual_m = probe(self);
        if self.params.compensate_gravity {
            self.preload_head = -g_head;
        }
        self.settle.residual_m = probe(self);
    }

    fn ctx(&self, prev_pose: Pose, pose: Pose, gravity: Vec3, wind: Vec3) -> StepCtx<'_> {
        let rot = Mat3::from_quat(pose.rotation);
        let p = &self.params;
        StepCtx {
            pose,
            prev_pose,
            friction: p.friction,
            force: gravity + pose.rotation * self.preload_head,
            rot,
            inv_rot: rot.transpose(),
            wind,
            drag: p.drag,
            decay: (-p.damping * p.dt()).exp(),
            bend: p.bend_stiffness,
            ftl_damping: p.ftl_damping,
            iterations: p.iterations,
            dt: p.dt(),
            sdf: &self.sdf,
            skip: self.sdf_skip.as_ref(),
            simd: self.simd,
        }
    }

    /// Runs the substeps `ctxs` on every group, then copies positions and velocities out
    /// to `x` and `v` (strand after strand). Each group runs all substeps in one go (its
    /// data stays in cache); groups are independent, so the result does not depend on how
    /// rayon spreads them over threads: bit-identical for any thread count.
    fn advance(&self, st: &mut [GroupState], x: &mut [Vec3], v: &mut [Vec3], ctxs: &[StepCtx]) {
        let ns = self.offsets.len() - 1;
        // Each group's strands are consecutive, so its points are one range of x and v.
        let bounds: Vec<usize> = (0..=self.groups.len()).map(|gi| self.offsets[(gi * LANES).min(ns)]).collect();
        let xs = split_at_bounds(x, &bounds);
        let vs = split_at_bounds(v, &bounds);
        let work: Vec<_> = st.iter_mut().zip(xs.into_iter().zip(vs)).enumerate().collect();
        work.into_par_iter().for_each_init(Scratch::default, |scratch, (gi, (gs, (xo, vo)))| {
            let g = &self.groups[gi];
            for ctx in ctxs {
                substep_group(g, gs, ctx, scratch);
            }
            let mut at = 0;
            for l in 0..LANES {
                for j in 0..g.len[l] {
                    xo[at] = gs.x[j].lane(l);
                    vo[at] = gs.v[j].lane(l);
                    at += 1;
                }
            }
        });
    }

    /// Advances one output frame (`substeps` substeps of `1 / (fps · substeps)` s).
    pub fn step_frame(&mut self) {
        let dt = self.params.dt();
        let first = self.substep;
        let mut st = std::mem::take(&mut self.state);
        let (mut x, mut v) = (std::mem::take(&mut self.x), std::mem::take(&mut self.v));
        let ctxs: Vec<StepCtx> = (1..=self.params.substeps as u64)
            .map(|k| {
                let t = (first + k) as f32 * dt;
                self.ctx(self.motion.pose(t - dt), self.motion.pose(t), self.params.gravity, self.params.wind)
            })
            .collect();
        self.advance(&mut st, &mut x, &mut v, &ctxs);
        drop(ctxs);
        (self.state, self.x, self.v) = (st, x, v);
        self.substep += self.params.substeps as u64;
    }

    /// Turns the SDF query early-out off or on (on by default). The early-out skips a
    /// grid look-up when the last one, and how far the point has moved since, prove the
    /// point is outside the collision margin; it never changes a result (a test checks
    /// the frames are bit-identical), so this switch exists for that test and for timing.
    pub fn set_sdf_early_out(&mut self, on: bool) {
        self.sdf_skip = if on { SdfSkip::new(&self.sdf) } else { None };
    }

    /// Turns the kernel's AVX build off or on (on by default; used only where the CPU has
    /// AVX). Both builds give bit-identical frames (a test checks it); this switch exists
    /// for that test and for timing.
    pub fn set_simd(&mut self, on: bool) {
        self.simd = on;
    }

    /// Simulated time (seconds).
    pub fn time(&self) -> f32 {
        self.substep as f32 * self.params.dt()
    }

    /// Output frames simulated so far.
    pub fn frame(&self) -> usize {
        (self.substep / self.params.substeps as u64) as usize
    }

    /// The head's pose now.
    pub fn pose(&self) -> Pose {
        self.motion.pose(self.time())
    }

    /// The parameters in use.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// What building the rest state did.
    pub fn settle(&self) -> &Settle {
        &self.settle
    }

    /// Current positions, world frame, strand after strand.
    pub fn positions(&self) -> &[Vec3] {
        &self.x
    }

    /// Current velocities (m/s), world frame.
    pub fn velocities(&self) -> &[Vec3] {
        &self.v
    }

    /// The groom the simulation rests at (head rest frame; the input with any points that
    /// were inside the head moved out).
    pub fn rest(&self) -> StrandSet {
        StrandSet::from_parts(self.rest.clone(), self.offsets.clone()).expect("offsets come from a StrandSet")
    }

    /// Current strands in the world frame.
    pub fn strands_world(&self) -> StrandSet {
        StrandSet::from_parts(self.x.clone(), self.offsets.clone()).expect("offsets come from a StrandSet")
    }

    /// Current strands carried back into the head's rest frame (what the hair looks like
    /// relative to the head).
    pub fn strands_head_frame(&self) -> StrandSet {
        let pose = self.pose();
        let pts = self.x.iter().map(|p| pose.inverse_apply(*p)).collect();
        StrandSet::from_parts(pts, self.offsets.clone()).expect("offsets come from a StrandSet")
    }

    /// Kinetic and gravitational energy now (see [`Energy`]).
    pub fn energy(&self) -> Energy {
        let pose = self.pose();
        let g = self.params.gravity;
        let mut e = Energy::default();
        let (x, v) = (&self.x, &self.v);
        for i in 0..x.len() {
            let m = self.mass[i] as f64;
            e.kinetic += 0.5 * m * v[i].length_squared() as f64;
            e.gravitational += m * (-g).dot(x[i] - pose.apply(self.rest[i])) as f64;
        }
        e
    }

    /// The head SDF the strands collide with (head rest frame).
    pub fn head_sdf(&self) -> &SdfGrid {
        &self.sdf
    }

    /// Rest root frame of every strand (head rest frame; +x along the first segment).
    pub fn root_frames(&self) -> &[Quat] {
        &self.root_frame
    }
}

/// Splits `data` at the ascending indices `bounds` (first 0, last `data.len()`).
fn split_at_bounds<'a, T>(mut data: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (a, b) = std::mem::take(&mut data).split_at_mut(w[1] - w[0]);
        out.push(a);
        data = b;
    }
    out
}

/// Packs consecutive strands into groups of [`LANES`] for the kernel (see
/// [`crate::kernel`]); per-point arrays are indexed like the strand set's points.
fn build_groups(
    offsets: &[usize],
    pts: &[Vec3],
    rest_seg: &[Vec3],
    rest_len: &[f32],
    global_k: &[f32],
    min_sdf: &[f32],
    root_end: &[usize],
) -> Vec<Group> {
    let ns = offsets.len() - 1;
    (0..ns.div_ceil(LANES))
        .map(|gi| {
            let strands = gi * LANES..((gi + 1) * LANES).min(ns);
            let mut g = Group::default();
            for (l, s) in strands.clone().enumerate() {
                g.len[l] = offsets[s + 1] - offsets[s];
            }
            let n = g.len.iter().copied().max().unwrap_or(0);
            g.root_end = strands.clone().map(|s| root_end[s]).max().unwrap_or(1).min(n.max(1));
            g.rest = vec![V3L::default(); n];
            g.rest_seg = vec![V3L::default(); n];
            g.rest_len = vec![[0.0; LANES]; n];
            g.global_k = vec![[0.0; LANES]; n];
            g.min_sdf = vec![[0.0; LANES]; n];
            g.active = vec![[0.0; LANES]; n];
            for (l, s) in strands.enumerate() {
                let o = offsets[s];
                let len = g.len[l];
                for j in 0..n {
                    // Padding sits on the strand's last point (or the origin for an empty
                    // lane) and never moves.
                    let i = o + j.min(len.max(1) - 1);
                    if len == 0 {
                        continue;
                    }
                    g.rest[j].set_lane(l, pts[i]);
                    if j > 0 && j < len {
                        g.rest_seg[j].set_lane(l, rest_seg[i]);
                        g.rest_len[j][l] = rest_len[i];
                        g.global_k[j][l] = global_k[i];
                        g.min_sdf[j][l] = min_sdf[i];
                        g.active[j][l] = 1.0;
                    }
                }
            }
            g
        })
        .collect()
}
