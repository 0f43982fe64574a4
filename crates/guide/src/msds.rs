//! MSDS (HumanNorm's multi-step score distillation) for the fine texture stage: the render's
//! latent is noised to t ∈ [500, 510], a few DDIM steps of the (ControlNet-conditioned,
//! classifier-free guided) denoiser bring it back to t = 0, and the decoded image becomes a
//! fixed target that the render follows under L1 + a perceptual loss. As in StrandHead's
//! strand-texture-fine stage, the views come from a fixed camera set and each view keeps its
//! target until a step that is a multiple of `refresh_every` (`per_editing_step`) visits it.
//!
//! This module holds the network-independent parts: the options, the DDIM loop over any
//! noise predictor ([`ddim_to_x0`]), the target cache, the request a
//! [`Guidance::multi_step_target`](crate::Guidance::multi_step_target) answers (HumanNorm's
//! implementation: [`crate::humannorm::HumanNormGuidance`], feature `diffusion`) and the image
//! loss [`MsdsLoss`] (L1, plus VGG features when the user supplies VGG weights).

use crate::guidance::ImageBatch;
use crate::sds::{classifier_free, NoiseSchedule};
use crate::vgg::VggFeatures;
use crate::GuideError;
use candle_core::{DType, Device, Result as CResult, Tensor, Var};
use strandhead_render::ViewWord;

/// Settings of MSDS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MsdsOptions {
    /// Inclusive range of the noising timestep (HumanNorm: [500, 510]).
    pub t_min: usize,
    pub t_max: usize,
    /// DDIM steps from t back to 0 (HumanNorm: about 21).
    pub ddim_steps: usize,
    /// Optimisation steps a view keeps its target.
    pub refresh_every: usize,
    pub l1_weight: f64,
    pub perceptual_weight: f64,
}

impl Default for MsdsOptions {
    fn default() -> Self {
        Self { t_min: 500, t_max: 510, ddim_steps: 21, refresh_every: 10, l1_weight: 1.0, perceptual_weight: 1.0 }
    }
}

impl MsdsOptions {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), GuideError> {
        if self.t_min > self.t_max || self.ddim_steps == 0 || self.refresh_every == 0 {
            return Err(GuideError::Input(format!(
                "MSDS options {self:?}: need t_min <= t_max, ddim_steps >= 1, refresh_every >= 1"
            )));
        }
        if !(self.l1_weight >= 0.0 && self.perceptual_weight >= 0.0) {
            return Err(GuideError::Input(format!("MSDS loss weights {self:?} must be >= 0")));
        }
        Ok(())
    }
}

/// The DDIM timesteps from `t0` down to 0 in `steps` steps (t0 first, strictly decreasing,
/// the last one > 0 is followed by the clean estimate).
pub fn ddim_timesteps(t0: usize, steps: usize) -> Vec<usize> {
    let steps = steps.clamp(1, t0.max(1));
    let mut ts: Vec<usize> = (0..steps).map(|i| t0 - (i * t0) / steps).collect();
    ts.dedup();
    ts
}

/// One deterministic DDIM step (η = 0, diffusers' `DDIMScheduler.step`): the clean estimate
/// x̂0 = (x_t − √(1−ᾱ_t) ε)/√ᾱ_t and x_prev = √ᾱ_prev x̂0 + √(1−ᾱ_prev) ε; `prev = None`
/// returns x̂0 itself as the next sample. Returns (x_prev, x̂0).
pub fn ddim_step(
    schedule: &NoiseSchedule,
    x: &Tensor,
    eps: &Tensor,
    t: usize,
    prev: Option<usize>,
) -> CResult<(Tensor, Tensor)> {
    let a = schedule.alpha_bar(t);
    let x0 = ((x - (eps * (1.0 - a).sqrt())?)? / a.sqrt())?;
    let next = match prev {
        Some(tn) => {
            let an = schedule.alpha_bar(tn);
            ((&x0 * an.sqrt())? + (eps * (1.0 - an).sqrt())?)?
        }
        None => x0.clone(),
    };
    Ok((next, x0))
}

/// Deterministic DDIM (η = 0) from `x_t` at `t0` to the clean latent estimate, with
/// classifier-free guidance `scale` over `predict`'s (unconditional, conditional) outputs.
pub fn ddim_to_x0(
    schedule: &NoiseSchedule,
    x_t: &Tensor,
    t0: usize,
    steps: usize,
    scale: f64,
    mut predict: impl FnMut(&Tensor, usize) -> CResult<(Tensor, Tensor)>,
) -> CResult<Tensor> {
    let ts = ddim_timesteps(t0, steps);
    let mut x = x_t.detach();
    let mut x0 = x.clone();
    for (i, &t) in ts.iter().enumerate() {
        let (u, c) = predict(&x, t)?;
        let eps = classifier_free(&schedule.epsilon(&u, &x, t)?, &schedule.epsilon(&c, &x, t)?, scale)?;
        // The next timestep (0 after the last: the clean estimate itself).
        let (next, clean) = ddim_step(schedule, &x, &eps, t, ts.get(i + 1).copied())?;
        x0 = clean;
        x = next;
    }
    Ok(x0.detach())
}

/// A request for a target image.
pub struct TargetRequest<'a> {
    /// The current render (sRGB in [0, 1]).
    pub image: &'a ImageBatch,
    /// The normal map of the same view (ControlNet condition).
    pub control: &'a ImageBatch,
    pub view: ViewWord,
    pub prompt: &'a str,
    pub step: usize,
}

/// MSDS targets, one per key: a view index of a fixed camera set (StrandHead's fine stage:
/// each of its views keeps its edited image until a refresh step), or a refresh block of
/// randomly drawn views (only the current block's target is kept).
pub struct TargetCache {
    refresh_every: usize,
    targets: std::collections::BTreeMap<usize, ImageBatch>,
    /// How many targets were made.
    pub made: usize,
}

impl TargetCache {
    pub fn new(refresh_every: usize) -> Self {
        Self { refresh_every, targets: Default::default(), made: 0 }
    }

    /// The target of `key`, made by `make` when there is none yet or `refresh` is set;
    /// `keep_others = false` drops every other key's target (the per-block mode).
    pub fn get_or_make(
        &mut self,
        key: usize,
        refresh: bool,
        keep_others: bool,
        make: impl FnOnce() -> Result<ImageBatch, GuideError>,
    ) -> Result<ImageBatch, GuideError> {
        if !keep_others {
            self.targets.retain(|k, _| *k == key);
        }
        if !refresh {
            if let Some(t) = self.targets.get(&key) {
                return Ok(t.clone());
            }
        }
        let t = make()?;
        self.made += 1;
        self.targets.insert(key, t.clone());
        Ok(t)
    }

    /// Steps a target lives.
    pub fn refresh_every(&self) -> usize {
        self.refresh_every
    }

    /// How many targets are held.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether no target is held.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }
}

/// The MSDS image loss: `l1_weight · mean|x − y| + perceptual_weight · P(x, y)`, P = mean
/// squared difference of channel-normalised VGG features after each pooling block (LPIPS'
/// form without its learned per-channel weights). Without VGG weights the loss is L1 only.
pub struct MsdsLoss {
    pub l1_weight: f64,
    pub perceptual_weight: f64,
    vgg: Option<VggFeatures>,
}

impl MsdsLoss {
    /// L1 only.
    pub fn l1(opts: &MsdsOptions) -> Self {
        Self { l1_weight: opts.l1_weight, perceptual_weight: 0.0, vgg: None }
    }

    /// L1 + perceptual with the VGG weights `vgg`.
    pub fn with_vgg(opts: &MsdsOptions, vgg: VggFeatures) -> Self {
        Self { l1_weight: opts.l1_weight, perceptual_weight: opts.perceptual_weight, vgg: Some(vgg) }
    }

    /// Whether the perceptual term is active.
    pub fn has_perceptual(&self) -> bool {
        self.vgg.is_some() && self.perceptual_weight > 0.0
    }

    /// The loss of `image` against `target` and its gradient with respect to `image`.
    pub fn evaluate(&self, image: &ImageBatch, target: &ImageBatch) -> Result<(f64, Vec<f32>), GuideError> {
        if (image.batch, image.height, image.width) != (target.batch, target.height, target.width) {
            return Err(GuideError::Input(format!(
                "MSDS target {}x{}x{} differs from the render {}x{}x{}",
                target.batch, target.height, target.width, image.batch, image.height, image.width
            )));
        }
        let n = image.data.len() as f64;
        let mut value = 0.0f64;
        let mut grad = vec![0.0f32; image.data.len()];
        if self.l1_weight > 0.0 {
            let w = self.l1_weight / n;
            for (g, (x, y)) in grad.iter_mut().zip(image.data.iter().zip(&target.data)) {
                let d = x - y;
                value += self.l1_weight * d.abs() as f64 / n;
                *g += (w as f32)
                    * if d > 0.0 {
                        1.0
                    } else if d < 0.0 {
                        -1.0
                    } else {
                        0.0
                    };
            }
        }
        if let (Some(vgg), true) = (&self.vgg, self.perceptual_weight > 0.0) {
            let dev = vgg.device().clone();
            let dt = vgg.dtype();
            let shape = (image.batch, image.height, image.width, 3);
            let x = Var::from_tensor(&Tensor::from_slice(&image.data, shape, &dev)?.to_dtype(dt)?)?;
            let y = Tensor::from_slice(&target.data, shape, &dev)?.to_dtype(dt)?;
            let fx = vgg.features(&x.as_tensor().permute((0, 3, 1, 2))?)?;
            let fy = vgg.features(&y.permute((0, 3, 1, 2))?)?;
            let mut p: Option<Tensor> = None;
            for (a, b) in fx.iter().zip(&fy) {
                let d = (unit_channels(a)? - unit_channels(&b.detach())?)?.sqr()?.mean_all()?;
                p = Some(match p {
                    Some(s) => (s + d)?,
                    None => d,
                });
            }
            if let Some(p) = p {
                let p = (p * self.perceptual_weight)?;
                value += p.to_dtype(DType::F64)?.to_scalar::<f64>()?;
                let gs = p.backward()?;
                if let Some(g) = gs.get(x.as_tensor()) {
                    let g: Vec<f32> = g.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
                    for (a, b) in grad.iter_mut().zip(g) {
                        *a += b;
                    }
                }
            }
        }
        Ok((value, grad))
    }
}

/// Features divided by their norm over the channels at each pixel (LPIPS' normalisation).
fn unit_channels(f: &Tensor) -> CResult<Tensor> {
    let norm = (f.sqr()?.sum_keepdim(1)? + 1e-10)?.sqrt()?;
    f.broadcast_div(&norm)
}

/// A device-independent helper: an image batch as a (B, 3, H, W) tensor.
pub fn image_tensor(images: &ImageBatch, device: &Device, dtype: DType) -> CResult<Tensor> {
    Tensor::from_slice(&images.data, (images.batch, images.height, images.width, 3), device)?
        .to_dtype(dtype)?
        .permute((0, 3, 1, 2))?
        .contiguous()
}

/// (B, 3, H, W) tensor → image batch, values clamped to [0, 1].
pub fn tensor_image(t: &Tensor) -> Result<ImageBatch, GuideError> {
    let (b, _, h, w) = t.dims4()?;
    let v: Vec<f32> = t.clamp(0.0, 1.0)?.permute((0, 2, 3, 1))?.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
    ImageBatch::new(b, h, w, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ddim_timesteps_descend_from_t0() {
        let ts = ddim_timesteps(505, 21);
        assert_eq!(ts[0], 505);
        assert_eq!(ts.len(), 21);
        assert!(ts.windows(2).all(|w| w[1] < w[0]));
        assert!(*ts.last().unwrap() > 0 && *ts.last().unwrap() <= 505 / 21 + 1);
        assert_eq!(ddim_timesteps(3, 10), vec![3, 2, 1]);
    }

    /// With a denoiser that predicts the exact noise for a known clean latent, DDIM from any
    /// noised latent returns that latent (for any CFG scale, since both branches agree).
    #[test]
    fn ddim_with_an_exact_denoiser_recovers_the_clean_latent() {
        let dev = Device::Cpu;
        let s = NoiseSchedule::sd15();
        let x0 = Tensor::randn(0f32, 1.0, (1, 4, 4, 4), &dev).unwrap();
        let eps = Tensor::randn(0f32, 1.0, (1, 4, 4, 4), &dev).unwrap();
        let x_t = s.add_noise(&x0, &eps, 505).unwrap();
        let exact = |x: &Tensor, t: usize| {
            let a = s.alpha_bar(t);
            let e = ((x - (&x0 * a.sqrt())?)? / (1.0 - a).sqrt())?;
            Ok((e.clone(), e))
        };
        let out = ddim_to_x0(&s, &x_t, 505, 21, 7.5, exact).unwrap();
        let d = (out - &x0).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d < 1e-3, "{d}");
    }

    #[test]
    fn l1_gradient_is_the_scaled_sign() {
        let a = ImageBatch::single(1, 2, vec![0.1, 0.5, 0.9, 0.2, 0.2, 0.2]).unwrap();
        let b = ImageBatch::single(1, 2, vec![0.2, 0.5, 0.1, 0.2, 0.4, 0.0]).unwrap();
        let loss = MsdsLoss::l1(&MsdsOptions::default());
        let (v, g) = loss.evaluate(&a, &b).unwrap();
        assert!((v - (0.1 + 0.8 + 0.2 + 0.2) / 6.0).abs() < 1e-6);
        let w = 1.0 / 6.0;
        assert_eq!(g, vec![-w, 0.0, w, 0.0, -w, w]);
        let c = ImageBatch::single(2, 1, vec![0.0; 6]).unwrap();
        assert!(loss.evaluate(&a, &c).is_err());
    }

    #[test]
    fn cache_keeps_a_target_per_block() {
        let mut c = TargetCache::new(10);
        let img = |v: f32| ImageBatch::single(1, 1, vec![v; 3]).unwrap();
        // Per block: only the current block's target is kept.
        assert_eq!(c.get_or_make(0, false, false, || Ok(img(0.1))).unwrap(), img(0.1));
        assert_eq!(c.get_or_make(0, false, false, || Ok(img(0.9))).unwrap(), img(0.1));
        assert_eq!(c.get_or_make(1, false, false, || Ok(img(0.5))).unwrap(), img(0.5));
        assert_eq!((c.made, c.len()), (2, 1));
        // Per view of a fixed set: every view keeps its own until a refresh.
        assert_eq!(c.get_or_make(7, false, true, || Ok(img(0.3))).unwrap(), img(0.3));
        assert_eq!(c.get_or_make(1, false, true, || Ok(img(0.8))).unwrap(), img(0.5));
        assert_eq!(c.get_or_make(7, true, true, || Ok(img(0.6))).unwrap(), img(0.6));
        assert_eq!((c.made, c.len()), (4, 2));
    }
}
