//! HumanNorm guidance with candle: the four diffusers folders under `--weights DIR`
//! (`normal-adapted-sd1.5/`, `depth-adapted-sd1.5/`, `normal-aligned-sd1.5/`,
//! `controlnet-normal-sd1.5/`), each model built from its own `config.json`, and SDS on
//! rendered images with the gradient carried back through the VAE encoder and the resize to
//! the pixels.
//!
//! Everything is loaded and checked (configs, tokenizer, every tensor's name, shape and
//! dtype) in the constructors, so a broken folder fails before the first step.

use crate::clip::ClipText;
use crate::config::{self, JsonFile, UNetSpec};
use crate::controlnet::{controlnet_spec, ControlNet};
use crate::guidance::{Guidance, GuidanceOutput, GuidanceRequest, ImageBatch, PassKind};
use crate::resize::resize_bchw;
use crate::sds::{sds_on_latents, NoiseSchedule, TimestepRange};
use crate::tokenizer::ClipTokenizer;
use crate::vae::VaeEncoder;
use crate::weights::{build_error, WeightFile};
use crate::GuideError;
use candle_core::{DType, Device, Tensor, Var};
use candle_transformers::models::stable_diffusion::unet_2d::UNet2DConditionModel;
use candle_transformers::models::stable_diffusion::vae::AutoEncoderKL;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Folder names under the weights directory.
pub const NORMAL_ADAPTED: &str = "normal-adapted-sd1.5";
pub const DEPTH_ADAPTED: &str = "depth-adapted-sd1.5";
pub const NORMAL_ALIGNED: &str = "normal-aligned-sd1.5";
pub const CONTROLNET_NORMAL: &str = "controlnet-normal-sd1.5";

/// Settings of the HumanNorm models.
#[derive(Clone, Debug)]
pub struct HumanNormOptions {
    pub device: Device,
    /// Compute dtype (F32 on CPU; F16 halves GPU memory).
    pub dtype: DType,
    /// CFG scale of the geometry models (paper: 50).
    pub geometry_guidance_scale: f64,
    /// CFG scale of the texture model (paper: 7.5).
    pub texture_guidance_scale: f64,
    /// t range of the geometry passes (normal, depth).
    pub timesteps: TimestepRange,
    /// t range of the colour pass's ControlNet SDS (official: up to 0.98).
    pub texture_timesteps: TimestepRange,
    /// Multiplier of the ControlNet residuals.
    pub controlnet_scale: f64,
    /// The unconditional prompt of CFG.
    pub negative_prompt: String,
    /// Seed of t, the noise ε and the VAE posterior draw (each step draws from its own stream).
    pub seed: u64,
}

impl Default for HumanNormOptions {
    fn default() -> Self {
        Self {
            device: Device::Cpu,
            dtype: DType::F32,
            geometry_guidance_scale: 50.0,
            texture_guidance_scale: 7.5,
            timesteps: TimestepRange::geometry(),
            texture_timesteps: TimestepRange::texture(),
            controlnet_scale: 1.0,
            negative_prompt: String::new(),
            seed: 0,
        }
    }
}

fn build<T>(path: &Path, r: candle_core::Result<T>) -> Result<T, GuideError> {
    r.map_err(|e| build_error(path, e))
}

/// One Stable Diffusion model folder: UNet, VAE encoder, CLIP text encoder, tokenizer and
/// noise schedule, with cached prompt embeddings.
pub struct SdModel {
    pub folder: PathBuf,
    pub unet_spec: UNetSpec,
    unet: UNet2DConditionModel,
    vae: VaeEncoder,
    /// The whole autoencoder, for MSDS's decoding (loaded for the texture model only).
    decoder: Option<AutoEncoderKL>,
    text: ClipText,
    tokenizer: ClipTokenizer,
    pub schedule: NoiseSchedule,
    dtype: DType,
    device: Device,
    embeddings: BTreeMap<String, Tensor>,
    /// What loading noticed but did not refuse (unused tensors, a VAE `sample_size` that
    /// differs from the UNet's latent size, a size other than SD 1.5's).
    pub notes: Vec<String>,
    /// Render side: the UNet's `sample_size` (latent side) × the VAE's downscale.
    image_size: usize,
}

impl SdModel {
    /// Loads the diffusers folder `folder` (the VAE's encoder half only).
    pub fn load(folder: &Path, device: &Device, dtype: DType) -> Result<Self, GuideError> {
        Self::load_with(folder, device, dtype, false)
    }

    /// Loads `folder`; `decoder` also loads (and checks) the VAE's decoder, which MSDS needs.
    pub fn load_with(folder: &Path, device: &Device, dtype: DType, decoder: bool) -> Result<Self, GuideError> {
        if !folder.is_dir() {
            return Err(GuideError::Missing { path: folder.to_path_buf(), what: "a diffusers model folder".into() });
        }
        // Configs and tokenizer first (cheap), then the weights.
        let unet_cfg = JsonFile::read(&folder.join("unet/config.json"), "the UNet config")?;
        let unet_spec = config::unet_spec(&unet_cfg)?;
        let vae_cfg = JsonFile::read(&folder.join("vae/config.json"), "the VAE config")?;
        let vae_spec = config::vae_spec(&vae_cfg)?;
        let clip_cfg = JsonFile::read(&folder.join("text_encoder/config.json"), "the text encoder config")?;
        let clip_spec = config::clip_spec(&clip_cfg)?;
        let sched_path = folder.join("scheduler/scheduler_config.json");
        let schedule = config::noise_schedule(&JsonFile::read(&sched_path, "the scheduler config")?)?;
        let tokenizer = ClipTokenizer::from_folder(&folder.join("tokenizer"))?;
        if unet_spec.config.cross_attention_dim != clip_spec.hidden_size {
            return Err(GuideError::malformed(
                &unet_cfg.path,
                format!(
                    "cross_attention_dim {} differs from the text encoder's hidden_size {}",
                    unet_spec.config.cross_attention_dim, clip_spec.hidden_size
                ),
            ));
        }
        if unet_spec.in_channels != vae_spec.config.latent_channels {
            return Err(GuideError::malformed(
                &unet_cfg.path,
                format!(
                    "in_channels {} differs from the VAE's latent_channels {}",
                    unet_spec.in_channels, vae_spec.config.latent_channels
                ),
            ));
        }
        let image_size = unet_spec.sample_size * vae_spec.downscale();
        let mut notes = Vec::new();
        if vae_spec.sample_size != image_size {
            // Some VAE folders (fine-tuned VAEs swapped in) carry another sample_size; the
            // UNet's latent size decides what the pipeline renders.
            notes.push(format!(
                "{}: sample_size {} differs from the UNet's {} latents × {} = {image_size}; rendering at {image_size}²",
                vae_cfg.path.display(),
                vae_spec.sample_size,
                unet_spec.sample_size,
                vae_spec.downscale()
            ));
        }
        if image_size != 512 {
            notes.push(format!(
                "{}: {}² latents × {} = {image_size}² images, not SD 1.5's 64² latents at 512²",
                unet_cfg.path.display(),
                unet_spec.sample_size,
                vae_spec.downscale()
            ));
        }
        let fp16 = dtype == DType::F16;
        let w = WeightFile::find_for(&folder.join("unet"), fp16)?;
        let (vb, unet_used) = WeightFile::open(&w, device)?.tracked(dtype, device);
        let unet = build(
            &w,
            UNet2DConditionModel::new(
                vb,
                unet_spec.in_channels,
                unet_spec.out_channels,
                false,
                unet_spec.config.clone(),
            ),
        )?;
        let w = WeightFile::find_for(&folder.join("vae"), fp16)?;
        let (vb, vae_used) = WeightFile::open(&w, device)?.tracked(dtype, device);
        let vae = build(&w, VaeEncoder::new(vb.clone(), &vae_spec))?;
        let decoder = if decoder {
            Some(build(
                &w,
                AutoEncoderKL::new(vb, vae_spec.in_channels, vae_spec.in_channels, vae_spec.config.clone()),
            )?)
        } else {
            None
        };
        let w = WeightFile::find_for(&folder.join("text_encoder"), fp16)?;
        let (vb, text_used) = WeightFile::open(&w, device)?.tracked(dtype, device);
        let text = build(&w, ClipText::new(vb, &clip_spec))?;
        for used in [&unet_used, &vae_used, &text_used] {
            let mut unused = used.unused();
            if decoder.is_none() && used.path == vae_used.path {
                unused.retain(|n| !n.starts_with("decoder.") && !n.starts_with("post_quant_conv."));
            }
            if !unused.is_empty() {
                notes.push(format!("{}: {} unused tensors: {}", used.path.display(), unused.len(), unused.join(", ")));
            }
        }
        Ok(Self {
            folder: folder.to_path_buf(),
            unet_spec,
            unet,
            vae,
            decoder,
            text,
            tokenizer,
            schedule,
            dtype,
            device: device.clone(),
            embeddings: BTreeMap::new(),
            notes,
            image_size,
        })
    }

    /// Image side the VAE expects.
    pub fn image_size(&self) -> usize {
        self.image_size
    }

    /// The text embedding (1, L, D) of `text`, computed once per distinct text.
    pub fn embed(&mut self, text: &str) -> Result<Tensor, GuideError> {
        if let Some(e) = self.embeddings.get(text) {
            return Ok(e.clone());
        }
        let len = self.text.spec().max_position_embeddings;
        let ids = self.tokenizer.encode(text, len)?;
        let ids = Tensor::from_vec(ids, (1, len), &self.device)?;
        let e = self.text.forward(&ids)?.detach();
        self.embeddings.insert(text.to_string(), e.clone());
        Ok(e)
    }

    /// The tokenizer (for parity checks and diagnostics).
    pub fn tokenizer(&self) -> &ClipTokenizer {
        &self.tokenizer
    }

    /// The text encoder.
    pub fn text_encoder(&self) -> &ClipText {
        &self.text
    }

    /// The VAE encoder half.
    pub fn vae_encoder(&self) -> &VaeEncoder {
        &self.vae
    }

    /// The UNet.
    pub fn unet(&self) -> &UNet2DConditionModel {
        &self.unet
    }

    /// Number of cached embeddings.
    pub fn cached_embeddings(&self) -> usize {
        self.embeddings.len()
    }

    /// Pixels (B, 3, H, W) in [0, 1] → scaled latents, differentiable; `eps` is the posterior
    /// draw (None: the posterior mean).
    pub fn encode(&self, pixels: &Tensor, eps: Option<&Tensor>) -> candle_core::Result<Tensor> {
        let s = self.image_size();
        let x = resize_bchw(pixels, s, s)?;
        let x = ((x * 2.0)? - 1.0)?;
        self.vae.latents(&x, eps)
    }

    /// Scaled latents → pixels (B, 3, S, S) in [0, 1] through the VAE decoder (loaded with
    /// [`SdModel::load_with`]).
    pub fn decode(&self, z: &Tensor) -> Result<Tensor, GuideError> {
        let d = self
            .decoder
            .as_ref()
            .ok_or_else(|| GuideError::Input(format!("{}: the VAE decoder was not loaded", self.folder.display())))?;
        let x = d.decode(&(z / self.vae.spec().scaling_factor)?)?;
        Ok(((x + 1.0)? * 0.5)?.clamp(0.0, 1.0)?)
    }

    /// The latent shape for a batch of `b`.
    pub fn latent_shape(&self, b: usize) -> (usize, usize, usize, usize) {
        let s = self.image_size() / self.vae.spec().downscale();
        (b, self.vae.spec().config.latent_channels, s, s)
    }

    /// The UNet's (unconditional, conditional) outputs at x_t; `control` adds ControlNet residuals.
    pub fn predict(
        &self,
        x_t: &Tensor,
        t: usize,
        uncond: &Tensor,
        cond: &Tensor,
        control: Option<(&ControlNet, &Tensor, f64)>,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        let b = x_t.dims4()?.0;
        let x_in = Tensor::cat(&[x_t, x_t], 0)?;
        let text = Tensor::cat(&[uncond.repeat((b, 1, 1))?, cond.repeat((b, 1, 1))?], 0)?;
        let out = match control {
            None => self.unet.forward(&x_in, t as f64, &text)?,
            Some((net, image, scale)) => {
                let image = Tensor::cat(&[image, image], 0)?;
                let r = net.forward(&x_in, t as f64, &text, &image, scale)?;
                self.unet.forward_with_additional_residuals(&x_in, t as f64, &text, Some(&r.down), Some(&r.mid))?
            }
        };
        let parts = out.chunk(2, 0)?;
        Ok((parts[0].clone(), parts[1].clone()))
    }
}

/// Loads the ControlNet folder `dir` (config.json + weights; the `.fp16` variant first when
/// `dtype` is F16); returns the network and what loading noticed (unused tensors by name).
pub fn load_controlnet(dir: &Path, device: &Device, dtype: DType) -> Result<(ControlNet, Vec<String>), GuideError> {
    if !dir.is_dir() {
        return Err(GuideError::Missing { path: dir.to_path_buf(), what: "the ControlNet folder".into() });
    }
    let cfg = JsonFile::read(&dir.join("config.json"), "the ControlNet config")?;
    let spec = controlnet_spec(&cfg)?;
    let w = WeightFile::find_for(dir, dtype == DType::F16)?;
    let (vb, used) = WeightFile::open(&w, device)?.tracked(dtype, device);
    let net = build(&w, ControlNet::new(vb, &spec))?;
    let unused = used.unused();
    let mut notes = Vec::new();
    if !unused.is_empty() {
        notes.push(format!("{}: {} unused tensors: {}", w.display(), unused.len(), unused.join(", ")));
    }
    Ok((net, notes))
}

/// Standard normal samples from a seeded stream (Box–Muller).
pub fn seeded_normal(rng: &mut impl Rng, n: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(n + 1);
    while out.len() < n {
        let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = rng.gen();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        out.push((r * a.cos()) as f32);
        out.push((r * a.sin()) as f32);
    }
    out.truncate(n);
    out
}

/// Images (B, H, W, 3) as a leaf variable and its (B, 3, H, W) view.
fn pixels_var(images: &ImageBatch, device: &Device, dtype: DType) -> candle_core::Result<(Var, Tensor)> {
    let t =
        Tensor::from_slice(&images.data, (images.batch, images.height, images.width, 3), device)?.to_dtype(dtype)?;
    let v = Var::from_tensor(&t)?;
    let chw = v.as_tensor().permute((0, 3, 1, 2))?;
    Ok((v, chw))
}

/// One SDS evaluation with explicit randomness (t, ε, posterior draw); the building block of
/// [`HumanNormGuidance`] and of the gradient tests.
pub struct SdsDraw {
    pub t: usize,
    pub noise: Tensor,
    pub posterior: Option<Tensor>,
}

impl SdsDraw {
    /// Draws t from `range` and ε, posterior noise from `rng`.
    pub fn sample(
        model: &SdModel,
        b: usize,
        range: &TimestepRange,
        step: usize,
        steps: usize,
        rng: &mut impl Rng,
    ) -> candle_core::Result<Self> {
        let t = range.sample(step, steps, model.schedule.len(), rng);
        let shape = model.latent_shape(b);
        let n = shape.0 * shape.1 * shape.2 * shape.3;
        let mk = |v: Vec<f32>| Tensor::from_vec(v, shape, &model.device)?.to_dtype(model.dtype);
        let noise = mk(seeded_normal(rng, n))?;
        let posterior = Some(mk(seeded_normal(rng, n))?);
        Ok(Self { t, noise, posterior })
    }
}

/// SDS of `images` under `model`: returns the loss value and dL/dimages (images' layout).
#[allow(clippy::too_many_arguments)]
pub fn sds_images(
    model: &SdModel,
    images: &ImageBatch,
    uncond: &Tensor,
    cond: &Tensor,
    guidance_scale: f64,
    draw: &SdsDraw,
    control: Option<(&ControlNet, &ImageBatch, f64)>,
) -> Result<(f64, Vec<f32>), GuideError> {
    let control_t = match control {
        Some((net, img, scale)) => {
            let (b, _, lh, lw) = model.latent_shape(images.batch);
            if img.batch != b {
                return Err(GuideError::Input(format!("control batch {} differs from image batch {b}", img.batch)));
            }
            let s = net.spec().downscale();
            let (_, c) = pixels_var(img, &model.device, model.dtype)?;
            Some((net, resize_bchw(&c.detach(), lh * s, lw * s)?, scale))
        }
        None => None,
    };
    sds_images_with(model, images, guidance_scale, draw, |x_t, t| {
        model.predict(x_t, t, uncond, cond, control_t.as_ref().map(|(n, i, s)| (*n, i, *s)))
    })
}

/// [`sds_images`] with any noise predictor (x_t, t) → (unconditional, conditional) outputs:
/// the pixel → resize → VAE → SDS → backward chain, shared by the UNet path and tests.
pub fn sds_images_with(
    model: &SdModel,
    images: &ImageBatch,
    guidance_scale: f64,
    draw: &SdsDraw,
    predict: impl FnOnce(&Tensor, usize) -> candle_core::Result<(Tensor, Tensor)>,
) -> Result<(f64, Vec<f32>), GuideError> {
    let (var, chw) = pixels_var(images, &model.device, model.dtype)?;
    let z = model.encode(&chw, draw.posterior.as_ref())?;
    let terms = sds_on_latents(&z, &draw.noise, draw.t, &model.schedule, guidance_scale, predict)?;
    let loss = terms.loss.to_dtype(DType::F64)?.to_scalar::<f64>()?;
    let grads = terms.loss.backward()?;
    let g = grads
        .get(var.as_tensor())
        .ok_or_else(|| GuideError::Input("the SDS loss does not depend on the images".into()))?;
    let grad: Vec<f32> = g.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
    Ok((loss, grad))
}

/// HumanNorm's SDS guidance: normal pass → normal-adapted model, depth pass → depth-adapted
/// model (CFG 50), colour pass → normal-aligned model + normal ControlNet (CFG 7.5).
pub struct HumanNormGuidance {
    normal: Option<SdModel>,
    depth: Option<SdModel>,
    colour: Option<(SdModel, ControlNet)>,
    opts: HumanNormOptions,
    control_notes: Vec<String>,
}

impl HumanNormGuidance {
    /// The geometry models (normal- and depth-adapted) from the weights directory `dir`.
    pub fn geometry(dir: &Path, opts: &HumanNormOptions) -> Result<Self, GuideError> {
        Self::load(dir, opts, true, false)
    }

    /// The texture model (normal-aligned + ControlNet).
    pub fn texture(dir: &Path, opts: &HumanNormOptions) -> Result<Self, GuideError> {
        Self::load(dir, opts, false, true)
    }

    /// All four folders.
    pub fn all(dir: &Path, opts: &HumanNormOptions) -> Result<Self, GuideError> {
        Self::load(dir, opts, true, true)
    }

    fn load(dir: &Path, opts: &HumanNormOptions, geometry: bool, texture: bool) -> Result<Self, GuideError> {
        if !dir.is_dir() {
            return Err(GuideError::Missing {
                path: dir.to_path_buf(),
                what: "the HumanNorm weights directory".into(),
            });
        }
        opts.timesteps.validate()?;
        opts.texture_timesteps.validate()?;
        let (dev, dt) = (&opts.device, opts.dtype);
        let (normal, depth) = if geometry {
            (
                Some(SdModel::load(&dir.join(NORMAL_ADAPTED), dev, dt)?),
                Some(SdModel::load(&dir.join(DEPTH_ADAPTED), dev, dt)?),
            )
        } else {
            (None, None)
        };
        let mut control_notes = Vec::new();
        let colour = if texture {
            let m = SdModel::load_with(&dir.join(NORMAL_ALIGNED), dev, dt, true)?;
            let (net, notes) = load_controlnet(&dir.join(CONTROLNET_NORMAL), dev, dt)?;
            if net.spec().unet.config.cross_attention_dim != m.unet_spec.config.cross_attention_dim {
                return Err(GuideError::malformed(
                    dir.join(CONTROLNET_NORMAL).join("config.json"),
                    "cross_attention_dim differs from the normal-aligned UNet's",
                ));
            }
            control_notes = notes;
            Some((m, net))
        } else {
            None
        };
        Ok(Self { normal, depth, colour, opts: opts.clone(), control_notes })
    }

    /// The prompt the model sees: prompt + pass suffix + `", only head"` + view suffix, as
    /// StrandHead's prompt processor writes it for head cameras (`"{s}, only head, left side
    /// view"`).
    pub fn full_prompt(prompt: &str, kind: PassKind, view: strandhead_render::ViewWord) -> String {
        format!("{prompt}{}, only head{}", kind.prompt_suffix(), view.suffix())
    }

    fn rng(&self, step: usize, kind: PassKind) -> rand_chacha::ChaCha8Rng {
        let k = match kind {
            PassKind::Normal => 1u64,
            PassKind::Depth => 2,
            PassKind::Colour => 3,
        };
        rand_chacha::ChaCha8Rng::seed_from_u64(
            self.opts.seed ^ (step as u64).wrapping_mul(0xA076_1D64_78BD_642F) ^ k.wrapping_mul(0xE703_7ED1_A0B4_28DB),
        )
    }
}

impl Guidance for HumanNormGuidance {
    fn guide(&mut self, req: &GuidanceRequest<'_>) -> Result<GuidanceOutput, GuideError> {
        let mut rng = self.rng(req.step, req.kind);
        let text = Self::full_prompt(req.prompt, req.kind, req.view);
        let neg = self.opts.negative_prompt.clone();
        let (model, net, scale) = match req.kind {
            PassKind::Normal => (self.normal.as_mut(), None, self.opts.geometry_guidance_scale),
            PassKind::Depth => (self.depth.as_mut(), None, self.opts.geometry_guidance_scale),
            PassKind::Colour => match self.colour.as_mut() {
                Some((m, n)) => (Some(m), Some(&*n), self.opts.texture_guidance_scale),
                None => (None, None, 0.0),
            },
        };
        let model = model.ok_or_else(|| GuideError::Input(format!("no model loaded for the {:?} pass", req.kind)))?;
        let control = match (net, req.control) {
            (Some(n), Some(c)) => Some((n, c, self.opts.controlnet_scale)),
            (Some(_), None) => return Err(GuideError::Input("the colour pass needs the normal map as control".into())),
            _ => None,
        };
        let uncond = model.embed(&neg)?;
        let cond = model.embed(&text)?;
        let range = if req.kind == PassKind::Colour { &self.opts.texture_timesteps } else { &self.opts.timesteps };
        let draw = SdsDraw::sample(model, req.images.batch, range, req.step, req.steps, &mut rng)?;
        let (loss, grad) = sds_images(model, req.images, &uncond, &cond, scale, &draw, control)?;
        Ok(GuidanceOutput { loss, grad, timestep: draw.t })
    }

    /// MSDS target: the render's latent noised to t ∈ [t_min, t_max], `ddim_steps` DDIM steps
    /// of the normal-aligned UNet with the ControlNet (CFG at the texture scale) back to t = 0,
    /// decoded and resized to the render's size.
    fn multi_step_target(
        &mut self,
        req: &crate::msds::TargetRequest<'_>,
        opts: &crate::msds::MsdsOptions,
    ) -> Result<Option<ImageBatch>, GuideError> {
        opts.validate()?;
        let mut rng = self.rng(req.step ^ 0x5eed_0000, PassKind::Colour);
        let text = Self::full_prompt(req.prompt, PassKind::Colour, req.view);
        let neg = self.opts.negative_prompt.clone();
        let (scale, cscale) = (self.opts.texture_guidance_scale, self.opts.controlnet_scale);
        let Some((model, net)) = self.colour.as_mut() else {
            return Ok(None);
        };
        let uncond = model.embed(&neg)?;
        let cond = model.embed(&text)?;
        let b = req.image.batch;
        if req.control.batch != b {
            return Err(GuideError::Input(format!("control batch {} differs from image batch {b}", req.control.batch)));
        }
        let (_, _, lh, lw) = model.latent_shape(b);
        let ds = net.spec().downscale();
        let control =
            resize_bchw(&crate::msds::image_tensor(req.control, &model.device, model.dtype)?, lh * ds, lw * ds)?;
        let pixels = crate::msds::image_tensor(req.image, &model.device, model.dtype)?;
        let shape = model.latent_shape(b);
        let n = shape.0 * shape.1 * shape.2 * shape.3;
        let mk = |v: Vec<f32>| Tensor::from_vec(v, shape, &model.device)?.to_dtype(model.dtype);
        let posterior = mk(seeded_normal(&mut rng, n))?;
        let z = model.encode(&pixels, Some(&posterior))?.detach();
        let t0 = rng.gen_range(opts.t_min..=opts.t_max).min(model.schedule.len() - 1);
        let noise = mk(seeded_normal(&mut rng, n))?;
        let x_t = model.schedule.add_noise(&z, &noise, t0)?;
        let model = &*model;
        let x0 = crate::msds::ddim_to_x0(&model.schedule, &x_t, t0, opts.ddim_steps, scale, |x, t| {
            model.predict(x, t, &uncond, &cond, Some((&*net, &control, cscale)))
        })?;
        let img = resize_bchw(&model.decode(&x0)?, req.image.height, req.image.width)?;
        Ok(Some(crate::msds::tensor_image(&img)?))
    }

    /// Every loaded folder's notes (unused tensors by name, sizes other than SD 1.5's).
    fn load_notes(&self) -> Vec<String> {
        let models = [self.normal.as_ref(), self.depth.as_ref(), self.colour.as_ref().map(|c| &c.0)];
        models
            .into_iter()
            .flatten()
            .flat_map(|m| m.notes.iter().cloned())
            .chain(self.control_notes.iter().cloned())
            .collect()
    }

    fn preferred_size(&self) -> usize {
        [self.normal.as_ref(), self.depth.as_ref(), self.colour.as_ref().map(|c| &c.0)]
            .into_iter()
            .flatten()
            .map(SdModel::image_size)
            .max()
            .unwrap_or(512)
    }

    fn name(&self) -> String {
        let mut parts = vec![];
        if self.normal.is_some() {
            parts.push(NORMAL_ADAPTED);
        }
        if self.depth.is_some() {
            parts.push(DEPTH_ADAPTED);
        }
        if self.colour.is_some() {
            parts.push(NORMAL_ALIGNED);
            parts.push(CONTROLNET_NORMAL);
        }
        format!("HumanNorm SDS [{}]", parts.join(", "))
    }
}
