//! The hair texture stage of `generate`, between the pipeline and the outputs. Its schedule
//! is the config's `[texture]` section (strandhead_pipeline::config::TextureConfig); the
//! `--texture-*` flags override it.
//!
//! - Diffusion mode (`--guidance humannorm --weights DIR`): the strand-aware texture field of
//!   strandhead-guide is optimised on the final guide strands with ControlNet SDS
//!   (`texture.coarse_steps`, paper 2000) and then MSDS (`texture.fine_steps`, paper 5000;
//!   L1 + VGG perceptual with `--vgg DIR`, L1 only otherwise), and every dense strand's
//!   root/tip colour is read from the field.
//! - Prior mode (by default; `texture.prior_fit`): the same field is fitted to the melanin
//!   colours of the guide strands (at root and tip, `texture.prior_fit_samples`) and read at
//!   every dense strand, so both modes export the same way and the fit's cost does not grow
//!   with the dense count (it did when it was fitted on the dense strands: 52 s at 60 000);
//!   `--no-texture-field` (or `texture.prior_fit = false`) exports the melanin colours of
//!   the dense strands directly instead.

use anyhow::{Context, Result};
use glam::Vec2;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use strandhead_guide::humannorm::HumanNormGuidance;
use strandhead_guide::texture_stage::{HairTextureStage, TextureStageOptions};
use strandhead_guide::{fit_root_tip, strand_root_tip, MsdsLoss, MsdsOptions, TextureFieldConfig};
use strandhead_pipeline::config::TextureConfig;
use strandhead_pipeline::{Generated, Progress, StrandColour};

/// The texture-stage flags (flattened into `generate` and `batch`); each overrides its key of
/// the config's `[texture]` section.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct TextureArgs {
    /// Diffusion mode: ControlNet SDS steps of the hair texture (texture.coarse_steps; paper 2000).
    #[arg(long)]
    pub texture_coarse: Option<usize>,
    /// Diffusion mode: MSDS steps after the coarse texture (texture.fine_steps; paper 5000).
    #[arg(long)]
    pub texture_fine: Option<usize>,
    /// Adam learning rate of the texture field (texture.lr; 0.01).
    #[arg(long)]
    pub texture_lr: Option<f64>,
    /// Folder with VGG16 weights (vgg16.safetensors or model.safetensors, torchvision names)
    /// for MSDS's perceptual loss; without it MSDS uses L1 only.
    #[arg(long, value_name = "DIR")]
    pub vgg: Option<PathBuf>,
    /// Prior mode: fit the strand-aware texture field to the melanin colours of every dense
    /// strand and export the field's colours, as the diffusion mode does (texture.prior_fit).
    /// On by default (texture.prior_fit = true); this flag forces it on over a config file.
    #[arg(long, conflicts_with = "no_texture_field")]
    pub texture_field: bool,
    /// Prior mode: skip the texture-field fit and export the melanin colours directly
    /// (texture.prior_fit = false); saves ≈ 4 s.
    #[arg(long)]
    pub no_texture_field: bool,
}

/// Applies the flags to the config's `[texture]` section (flags win), then checks it.
pub fn apply_flags(t: &mut TextureConfig, a: &TextureArgs) -> Result<()> {
    if let Some(v) = a.texture_coarse {
        t.coarse_steps = v;
    }
    if let Some(v) = a.texture_fine {
        t.fine_steps = v;
    }
    if let Some(v) = a.texture_lr {
        t.lr = v;
    }
    if a.texture_field {
        t.prior_fit = true;
    }
    if a.no_texture_field {
        t.prior_fit = false;
    }
    t.validate().map_err(|e| {
        let flag = [("coarse_steps", "--texture-coarse"), ("fine_steps", "--texture-fine"), ("lr", "--texture-lr")]
            .iter()
            .find(|(k, _)| e.starts_with(&format!("texture.{k} ")))
            .map_or(String::new(), |(_, f)| format!(" (set by --config or {f})"));
        anyhow::anyhow!("configuration: {e}{flag}")
    })
}

/// The field sizes of `t`, seeded with the run's seed.
pub fn field_config(t: &TextureConfig, seed: u64) -> TextureFieldConfig {
    TextureFieldConfig {
        levels: t.field_levels,
        features: t.field_features,
        log2_table: t.field_log2_table,
        base_resolution: t.field_base_resolution,
        max_resolution: t.field_max_resolution,
        frequencies: t.field_frequencies,
        hidden: t.field_hidden,
        seed,
    }
}

/// MSDS's settings from `t`.
pub fn msds_options(t: &TextureConfig) -> MsdsOptions {
    MsdsOptions {
        t_min: t.msds_t_min,
        t_max: t.msds_t_max,
        ddim_steps: t.msds_ddim_steps,
        refresh_every: t.msds_refresh_every,
        l1_weight: t.l1_weight,
        perceptual_weight: t.vgg_weight,
    }
}

/// The prior-mode fit's result: the field's colours of every strand and their error against
/// the melanin colours (per channel, root and tip).
pub struct PriorFit {
    pub field: strandhead_guide::TextureField,
    pub colours: Vec<strandhead_guide::RootTip>,
    pub mean_error: f64,
    pub max_error: f32,
}

/// Fits the texture field to `melanin` on every strand (`t.prior_fit_samples` points from
/// root to tip, `t.prior_fit_steps` Adam steps) and reads it back at the same points.
pub fn fit_prior(
    field: &TextureFieldConfig,
    t: &TextureConfig,
    strands: &strandhead_geom::StrandSet,
    uv: &[Vec2],
    melanin: &[strandhead_guide::RootTip],
) -> Result<PriorFit> {
    let device = strandhead_guide::Device::Cpu;
    let samples = t.prior_fit_samples;
    let (f, _) = fit_root_tip(field, strands, uv, melanin, samples, t.prior_fit_steps, t.lr, &device)
        .context("fitting the texture field to the melanin colours")?;
    let colours = strand_root_tip(&f, strands, uv, samples)?;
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
    Ok(PriorFit { field: f, colours, mean_error, max_error })
}

/// Runs the texture stage `o` asks for on `g` (replacing `g.colours`), timing it as "texture".
pub fn run(
    g: &mut Generated,
    o: &super::generate::GenerateOptions,
    config: &strandhead_pipeline::Config,
    prompt: &str,
    progress: &mut dyn Progress,
    cancel: &AtomicBool,
) -> Result<()> {
    let t = &config.texture;
    let diffusion = o.guidance.diffusion()?;
    if diffusion.is_none() && !t.prior_fit {
        return Ok(());
    }
    let Some(dense) = g.dense.as_ref() else {
        return Ok(());
    };
    let t0 = Instant::now();
    let dense_uv: Vec<Vec2> = dense.roots.iter().map(|r| r.uv).collect();
    let cfg = field_config(t, o.seed);
    let colours: Vec<strandhead_guide::RootTip> = match diffusion {
        None => {
            progress.start("texture", 1);
            // The guides' melanin colours, drawn as the dense strands' are (same model, same
            // seed), so the field sees the groom's colour statistics.
            let melanin: Vec<strandhead_guide::RootTip> =
                strandhead_pipeline::ColourModel::new(&g.spec.hair.color, &config.colour)
                    .strands(g.guides.strands.num_strands(), o.seed)
                    .iter()
                    .map(|c| (c.root, c.tip))
                    .collect();
            let guide_uv: Vec<Vec2> = g.guides.roots.iter().map(|r| r.uv).collect();
            let mut fit = fit_prior(&cfg, t, &g.guides.strands, &guide_uv, &melanin)?;
            progress.step(
                1,
                &format!(
                    "texture field vs the guides' melanin colours: mean |error| {:.4}, max {:.4}",
                    fit.mean_error, fit.max_error
                ),
            );
            fit.colours = strand_root_tip(&fit.field, &dense.strands, &dense_uv, t.prior_fit_samples)?;
            fit.colours
        }
        Some(d) => {
            let msds = msds_options(t);
            let guidance = HumanNormGuidance::texture(&d.weights, &d.options)
                .with_context(|| format!("--weights {}: loading the texture models", d.weights.display()))?;
            let loss = match &o.texture.vgg {
                Some(dir) => {
                    let vgg = strandhead_guide::vgg::VggFeatures::load(dir, &d.options.device, d.options.dtype)
                        .with_context(|| format!("--vgg {}", dir.display()))?;
                    MsdsLoss::with_vgg(&msds, vgg)
                }
                None => {
                    if t.fine_steps > 0 {
                        eprintln!(
                            "generate: warning: no --vgg weights, so MSDS uses L1 only (the paper adds a VGG perceptual loss)"
                        );
                    }
                    MsdsLoss::l1(&msds)
                }
            };
            let skin = g.head.skin_srgb.map(strandhead_io::srgb_to_linear);
            let guide_uv: Vec<Vec2> = g.guides.roots.iter().map(|r| r.uv).collect();
            let opts = TextureStageOptions {
                head_albedo: skin,
                field: cfg,
                learning_rate: t.lr,
                sides: t.sides,
                radius_scale: t.radius_scale as f32,
                render_size: (t.resolution > 0).then_some(t.resolution),
                coarse_steps: t.coarse_steps,
                fine_steps: t.fine_steps,
                msds,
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
            let total = t.coarse_steps + t.fine_steps;
            progress.start("texture", total);
            stage
                .run(&loss, |s, r| {
                    if s % 10 == 0 || s + 1 == total {
                        let phase = if s < t.coarse_steps { "SDS" } else { "MSDS" };
                        progress.step(s + 1, &format!("{phase} loss {:.4}", r.loss));
                    }
                    !cancel.load(Ordering::Relaxed)
                })
                .context("texture stage")?;
            if cancel.load(Ordering::Relaxed) {
                anyhow::bail!("interrupted");
            }
            strand_root_tip(stage.field(), &dense.strands, &dense_uv, t.samples_per_strand)?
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

    /// The field fitted to the pipeline's melanin colours reproduces every strand's root and
    /// tip colour (linear RGB): a brown groom (colours 0.02–0.2, small per-strand variation)
    /// and a grey one (a seeded mix of white and pigmented strands, the hardest case: the
    /// field must carry per-strand jumps of ~0.5 between neighbouring roots). Measured on 2000
    /// strands, 2 samples, 60 steps: brown mean 0.0004 / max 0.0038, grey 0.027 / 0.127.
    #[test]
    fn prior_fit_matches_the_melanin_colours() {
        let n = 2000;
        let strands = strandhead_render::shapes::groom_on_ellipsoid(
            Vec3::new(0.0, 1.7, 0.0),
            Vec3::new(0.08, 0.11, 0.1),
            n,
            20,
            2,
        );
        let uv: Vec<Vec2> = (0..n).map(|i| Vec2::new((i % 50) as f32 / 49.0, (i / 50) as f32 / 39.0)).collect();
        let t = TextureConfig::default();
        for (prompt, mean_bound, max_bound) in
            [("A woman with long brown hair", 0.002, 0.01), ("A man with short gray hair", 0.04, 0.2)]
        {
            let spec = strandhead_spec::parse_prompt(prompt).unwrap();
            let model = strandhead_pipeline::ColourModel::new(&spec.hair.color, &Default::default());
            let melanin: Vec<strandhead_guide::RootTip> = model.strands(n, 7).iter().map(|c| (c.root, c.tip)).collect();
            let fit = fit_prior(&field_config(&t, 0), &t, &strands, &uv, &melanin).unwrap();
            assert_eq!(fit.colours.len(), n);
            eprintln!("{prompt}: prior fit mean |error| {:.4}, max {:.4}", fit.mean_error, fit.max_error);
            assert!(
                fit.mean_error < mean_bound && fit.max_error < max_bound,
                "{prompt}: mean {} max {}",
                fit.mean_error,
                fit.max_error
            );
        }
    }

    /// Contract: the [texture] defaults are the texture stage's own defaults (and today's
    /// flag defaults), so a run without a config file is the paper's schedule.
    #[test]
    fn texture_config_defaults_are_the_stage_defaults() {
        let t = TextureConfig::default();
        let stage = TextureStageOptions::for_scalp_area(0.03);
        assert_eq!(field_config(&t, 0), TextureFieldConfig::default());
        assert_eq!(msds_options(&t), MsdsOptions::default());
        assert_eq!((t.coarse_steps, t.fine_steps, t.sides), (stage.coarse_steps, stage.fine_steps, stage.sides));
        assert_eq!((t.lr, t.radius_scale as f32, t.resolution), (stage.learning_rate, stage.radius_scale, 0));
        assert!(stage.render_size.is_none() && t.prior_fit);
    }

    fn options(config: Option<PathBuf>, texture: TextureArgs) -> super::super::generate::GenerateOptions {
        super::super::generate::GenerateOptions { config, texture, ..Default::default() }
    }

    /// A config file's [texture] section sets the schedule, the --texture-* flags override
    /// it, and unknown keys or bad values are errors naming the key (or the flag).
    #[test]
    fn texture_schedule_comes_from_the_config_file_and_flags_override_it() {
        use super::super::generate::effective_config;
        let dir = std::env::temp_dir().join(format!("strandhead-texture-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            p
        };
        let good = write(
            "good.toml",
            "[texture]\ncoarse_steps = 30\nfine_steps = 70\nmsds_refresh_every = 5\nvgg_weight = 0.5\nfield_hidden = 32\nprior_fit = true\n",
        );
        let c = effective_config(&options(Some(good.clone()), TextureArgs::default())).unwrap().texture;
        assert_eq!((c.coarse_steps, c.fine_steps, c.msds_refresh_every, c.field_hidden), (30, 70, 5, 32));
        assert_eq!((c.vgg_weight, c.prior_fit, c.lr), (0.5, true, 0.01));
        assert_eq!(msds_options(&c).refresh_every, 5);
        let flags = TextureArgs { texture_coarse: Some(3), texture_lr: Some(0.2), ..Default::default() };
        let c = effective_config(&options(Some(good), flags)).unwrap().texture;
        assert_eq!((c.coarse_steps, c.fine_steps, c.lr), (3, 70, 0.2));
        // No file: the defaults (prior fit on); --no-texture-field switches it off, and
        // --texture-field back on over a file that switched it off.
        let c = effective_config(&options(None, TextureArgs::default())).unwrap().texture;
        assert_eq!(c, TextureConfig::default());
        assert!(c.prior_fit);
        let off = TextureArgs { no_texture_field: true, ..Default::default() };
        assert!(!effective_config(&options(None, off)).unwrap().texture.prior_fit);
        let no_fit = write("nofit.toml", "[texture]\nprior_fit = false\n");
        let on = TextureArgs { texture_field: true, ..Default::default() };
        assert!(effective_config(&options(Some(no_fit.clone()), on)).unwrap().texture.prior_fit);
        assert!(!effective_config(&options(Some(no_fit), TextureArgs::default())).unwrap().texture.prior_fit);
        for (name, text, key) in [
            ("unknown.toml", "[texture]\ncoarse_step = 5\n", "coarse_step"),
            ("refresh.toml", "[texture]\nmsds_refresh_every = 0\n", "texture.msds_refresh_every"),
            ("lr.toml", "[texture]\nlr = -1.0\n", "texture.lr"),
            ("tmin.toml", "[texture]\nmsds_t_min = 700\n", "texture.msds_t_min"),
            ("type.toml", "[texture]\nfine_steps = \"many\"\n", "fine_steps"),
        ] {
            let p = write(name, text);
            let e = format!("{:#}", effective_config(&options(Some(p), TextureArgs::default())).unwrap_err());
            assert!(e.contains(key) && e.contains(name), "{text:?}: {e}");
        }
        let bad_flag = TextureArgs { texture_lr: Some(f64::NAN), ..Default::default() };
        let e = format!("{:#}", effective_config(&options(None, bad_flag)).unwrap_err());
        assert!(e.contains("texture.lr") && e.contains("--texture-lr"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
