//! Measures the cost of one hair-geometry SDS step on the CPU.
//!
//! `cargo run --profile test -p strandhead-guide --example sds_cost` times, with the tiny
//! random HumanNorm-layout models: loading, one SDS query per pass at 32², and one full
//! `HairGeometrySds::add_gradients` step; plus the render + backward part alone at 512² with
//! 3000 guides × 100 points (the paper's sizes) under an analytic image loss.
//! With `--full` (or `--unet` / `--vae` for one part) it also builds randomly initialised full-size SD 1.5 networks in memory and
//! times the two expensive parts of an SDS query at 512²: the UNet forward (batch 2 for CFG)
//! and the VAE encoder forward + backward.

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use candle_transformers::models::stable_diffusion::unet_2d::{BlockConfig, UNet2DConditionModelConfig};
use glam::Vec3;
use std::time::Instant;
use strandhead_guide::config::VaeSpec;
use strandhead_guide::guidance::{Guidance, GuidanceOutput, GuidanceRequest, PassKind};
use strandhead_guide::humannorm::{HumanNormGuidance, HumanNormOptions};
use strandhead_guide::tiny::{write_tiny_weights, TinyOptions};
use strandhead_guide::vae::VaeEncoder;
use strandhead_guide::{GuideError, HairGeometrySds, HairSdsOptions};
use strandhead_render::shapes::{groom_on_ellipsoid, standin_head};
use strandhead_render::ViewWord;

struct Linear(usize);
impl Guidance for Linear {
    fn guide(&mut self, req: &GuidanceRequest<'_>) -> Result<GuidanceOutput, GuideError> {
        let grad: Vec<f32> = (0..req.images.data.len()).map(|i| ((i % 7) as f32 - 3.0) * 0.1).collect();
        let loss = req.images.data.iter().zip(&grad).map(|(a, b)| (a * b) as f64).sum();
        Ok(GuidanceOutput { loss, grad, timestep: 0 })
    }
    fn preferred_size(&self) -> usize {
        self.0
    }
    fn name(&self) -> String {
        "linear".into()
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let has = |f: &str| args.iter().any(|a| a == f);
    let (unet_part, vae_part) = (has("--full") || has("--unet"), has("--full") || has("--vae"));
    let threads = rayon::current_num_threads();
    println!("threads: {threads}");
    let dir = tempfile::tempdir()?;
    let t = Instant::now();
    write_tiny_weights(dir.path(), &TinyOptions::default())?;
    println!("tiny weights written: {:.0} ms", ms(t));
    let t = Instant::now();
    let mut g = HumanNormGuidance::geometry(dir.path(), &HumanNormOptions::default())?;
    println!("tiny geometry models loaded: {:.0} ms", ms(t));
    let img = strandhead_guide::ImageBatch::single(32, 32, vec![0.4; 32 * 32 * 3])?;
    let mut best = f64::INFINITY;
    for step in 0..6 {
        let t = Instant::now();
        g.guide(&GuidanceRequest {
            images: &img,
            kind: PassKind::Normal,
            control: None,
            view: ViewWord::Front,
            prompt: "a man",
            step,
            steps: 6,
        })?;
        best = best.min(ms(t));
    }
    println!("tiny SDS query (32², CFG batch 2, VAE backward): best of 6 {best:.1} ms");

    let head = standin_head();
    let c = Vec3::new(0.0, 1.72, 0.0);
    let r = Vec3::new(0.078, 0.115, 0.098);
    let guides = groom_on_ellipsoid(c, r, 300, 100, 1);
    let o = HairSdsOptions { render_size: Some(32), ..HairSdsOptions::for_scalp_area(0.035) };
    let mut sds = HairGeometrySds::from_weights(dir.path(), "a man with short hair", &head, o)?;
    let mut grad = vec![Vec3::ZERO; guides.num_points()];
    let mut best = f64::INFINITY;
    for step in 0..4 {
        let t = Instant::now();
        sds.add_gradients(step, 4, &guides, &mut grad)?;
        best = best.min(ms(t));
    }
    println!("tiny add_gradients (300 guides × 100 points, 32², normal + depth): best of 4 {best:.1} ms");

    let guides = groom_on_ellipsoid(c, r, 3000, 100, 1);
    let o = HairSdsOptions { render_size: Some(512), ..HairSdsOptions::for_scalp_area(0.035) };
    let mut lin = HairGeometrySds::new(Box::new(Linear(512)), "x", &head, o)?;
    let mut grad = vec![Vec3::ZERO; guides.num_points()];
    let mut best = f64::INFINITY;
    for step in 0..3 {
        let t = Instant::now();
        lin.add_gradients(step, 3, &guides, &mut grad)?;
        best = best.min(ms(t));
    }
    println!("render + backward only (3000 × 100 guides, 512², normal + depth): best of 3 {best:.0} ms");

    let dev = Device::Cpu;
    if unet_part {
        let block = |c, x| BlockConfig { out_channels: c, use_cross_attn: x, attention_head_dim: 8 };
        let cfg = UNet2DConditionModelConfig {
            blocks: vec![block(320, Some(1)), block(640, Some(1)), block(1280, Some(1)), block(1280, None)],
            cross_attention_dim: 768,
            ..Default::default()
        };
        let vm = VarMap::new();
        let t = Instant::now();
        let unet = candle_transformers::models::stable_diffusion::unet_2d::UNet2DConditionModel::new(
            VarBuilder::from_varmap(&vm, DType::F32, &dev),
            4,
            4,
            false,
            cfg,
        )?;
        let params: usize = vm.all_vars().iter().map(|v| v.elem_count()).sum();
        println!("SD 1.5 UNet built (random, {:.0} M parameters): {:.0} ms", params as f64 / 1e6, ms(t));
        let x = Tensor::randn(0f32, 1.0, (2, 4, 64, 64), &dev)?;
        let text = Tensor::randn(0f32, 1.0, (2, 77, 768), &dev)?;
        let t = Instant::now();
        let y = unet.forward(&x, 500.0, &text)?;
        let _ = y.sum_all()?.to_scalar::<f32>()?;
        println!("SD 1.5 UNet forward, batch 2, 64×64 latents: {:.0} ms", ms(t));
    }
    if vae_part {
        let vae_spec = VaeSpec {
            config: candle_transformers::models::stable_diffusion::vae::AutoEncoderKLConfig {
                block_out_channels: vec![128, 256, 512, 512],
                layers_per_block: 2,
                latent_channels: 4,
                norm_num_groups: 32,
                use_quant_conv: true,
                use_post_quant_conv: true,
            },
            in_channels: 3,
            scaling_factor: 0.18215,
            sample_size: 512,
        };
        let vm = VarMap::new();
        let vae = VaeEncoder::new(VarBuilder::from_varmap(&vm, DType::F32, &dev), &vae_spec)?;
        let px = Var::from_tensor(&Tensor::rand(-1f32, 1.0, (1, 3, 512, 512), &dev)?)?;
        let t = Instant::now();
        let z = vae.latents(px.as_tensor(), None)?;
        let fwd = ms(t);
        let g = z.sqr()?.sum_all()?.backward()?;
        let _ = g.get(px.as_tensor()).map(|g| g.dims().to_vec());
        println!("SD 1.5 VAE encoder at 512²: forward {fwd:.0} ms, forward + backward {:.0} ms", ms(t));
    }
    Ok(())
}
