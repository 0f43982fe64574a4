//! `strandhead eval OUT_DIR`: recomputes a generate folder's `metrics` from its files
//! alone — the head rebuilt from head.json's attributes (deterministic), the hair spec from
//! spec.json, the guides from hair_guides.data, L_bbox's box from report.json — and
//! compares them with the metrics report.json claims.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use strandhead_pipeline::metrics::{measure_guides, BoxBounds, Metrics};

#[derive(clap::Args)]
pub struct Args {
    /// A folder written by `strandhead generate`.
    pub dir: PathBuf,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
}

fn read_json(dir: &std::path::Path, name: &str) -> Result<serde_json::Value> {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", p.display()))
}

/// The metrics of a folder, from its files.
pub fn evaluate(dir: &std::path::Path, assets: Option<&std::path::Path>) -> Result<Metrics> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let head_json = read_json(dir, "head.json")?;
    let head_spec: strandhead_spec::head_words::HeadSpec =
        serde_json::from_value(head_json.get("attributes").cloned().context("head.json has no \"attributes\"")?)
            .context("head.json: \"attributes\" is not a head spec")?;
    let spec: strandhead_spec::Spec =
        serde_json::from_value(read_json(dir, "spec.json")?).context("spec.json: not a strandhead spec")?;
    let bbox: Option<BoxBounds> = match read_json(dir, "report.json") {
        Ok(r) => r.get("bbox").cloned().and_then(|b| serde_json::from_value(b).ok()),
        Err(_) => None,
    };
    let p = dir.join("hair_guides.data");
    let guides = strandhead_io::read_strands(&p).with_context(|| format!("reading {}", p.display()))?;
    let assets = strandhead_head::Assets::locate_or_fetch(assets).context("locating the head assets")?;
    let head = strandhead_head::Head::build(&head_spec, &assets).context("rebuilding the head from head.json")?;
    Ok(measure_guides(&head, &guides, &spec.hair, bbox.as_ref()))
}

pub fn run(a: Args) -> Result<()> {
    let m = evaluate(&a.dir, a.assets.as_deref())?;
    println!("{}", serde_json::to_string_pretty(&m)?);
    let claimed: Option<Metrics> = read_json(&a.dir, "report.json")
        .ok()
        .and_then(|r| r.get("metrics").cloned())
        .and_then(|v| serde_json::from_value(v).ok());
    match claimed {
        Some(c) if c == m => eprintln!("eval: metrics match report.json"),
        Some(c) => bail!(
            "eval: recomputed metrics differ from report.json's:\n  report: {}\n  files:  {}",
            serde_json::to_string(&c)?,
            serde_json::to_string(&m)?
        ),
        None => eprintln!("eval: no report.json metrics to compare with"),
    }
    Ok(())
}
