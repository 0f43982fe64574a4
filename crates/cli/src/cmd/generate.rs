//! `strandhead generate "<prompt>" -o OUT_DIR`: the product's main command. Runs the
//! pipeline (crates/pipeline) and the texture stage (cmd/texture.rs), and writes the output
//! folder atomically through strandhead-folder (docs/FORMATS.md lists its files).
//!
//! Checkpoints for `--resume` live in a hidden folder beside OUT_DIR (`.NAME.partial`),
//! removed once the output folder is complete.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use strandhead_folder::{Contents, Staging, WriteOptions};
use strandhead_pipeline::{Checkpoint, Config, Generated, GuidanceHook, Hooks, Request};

/// `strandhead generate`'s arguments: the prompt, the output folder and every run option.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// The prompt, e.g. "A man with short curly black hair".
    pub prompt: String,
    /// Output folder (created; an existing one is replaced only once the new one is complete).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    #[command(flatten)]
    pub opts: GenerateOptions,
}

/// The options of one generate run, shared by `generate` and `batch` (which flattens them,
/// so both commands take the same flags with the same meaning).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct GenerateOptions {
    /// Seed for every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Guide strands (overrides the config's guides.strands; default 3000).
    #[arg(long)]
    pub strands: Option<usize>,
    /// A fixed number of dense strands (overrides dense.strands; by default the count
    /// follows the density, --density).
    #[arg(long, conflicts_with = "density")]
    pub dense: Option<usize>,
    /// Dense strands per cm² of the measured scalp area (overrides dense.per_cm2; default 120).
    #[arg(long, value_name = "PER_CM2")]
    pub density: Option<f64>,
    /// Optimisation iterations (overrides optimise.iterations and, with --guidance, optimise.guided_iterations).
    #[arg(long)]
    pub iters: Option<usize>,
    /// TOML file with any of the pipeline's settings (see docs/GENERATE.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue from the checkpoint an interrupted run of the same prompt/seed/config left
    /// (batch: also skips prompts whose folder already holds a report.json).
    #[arg(long)]
    pub resume: bool,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Skip turntable.gif (saves a few seconds).
    #[arg(long)]
    pub no_turntable: bool,
    /// Skip preview.png (batch runs that only want the data).
    #[arg(long)]
    pub no_preview: bool,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// Diffusion mode: `--guidance humannorm --weights DIR [--device cpu|cuda]` (cmd/guidance.rs).
    #[command(flatten)]
    pub guidance: super::guidance::GuidanceArgs,
    /// The hair texture stage's flags (cmd/texture.rs).
    #[command(flatten)]
    pub texture: super::texture::TextureArgs,
}

/// The SDS hook `opts` asks for with `prompt` (None in the prior mode).
pub fn guidance_hook(opts: &GenerateOptions, prompt: &str) -> Result<Option<Box<dyn GuidanceHook>>> {
    super::guidance::hook(&opts.guidance, prompt, opts.assets.as_deref())
}

pub fn run(a: Args) -> Result<()> {
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        // A second Ctrl-C while the run is winding down is left to the default handler's
        // effect: our handler only sets the flag, the process exits through the error path.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }
    let hook = guidance_hook(&a.opts, &a.prompt)?;
    run_with(&a, hook, &cancel).map(|_| ())
}

/// The effective configuration of a run: the file (if any), then the flags.
pub fn effective_config(a: &GenerateOptions) -> Result<Config> {
    let mut cfg = match &a.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("--config {}: reading", p.display()))?;
            Config::from_toml(&text, &p.display().to_string())?
        }
        None => Config::default(),
    };
    if let Some(s) = a.strands {
        if s == 0 || s > strandhead_pipeline::config::MAX_GUIDES {
            bail!("--strands {s}: use 1..={} guide strands", strandhead_pipeline::config::MAX_GUIDES);
        }
        cfg.guides.strands = s;
    }
    if let Some(d) = a.dense {
        if d == 0 || d > strandhead_pipeline::config::MAX_DENSE {
            bail!("--dense {d}: use 1..={} dense strands", strandhead_pipeline::config::MAX_DENSE);
        }
        cfg.dense.strands = d;
    }
    if let Some(p) = a.density {
        if !(p.is_finite() && p > 0.0 && p <= strandhead_pipeline::config::MAX_DENSE_PER_CM2) {
            bail!("--density {p}: use (0, {}] strands per cm²", strandhead_pipeline::config::MAX_DENSE_PER_CM2);
        }
        cfg.dense.per_cm2 = p;
        cfg.dense.strands = 0;
    }
    if let Some(i) = a.iters {
        if i > strandhead_pipeline::config::MAX_ITERATIONS {
            bail!("--iters {i}: at most {}", strandhead_pipeline::config::MAX_ITERATIONS);
        }
        cfg.optimise.iterations = i;
        cfg.optimise.guided_iterations = i;
    }
    super::texture::apply_flags(&mut cfg.texture, &a.texture)?;
    cfg.validate().map_err(|e| anyhow::anyhow!("configuration: {e}"))?;
    Ok(cfg)
}

/// Runs one prompt into `a.out`; `guidance` is the optional SDS hook (the lead's adapter).
pub fn run_with(a: &Args, guidance: Option<Box<dyn GuidanceHook + '_>>, cancel: &AtomicBool) -> Result<Generated> {
    if a.prompt.trim().is_empty() {
        bail!("the prompt is empty: describe the person and the hair, e.g. \"A man with short curly black hair\"");
    }
    let o = &a.opts;
    let cfg = effective_config(o)?;
    // Fail on an unusable output folder before minutes of work.
    Staging::probe(&a.out)?;
    let assets = strandhead_head::Assets::locate_or_fetch(o.assets.as_deref()).context("locating the head assets")?;
    let ck_dir = strandhead_folder::partial_dir(&a.out)?;
    let ck_path = ck_dir.join("checkpoint.safetensors");
    let resume = if o.resume {
        match std::fs::read(&ck_path) {
            Ok(bytes) => Some(
                Checkpoint::from_bytes(&bytes, &ck_path.display().to_string())
                    .map_err(|e| anyhow::anyhow!("--resume: {e}"))?,
            ),
            Err(_) => {
                if !o.quiet {
                    eprintln!(
                        "generate: --resume: no checkpoint at {}; starting from the beginning",
                        ck_path.display()
                    );
                }
                None
            }
        }
    } else {
        None
    };
    let mut progress = crate::progress::make_progress(o.quiet);
    let ck_dir2 = ck_dir.clone();
    let save = move |ck: &Checkpoint| -> Result<(), String> {
        std::fs::create_dir_all(&ck_dir2).map_err(|e| format!("creating {}: {e}", ck_dir2.display()))?;
        let p = ck_dir2.join("checkpoint.safetensors");
        strandhead_io::write_atomic(&p, &ck.to_bytes()?).map_err(|e| format!("writing {}: {e}", p.display()))
    };
    let hooks = Hooks {
        guidance,
        progress: Some(progress.as_mut()),
        checkpoint: Some(Box::new(save)),
        resume,
        cancel: Some(cancel),
    };
    // The pipeline does not run the texture stage: its checkpoint key must not change with the
    // [texture] schedule (config.toml keeps the section).
    let pipeline_cfg = Config { texture: Default::default(), ..cfg.clone() };
    let req = Request { prompt: &a.prompt, seed: o.seed, config: pipeline_cfg, assets: &assets, codec: None };
    let mut g = strandhead_pipeline::generate(req, hooks).map_err(|e| match e {
        strandhead_pipeline::PipelineError::Cancelled => {
            anyhow::anyhow!("interrupted; nothing was written to {} (continue with --resume)", a.out.display())
        }
        e => anyhow::Error::new(e).context("generating"),
    })?;
    super::texture::run(&mut g, o, &cfg, &a.prompt, progress.as_mut(), cancel)?;
    let opts = WriteOptions { output: cfg.output.clone(), preview: !o.no_preview, turntable: !o.no_turntable };
    let mut report = g.report.clone();
    let written = strandhead_folder::write_folder(
        &a.out,
        &Contents::generated(&g, &cfg, "generate"),
        Some(&mut report),
        &opts,
        progress.as_mut(),
        cancel,
    );
    if cancel.load(Ordering::Relaxed) {
        bail!("interrupted; nothing was written to {} (continue with --resume)", a.out.display());
    }
    written?;
    g.report = report;
    let _ = std::fs::remove_dir_all(&ck_dir);
    if !o.quiet {
        let r = &g.report;
        let m = &r.metrics;
        let total: f64 = r.timings_s.values().sum();
        eprintln!(
            "generate: {} ({} guides, {} dense) → {} in {:.1} s; CS_ori {:.3}, C_mean {:.3} (target {:.3}), collision {:.4} %, face {:.3} %; {}",
            r.spec.hair.style.name(),
            m.strands,
            g.dense.as_ref().map_or(0, |d| d.strands.num_strands()),
            a.out.display(),
            total,
            m.cs_ori,
            m.c_mean,
            m.c_target,
            100.0 * m.collision_fraction,
            100.0 * m.face_fraction,
            if r.acceptance.all() { "all checks pass".to_string() } else { format!("checks: {:?}", r.acceptance) }
        );
    }
    Ok(g)
}
