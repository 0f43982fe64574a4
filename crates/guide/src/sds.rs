//! Score distillation arithmetic, independent of any particular network: the DDPM noise
//! schedule (ᾱ_t from the scheduler's betas), the timestep range and its schedule over the
//! optimisation, w(t) = 1 − ᾱ_t, classifier-free guidance, and the SDS surrogate loss
//! `0.5‖z − sg(z − grad)‖² / B` whose gradient with respect to the latents z is exactly
//! `w(t)(ε̂ − ε) / B` (the paper's eq. for ∇L_SDS, without differentiating the denoiser).

use crate::GuideError;
use candle_core::{Result as CResult, Tensor};
use rand::Rng;

/// What the denoiser's output means (diffusers' `prediction_type`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prediction {
    Epsilon,
    VPrediction,
}

/// ᾱ_t for t = 0..T−1 and the prediction type of the model trained on it.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSchedule {
    pub alphas_cumprod: Vec<f64>,
    pub prediction: Prediction,
}

/// diffusers' beta schedules.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BetaSchedule {
    Linear,
    /// Linear in √β (Stable Diffusion's).
    ScaledLinear,
    /// Cosine ᾱ (squaredcos_cap_v2).
    SquaredCosCapV2,
}

impl NoiseSchedule {
    /// Builds ᾱ_t = Π(1 − β_s) from a beta schedule over `train_timesteps` steps.
    pub fn from_betas(
        beta_start: f64,
        beta_end: f64,
        schedule: BetaSchedule,
        train_timesteps: usize,
        prediction: Prediction,
    ) -> Result<Self, GuideError> {
        if train_timesteps < 2 {
            return Err(GuideError::Input(format!("num_train_timesteps {train_timesteps} must be at least 2")));
        }
        let n = train_timesteps;
        let lin = |a: f64, b: f64, i: usize| a + (b - a) * i as f64 / (n - 1) as f64;
        let betas: Vec<f64> = match schedule {
            BetaSchedule::Linear => (0..n).map(|i| lin(beta_start, beta_end, i)).collect(),
            BetaSchedule::ScaledLinear => (0..n).map(|i| lin(beta_start.sqrt(), beta_end.sqrt(), i).powi(2)).collect(),
            BetaSchedule::SquaredCosCapV2 => {
                let f = |t: f64| ((t + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2);
                (0..n).map(|i| (1.0 - f((i + 1) as f64 / n as f64) / f(i as f64 / n as f64)).min(0.999)).collect()
            }
        };
        if let Some(b) = betas.iter().find(|b| !(**b > 0.0 && **b < 1.0)) {
            return Err(GuideError::Input(format!("beta {b} outside (0, 1)")));
        }
        let mut acc = 1.0;
        let alphas_cumprod = betas
            .iter()
            .map(|b| {
                acc *= 1.0 - b;
                acc
            })
            .collect();
        Ok(Self { alphas_cumprod, prediction })
    }

    /// Stable Diffusion 1.5's schedule: scaled-linear betas 0.00085 → 0.012 over 1000 steps.
    pub fn sd15() -> Self {
        Self::from_betas(0.00085, 0.012, BetaSchedule::ScaledLinear, 1000, Prediction::Epsilon)
            .expect("constant schedule is valid")
    }

    /// Number of training timesteps T.
    pub fn len(&self) -> usize {
        self.alphas_cumprod.len()
    }

    /// Whether the schedule is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.alphas_cumprod.is_empty()
    }

    /// ᾱ_t.
    pub fn alpha_bar(&self, t: usize) -> f64 {
        self.alphas_cumprod[t.min(self.len() - 1)]
    }

    /// The SDS weight w(t) = 1 − ᾱ_t.
    pub fn weight(&self, t: usize) -> f64 {
        1.0 - self.alpha_bar(t)
    }

    /// The noisy latent x_t = √ᾱ z + √(1 − ᾱ) ε.
    pub fn add_noise(&self, z: &Tensor, noise: &Tensor, t: usize) -> CResult<Tensor> {
        let a = self.alpha_bar(t);
        (z * a.sqrt())? + (noise * (1.0 - a).sqrt())?
    }

    /// The noise estimate ε̂ from a model output at x_t.
    pub fn epsilon(&self, model_out: &Tensor, x_t: &Tensor, t: usize) -> CResult<Tensor> {
        match self.prediction {
            Prediction::Epsilon => Ok(model_out.clone()),
            // v = √ᾱ ε − √(1−ᾱ) x0  ⇒  ε = √ᾱ v + √(1−ᾱ) x_t.
            Prediction::VPrediction => {
                let a = self.alpha_bar(t);
                (model_out * a.sqrt())? + (x_t * (1.0 - a).sqrt())?
            }
        }
    }
}

/// The range t is drawn from: `[min_frac·T, max_frac·T]`, the upper end moving linearly from
/// `max_frac_start` to `max_frac_end` over the first `anneal_fraction` of the optimisation
/// (threestudio's `max_step_percent` schedule; equal ends give a fixed range).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimestepRange {
    pub min_frac: f64,
    pub max_frac_start: f64,
    pub max_frac_end: f64,
    pub anneal_fraction: f64,
}

impl TimestepRange {
    /// The geometry stage: t ∈ [0.02, 0.8]·T throughout.
    pub fn geometry() -> Self {
        Self { min_frac: 0.02, max_frac_start: 0.8, max_frac_end: 0.8, anneal_fraction: 1.0 }
    }

    /// The coarse texture stage (StrandHead's strand-texture-coarse): t ∈ [0.02, 0.98]·T.
    pub fn texture() -> Self {
        Self { min_frac: 0.02, max_frac_start: 0.98, max_frac_end: 0.98, anneal_fraction: 1.0 }
    }

    /// Checks 0 ≤ min < max ≤ 1 at both ends.
    pub fn validate(&self) -> Result<(), GuideError> {
        let ok = |m: f64| (0.0..=1.0).contains(&self.min_frac) && m <= 1.0 && self.min_frac < m;
        if !ok(self.max_frac_start)
            || !ok(self.max_frac_end)
            || self.anneal_fraction.is_nan()
            || self.anneal_fraction < 0.0
        {
            return Err(GuideError::Input(format!("timestep range {self:?} is not 0 <= min < max <= 1")));
        }
        Ok(())
    }

    /// Inclusive integer bounds at `step` of `steps` for a T-step schedule.
    pub fn bounds(&self, step: usize, steps: usize, train_timesteps: usize) -> (usize, usize) {
        let progress = if steps == 0 || self.anneal_fraction <= 0.0 {
            1.0
        } else {
            (step as f64 / (steps as f64 * self.anneal_fraction)).clamp(0.0, 1.0)
        };
        let max_frac = self.max_frac_start + (self.max_frac_end - self.max_frac_start) * progress;
        let t = train_timesteps as f64;
        let lo = (self.min_frac * t) as usize;
        let hi = ((max_frac * t) as usize).clamp(lo, train_timesteps - 1);
        (lo, hi)
    }

    /// Draws t uniformly from [`bounds`](Self::bounds).
    pub fn sample(&self, step: usize, steps: usize, train_timesteps: usize, rng: &mut impl Rng) -> usize {
        let (lo, hi) = self.bounds(step, steps, train_timesteps);
        rng.gen_range(lo..=hi)
    }
}

/// Classifier-free guidance: ε_u + s(ε_c − ε_u).
pub fn classifier_free(uncond: &Tensor, cond: &Tensor, scale: f64) -> CResult<Tensor> {
    uncond + ((cond - uncond)? * scale)?
}

/// The result of one SDS evaluation on latents.
#[derive(Debug)]
pub struct SdsTerms {
    /// `0.5‖z − sg(z − grad)‖² / B`, still connected to `z`'s graph.
    pub loss: Tensor,
    /// The (detached) SDS gradient `w(t)(ε̂ − ε)`, NaN/inf replaced by zero.
    pub grad: Tensor,
}

/// SDS on latents `z` (B, C, h, w) at timestep `t` with the given `noise`. `predict` gets x_t
/// and t and returns the model's (unconditional, conditional) outputs.
pub fn sds_on_latents(
    z: &Tensor,
    noise: &Tensor,
    t: usize,
    schedule: &NoiseSchedule,
    guidance_scale: f64,
    predict: impl FnOnce(&Tensor, usize) -> CResult<(Tensor, Tensor)>,
) -> CResult<SdsTerms> {
    let z_const = z.detach();
    let x_t = schedule.add_noise(&z_const, noise, t)?;
    let (uncond, cond) = predict(&x_t, t)?;
    let eps_u = schedule.epsilon(&uncond, &x_t, t)?;
    let eps_c = schedule.epsilon(&cond, &x_t, t)?;
    let eps = classifier_free(&eps_u, &eps_c, guidance_scale)?;
    let grad = ((eps - noise)? * schedule.weight(t))?;
    // A non-finite prediction must not poison the parameters: zero it (threestudio does too).
    let not_nan = grad.eq(&grad)?;
    let grad = not_nan.where_cond(&grad, &grad.zeros_like()?)?.clamp(-1e6f32, 1e6f32)?.detach();
    let target = (&z_const - &grad)?.detach();
    let b = z.dims()[0].max(1) as f64;
    let loss = ((z - target)?.sqr()?.sum_all()? * (0.5 / b))?;
    Ok(SdsTerms { loss, grad })
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::SeedableRng;

    #[test]
    fn sd15_schedule_matches_known_values() {
        let s = NoiseSchedule::sd15();
        assert_eq!(s.len(), 1000);
        // β_0 = 0.00085 exactly; ᾱ decreases monotonically to ≈ 0.0047 at t = 999.
        assert!((s.alpha_bar(0) - (1.0 - 0.00085)).abs() < 1e-12);
        assert!(s.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
        assert!((s.alpha_bar(999) - 0.004_66).abs() < 2e-4, "{}", s.alpha_bar(999));
        assert!((s.weight(500) - (1.0 - s.alpha_bar(500))).abs() < 1e-15);
        assert!(s.weight(20) < s.weight(800));
    }

    #[test]
    fn timestep_bounds_follow_the_paper_and_the_anneal() {
        let r = TimestepRange::geometry();
        r.validate().unwrap();
        assert_eq!(r.bounds(0, 5000, 1000), (20, 800));
        assert_eq!(r.bounds(4999, 5000, 1000), (20, 800));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let ts: Vec<usize> = (0..20000).map(|i| r.sample(i, 20000, 1000, &mut rng)).collect();
        assert!(ts.iter().all(|t| (20..=800).contains(t)));
        assert!(ts.contains(&20) && ts.contains(&800));
        let a = TimestepRange { max_frac_start: 0.98, max_frac_end: 0.5, anneal_fraction: 0.5, ..r };
        assert_eq!(a.bounds(0, 1000, 1000), (20, 980));
        assert_eq!(a.bounds(250, 1000, 1000), (20, 740));
        assert_eq!(a.bounds(900, 1000, 1000), (20, 500));
        assert!(TimestepRange { min_frac: 0.9, ..r }.validate().is_err());
    }

    #[test]
    fn classifier_free_guidance_arithmetic() {
        let dev = Device::Cpu;
        let u = Tensor::new(&[1.0f32, -2.0], &dev).unwrap();
        let c = Tensor::new(&[3.0f32, 0.0], &dev).unwrap();
        let g: Vec<f32> = classifier_free(&u, &c, 7.5).unwrap().to_vec1().unwrap();
        assert_eq!(g, vec![1.0 + 7.5 * 2.0, -2.0 + 7.5 * 2.0]);
        let one: Vec<f32> = classifier_free(&u, &c, 1.0).unwrap().to_vec1().unwrap();
        assert_eq!(one, vec![3.0, 0.0]);
    }

    #[test]
    fn sds_gradient_on_latents_is_weighted_noise_residual() {
        let dev = Device::Cpu;
        let s = NoiseSchedule::sd15();
        let z = Var::from_tensor(&Tensor::randn(0f32, 1.0, (2, 4, 3, 3), &dev).unwrap()).unwrap();
        let noise = Tensor::randn(0f32, 1.0, (2, 4, 3, 3), &dev).unwrap();
        let pu = Tensor::randn(0f32, 1.0, (2, 4, 3, 3), &dev).unwrap();
        let pc = Tensor::randn(0f32, 1.0, (2, 4, 3, 3), &dev).unwrap();
        let t = 400;
        let terms = sds_on_latents(z.as_tensor(), &noise, t, &s, 50.0, |_, _| Ok((pu.clone(), pc.clone()))).unwrap();
        let want = ((classifier_free(&pu, &pc, 50.0).unwrap() - &noise).unwrap() * s.weight(t)).unwrap();
        let g = terms.loss.backward().unwrap();
        let gz = g.get(&z).unwrap();
        // dL/dz = grad / B.
        let diff = ((gz * 2.0).unwrap() - &want).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(diff < 1e-4, "{diff}");
        let loss = terms.loss.to_scalar::<f32>().unwrap() as f64;
        let norm2 = want.sqr().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap() as f64;
        assert!((loss - 0.25 * norm2).abs() < 1e-3 * norm2);
    }

    #[test]
    fn v_prediction_converts_to_epsilon() {
        let dev = Device::Cpu;
        let s = NoiseSchedule { prediction: Prediction::VPrediction, ..NoiseSchedule::sd15() };
        let z = Tensor::randn(0f32, 1.0, (1, 4, 2, 2), &dev).unwrap();
        let eps = Tensor::randn(0f32, 1.0, (1, 4, 2, 2), &dev).unwrap();
        let t = 300;
        let a = s.alpha_bar(t);
        let x_t = s.add_noise(&z, &eps, t).unwrap();
        let v = ((&eps * a.sqrt()).unwrap() - (&z * (1.0 - a).sqrt()).unwrap()).unwrap();
        let back = s.epsilon(&v, &x_t, t).unwrap();
        let d = (back - eps).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d < 1e-5);
    }
}
