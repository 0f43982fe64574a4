//! `strandhead head "<prompt>" -o OUT_DIR`: the parametric bald head alone, written
//! atomically as one folder (through strandhead-folder): head.obj (metres, skin vertex colours, groups scalp / face /
//! ears / skin / neck_cap / eye_left / eye_right), scalp.obj and head.json (attributes,
//! decisions, target weights, scalp area, bounds, eye positions, landmarks).

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use strandhead_folder::{Contents, WriteOptions};
use strandhead_head::{Assets, FlameOptions, Head};
use strandhead_spec::head_words::HeadSpec;

#[derive(clap::Args)]
pub struct Args {
    /// The prompt, e.g. "An elderly African grandmother with wrinkles". Omit with --spec.
    pub prompt: Option<String>,
    /// Output folder (created; an existing one is replaced only after the new one is complete).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Head attributes as JSON (the `HeadSpec` fields; missing ones take their defaults)
    /// instead of a prompt.
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// A FLAME head model converted to .npz (v_template, f, optional shapedirs + betas, and a
    /// scalp_mask); replaces the MakeHuman head. The prompt or --spec still sets the skin.
    #[arg(long = "head-model", value_name = "FILE.npz")]
    pub head_model: Option<PathBuf>,
    /// Comma-separated FLAME shape coefficients for --head-model (override the file's betas).
    #[arg(long, value_delimiter = ',', requires = "head_model")]
    pub betas: Option<Vec<f32>>,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

pub fn run(a: Args) -> Result<()> {
    let (prompt, spec, decisions, ignored) = match (&a.prompt, &a.spec) {
        (Some(_), Some(_)) => bail!("give either a prompt or --spec FILE, not both"),
        (None, None) if a.head_model.is_some() => (String::new(), HeadSpec::default(), Vec::new(), Vec::new()),
        (None, None) => bail!("give a prompt (e.g. strandhead head \"a woman\" -o out) or --spec FILE"),
        (Some(p), None) => {
            let s = strandhead_spec::parse_prompt(p).context("reading the prompt")?;
            (p.clone(), s.head, s.decisions, s.ignored)
        }
        (None, Some(f)) => {
            let bytes = std::fs::read(f).with_context(|| format!("--spec {}", f.display()))?;
            let spec: HeadSpec =
                serde_json::from_slice(&bytes).with_context(|| format!("--spec {}: not a head spec", f.display()))?;
            (String::new(), spec, Vec::new(), Vec::new())
        }
    };
    let head = match &a.head_model {
        Some(model) => {
            let opts = FlameOptions { spec, betas: a.betas.clone(), ..Default::default() };
            Head::from_flame_npz(model, &opts).with_context(|| format!("--head-model {}", model.display()))?
        }
        None => {
            let assets = Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
            Head::build(&spec, &assets).context("building the head")?
        }
    };
    let contents = Contents {
        written_by: "head",
        prompt: &prompt,
        head: Some(&head),
        decisions: &decisions,
        ignored: &ignored,
        ..Default::default()
    };
    let opts = WriteOptions::default();
    strandhead_folder::write_folder(
        &a.out,
        &contents,
        None,
        &opts,
        &mut strandhead_pipeline::Silent,
        &AtomicBool::new(false),
    )?;
    if a.quiet {
        return Ok(());
    }
    eprintln!(
        "strandhead: head ({} triangles, scalp {:.4} m², crown to chin {:.3} m) → {}",
        head.mesh.faces.len(),
        head.scalp.area,
        head.landmarks.head_height(),
        a.out.display()
    );
    Ok(())
}
