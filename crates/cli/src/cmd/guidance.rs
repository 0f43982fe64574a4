//! `generate --guidance DIR`: score distillation from HumanNorm's models (crates/guide)
//! plugged into the pipeline's optimiser hook (crates/pipeline). The two crates do not
//! know each other; this adapter is the only place they meet.

use anyhow::{Context, Result};
use glam::Vec3;
use std::path::Path;
use strandhead_geom::StrandSet;
use strandhead_guide::{HairGeometrySds, HairSdsOptions};
use strandhead_pipeline::GuidanceHook;

/// The SDS adapter seen through the pipeline's hook.
pub struct SdsHook {
    sds: HairGeometrySds,
}

impl GuidanceHook for SdsHook {
    fn add_gradients(&mut self, step: usize, steps: usize, guides: &StrandSet, grad: &mut [Vec3]) -> Result<f64> {
        self.sds.add_gradients(step, steps, guides, grad).with_context(|| format!("score distillation at step {step}"))
    }

    fn name(&self) -> String {
        "humannorm-sds".to_string()
    }
}

/// Loads the models under `weights` (layout in docs/DIFFUSION.md) for `prompt` on the head
/// that the pipeline will build for the same prompt (head building is deterministic, so
/// building it here gives the same mesh the pipeline optimises around).
pub fn load(weights: &Path, prompt: &str, assets: Option<&Path>) -> Result<SdsHook> {
    let spec = strandhead_spec::parse_prompt(prompt).context("reading the prompt")?;
    let assets = strandhead_head::Assets::locate_or_fetch(assets).context("locating the head assets")?;
    let head = strandhead_head::Head::build(&spec.head, &assets).context("building the head for guidance")?;
    let opts = HairSdsOptions::for_scalp_area(head.scalp.area);
    let sds = HairGeometrySds::from_weights(weights, prompt, &head.mesh, opts)
        .with_context(|| format!("--guidance {}: loading the diffusion models", weights.display()))?;
    Ok(SdsHook { sds })
}

/// `strandhead tiny-weights DIR`: writes tiny, randomly initialised stand-ins for the four
/// HumanNorm models in the real diffusers layout, so the `--guidance` path can be checked end
/// to end without the real weights (the results are noise, not guidance).
#[derive(clap::Args)]
pub struct TinyArgs {
    /// Folder to create (must not exist or be empty).
    pub dir: std::path::PathBuf,
    /// Seed of the random weights.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Store the tensors as fp16.
    #[arg(long)]
    pub fp16: bool,
}

pub fn run_tiny(a: TinyArgs) -> Result<()> {
    let opts = strandhead_guide::tiny::TinyOptions { seed: a.seed, fp16: a.fp16, zero_controlnet: false };
    strandhead_guide::tiny::write_tiny_weights(&a.dir, &opts)
        .with_context(|| format!("writing {}", a.dir.display()))?;
    eprintln!("tiny-weights: wrote stand-in models (random, for wiring checks only) → {}", a.dir.display());
    Ok(())
}
