//! The guide-strand solver: position-based elastic rods (see the crate docs for the model).
#![allow(clippy::needless_range_loop)] // index loops over j − 1, j read best in these kernels
//!
//! Indexing: point `j` of a strand owns the segment `(j − 1, j)` (its rest length
//! `rest_len[j]`); point 0 is the root and owns nothing. Frames (used by the skinning)
//! are unit quaternions whose local +x axis is the direction of the segment they belong to.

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

/// Immutable per-strand data, borrowed by the per-strand kernels.
struct RestView<'a> {
    rest: &'a [Vec3],
    rest_len: &'a [f32],
    global_k: &'a [f32],
    min_sdf: &'a [f32],
}

/// Per-substep world quantities shared by every strand.
struct StepCtx<'a> {
    pose: Pose,
    /// The pose at the start of the substep (for friction against the moving head).
    prev_pose: Pose,
    friction: f32,
    /// World-space gravity pre-load (zero when not compensating).
    preload: Vec3,
    rot: Mat3,
    inv_rot: Mat3,
    gravity: Vec3,
    wind: Vec3,
    drag: f32,
    decay: f32,
    bend: f32,
    iterations: usize,
    dt: f32,
    sdf: &'a SdfGrid,
}

/// The guide-strand simulator. Positions are world coordinates; the groom, the head SDF
/// and [`HeadMotion`] poses are in the head's rest frame.
pub struct Simulator {
    params: SimParams,
    sdf: SdfGrid,
    motion: HeadMotion,
    offsets: Vec<usize>,
    rest: Vec<Vec3>,
    rest_len: Vec<f32>,
    global_k: Vec<f32>,
    min_sdf: Vec<f32>,
    mass: Vec<f32>,
    root_frame: Vec<Quat>,
    /// Head-frame body force balancing gravity at rest (see `compensate`).
    preload_head: Vec3,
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
        let mut root_frame = Vec::with_capacity(offsets.len() - 1);
        for s in 0..offsets.len() - 1 {
            let r = offsets[s]..offsets[s + 1];
            let st = &pts[r.clone()];
            let rf = root_frame_of(st);
            root_frame.push(rf);
            let total: f32 = rest_len[r.clone()].iter().sum();
            let mut arc = 0.0f32;
            for j in 1..st.len() {
                let i = r.start + j;
                arc += rest_len[i];
                let u = if total > 0.0 && params.root_range > 0.0 { arc / (params.root_range * total) } else { 1.0 };
                global_k[i] = params.root_stiffness * (1.0 - u).max(0.0).powi(2);
                let d0 = head_sdf.value(st[j]);
                min_sdf[i] = d0.clamp(0.0, params.collision_margin);
                mass[i] += 0.5 * rest_len[i];
                mass[i - 1] += 0.5 * rest_len[i];
            }
        }
        let rest_pts = pts;
        let start = motion.pose(0.0);
        let x: Vec<Vec3> = rest_pts.iter().map(|p| start.apply(*p)).collect();
        let mut sim = Simulator {
            v: vec![Vec3::ZERO; n],
            x,
            params,
            sdf: head_sdf.clone(),
            motion,
            offsets,
            rest: rest_pts,
            rest_len,
            global_k,
            min_sdf,
            mass,
            root_frame,
            preload_head: Vec3::ZERO,
            substep: 0,
            settle,
        };
        sim.compensate(start);
        Ok(sim)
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
            let mut x = sim.rest.clone();
            let mut v = vec![Vec3::ZERO; x.len()];
            let ctx = sim.ctx(Pose::IDENTITY, Pose::IDENTITY, g_head, Vec3::ZERO);
            sim.substep_all(&mut x, &mut v, &ctx);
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
            preload: pose.rotation * self.preload_head,
            rot,
            inv_rot: rot.transpose(),
            gravity,
            wind,
            drag: p.drag,
            decay: (-p.damping * p.dt()).exp(),
            bend: p.bend_stiffness,
            iterations: p.iterations,
            dt: p.dt(),
            sdf: &self.sdf,
        }
    }

    fn view(&self, s: usize) -> RestView<'_> {
        let r = self.offsets[s]..self.offsets[s + 1];
        RestView {
            rest: &self.rest[r.clone()],
            rest_len: &self.rest_len[r.clone()],
            global_k: &self.global_k[r.clone()],
            min_sdf: &self.min_sdf[r],
        }
    }

    /// One substep of every strand (strands are independent, so the result does not
    /// depend on how rayon schedules them).
    fn substep_all(&self, x: &mut [Vec3], v: &mut [Vec3], ctx: &StepCtx) {
        let mut xs: Vec<(usize, &mut [Vec3], &mut [Vec3])> = Vec::with_capacity(self.offsets.len() - 1);
        let (mut xr, mut vr) = (x, v);
        for s in 0..self.offsets.len() - 1 {
            let len = self.offsets[s + 1] - self.offsets[s];
            let (xa, xb) = std::mem::take(&mut xr).split_at_mut(len);
            let (va, vb) = std::mem::take(&mut vr).split_at_mut(len);
            xs.push((s, xa, va));
            xr = xb;
            vr = vb;
        }
        xs.par_iter_mut().with_min_len(16).for_each_init(Vec::new, |old, (s, xa, va)| {
            substep_strand(&self.view(*s), xa, va, ctx, old);
        });
    }

    /// Advances one output frame (`substeps` substeps of `1 / (fps · substeps)` s).
    pub fn step_frame(&mut self) {
        for _ in 0..self.params.substeps {
            self.substep += 1;
            let t = self.substep as f32 * self.params.dt();
            let prev_pose = self.motion.pose(t - self.params.dt());
            let pose = self.motion.pose(t);
            let (mut x, mut v) = (std::mem::take(&mut self.x), std::mem::take(&mut self.v));
            let ctx = self.ctx(prev_pose, pose, self.params.gravity, self.params.wind);
            self.substep_all(&mut x, &mut v, &ctx);
            self.x = x;
            self.v = v;
        }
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
        for i in 0..self.x.len() {
            let m = self.mass[i] as f64;
            e.kinetic += 0.5 * m * self.v[i].length_squared() as f64;
            e.gravitational += m * (-g).dot(self.x[i] - pose.apply(self.rest[i])) as f64;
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

/// One substep of one strand. `old` is scratch space.
fn substep_strand(r: &RestView, x: &mut [Vec3], v: &mut [Vec3], c: &StepCtx, old: &mut Vec<Vec3>) {
    let n = x.len();
    if n == 0 {
        return;
    }
    let dt = c.dt;
    old.clear();
    old.extend_from_slice(x);
    let to_world = |p: Vec3| c.rot * p + c.pose.translation;
    x[0] = to_world(r.rest[0]);
    // Predict: gravity, drag against the wind (perpendicular to the strand), inertia.
    for j in 1..n {
        let t = (x[j] - x[j - 1]).normalize_or_zero();
        let rel = c.wind - v[j];
        let perp = rel - t * rel.dot(t);
        v[j] += (c.gravity + c.preload + c.drag * perp) * dt;
        x[j] += v[j] * dt;
    }
    for _ in 0..c.iterations {
        // Rest shape near the root, carried rigidly by the head.
        for j in 1..n {
            let k = r.global_k[j];
            if k > 0.0 {
                x[j] += (to_world(r.rest[j]) - x[j]) * k;
            }
        }
        // Bend and twist: each segment toward its rest vector in the frame of the segment
        // before it (frames parallel-transported from the head-fixed root frame). Both
        // ends move (equal masses; the root never), so the correction exerts no net
        // force on the pair: moving only the child made the chain gain energy.
        for j in 1..n {
            let goal = x[j - 1] + c.rot * (r.rest[j] - r.rest[j - 1]);
            let d = (goal - x[j]) * c.bend;
            if j == 1 {
                x[1] += d;
            } else {
                x[j] += 0.5 * d;
                x[j - 1] -= 0.5 * d;
            }
        }
        // Stretch, Gauss–Seidel from the root.
        for j in 1..n {
            let d = x[j] - x[j - 1];
            let l = d.length();
            if l > 1e-12 {
                let corr = d * ((l - r.rest_len[j]) / l);
                if j == 1 {
                    x[1] -= corr;
                } else {
                    x[j - 1] += 0.5 * corr;
                    x[j] -= 0.5 * corr;
                }
            }
        }
        for j in 1..n {
            collide_point(r, x, j, c, old[j]);
        }
    }
    // Exact inextensibility (follow the leader) fused with the last collision passes
    // (twice: a deep push in the first pass is mostly resolved by the second).
    for j in (1..n).chain(1..n) {
        let d = x[j] - x[j - 1];
        let l = d.length();
        x[j] =
            if l > 1e-12 { x[j - 1] + d * (r.rest_len[j] / l) } else { x[j - 1] + c.rot * (r.rest[j] - r.rest[j - 1]) };
        // Collision. The moving head can sweep several mm into the hair per substep;
        // a plain push along the normal would stretch the segment, so a pushed point is
        // put on the circle where the sphere of its rest length about the previous
        // point meets the pushed-to tangent plane (exact for a flat surface), and the
        // push is repeated for the curvature that is left.
        if let Some(nrm) = collide_point(r, x, j, c, old[j]) {
            let p = x[j];
            let cprev = x[j - 1];
            let len = r.rest_len[j];
            let h = nrm.dot(cprev - p);
            if len > h.abs() {
                let centre = cprev - nrm * h;
                let u = (p - centre).normalize_or_zero();
                if u != Vec3::ZERO {
                    x[j] = centre + u * (len * len - h * h).sqrt();
                }
            } else {
                x[j] = cprev + (p - cprev).normalize_or_zero() * len;
            }
            for _ in 0..3 {
                if collide_point(r, x, j, c, old[j]).is_none() {
                    break;
                }
            }
        }
    }
    for j in 0..n {
        v[j] = (x[j] - old[j]) * (c.decay / dt);
    }
}

/// Pushes point `j` out of the head along the SDF gradient (queried in the head frame);
/// returns the world-space unit normal it was pushed along, if it was.
#[inline]
fn collide_point(r: &RestView, x: &mut [Vec3], j: usize, c: &StepCtx, old: Vec3) -> Option<Vec3> {
    let q = c.inv_rot * (x[j] - c.pose.translation);
    let (d, g) = c.sdf.value_grad(q);
    let m = r.min_sdf[j];
    if d < m {
        let gl = g.length();
        if gl > 1e-6 {
            let n = c.rot * (g / gl);
            let push = m - d + 1e-5;
            // 10 µm beyond the margin so trilinear curvature cannot leave it just inside.
            x[j] += n * push;
            // Friction: the slip relative to the head surface since the substep began
            // (where the head would have carried the old position) is cancelled up to
            // friction × push (static), else reduced by that much (kinetic).
            if c.friction > 0.0 {
                let carried = c.pose.apply(c.prev_pose.inverse_apply(old));
                let slip = x[j] - carried;
                let tangential = slip - n * slip.dot(n);
                let tl = tangential.length();
                let limit = c.friction * push;
                x[j] -= if tl <= limit { tangential } else { tangential * (limit / tl) };
            }
            return Some(n);
        }
    }
    None
}
