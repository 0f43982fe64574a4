//! The hair texture stage of `generate`, between the pipeline and the outputs.
//!
//! - Diffusion mode (`--guidance humannorm --weights DIR`): the strand-aware texture field of
//!   strandhead-guide is optimised on the final guide strands with ControlNet SDS
//!   (`--texture-coarse`, paper 2000 steps) and then MSDS (`--texture-fine`, paper 5000;
//!   L1 + VGG perceptual with `--vgg DIR`, L1 only otherwise), and every dense strand's
//!   root/tip colour is read from the field.
//! - Prior mode with `--texture-field`: the same field is fitted to the melanin colours of the
//!   dense strands, and the exported colours are the field's, so both modes export the same
//!   way. Without the flag the melanin colours are exported directly (see docs/DIFFUSION.md
//!   for why it is not on by default).

use anyhow::{Context, Result};
use glam::Vec2;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use strandhead_guide::humannorm::HumanNormGuidance;
use strandhead_guide::texture_stage::{HairTextureStage, TextureStageOptions};
use strandhead_guide::{fit_root_tip, strand_root_tip, MsdsLoss, TextureFieldConfig};
use strandhead_pipeline::{Generated, Progress, StrandColour};

/// Samples per strand where the field is read (root/tip by least squares) and fitted.
pub const SAMPLES_PER_STRAND: usize = 8;

/// Adam steps of the prior-mode fit.
pub const PRIOR_FIT_STEPS: usize = 60;

/// At most this many dense strands (evenly spread) are fitted in the prior mode; the field is
/// then read on all of them (the fit costs ~0.3 s per step for 1000 strands on 2 cores).
pub const PRIOR_FIT_STRANDS: usize = 1000;

/// The texture-stage flags (flattened into `generate` and `batch`).
#[derive(clap::Args, Clone, Debug)]
pub struct TextureArgs {
    /// Diffusion mode: ControlNet SDS steps of the hair texture (paper: 2000).
    #[arg(long, default_value_t = 2000)]
    pub texture_coarse: usize,
    /// Diffusion mode: MSDS steps after the coarse texture (paper: 5000).
    #[arg(long, default_value_t = 5000)]
    pub texture_fine: usize,
    /// Folder with VGG16 weights (vgg16.safetensors or model.safetensors, torchvision names)
    /// for MSDS's perceptual loss; without it MSDS uses L1 only.
    #[arg(long, value_name = "DIR")]
    pub vgg: Option<PathBuf>,
    /// Prior mode: fit the strand-aware texture field to the melanin colours and export the
    /// field's colours (as the diffusion mode does).
    #[arg(long)]
    pub texture_field: bool,
}

impl Default for TextureArgs {
    fn default() -> Self {
        Self { texture_coarse: 2000, texture_fine: 5000, vgg: None, texture_field: false }
    }
}

/// The prior-mode fit's result: the field's colours of every strand and their error against
/// the melanin colours (per channel, root and tip).
pub struct PriorFit {
    pub colours: Vec<strandhead_guide::RootTip>,
    pub mean_error: f64,
    pub max_error: f32,
}

/// Fits the texture field to `melanin` on at most [`PRIOR_FIT_STRANDS`] evenly spread strands
/// and reads it back on all of them.
pub fn fit_prior(
    cfg: &TextureFieldConfig,
    strands: &strandhead_geom::StrandSet,
    uv: &[Vec2],
    melanin: &[strandhead_guide::RootTip],
) -> Result<PriorFit> {
    let every = strands.num_strands().div_ceil(PRIOR_FIT_STRANDS).max(1);
    let keep: Vec<usize> = (0..strands.num_strands()).step_by(every).collect();
    let subset = strands.filter(|i, _| i % every == 0);
    let sub_uv: Vec<Vec2> = keep.iter().map(|&i| uv[i]).collect();
    let sub_colours: Vec<strandhead_guide::RootTip> = keep.iter().map(|&i| melanin[i]).collect();
    let device = strandhead_guide::Device::Cpu;
    let (field, _) = fit_root_tip(cfg, &subset, &sub_uv, &sub_colours, SAMPLES_PER_STRAND, PRIOR_FIT_STEPS, &device)
        .context("fitting the texture field to the melanin colours")?;
    let colours = strand_root_tip(&field, strands, uv, SAMPLES_PER_STRAND)?;
    let (mut sum, mut max_error) = (0.0f64, 0.0f32);
    for (f, m) in colours.iter().zip(melanin) {
        for c in 0..3 {
            for e in [(f.0[c] - m.0[c]).abs(), (f.1[c] - m.1[c]).abs()] {
                sum += e as f64;
                max_error = max_error.max(e);
            }
        }
    }
    let mean_error = sum / (6 * colours.len().max(1)) as f64;
    Ok(PriorFit { colours, mean_error, max_error })
}

/// Runs the texture stage `o` asks for on `g` (replacing `g.colours`), timing it as "texture".
pub fn run(
    g: &mut Generated,
    o: &super::generate::GenerateOptions,
    prompt: &str,
    progress: &mut dyn Progress,
    cancel: &AtomicBool,
) -> Result<()> {
    let diffusion = o.guidance.diffusion()?;
    if diffusion.is_none() && !o.texture.texture_field {
        return Ok(());
    }
    let Some(dense) = g.dense.as_ref() else {
        return Ok(());
    };
    let t0 = Instant::now();
    let dense_uv: Vec<Vec2> = dense.roots.iter().map(|r| r.uv).collect();
    let cfg = TextureFieldConfig { seed: o.seed, ..Default::default() };
    let colours: Vec<strandhead_guide::RootTip> = match diffusion {
        None => {
            progress.start("texture", 0);
            let melanin: Vec<strandhead_guide::RootTip> = g.colours.iter().map(|c| (c.root, c.tip)).collect();
            let fit = fit_prior(&cfg, &dense.strands, &dense_uv, &melanin)?;
            progress.step(
                1,
                &format!(
                    "texture field vs melanin colours: mean |error| {:.4}, max {:.4}",
                    fit.mean_error, fit.max_error
                ),
            );
            fit.colours
        }
        Some(d) => {
            let t = &o.texture;
            let guidance = HumanNormGuidance::texture(&d.weights, &d.options)
                .with_context(|| format!("--weights {}: loading the texture models", d.weights.display()))?;
            let loss = match &t.vgg {
                Some(dir) => {
                    let vgg = strandhead_guide::vgg::VggFeatures::load(dir, &d.options.device, d.options.dtype)
                        .with_context(|| format!("--vgg {}", dir.display()))?;
                    MsdsLoss::with_vgg(&Default::default(), vgg)
                }
                None => {
                    if t.texture_fine > 0 {
                        eprintln!(
                            "generate: warning: no --vgg weights, so MSDS uses L1 only (the paper adds a VGG perceptual loss)"
                        );
                    }
                    MsdsLoss::l1(&Default::default())
                }
            };
            let skin = g.head.skin_srgb.map(strandhead_io::srgb_to_linear);
            let guide_uv: Vec<Vec2> = g.guides.roots.iter().map(|r| r.uv).collect();
            let opts = TextureStageOptions {
                head_albedo: skin,
                field: cfg,
                coarse_steps: t.texture_coarse,
                fine_steps: t.texture_fine,
                seed: o.seed,
                ..TextureStageOptions::for_scalp_area(g.head.scalp.area)
            };
            let mut stage = HairTextureStage::new(
                Box::new(guidance),
                prompt,
                &g.head.mesh,
                &g.guides.strands,
                &guide_uv,
                opts,
                &d.options.device,
            )
            .context("setting up the texture stage")?;
            let total = t.texture_coarse + t.texture_fine;
            progress.start("texture", total);
            stage
                .run(&loss, |s, r| {
                    if s % 10 == 0 || s + 1 == total {
                        let phase = if s < t.texture_coarse { "SDS" } else { "MSDS" };
                        progress.step(s + 1, &format!("{phase} loss {:.4}", r.loss));
                    }
                    !cancel.load(Ordering::Relaxed)
                })
                .context("texture stage")?;
            if cancel.load(Ordering::Relaxed) {
                anyhow::bail!("interrupted");
            }
            strand_root_tip(stage.field(), &dense.strands, &dense_uv, SAMPLES_PER_STRAND)?
        }
    };
    g.colours = colours.into_iter().map(|(root, tip)| StrandColour { root, tip }).collect();
    let s = t0.elapsed().as_secs_f64();
    progress.finish("texture", s);
    g.report.timings_s.insert("texture".to_string(), s);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The field fitted to the pipeline's melanin colours of a brown groom reproduces every
    /// strand's root and tip colour within a mean absolute error of 0.003 (linear RGB; the
    /// colours themselves are 0.02–0.2) and a worst error of 0.02.
    #[test]
    fn prior_fit_matches_the_melanin_colours() {
        let spec = strandhead_spec::parse_prompt("A woman with long brown hair").unwrap();
        let model = strandhead_pipeline::ColourModel::new(&spec.hair.color, &Default::default());
        let n = 200;
        let melanin: Vec<strandhead_guide::RootTip> = model.strands(n, 7).iter().map(|c| (c.root, c.tip)).collect();
        let strands = strandhead_render::shapes::groom_on_ellipsoid(
            Vec3::new(0.0, 1.7, 0.0),
            Vec3::new(0.08, 0.11, 0.1),
            n,
            20,
            2,
        );
        let uv: Vec<Vec2> = (0..n).map(|i| Vec2::new((i % 20) as f32 / 19.0, (i / 20) as f32 / 9.0)).collect();
        let fit = fit_prior(&TextureFieldConfig::default(), &strands, &uv, &melanin).unwrap();
        assert_eq!(fit.colours.len(), n);
        eprintln!("prior fit: mean |error| {:.4}, max {:.4}", fit.mean_error, fit.max_error);
        assert!(fit.mean_error < 0.003 && fit.max_error < 0.02, "mean {} max {}", fit.mean_error, fit.max_error);
    }
}
