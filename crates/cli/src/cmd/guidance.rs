//! `generate --guidance humannorm --weights DIR [--device cpu|cuda]`: score distillation from
//! HumanNorm's models (crates/guide) plugged into the pipeline's optimiser hook
//! (crates/pipeline). The two crates do not know each other; this adapter (and
//! `texture.rs` for the texture stage) is where they meet.

use anyhow::{bail, Context, Result};
use glam::Vec3;
use std::path::{Path, PathBuf};
use strandhead_geom::StrandSet;
use strandhead_guide::humannorm::HumanNormOptions;
use strandhead_guide::{HairGeometrySds, HairSdsOptions};
use strandhead_pipeline::GuidanceHook;

/// The guidance names `--guidance` accepts.
pub const GUIDANCE_NAMES: [&str; 1] = ["humannorm"];

/// The diffusion-mode flags (flattened into `generate` and `batch`).
#[derive(clap::Args, Clone, Debug)]
pub struct GuidanceArgs {
    /// Diffusion mode: score distillation from these models (`humannorm`: HumanNorm's SD 1.5
    /// fine-tunes, needs --weights). Adds normal + depth SDS to the hair geometry stage and
    /// runs the texture stage (ControlNet SDS, then MSDS). Without it the run is the prior mode.
    #[arg(long, value_name = "NAME")]
    pub guidance: Option<String>,
    /// Folder holding the models as diffusers folders (normal-adapted-sd1.5/,
    /// depth-adapted-sd1.5/, normal-aligned-sd1.5/, controlnet-normal-sd1.5/; docs/DIFFUSION.md).
    #[arg(long, value_name = "DIR")]
    pub weights: Option<PathBuf>,
    /// Where the diffusion models run: cpu, cuda or cuda:N (cuda needs a build with
    /// `--features cuda`, see docs/DIFFUSION.md).
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

impl Default for GuidanceArgs {
    fn default() -> Self {
        Self { guidance: None, weights: None, device: "cpu".into() }
    }
}

/// What the guidance flags ask for.
pub struct Diffusion {
    pub weights: PathBuf,
    pub options: HumanNormOptions,
}

impl GuidanceArgs {
    /// `None` in the prior mode; the checked weights folder and model options otherwise.
    pub fn diffusion(&self) -> Result<Option<Diffusion>> {
        let Some(name) = &self.guidance else {
            if let Some(w) = &self.weights {
                bail!("--weights {} needs --guidance humannorm", w.display());
            }
            return Ok(None);
        };
        if !GUIDANCE_NAMES.contains(&name.as_str()) {
            if Path::new(name).is_dir() {
                bail!("--guidance takes a model name now: use --guidance humannorm --weights {name}");
            }
            bail!("--guidance {name:?}: unknown guidance (known: {})", GUIDANCE_NAMES.join(", "));
        }
        let Some(weights) = &self.weights else {
            bail!("--guidance {name} needs --weights DIR (the folder with the diffusers models, docs/DIFFUSION.md)");
        };
        let device = strandhead_guide::device_from_name(&self.device).context("--device")?;
        Ok(Some(Diffusion { weights: weights.clone(), options: HumanNormOptions { device, ..Default::default() } }))
    }
}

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

/// Loads the geometry models for `prompt` on the head that the pipeline will build for the
/// same prompt (head building is deterministic, so building it here gives the same mesh the
/// pipeline optimises around).
pub fn load(d: &Diffusion, prompt: &str, assets: Option<&Path>) -> Result<SdsHook> {
    let spec = strandhead_spec::parse_prompt(prompt).context("reading the prompt")?;
    let assets = strandhead_head::Assets::locate_or_fetch(assets).context("locating the head assets")?;
    let head = strandhead_head::Head::build(&spec.head, &assets).context("building the head for guidance")?;
    let opts = HairSdsOptions { humannorm: d.options.clone(), ..HairSdsOptions::for_scalp_area(head.scalp.area) };
    let sds = HairGeometrySds::from_weights(&d.weights, prompt, &head.mesh, opts)
        .with_context(|| format!("--weights {}: loading the diffusion models", d.weights.display()))?;
    Ok(SdsHook { sds })
}

/// The SDS hook the flags ask for (None in the prior mode).
pub fn hook(a: &GuidanceArgs, prompt: &str, assets: Option<&Path>) -> Result<Option<Box<dyn GuidanceHook>>> {
    Ok(match a.diffusion()? {
        Some(d) => Some(Box::new(load(&d, prompt, assets)?)),
        None => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(g: Option<&str>, w: Option<&str>, d: &str) -> GuidanceArgs {
        GuidanceArgs { guidance: g.map(Into::into), weights: w.map(Into::into), device: d.into() }
    }

    #[test]
    fn flags_are_checked() {
        assert!(args(None, None, "cpu").diffusion().unwrap().is_none());
        let e = args(Some("sdxl"), Some("/w"), "cpu").diffusion().err().unwrap().to_string();
        assert!(e.contains("unknown guidance") && e.contains("humannorm"), "{e}");
        let e = args(Some("humannorm"), None, "cpu").diffusion().err().unwrap().to_string();
        assert!(e.contains("--weights"), "{e}");
        let e = args(None, Some("/w"), "cpu").diffusion().err().unwrap().to_string();
        assert!(e.contains("--guidance humannorm"), "{e}");
        let e = format!("{:#}", args(Some("humannorm"), Some("/w"), "tpu").diffusion().err().unwrap());
        assert!(e.contains("--device") && e.contains("cuda"), "{e}");
        assert!(args(Some("humannorm"), Some("/w"), "cpu").diffusion().unwrap().is_some());
        if !cfg!(feature = "cuda") {
            let e = format!("{:#}", args(Some("humannorm"), Some("/w"), "cuda").diffusion().err().unwrap());
            assert!(e.contains("--features cuda") && e.contains("nvcc"), "{e}");
        }
    }
}
