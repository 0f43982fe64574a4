//! Curl / coil: a helix (elliptic for waves) around each strand's centreline in a
//! parallel-transport frame, shared by the strands of a clump.
//!
//! The helix radius is the operator's (capped by what the curvature target allows); the
//! angular frequency is solved per clump by bisection so that the mean curvature of the
//! resampled strand meets C_target (the curvature of a strand sampled at P points is
//! c ≈ 2 sin(θ/2) with θ the turning per segment, so the frequency depends on the strand's
//! length and P, and on how much the centreline already bends). Members take their clump's
//! helix scaled by their length, so every strand of a clump turns the same angle per point.
//!
//! Phases: [`CurlPhase::Field`] draws them from a smooth field over the scalp (neighbours
//! nearly in step, waves that read as one surface); [`CurlPhase::PerClump`] gives each clump
//! a random phase of its own (ringlets: no bands across the head). The radius ramps in from
//! the root over `taper_in_m` (hair leaves the scalp straight, then curls).

use super::{GroomContext, GroomOp, GroomState};
use crate::grow::SmoothNoise;
use crate::roots::Root;
use crate::style::StyleParams;
use crate::HairError;
use glam::Vec3;
use rand::Rng;
use rayon::prelude::*;
use strandhead_geom::strands::{polyline_length, resample_polyline_into};
use strandhead_geom::StrandSet;
pub use strandhead_spec::groom::{Curl, CurlPhase};

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn rotate_about(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

impl GroomOp for Curl {
    fn prepare(&self, p: &mut StyleParams) {
        p.curl_radius = self.radius_m;
        p.curl_roundness = self.roundness;
        p.coil = self.coil;
    }

    fn apply(&self, state: &mut GroomState, ctx: &GroomContext) -> Result<(), HairError> {
        let n = state.num_strands();
        if n == 0 || self.radius_m <= 0.0 {
            return Ok(());
        }
        let seed = ctx.seed;
        let phase_field = SmoothNoise::new(seed ^ 0xc0e1, 0.12);
        let omega_field = SmoothNoise::new(seed ^ 0x03e9, 0.1);
        let radius_field = SmoothNoise::new(seed ^ 0xd1a, 0.06);
        let strands = &state.strands;
        let (roots, clump, centre, target) = (&state.roots, &state.clump, &state.clump_centre, &state.target_len);
        let scale_len = |i: usize| target[i].unwrap_or_else(|| polyline_length(strands.strand(i))).max(1e-4);
        // Solve each clump's helix on its centre strand.
        let clump_curl: Vec<Option<CurlParams>> = centre
            .par_iter()
            .enumerate()
            .map(|(c, &ci)| {
                let ci = ci as usize;
                if ci >= n {
                    return None;
                }
                let mut rng = ctx.rng(c, 0xc7);
                let goal = ctx.groom.c_target * (1.0 + rng.gen_range(-0.03..0.03));
                let rt = &roots[ci];
                let phase = match self.phase {
                    CurlPhase::Field => self.phase_field_amp * phase_field.at(rt.position),
                    CurlPhase::PerClump => ctx.rng(c, 0xc9).gen_range(0.0..std::f32::consts::TAU),
                };
                let mut cp = CurlParams {
                    radius: self.radius_m * (1.0 + 0.12 * radius_field.at(rt.position)),
                    roundness: self.roundness,
                    taper_in: self.taper_in_m,
                    phase,
                    omega: 0.0,
                };
                cp.omega = solve_omega(strands.strand(ci), &mut cp, target[ci], ctx.points, goal, self.coil);
                Some(cp)
            })
            .collect();
        let new: Vec<Vec<Vec3>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let c = clump[i] as usize;
                let Some(Some(mut cp)) = clump_curl.get(c).copied() else {
                    return strands.strand(i).to_vec();
                };
                let ci = centre[c] as usize;
                let scale = scale_len(i) / scale_len(ci);
                cp.radius *= scale;
                cp.omega /= scale;
                let mut rng = ctx.rng(i, 0xc8);
                cp.phase += rng.gen_range(-self.phase_jitter..self.phase_jitter);
                if self.omega_jitter > 0.0 {
                    cp.omega *= 1.0
                        + 0.06 * omega_field.at(roots[i].position)
                        + rng.gen_range(-self.omega_jitter..self.omega_jitter);
                }
                apply_curl(strands.strand(i), &cp, target[i])
            })
            .collect();
        state.set_strands(new);
        Ok(())
    }
}

/// Helix parameters around a centreline.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CurlParams {
    pub radius: f32,
    pub roundness: f32,
    /// Longest arc over which the radius ramps in from the root (metres).
    pub taper_in: f32,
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
    let ramp = (0.2 * total).clamp(1e-4, cp.taper_in.max(1e-4));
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
fn clump_radius_limit(line: &[Vec3], cut: Option<f32>, points: usize, c_target: f32, radius: f32, coil: f32) -> f32 {
    let len = cut.unwrap_or_else(|| polyline_length(line)).max(1e-4);
    let seg = len / (points - 1) as f32;
    let kappa = 2.0 * (c_target / 2.0).min(0.99).asin() / seg;
    radius.min(coil.clamp(0.05, 0.95) / kappa.max(1e-3))
}

/// Finds the curl frequency that gives `line` (curled, cut, resampled to `points`) the
/// mean curvature `target`; returns 0 when the centreline alone already bends enough.
fn solve_omega(line: &[Vec3], cp: &mut CurlParams, cut: Option<f32>, points: usize, target: f32, coil: f32) -> f32 {
    cp.radius = clump_radius_limit(line, cut, points, target, cp.radius, coil);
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

/// How much the curl of neighbouring strands moves in step: the mean correlation of their
/// curvature vectors (second differences) by point index, past the first fifth of each
/// strand (where the curl ramps in). 1 = in step, 0 = unrelated phases, −1 = opposite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseCorrelation {
    /// Between each strand and its clump's centre strand.
    pub within_clump: f32,
    /// Between each clump's centre strand and the centre of the nearest other clump.
    pub between_clumps: f32,
}

/// Measures [`PhaseCorrelation`] of uniform strands with clump ids and clump centres.
pub fn ringlet_phase_correlation(strands: &StrandSet, roots: &[Root], clump: &[u32]) -> PhaseCorrelation {
    let n = strands.num_strands();
    let centre_of = |c: u32| clump.iter().position(|&k| k == c);
    let mut centres: Vec<usize> = Vec::new();
    let mut seen = std::collections::BTreeMap::new();
    for &c in clump {
        seen.entry(c).or_insert_with(|| centre_of(c));
    }
    // A clump's centre strand is the one whose index is its id (the grower's convention),
    // else its first strand.
    let centre: std::collections::BTreeMap<u32, usize> = seen
        .iter()
        .filter_map(|(&c, first)| {
            let ci = if (c as usize) < n && clump[c as usize] == c { Some(c as usize) } else { *first };
            ci.map(|ci| (c, ci))
        })
        .collect();
    centres.extend(centre.values().copied());
    let sig = |i: usize| -> Vec<Vec3> {
        let s = strands.strand(i);
        let start = (s.len() / 5).max(1);
        (start..s.len().saturating_sub(1)).map(|j| s[j + 1] - 2.0 * s[j] + s[j - 1]).collect()
    };
    let corr = |a: &[Vec3], b: &[Vec3]| -> Option<f32> {
        let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
        for (x, y) in a.iter().zip(b) {
            ab += x.dot(*y) as f64;
            aa += x.length_squared() as f64;
            bb += y.length_squared() as f64;
        }
        (aa > 0.0 && bb > 0.0).then(|| (ab / (aa * bb).sqrt()) as f32)
    };
    let sigs: Vec<Vec<Vec3>> = (0..n).into_par_iter().map(sig).collect();
    let mut within = Vec::new();
    for i in 0..n {
        if let Some(&ci) = centre.get(&clump[i]) {
            if ci != i {
                within.extend(corr(&sigs[i], &sigs[ci]));
            }
        }
    }
    let mut between = Vec::new();
    if centres.len() > 1 {
        let pts: Vec<[f32; 3]> = centres.iter().map(|&i| roots[i].position.to_array()).collect();
        let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts);
        for (k, &ci) in centres.iter().enumerate() {
            let near = tree.nearest_n::<kiddo::SquaredEuclidean>(&pts[k], std::num::NonZero::new(2).unwrap());
            if let Some(other) = near.iter().map(|nb| nb.item as usize).find(|&o| o != k) {
                between.extend(corr(&sigs[ci], &sigs[centres[other]]));
            }
        }
    }
    let mean = |v: &[f32]| if v.is_empty() { 0.0 } else { v.iter().sum::<f32>() / v.len() as f32 };
    PhaseCorrelation { within_clump: mean(&within), between_clumps: mean(&between) }
}

#[cfg(test)]
mod tests {
    use super::*;
    const FINE: usize = 400;

    fn line(len: f32) -> Vec<Vec3> {
        (0..FINE).map(|i| Vec3::new(0.0, -len * i as f32 / (FINE - 1) as f32, 0.0)).collect()
    }

    #[test]
    fn curl_is_a_helix_of_the_asked_radius_around_the_centreline() {
        let cp = CurlParams { radius: 0.005, roundness: 1.0, taper_in: 0.015, phase: 0.3, omega: 300.0 };
        let c = apply_curl(&line(0.2), &cp, None);
        assert_eq!(c.len(), FINE);
        for p in &c[FINE / 4..] {
            let r = Vec3::new(p.x, 0.0, p.z).length();
            assert!((r - 0.005).abs() < 2e-4, "radius {r}");
        }
        // The root stays put; a cut shortens the strand to the cut length.
        assert_eq!(c[0], Vec3::ZERO);
        let cut = apply_curl(&line(0.2), &cp, Some(0.1));
        assert!((polyline_length(&cut) - 0.1).abs() < 1e-3);
    }

    #[test]
    fn solved_frequency_meets_the_curvature_target() {
        for target in [0.05f32, 0.1, 0.2] {
            let l = line(0.3);
            let mut cp = CurlParams { radius: 0.01, roundness: 0.8, taper_in: 0.015, phase: 0.0, omega: 0.0 };
            cp.omega = solve_omega(&l, &mut cp, Some(0.3), 100, target, 0.55);
            let got = resampled_c_mean(&apply_curl(&l, &cp, Some(0.3)), 100);
            assert!((got - target).abs() < 0.02 * target, "target {target}: got {got}");
        }
        // A centreline that already bends enough gets no curl.
        let bent: Vec<Vec3> = (0..FINE)
            .map(|i| {
                let a = 6.0 * i as f32 / (FINE - 1) as f32;
                Vec3::new(a.cos(), a.sin(), 0.0) * 0.05
            })
            .collect();
        let mut cp = CurlParams { radius: 0.01, roundness: 1.0, taper_in: 0.015, phase: 0.0, omega: 0.0 };
        assert_eq!(solve_omega(&bent, &mut cp, None, 100, 0.02, 0.55), 0.0);
    }
}
