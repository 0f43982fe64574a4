//! Adam on strand points with pinned roots.

use glam::Vec3;
use rayon::prelude::*;
use strandhead_geom::StrandSet;

use crate::util::split_by_offsets;

/// A size mismatch between the optimiser, the strands and the gradient.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum AdamError {
    #[error("PointAdam was built for {expected} points but the strand set has {found}")]
    Points { expected: usize, found: usize },
    #[error("gradient has {found} entries, expected one per point ({expected})")]
    Grad { expected: usize, found: usize },
}

/// Adam (Kingma & Ba) over every point coordinate, with the first point of each strand
/// pinned: its gradient is ignored, its moments stay zero and it never moves. Non-finite
/// gradient entries are treated as zero so one bad point cannot poison the groom.
///
/// The learning rate is in metres per step (Adam's steps are about `lr` per coordinate
/// whatever the gradient scale, which is why the loss weights only matter relative to each
/// other at each point).
///
/// ```
/// use glam::Vec3;
/// use strandhead_geom::StrandSet;
/// use strandhead_loss::PointAdam;
/// let mut s = StrandSet::new();
/// s.push_strand(&[Vec3::ZERO, Vec3::new(0.0, -0.1, 0.0)]);
/// let mut adam = PointAdam::new(s.num_points(), 1e-3);
/// adam.step(&mut s, &[Vec3::ONE, Vec3::ONE]);
/// assert_eq!(s.strand(0)[0], Vec3::ZERO); // root pinned
/// assert!(s.strand(0)[1].x < 0.0); // moved against the gradient
/// ```
#[derive(Clone, Debug)]
pub struct PointAdam {
    /// Step size (metres).
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    t: u32,
    m: Vec<Vec3>,
    v: Vec<Vec3>,
}

impl PointAdam {
    /// Adam for `n_points` points with β = (0.9, 0.999), ε = 1e-8.
    pub fn new(n_points: usize, lr: f64) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vec![Vec3::ZERO; n_points],
            v: vec![Vec3::ZERO; n_points],
        }
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u32 {
        self.t
    }

    /// One update: `p ← p − lr · m̂ / (√v̂ + ε)` for every non-root point. Panics when the
    /// sizes do not match (see [`try_step`](Self::try_step)).
    pub fn step(&mut self, strands: &mut StrandSet, grad: &[Vec3]) {
        if let Err(e) = self.try_step(strands, grad) {
            panic!("PointAdam::step: {e}");
        }
    }

    /// Like [`step`](Self::step) but reports size mismatches as errors (nothing moves then).
    pub fn try_step(&mut self, strands: &mut StrandSet, grad: &[Vec3]) -> Result<(), AdamError> {
        let n = self.m.len();
        if strands.num_points() != n {
            return Err(AdamError::Points { expected: n, found: strands.num_points() });
        }
        if grad.len() != n {
            return Err(AdamError::Grad { expected: n, found: grad.len() });
        }
        self.t += 1;
        let (b1, b2) = (self.beta1 as f32, self.beta2 as f32);
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        // Folded bias corrections: step = lr·√bc2/bc1 · m / (√v + ε·√bc2).
        let step = (self.lr * bc2.sqrt() / bc1) as f32;
        let eps = (self.eps * bc2.sqrt()) as f32;
        let offsets = strands.offsets().to_vec();
        let pts = split_by_offsets(strands.points_mut(), &offsets);
        let ms = split_by_offsets(&mut self.m, &offsets);
        let vs = split_by_offsets(&mut self.v, &offsets);
        pts.into_par_iter().zip(ms).zip(vs).enumerate().for_each(|(i, ((p, m), v))| {
            let g = &grad[offsets[i]..offsets[i + 1]];
            for j in 1..p.len() {
                let gj = if g[j].is_finite() { g[j] } else { Vec3::ZERO };
                m[j] = m[j] * b1 + gj * (1.0 - b1);
                v[j] = v[j] * b2 + gj * gj * (1.0 - b2);
                p[j] -= m[j] * step / (v[j].powf(0.5) + Vec3::splat(eps));
            }
        });
        Ok(())
    }
}
