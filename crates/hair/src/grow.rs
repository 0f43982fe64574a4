//! Growing guide strands on the scalp.
//!
//! Per strand, in order:
//! 1. **Centreline**: integrate a direction field from the root. The field is the style's
//!    combing direction ([`Flow`]) plus gravity (after `gravity_after` metres) plus a smooth
//!    per-strand noise; the strand turns toward it over `bend` metres (stiffness). Each
//!    step is pushed out of the head SDF to a stand-off that grows with the distance the
//!    strand has travelled over the scalp (strands rooted higher lie on top of the ones they
//!    pass, which is what gives hair its volume), and out of the face volume unless a
//!    fringe was asked for. Growth stops at the strand's length or at the cut plane.
//! 2. **Clumping**: strands gather toward their clump's centre strand, more toward the tip.
//! 3. **Curl**: a helix (elliptic for waves) around the centreline in a parallel-transport
//!    frame. Its radius is the style's; its angular frequency is solved per clump by
//!    bisection so that the mean curvature of the resampled strand meets C_target (the
//!    curvature of a strand sampled at P points is c ≈ 2 sin(θ/2) with θ the turning angle
//!    per segment, so the frequency depends on the strand's length and P, and on how much
//!    the centreline already bends). Neighbouring clumps get nearby phases from a smooth
//!    field, so orientations stay coherent (CS_ori).
//! 4. **Clean-up**: a final push out of the head (1 mm clearance) and of the face volume,
//!    then arc-length resampling to exactly P points.

use crate::roots::{sample_roots, Root};
use crate::style::{Cut, Flow, StyleParams};
use crate::surface::{HeadLandmarks, HeadSurface};
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use strandhead_geom::strands::{polyline_length, resample_polyline_into};
use strandhead_geom::StrandSet;
use strandhead_spec::hair_words::{HairSpec, Parting};

/// Clearance kept from the head surface by every point after the root (metres).
pub const HEAD_CLEARANCE: f32 = 0.001;
/// Clearance kept from the face volume (metres).
pub const FACE_CLEARANCE: f32 = 0.002;
/// Centreline samples per strand used for clumping and curling.
const FINE: usize = 400;

/// How many guides, how many points each, which seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrowOptions {
    /// Number of guide strands (the paper's N_s = 3000).
    pub guides: usize,
    /// Points per strand (the paper's N_p = 100).
    pub points: usize,
    pub seed: u64,
}

impl Default for GrowOptions {
    fn default() -> Self {
        GrowOptions { guides: 3000, points: 100, seed: 0 }
    }
}

/// Guide strands and where they grow from.
#[derive(Clone, Debug)]
pub struct Guides {
    /// One strand per root, `points` points each, root first.
    pub strands: StrandSet,
    pub roots: Vec<Root>,
    /// Clump index of every strand.
    pub clump: Vec<u32>,
    pub params: StyleParams,
}

/// Why hair could not be grown.
#[derive(Debug, thiserror::Error)]
pub enum HairError {
    #[error("{0} guide strands requested; use 1..=200000")]
    GuideCount(usize),
    #[error("{0} points per strand requested; use 3..=1000")]
    PointCount(usize),
    #[error("{0} dense strands requested; use 1..=2000000")]
    DenseCount(usize),
    #[error("the head has no scalp triangles to grow hair on")]
    NoScalp,
}

/// Where things are on this head, for laying out the styles.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    /// Approximate skull centre and radius.
    pub c: Vec3,
    pub r: f32,
    pub lm: HeadLandmarks,
    /// x of the parting line, if any.
    pub part_x: Option<f32>,
}

impl Layout {
    pub(crate) fn new(head: &dyn HeadSurface, parting: Parting) -> Layout {
        let lm = head.landmarks();
        let scalp = head.scalp_mesh();
        let (lo, hi) = scalp.bounds().unwrap_or((lm.crown, lm.crown));
        let r = 0.5 * (hi.x - lo.x).max(0.05);
        let c = Vec3::new(0.5 * (lm.ear_left.x + lm.ear_right.x), lm.crown.y - 1.05 * r, 0.5 * (lo.z + hi.z));
        let part_x = match parting {
            Parting::Left => Some(c.x + 0.4 * r),
            Parting::Right => Some(c.x - 0.4 * r),
            Parting::Centre => Some(c.x),
            Parting::None => None,
        };
        Layout { c, r, lm, part_x }
    }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A smooth scalar field in about −1..1 over space: a few seeded plane waves.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SmoothNoise {
    waves: [(Vec3, f32); 4],
}

impl SmoothNoise {
    pub(crate) fn new(seed: u64, wavelength: f32) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let waves = std::array::from_fn(|_| {
            let d = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                .normalize_or(Vec3::X);
            let f = std::f32::consts::TAU / (wavelength * rng.gen_range(0.7..1.4));
            (d * f, rng.gen_range(0.0..std::f32::consts::TAU))
        });
        SmoothNoise { waves }
    }
    pub(crate) fn at(&self, p: Vec3) -> f32 {
        self.waves.iter().map(|(k, ph)| (k.dot(p) + ph).sin()).sum::<f32>() * 0.5
    }
}

fn strand_rng(seed: u64, i: usize, salt: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (i as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93) ^ salt)
}

/// Grows guide strands for `spec` on `head`.
pub fn grow_guides(head: &dyn HeadSurface, spec: &HairSpec, opt: &GrowOptions) -> Result<Guides, HairError> {
    if opt.guides == 0 || opt.guides > 200_000 {
        return Err(HairError::GuideCount(opt.guides));
    }
    if opt.points < 3 || opt.points > 1000 {
        return Err(HairError::PointCount(opt.points));
    }
    let params = StyleParams::from_spec(spec);
    if spec.is_bald() {
        return Ok(Guides { strands: StrandSet::new(), roots: Vec::new(), clump: Vec::new(), params });
    }
    if head.scalp_mesh().faces.is_empty() {
        return Err(HairError::NoScalp);
    }
    let lay = Layout::new(head, if params.flow == Flow::Side && params.parting == Parting::None { Parting::Left } else { params.parting });
    let density = |p: Vec3, hairline: f32| -> f32 {
        // A soft hairline: sparser in the last 8 mm.
        let mut w = 0.3 + 0.7 * smoothstep(0.0, 0.008, hairline);
        if let Some(hw) = params.strip_half_width {
            w *= 1.0 - smoothstep(hw, hw + 0.004, (p.x - lay.c.x).abs());
        }
        w
    };
    let roots = sample_roots(head, opt.guides, &density, opt.seed);
    let n = roots.len();
    if n == 0 {
        return Err(HairError::NoScalp);
    }

    // Per-root target lengths: a length profile normalised to mean 1, times the spec length.
    let length_noise = SmoothNoise::new(opt.seed ^ 0x1e57, 0.08);
    let profile: Vec<f32> = roots
        .iter()
        .map(|rt| {
            let t = smoothstep(lay.c.y - 0.2 * lay.r, lay.c.y + 0.85 * lay.r, rt.position.y);
            params.side_length + (1.0 - params.side_length) * t
        })
        .collect();
    let mean_profile = profile.iter().sum::<f32>() / n as f32;
    let lengths: Vec<f32> = profile
        .iter()
        .zip(&roots)
        .enumerate()
        .map(|(i, (f, rt))| {
            let mut rng = strand_rng(opt.seed, i, 0x1e);
            let jitter = 1.0 + 0.06 * length_noise.at(rt.position) + rng.gen_range(-0.04..0.04);
            params.length_m * f / mean_profile * jitter
        })
        .collect();

    let grower = Grower::new(head, &params, lay, opt.seed);
    let centrelines: Vec<Vec<Vec3>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let line = grower.centreline(&roots[i], lengths[i], i);
            let mut fine = Vec::with_capacity(FINE);
            resample_polyline_into(&line, FINE, &mut fine);
            fine
        })
        .collect();

    // Clumps: a random subset of the (blue-noise) roots are clump centres.
    let n_clumps = (n / params.clump_size.max(1)).max(1);
    let centre_pts: Vec<[f32; 3]> = roots[..n_clumps].iter().map(|r| r.position.to_array()).collect();
    let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&centre_pts);
    let clump: Vec<u32> = roots
        .iter()
        .map(|r| tree.nearest_one::<kiddo::SquaredEuclidean>(&r.position.to_array()).item as u32)
        .collect();
    let clumped: Vec<Vec<Vec3>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let c = clump[i] as usize;
            let mut line = centrelines[i].clone();
            if c != i && params.clump_strength > 0.0 {
                let centre = &centrelines[c];
                let offset = roots[i].position - roots[c].position;
                for (j, p) in line.iter_mut().enumerate() {
                    let t = j as f32 / (FINE - 1) as f32;
                    let a = params.clump_strength * t.powf(1.5);
                    // Gather toward the centre strand, keeping a little of the root offset so
                    // the clump keeps some width.
                    let target = centre[j] + offset * 0.25 * (1.0 - t);
                    *p = p.lerp(target, a);
                }
            }
            line
        })
        .collect();

    // Curl: solve each clump's frequency on its centre strand.
    let phase_field = SmoothNoise::new(opt.seed ^ 0xc0e1, 0.07);
    let radius_field = SmoothNoise::new(opt.seed ^ 0xd1a, 0.06);
    let curl_len = |i: usize| match params.cut {
        Cut::Length => Some(lengths[i]),
        Cut::Plane { .. } => None,
    };
    let curl_of = |i: usize| -> CurlParams {
        let rt = &roots[i];
        let base_r = params.curl_radius * (1.0 + 0.12 * radius_field.at(rt.position));
        CurlParams {
            radius: base_r,
            roundness: params.curl_roundness,
            phase: std::f32::consts::PI * phase_field.at(rt.position),
            omega: 0.0,
        }
    };
    let clump_omega: Vec<f32> = (0..n_clumps)
        .into_par_iter()
        .map(|c| {
            let mut rng = strand_rng(opt.seed, c, 0xc7);
            let target = params.c_target * (1.0 + rng.gen_range(-0.06..0.06));
            let mut cp = curl_of(c);
            solve_omega(&clumped[c], &mut cp, curl_len(c), opt.points, target)
        })
        .collect();
    let strands_pts: Vec<Vec<Vec3>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let c = clump[i] as usize;
            let mut cp = curl_of(i);
            cp.radius = clump_radius_limit(&clumped[c], curl_len(c), opt.points, params.c_target, cp.radius);
            cp.omega = clump_omega[c];
            let mut rng = strand_rng(opt.seed, i, 0xc8);
            cp.phase += rng.gen_range(-0.25..0.25);
            let curled = apply_curl(&clumped[i], &cp, curl_len(i));
            let mut out = Vec::with_capacity(opt.points);
            resample_polyline_into(&curled, opt.points, &mut out);
            grower.clean(&mut out, &roots[i]);
            out
        })
        .collect();

    let mut strands = StrandSet::with_capacity(n, n * opt.points);
    for s in &strands_pts {
        strands.push_strand(s);
    }
    Ok(Guides { strands, roots, clump, params })
}

/// The state a growing strand needs.
struct Grower<'a> {
    head: &'a dyn HeadSurface,
    p: &'a StyleParams,
    lay: Layout,
    seed: u64,
    /// Ponytail / bun tie point (on the head, lifted) and its outward normal.
    tie: (Vec3, Vec3),
}

impl<'a> Grower<'a> {
    fn new(head: &'a dyn HeadSurface, p: &'a StyleParams, lay: Layout, seed: u64) -> Self {
        let dir = match p.flow {
            Flow::Bun => Vec3::new(0.0, 0.8, -0.6),
            _ => Vec3::new(0.0, 0.15, -1.0),
        }
        .normalize();
        // Walk from outside toward the skull centre to the surface.
        let mut q = lay.c + dir * lay.r * 2.0;
        for _ in 0..60 {
            let (v, g) = head.head_sdf(q);
            if v.abs() < 1e-4 {
                break;
            }
            q -= g.normalize_or(dir) * v;
        }
        let (_, g) = head.head_sdf(q);
        let n = g.normalize_or(dir);
        Grower { head, p, lay, seed, tie: (q + n * 0.006, n) }
    }

    /// Stand-off from the head after travelling `s` metres.
    fn layer(&self, s: f32) -> f32 {
        0.0012 + (self.p.layer_rate * s).min(self.p.max_layer)
    }

    /// True when this root grows a fringe over the forehead.
    fn is_fringe(&self, root: &Root) -> bool {
        let q = root.position - self.lay.c;
        self.p.fringe && q.z > 0.45 * self.lay.r && q.x.abs() < 0.75 * self.lay.r
    }

    /// The combing direction at `p` for a strand from `root`, `s` metres along.
    fn field(&self, p: Vec3, root: &Root, s: f32, fringe: bool) -> Vec3 {
        let (c, r) = (self.lay.c, self.lay.r);
        let q = p - c;
        let rq = root.position - c;
        let fall = smoothstep(c.y + 0.25 * r, c.y - 0.35 * r, p.y);
        let down = Vec3::NEG_Y + Vec3::new(q.x, 0.0, q.z).normalize_or_zero() * 0.12;
        if fringe {
            return Vec3::new(rq.x * 0.6 / r, -0.9, 0.6);
        }
        match self.p.flow {
            Flow::Whorl => {
                let whorl = c + Vec3::new(0.0, 0.55, -0.8) * r;
                let mut d = (p - whorl).normalize_or(Vec3::NEG_Z) + Vec3::NEG_Y * 0.35;
                // Front: a small quiff lifted up and back, never into the face.
                let front = smoothstep(0.15 * r, 0.75 * r, rq.z);
                let quiff = Vec3::new(rq.x.signum() * 0.25, 0.85, -0.15 + 0.3 * (1.0 - front));
                d = d.lerp(quiff, front * 0.85);
                d.lerp(down, fall * 0.6)
            }
            Flow::Parting | Flow::Back | Flow::Side => {
                let (top, back_comb) = match self.p.flow {
                    Flow::Back => (Vec3::new(rq.x * 0.25 / r, -0.25, -1.0), 1.0),
                    Flow::Side => {
                        let px = self.lay.part_x.unwrap_or(c.x + 0.4 * r);
                        let side = if root.position.x > px { 1.0 } else { -1.0 };
                        (Vec3::new(side, -0.15, -0.35), 0.0)
                    }
                    _ => match self.lay.part_x {
                        Some(px) => {
                            let side = if root.position.x > px { 1.0 } else { -1.0 };
                            (Vec3::new(side, -0.35, -0.15), 0.0)
                        }
                        None => (Vec3::new(rq.x * 0.3 / r, -0.4, -0.8), 1.0),
                    },
                };
                // Hair rooted at the back falls straight down the back.
                let back = smoothstep(-0.15 * r, -0.65 * r, rq.z) * (1.0 - back_comb);
                let back_dir = Vec3::new(rq.x * 0.3 / r, -1.0, -0.25);
                let d = top.normalize().lerp(back_dir.normalize(), back);
                d.lerp(down, fall)
            }
            Flow::Up => {
                let mut d = root.normal + Vec3::Y * 0.45 + Vec3::NEG_Z * 0.2;
                if self.p.strip_half_width.is_some() {
                    d = root.normal + Vec3::Y * 0.6 + Vec3::NEG_Z * 0.1;
                    d.x *= 0.3;
                }
                d
            }
            Flow::Radial => (p - (c - Vec3::Y * 0.25 * r)).normalize_or(root.normal) + Vec3::Y * 0.1,
            Flow::Ponytail | Flow::Bun => {
                let to_tie = self.tie.0 - p;
                to_tie.normalize_or(Vec3::NEG_Y) + Vec3::NEG_Y * 0.05 * s.min(0.0)
            }
        }
    }

    /// Integrates the centreline of one strand.
    fn centreline(&self, root: &Root, length: f32, index: usize) -> Vec<Vec3> {
        let mut rng = strand_rng(self.seed, index, 0x9e0);
        let fringe = self.is_fringe(root);
        let plane = match (self.p.cut, fringe) {
            (_, true) => Some((self.lay.lm.eye_left.y + 0.022, 0.0)),
            (Cut::Plane { above_chin, back_rise }, _) => Some((self.lay.lm.chin.y + above_chin, back_rise)),
            _ => None,
        };
        let max_len = if plane.is_some() { 1.2 } else { length };
        let h = (max_len / 160.0).clamp(0.0003, 0.003);
        // Per-strand noise: two slow sinusoids in random directions.
        let n1 = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        let n2 = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        let (f1, f2) = (rng.gen_range(20.0..45.0), rng.gen_range(40.0..90.0));
        let (ph1, ph2) = (rng.gen_range(0.0..6.3), rng.gen_range(0.0..6.3));

        let mut pts = vec![root.position];
        let n0 = root.normal;
        let comb = {
            let f = self.field(root.position, root, 0.0, fringe);
            (f - n0 * f.dot(n0)).normalize_or(n0.any_orthonormal_vector())
        };
        let lift = if fringe { 0.3 } else { self.p.lift };
        let mut d = (comb * lift.cos() + n0 * lift.sin()).normalize();
        let mut p = root.position;
        let mut s = 0.0f32;
        let gather = matches!(self.p.flow, Flow::Ponytail | Flow::Bun);
        while s < max_len {
            let layer = self.layer(s);
            let mut t = self.field(p, root, s, fringe).normalize_or(d);
            let g_w = self.p.gravity * smoothstep(0.0, self.p.gravity_after.max(1e-4), s);
            t += Vec3::NEG_Y * g_w;
            t += (n1 * (s * f1 + ph1).sin() + n2 * (s * f2 + ph2).sin()) * self.p.noise;
            // Follow the surface: near the head, never aim into it.
            let (v, g) = self.head.head_sdf(p);
            if v < layer + 0.01 {
                let into = t.dot(g);
                if into < 0.0 {
                    t -= g * into * smoothstep(layer + 0.01, layer, v).max(0.6);
                }
            }
            let t = t.normalize_or(d);
            let rate = (h / self.p.bend.max(h)).min(1.0);
            d = (d + (t - d) * rate).normalize_or(t);
            let mut next = p + d * h;
            let (v, g) = self.head.head_sdf(next);
            if v < layer {
                next += g.normalize_or(n0) * (layer - v);
            }
            if !fringe && !self.p.fringe {
                let (fv, fg) = self.head.face_sdf(next);
                if fv < FACE_CLEARANCE * 2.0 {
                    next += fg.normalize_or(Vec3::Y) * (FACE_CLEARANCE * 2.0 - fv);
                }
            }
            let step = next.distance(p);
            d = (next - p).normalize_or(d);
            if let Some((y0, back_rise)) = plane {
                let q = next - self.lay.c;
                let cut_y = y0 + back_rise * smoothstep(0.3 * self.lay.r, -0.8 * self.lay.r, q.z);
                if next.y < cut_y && s > 0.01 {
                    break;
                }
            }
            p = next;
            s += step.max(1e-6);
            pts.push(p);
            if gather && p.distance(self.tie.0) < 0.012 {
                let remaining = match self.p.flow {
                    Flow::Ponytail => 0.26 + rng.gen_range(-0.03..0.03),
                    _ => 0.13 + rng.gen_range(-0.02..0.02),
                };
                self.tail(&mut pts, d, remaining, h, &mut rng);
                return pts;
            }
            if pts.len() > 4000 {
                break;
            }
        }
        if pts.len() < 2 {
            pts.push(root.position + root.normal * 0.001);
        }
        pts
    }

    /// The part of a ponytail / bun strand after the tie.
    fn tail(&self, pts: &mut Vec<Vec3>, arrive_dir: Vec3, length: f32, h: f32, rng: &mut ChaCha8Rng) {
        let (tie, nt) = self.tie;
        let start = *pts.last().unwrap();
        let off = start - tie;
        let off = off - nt * off.dot(nt);
        let steps = (length / h).ceil() as usize;
        match self.p.flow {
            Flow::Ponytail => {
                // Tail axis: out of the head, then down; strands keep their place in the
                // bundle, which flares a little below the band.
                let side = off.normalize_or(Vec3::X);
                let r0 = rng.gen_range(0.15f32..1.0).sqrt() * 0.012;
                let ang0 = side.x.atan2(side.y);
                for k in 1..=steps {
                    let u = k as f32 * h;
                    let axis = tie + nt * (0.035 * (1.0 - (-u / 0.025).exp())) + Vec3::NEG_Y * u;
                    let flare = 1.0 + 1.6 * smoothstep(0.0, 0.12, u);
                    let (sa, ca) = ang0.sin_cos();
                    let lateral = Vec3::X * sa + nt.cross(Vec3::X).normalize_or(Vec3::Z) * ca;
                    pts.push(axis + lateral * r0 * flare);
                }
            }
            _ => {
                // Bun: wind on a ball beside the tie.
                let rho = rng.gen_range(0.022f32..0.032);
                let centre = tie + nt * 0.036;
                let e1 = (arrive_dir - nt * arrive_dir.dot(nt)).normalize_or(nt.any_orthonormal_vector());
                let psi0 = rng.gen_range(0.0..std::f32::consts::TAU);
                let from = centre - nt * rho;
                for k in 1..=steps {
                    let u = k as f32 * h;
                    let th = u / rho;
                    let psi = psi0 + 0.3 * th;
                    let e = rotate_about(e1, nt, psi);
                    let on_ball = centre + (-nt * th.cos() + e * th.sin()) * rho;
                    // Ease from the tie onto the ball over the first centimetre.
                    let w = smoothstep(0.0, 0.012, u);
                    pts.push(start.lerp(from, w).lerp(on_ball, w));
                }
            }
        }
    }

    /// Final pass: out of the head by [`HEAD_CLEARANCE`], out of the face volume (except
    /// for a fringe); the root stays where it is.
    fn clean(&self, pts: &mut [Vec3], root: &Root) {
        let fringe = self.is_fringe(root) || self.p.fringe;
        for p in pts.iter_mut().skip(1) {
            for _ in 0..3 {
                let (v, g) = self.head.head_sdf(*p);
                if v >= HEAD_CLEARANCE {
                    break;
                }
                *p += g.normalize_or(root.normal) * (HEAD_CLEARANCE - v);
            }
            if !fringe {
                let (fv, fg) = self.head.face_sdf(*p);
                if fv < FACE_CLEARANCE {
                    *p += fg.normalize_or(Vec3::Y) * (FACE_CLEARANCE - fv);
                    let (v, g) = self.head.head_sdf(*p);
                    if v < HEAD_CLEARANCE {
                        *p += g.normalize_or(root.normal) * (HEAD_CLEARANCE - v);
                    }
                }
            }
        }
        pts[0] = root.position;
    }
}

fn rotate_about(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

/// Helix parameters around a centreline.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CurlParams {
    pub radius: f32,
    pub roundness: f32,
    pub phase: f32,
    /// Angular frequency per metre of centreline.
    pub omega: f32,
}

/// Curls `line` (evenly sampled centreline) with a helix in its parallel-transport frame;
/// cuts the result at arc length `cut` when given.
pub(crate) fn apply_curl(line: &[Vec3], cp: &CurlParams, cut: Option<f32>) -> Vec<Vec3> {
    if cp.omega <= 0.0 || cp.radius <= 0.0 || line.len() < 3 {
        return line.to_vec();
    }
    let total = polyline_length(line);
    let ramp = (0.2 * total).min(0.015).max(1e-4);
    let mut out = Vec::with_capacity(line.len());
    let mut t0 = (line[1] - line[0]).normalize_or(Vec3::NEG_Y);
    // Start frame: the side direction, so neighbouring strands start alike.
    let mut n1 = t0.cross(Vec3::Y);
    if n1.length_squared() < 1e-6 {
        n1 = t0.cross(Vec3::X);
    }
    n1 = n1.normalize();
    let mut s = 0.0f32;
    let mut arc = 0.0f32;
    let mut prev: Option<Vec3> = None;
    for k in 0..line.len() {
        if k > 0 {
            s += line[k].distance(line[k - 1]);
            let t1 = if k + 1 < line.len() { (line[k + 1] - line[k - 1]).normalize_or(t0) } else { t0 };
            // Parallel transport: rotate n1 by the rotation taking t0 to t1.
            let axis = t0.cross(t1);
            let sin = axis.length();
            if sin > 1e-7 {
                let ang = sin.atan2(t0.dot(t1));
                n1 = rotate_about(n1, axis / sin, ang);
            }
            n1 = (n1 - t1 * n1.dot(t1)).normalize_or(n1);
            t0 = t1;
        }
        let n2 = t0.cross(n1);
        let a = cp.omega * s + cp.phase;
        let r = cp.radius * smoothstep(0.0, ramp, s);
        let p = line[k] + (n1 * a.cos() + n2 * (cp.roundness * a.sin())) * r;
        if let (Some(q), Some(cut)) = (prev, cut) {
            let seg = p.distance(q);
            if arc + seg >= cut {
                let f = ((cut - arc) / seg.max(1e-9)).clamp(0.0, 1.0);
                out.push(q.lerp(p, f));
                return out;
            }
            arc += seg;
        }
        prev = Some(p);
        out.push(p);
    }
    out
}

fn resampled_c_mean(line: &[Vec3], points: usize) -> f32 {
    let mut out = Vec::with_capacity(points);
    resample_polyline_into(line, points, &mut out);
    let c = strandhead_geom::curvatures(&out);
    if c.is_empty() {
        0.0
    } else {
        c.iter().sum::<f32>() / c.len() as f32
    }
}

/// Keeps the helix radius below what the curvature target allows for this strand's
/// sampling (a helix of radius R has curvature at most 1/R).
fn clump_radius_limit(line: &[Vec3], cut: Option<f32>, points: usize, c_target: f32, radius: f32) -> f32 {
    let len = cut.unwrap_or_else(|| polyline_length(line)).max(1e-4);
    let seg = len / (points - 1) as f32;
    let kappa = 2.0 * (c_target / 2.0).min(0.99).asin() / seg;
    radius.min(0.55 / kappa.max(1e-3))
}

/// Finds the curl frequency that gives `line` (curled, cut, resampled to `points`) the
/// mean curvature `target`; returns 0 when the centreline alone already bends enough.
fn solve_omega(line: &[Vec3], cp: &mut CurlParams, cut: Option<f32>, points: usize, target: f32) -> f32 {
    cp.radius = clump_radius_limit(line, cut, points, target, cp.radius);
    let eval = |cp: &CurlParams| resampled_c_mean(&apply_curl(line, cp, cut), points);
    cp.omega = 0.0;
    if eval(cp) >= target {
        return 0.0;
    }
    // Scan up geometrically to the first frequency that bends enough (the resampled
    // curvature is not monotone once a turn spans only a few points), then bisect.
    let mut lo = 0.0f32;
    let mut hi = 0.05 / cp.radius;
    loop {
        cp.omega = hi;
        if eval(cp) >= target {
            break;
        }
        lo = hi;
        hi *= 1.3;
        if hi > 6.0 / cp.radius {
            return lo;
        }
    }
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        cp.omega = mid;
        if eval(cp) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
