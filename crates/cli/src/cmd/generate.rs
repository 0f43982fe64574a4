//! `strandhead generate "<prompt>" -o OUT_DIR`: the product's main command. Runs the
//! pipeline (crates/pipeline) and writes the output folder atomically: spec.json, head.obj,
//! head.json, scalp.obj, hair_guides.data, hair.data, hair.usda, hair.ply, preview.png,
//! turntable.gif, config.toml, nst.safetensors, report.json.
//!
//! Checkpoints for `--resume` live in a hidden folder beside OUT_DIR (`.NAME.partial`),
//! removed once the output folder is complete.

use anyhow::{bail, Context, Result};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use strandhead_io::{ColorSpace, Groom, StrandColors, UsdMesh, UsdOptions, VertexColors};
use strandhead_pipeline::{Checkpoint, Config, Generated, GuidanceHook, Hooks, Progress, Request};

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
    /// Dense strands (overrides dense.strands; default 10000).
    #[arg(long)]
    pub dense: Option<usize>,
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
    let probe =
        crate::outdir::Staging::new(&a.out).with_context(|| format!("-o {}: cannot write there", a.out.display()))?;
    drop(probe);
    let assets = strandhead_head::Assets::locate_or_fetch(o.assets.as_deref()).context("locating the head assets")?;
    let ck_dir = checkpoint_dir(&a.out)?;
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
    let mut progress = make_progress(o.quiet);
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
    super::texture::run(&mut g, o, &cfg.texture, &a.prompt, progress.as_mut(), cancel)?;
    let staging = crate::outdir::Staging::new(&a.out)?;
    write_outputs(staging.path(), &mut g, &cfg, !o.no_turntable, progress.as_mut(), cancel)?;
    if cancel.load(Ordering::Relaxed) {
        bail!("interrupted; nothing was written to {} (continue with --resume)", a.out.display());
    }
    staging.commit()?;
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

/// `.NAME.partial` beside the output folder.
fn checkpoint_dir(out: &Path) -> Result<PathBuf> {
    let name = out.file_name().with_context(|| format!("-o {}: not a folder name", out.display()))?;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok(parent.join(format!(".{}.partial", name.to_string_lossy())))
}

/// Writes every output of a finished run into `dir` (a staging folder), the report last
/// (with the time the writing took). `edit`, `transfer` and `simulate` can write the same
/// layout through this.
pub fn write_outputs(
    dir: &Path,
    g: &mut Generated,
    cfg: &Config,
    turntable: bool,
    progress: &mut dyn Progress,
    cancel: &AtomicBool,
) -> Result<()> {
    let mut stage = |name: &str,
                     f: &mut dyn FnMut() -> Result<()>,
                     timings: &mut std::collections::BTreeMap<String, f64>|
     -> Result<()> {
        if cancel.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        progress.start(name, 0);
        let t = Instant::now();
        f()?;
        let s = t.elapsed().as_secs_f64();
        progress.finish(name, s);
        timings.insert(name.to_string(), s);
        Ok(())
    };
    let mut timings = std::mem::take(&mut g.report.timings_s);
    let empty = strandhead_geom::StrandSet::new();
    let dense = g.dense.as_ref().map_or(&empty, |d| &d.strands);
    let linear: Vec<[f32; 3]> = g.colours.iter().map(|c| c.mean()).collect();
    stage(
        "write",
        &mut || {
            super::head::write_head_files(dir, &g.spec.prompt, &g.head, &g.spec.decisions, &g.spec.ignored)?;
            let w = |name: &str, bytes: &[u8]| -> Result<()> {
                strandhead_io::write_atomic(&dir.join(name), bytes).with_context(|| format!("writing {name}"))
            };
            w("spec.json", (serde_json::to_string_pretty(&g.spec)? + "\n").as_bytes())?;
            w("config.toml", cfg.to_toml().as_bytes())?;
            strandhead_io::write_strands(dir.join("hair_guides.data"), &g.guides.strands)
                .context("writing hair_guides.data")?;
            strandhead_io::write_strands(dir.join("hair.data"), dense).context("writing hair.data")?;
            if let Some(nst) = &g.nst {
                nst.save(&dir.join("nst.safetensors")).context("writing nst.safetensors")?;
            }
            let mut groom = Groom::new(dense.clone());
            if !linear.is_empty() {
                groom.colors = Some(StrandColors { rgb: linear.clone(), space: ColorSpace::Linear });
            }
            groom.root_uv = g.dense.as_ref().map(|d| d.roots.iter().map(|r| r.uv.to_array()).collect());
            let skin = vec![g.head.skin_srgb; g.head.mesh.positions.len()];
            let head_mesh = UsdMesh {
                name: "Head",
                mesh: &g.head.mesh,
                normals: Some(&g.head.normals),
                colors: Some(VertexColors { rgb: &skin, space: ColorSpace::Srgb }),
            };
            strandhead_io::write_usda_scene(
                dir.join("hair.usda"),
                Some(&head_mesh),
                Some(&groom),
                &UsdOptions::default(),
            )
            .context("writing hair.usda")?;
            strandhead_io::write_groom(dir.join("hair.ply"), &groom).context("writing hair.ply")?;
            Ok(())
        },
        &mut timings,
    )?;
    let o = &cfg.output;
    stage(
        "preview",
        &mut || {
            let (scene, c, r) = subset_scene(g, dense, o.preview_strands)?;
            let views = [(0.0, 0.0), (90.0, 0.0), (180.0, 0.0), (-90.0, 0.0)];
            let imgs = super::render::shaded_views(&scene, c, r, &views, o.preview_size)?;
            strandhead_render::image::Image::grid(&imgs, 4)?
                .save_png(&dir.join("preview.png"))
                .context("writing preview.png")?;
            Ok(())
        },
        &mut timings,
    )?;
    if turntable && o.turntable_frames > 0 {
        stage(
            "turntable",
            &mut || {
                let (scene, c, r) = subset_scene(g, dense, o.turntable_strands)?;
                let n = o.turntable_frames;
                let views: Vec<(f32, f32)> = (0..n).map(|k| (360.0 * k as f32 / n as f32, 8.0)).collect();
                let imgs = super::render::shaded_views(&scene, c, r, &views, o.turntable_size)?;
                strandhead_render::image::save_gif(
                    &imgs,
                    (200 / n.max(1)).clamp(4, 50) as u16,
                    &dir.join("turntable.gif"),
                )
                .context("writing turntable.gif")?;
                Ok(())
            },
            &mut timings,
        )?;
    }
    g.report.timings_s = timings;
    let text = serde_json::to_string_pretty(&g.report)? + "\n";
    strandhead_io::write_atomic(&dir.join("report.json"), text.as_bytes()).context("writing report.json")?;
    Ok(())
}

/// The head and an evenly spread subset of at most `max` dense strands (every k-th), with
/// their root→tip colours; the renderer thickens strands as their number drops.
fn subset_scene(
    g: &Generated,
    dense: &strandhead_geom::StrandSet,
    max: usize,
) -> Result<(strandhead_render::scene::Scene, glam::Vec3, f32)> {
    let n = dense.num_strands();
    let step = n.div_ceil(max.max(1)).max(1);
    let keep: Vec<usize> = (0..n).step_by(step).collect();
    let mut sub = strandhead_geom::StrandSet::with_capacity(keep.len(), keep.len() * 100);
    for &i in &keep {
        sub.push_strand(dense.strand(i));
    }
    let pick = |f: fn(&strandhead_pipeline::StrandColour) -> [f32; 3]| -> Vec<[f32; 3]> {
        keep.iter().filter_map(|&i| g.colours.get(i)).map(f).collect()
    };
    super::render::hair_scene(&g.head.mesh, g.head.skin_srgb, &sub, &pick(|c| c.root), &pick(|c| c.tip))
}

/// Bars on a terminal, plain lines otherwise, nothing with --quiet.
pub fn make_progress(quiet: bool) -> Box<dyn Progress> {
    if quiet {
        Box::new(strandhead_pipeline::Silent)
    } else if std::io::stderr().is_terminal() {
        Box::new(Bars { bar: None })
    } else {
        Box::new(Lines { total: 0, last: 0 })
    }
}

struct Bars {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress for Bars {
    fn start(&mut self, stage: &str, total: usize) {
        let bar = if total > 0 {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template("{prefix:>9} [{bar:30}] {pos}/{len} eta {eta} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b
        } else {
            let b = indicatif::ProgressBar::new_spinner();
            b.enable_steady_tick(std::time::Duration::from_millis(120));
            b
        };
        bar.set_prefix(stage.to_string());
        self.bar = Some(bar);
    }
    fn step(&mut self, done: usize, message: &str) {
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
            b.set_message(message.to_string());
        }
    }
    fn finish(&mut self, stage: &str, seconds: f64) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        eprintln!("{stage:>9} done in {seconds:.1} s");
    }
}

struct Lines {
    total: usize,
    last: usize,
}

impl Progress for Lines {
    fn start(&mut self, stage: &str, total: usize) {
        self.total = total;
        self.last = 0;
        if total > 0 {
            eprintln!("generate: {stage}: {total} steps");
        }
    }
    fn step(&mut self, done: usize, message: &str) {
        // About ten lines per stage.
        if self.total > 0 && (done * 10 / self.total > self.last * 10 / self.total || done == self.total) {
            eprintln!("generate:   {done}/{} {message}", self.total);
        }
        self.last = done;
    }
    fn finish(&mut self, stage: &str, seconds: f64) {
        eprintln!("generate: {stage} done in {seconds:.1} s");
    }
}
