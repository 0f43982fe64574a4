//! Fixtures for the prismatization benchmarks (`strandhead bench prism`, the criterion
//! bench, `bench/dp_jax.py`): a seeded hair-like groom and a copy-bandwidth measurement
//! that gives the memory-bandwidth floor its denominator.

use crate::StrandSet;
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// Centre of the synthetic head (the reference centre for the benchmarks).
pub const SYNTHETIC_CENTER: Vec3 = Vec3::new(0.0, 1.7, 0.0);

/// SplitMix64: a tiny seeded generator, so the fixture needs no dependency and is the same
/// on every platform.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * ((self.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
    }
}

/// `strands` hair-like strands of `points` points (≥ 2): roots on the upper half of a
/// 10 cm sphere about [`SYNTHETIC_CENTER`], growing outward and then falling under a
/// gravity-like pull with random wiggle, about 25 cm long. Same seed ⇒ same strands.
pub fn synthetic_groom(strands: usize, points: usize, seed: u64) -> StrandSet {
    let mut rng = SplitMix(seed);
    let mut set = StrandSet::with_capacity(strands, strands * points);
    let step = 0.25 / points.saturating_sub(1).max(1) as f32;
    for _ in 0..strands {
        let theta = rng.range(0.0, std::f32::consts::TAU);
        let polar = rng.range(0.0, 1.3);
        let dir = Vec3::new(polar.sin() * theta.cos(), polar.cos(), polar.sin() * theta.sin());
        let mut p = SYNTHETIC_CENTER + dir * 0.1;
        let mut d = dir;
        set.push_strand_iter((0..points).map(|j| {
            if j > 0 {
                let wiggle = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                d = (d + Vec3::new(0.0, -0.15, 0.0) + wiggle * 0.1).normalize_or(Vec3::NEG_Y);
                p += d * step;
            }
            p
        }));
    }
    set
}

/// Measured memory copy bandwidth in GB/s (10⁹ bytes per second), counting both the bytes
/// read and the bytes written, as STREAM's "copy" does: the median of `reps` copies of a
/// `bytes`-sized buffer, split across the rayon pool (all cores, as the kernels run).
/// Use a buffer well beyond the last-level cache (e.g. 256 MiB).
pub fn copy_bandwidth_gbs(bytes: usize, reps: usize) -> f64 {
    let n = (bytes / 8).max(1);
    let src: Vec<u64> = (0..n as u64).collect();
    let mut dst = vec![0u64; n];
    let chunk = n.div_ceil(rayon::current_num_threads().max(1) * 4).max(1);
    let mut times: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            dst.par_chunks_mut(chunk).zip(src.par_chunks(chunk)).for_each(|(d, s)| d.copy_from_slice(s));
            t.elapsed().as_secs_f64()
        })
        .collect();
    std::hint::black_box(&dst);
    times.sort_by(f64::total_cmp);
    (2 * n * 8) as f64 / times[times.len() / 2] / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groom_is_seeded_uniform_and_hair_like() {
        let a = synthetic_groom(20, 50, 3);
        assert_eq!(a, synthetic_groom(20, 50, 3));
        assert_ne!(a, synthetic_groom(20, 50, 4));
        assert_eq!(a.uniform_points(), Some(50));
        for i in 0..a.num_strands() {
            assert!((a.strand_length(i) - 0.25).abs() < 1e-3);
            let root = a.root(i).unwrap();
            assert!((root.distance(SYNTHETIC_CENTER) - 0.1).abs() < 1e-5);
            // Hair falls: the tip is below the root.
            assert!(a.strand(i)[49].y < root.y);
        }
    }

    #[test]
    fn copy_bandwidth_is_positive_and_finite() {
        let bw = copy_bandwidth_gbs(1 << 20, 3);
        assert!(bw.is_finite() && bw > 0.0);
    }
}
