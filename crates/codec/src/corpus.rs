//! Training corpora: root-local strands with a curliness class.
//!
//! [`synthetic`] generates hair-like strands directly in root frames (N = +z): straight,
//! wavy, curly and coily strands, 0.02–0.5 m long, leaving the scalp at a random tilt,
//! drooping under a random gravity direction, bending, and (half of them) following the
//! head surface (a sphere under the root) at a small offset. Curls ramp in from the root.
//! It is the stand-in for the hairstyle library's grooms, and the test corpus of this
//! crate. [`Corpus::from_world`] turns any world strands + frames (a library groom, a
//! USC-HairSalon file) into a corpus.

use crate::frame::{to_local, RootFrame, POINTS, STRAND_DIM};
use crate::CodecError;
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f32::consts::{PI, TAU};
use strandhead_geom::strands::{polyline_length, resample_polyline_into};
use strandhead_geom::StrandSet;

/// Curliness class of a strand (for per-class error tables).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Curliness {
    /// No curl (may still bend and droop).
    Straight,
    /// Planar waves, amplitude a few mm, wavelength several cm.
    Wavy,
    /// Helical curls, radius 4–12 mm.
    Curly,
    /// Tight helices, radius 1.5–4 mm.
    Coily,
}

impl Curliness {
    /// All classes in table order.
    pub const ALL: [Curliness; 4] = [Curliness::Straight, Curliness::Wavy, Curliness::Curly, Curliness::Coily];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Curliness::Straight => "straight",
            Curliness::Wavy => "wavy",
            Curliness::Curly => "curly",
            Curliness::Coily => "coily",
        }
    }

    /// Class of a measured 100-point strand from its mean turning per segment
    /// (`C_mean`-style curvature, see `strandhead_geom::stats`): < 0.03 straight,
    /// < 0.12 wavy, < 0.45 curly, else coily. Used for strands whose generator is unknown.
    pub fn classify(points: &[Vec3]) -> Curliness {
        let c = strandhead_geom::curvatures(points);
        let m = if c.is_empty() { 0.0 } else { c.iter().sum::<f32>() / c.len() as f32 };
        if m < 0.03 {
            Curliness::Straight
        } else if m < 0.12 {
            Curliness::Wavy
        } else if m < 0.45 {
            Curliness::Curly
        } else {
            Curliness::Coily
        }
    }
}

/// Root-local strands (segment-major displacements in metres, see [`crate::frame`]) with
/// a class per strand and a source description.
#[derive(Clone, Debug, Default)]
pub struct Corpus {
    /// `len() × 297` floats.
    pub disp: Vec<f32>,
    /// One class per strand.
    pub class: Vec<Curliness>,
    /// Where the strands came from (for reports).
    pub sources: Vec<String>,
}

impl Corpus {
    /// Number of strands.
    pub fn len(&self) -> usize {
        self.class.len()
    }

    /// True when there is no strand.
    pub fn is_empty(&self) -> bool {
        self.class.is_empty()
    }

    /// Displacements of strand `i`.
    pub fn strand(&self, i: usize) -> &[f32] {
        &self.disp[i * STRAND_DIM..(i + 1) * STRAND_DIM]
    }

    /// Appends another corpus.
    pub fn extend(&mut self, other: &Corpus) {
        self.disp.extend_from_slice(&other.disp);
        self.class.extend_from_slice(&other.class);
        self.sources.extend(other.sources.iter().cloned());
    }

    /// A corpus from world strands and their root frames. Strands are resampled to 100
    /// points by arc length; strands shorter than 1 mm or with fewer than 2 points are
    /// skipped (they carry no shape). Classes come from [`Curliness::classify`].
    pub fn from_world(strands: &StrandSet, frames: &[RootFrame], source: &str) -> Result<Corpus, CodecError> {
        crate::frame::check_frames(frames, strands.num_strands())?;
        let mut kept = StrandSet::new();
        let mut kept_frames = Vec::new();
        let mut buf = Vec::with_capacity(POINTS);
        for (i, s) in strands.iter().enumerate() {
            if s.len() < 2 || polyline_length(s) < 1e-3 || s.iter().any(|p| !p.is_finite()) {
                continue;
            }
            buf.clear();
            resample_polyline_into(s, POINTS, &mut buf);
            kept.push_strand(&buf);
            kept_frames.push(frames[i]);
        }
        let (_, disp) = to_local(&kept, &kept_frames)?;
        let class = kept.iter().map(Curliness::classify).collect();
        Ok(Corpus { disp, class, sources: vec![format!("{source}: {} strands", kept.num_strands())] })
    }

    /// Splits off every `k`-th strand (by a seeded shuffle) as a held-out set:
    /// `(train, heldout)` with `heldout.len() ≈ len / k`.
    pub fn split(&self, k: usize, seed: u64) -> (Corpus, Corpus) {
        let mut idx: Vec<usize> = (0..self.len()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for i in (1..idx.len()).rev() {
            idx.swap(i, rng.gen_range(0..=i));
        }
        let (mut a, mut b) = (Corpus::default(), Corpus::default());
        for (n, &i) in idx.iter().enumerate() {
            let dst = if k > 0 && n % k == 0 { &mut b } else { &mut a };
            dst.disp.extend_from_slice(self.strand(i));
            dst.class.push(self.class[i]);
        }
        a.sources = self.sources.clone();
        b.sources = self.sources.clone();
        (a, b)
    }
}

/// Parameters of one synthetic strand (exposed for tests and reports).
#[derive(Clone, Debug)]
pub struct SynthParams {
    /// Curliness class.
    pub class: Curliness,
    /// Arc length of the final strand (m).
    pub length: f32,
    /// Curl radius or wave amplitude (m); 0 for straight.
    pub curl_radius: f32,
    /// Curl pitch or wavelength along the centreline (m).
    pub curl_period: f32,
}

/// `n` synthetic strands, classes in equal shares (round robin), seeded.
pub fn synthetic(n: usize, seed: u64) -> Corpus {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = Corpus { disp: Vec::with_capacity(n * STRAND_DIM), class: Vec::with_capacity(n), sources: vec![] };
    for i in 0..n {
        let class = Curliness::ALL[i % 4];
        let (pts, _) = synthetic_strand(&mut rng, class);
        let mut d = pts.windows(2).flat_map(|w| (w[1] - w[0]).to_array());
        c.disp.extend(std::iter::from_fn(|| d.next()));
        c.class.push(class);
    }
    c.sources.push(format!("synthetic: {n} strands, seed {seed}"));
    c
}

/// One synthetic root-local strand of [`POINTS`] points (root at the origin, N = +z).
pub fn synthetic_strand(rng: &mut impl Rng, class: Curliness) -> (Vec<Vec3>, SynthParams) {
    let (curl_radius, curl_period) = match class {
        Curliness::Straight => (0.0, 1.0),
        Curliness::Wavy => (rng.gen_range(0.002..0.012), rng.gen_range(0.02..0.08)),
        Curliness::Curly => (rng.gen_range(0.004..0.012), rng.gen_range(0.01..0.04)),
        Curliness::Coily => (rng.gen_range(0.0015..0.004), rng.gen_range(0.003..0.010)),
    };
    let mut length = rng.gen_range(0.02f32..0.5);
    if class == Curliness::Curly || class == Curliness::Coily {
        // At least 8 resampled points per turn, or the 100-point strand aliases the helix.
        let turn = (curl_period * curl_period + (TAU * curl_radius).powi(2)).sqrt();
        length = length.min(turn * (POINTS - 1) as f32 / 8.0).max(0.02);
    }
    let stretch = match class {
        Curliness::Curly | Curliness::Coily => (1.0 + (TAU * curl_radius / curl_period).powi(2)).sqrt(),
        Curliness::Wavy => 1.0 + (PI * curl_radius / curl_period).powi(2) * 2.0,
        Curliness::Straight => 1.0,
    };
    let centre_len = length * 1.05 / stretch.max(1.0) + 0.01;

    // Centreline: direction integrated along arc length.
    let tilt = rng.gen_range(0.05f32..1.4);
    let az = rng.gen_range(0.0..TAU);
    let mut dir = Vec3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
    let gz = rng.gen_range(-1.0f32..0.2);
    let gaz = rng.gen_range(0.0..TAU);
    let gr = (1.0 - gz * gz).sqrt();
    let gravity = Vec3::new(gr * gaz.cos(), gr * gaz.sin(), gz);
    let droop = if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(0.0f32..40.0) };
    let bend_axis = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
        .try_normalize()
        .unwrap_or(Vec3::X);
    let bend = rng.gen_range(-8.0f32..8.0);
    let hug = rng.gen_bool(0.5);
    let head_r = rng.gen_range(0.07f32..0.11);
    let centre = Vec3::new(0.0, 0.0, -head_r);
    let offset = rng.gen_range(0.003f32..0.03);
    let ramp = rng.gen_range(0.005f32..0.03);
    let phase = rng.gen_range(0.0..TAU);
    let handed = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };

    let steps = 800;
    let ds = centre_len / steps as f32;
    let mut p = Vec3::ZERO;
    let mut u = dir.any_orthonormal_vector();
    let mut fine = Vec::with_capacity(steps + 1);
    fine.push(Vec3::ZERO);
    for k in 1..=steps {
        let s = k as f32 * ds;
        // Droop: turn towards gravity; bend: rotate about a fixed axis.
        dir = (dir + (gravity - dir * dir.dot(gravity)) * (droop * ds)).normalize();
        dir = glam::Quat::from_axis_angle(bend_axis, bend * ds) * dir;
        p += dir * ds;
        if hug {
            let r = p - centre;
            let min_r = head_r + offset * (s / 0.03).min(1.0);
            if r.length() < min_r {
                let n = r.normalize();
                p = centre + n * min_r;
                let inward = dir.dot(n).min(0.0);
                dir = (dir - n * inward).try_normalize().unwrap_or(dir);
            }
        }
        u = (u - dir * dir.dot(u)).try_normalize().unwrap_or_else(|| dir.any_orthonormal_vector());
        let v = dir.cross(u);
        let a = 1.0 - (-s / ramp).exp();
        let th = TAU * s / curl_period + phase;
        let off = match class {
            Curliness::Straight => Vec3::ZERO,
            Curliness::Wavy => u * (curl_radius * a * th.sin()),
            Curliness::Curly | Curliness::Coily => {
                (u * (th.cos() - phase.cos()) + v * handed * (th.sin() - phase.sin())) * (curl_radius * a)
            }
        };
        fine.push(p + off);
    }
    // Cut at the target arc length, then resample to 100 points.
    let mut acc = 0.0;
    let mut cut = vec![fine[0]];
    for w in fine.windows(2) {
        let l = w[0].distance(w[1]);
        if acc + l >= length {
            let t = if l > 0.0 { (length - acc) / l } else { 0.0 };
            cut.push(w[0].lerp(w[1], t));
            break;
        }
        acc += l;
        cut.push(w[1]);
    }
    let mut out = Vec::with_capacity(POINTS);
    resample_polyline_into(&cut, POINTS, &mut out);
    let length = polyline_length(&out);
    (out, SynthParams { class, length, curl_radius, curl_period })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_strands_are_hair_like_and_seeded() {
        let a = synthetic(400, 7);
        let b = synthetic(400, 7);
        assert_eq!(a.disp, b.disp);
        assert_eq!(a.len(), 400);
        for i in 0..a.len() {
            let pts = crate::frame::local_points(&a.disp, i);
            let len = polyline_length(&pts);
            assert!((0.015..0.56).contains(&len), "strand {i} length {len}");
            assert!(pts.iter().all(|p| p.is_finite()));
        }
        // Classes are distinguishable by their measured curvature.
        let mean_c = |cls: Curliness| {
            let v: Vec<f32> = (0..a.len())
                .filter(|&i| a.class[i] == cls)
                .map(|i| {
                    let c = strandhead_geom::curvatures(&crate::frame::local_points(&a.disp, i));
                    c.iter().sum::<f32>() / c.len() as f32
                })
                .collect();
            v.iter().sum::<f32>() / v.len() as f32
        };
        assert!(mean_c(Curliness::Straight) < mean_c(Curliness::Wavy));
        assert!(mean_c(Curliness::Wavy) < mean_c(Curliness::Curly));
    }
}
