//! `strandhead eval OUT_DIR`: recomputes a generate folder's `metrics` from its files
//! alone (strandhead_folder::read::evaluate) and compares them with the metrics
//! report.json claims.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use strandhead_folder::read::{claimed_metrics, evaluate};

#[derive(clap::Args)]
pub struct Args {
    /// A folder written by `strandhead generate`.
    pub dir: PathBuf,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// Print only the metrics JSON (no verdict line on stderr).
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

pub fn run(a: Args) -> Result<()> {
    if !a.dir.is_dir() {
        bail!("{} is not a folder", a.dir.display());
    }
    let assets = strandhead_head::Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
    let m = evaluate(&a.dir, &assets)?;
    println!("{}", serde_json::to_string_pretty(&m)?);
    match claimed_metrics(&a.dir) {
        Some(c) if c == m => {
            if !a.quiet {
                eprintln!("eval: metrics match report.json")
            }
        }
        Some(c) => bail!(
            "eval: recomputed metrics differ from report.json's:\n  report: {}\n  files:  {}",
            serde_json::to_string(&c)?,
            serde_json::to_string(&m)?
        ),
        None => {
            if !a.quiet {
                eprintln!("eval: no report.json metrics to compare with")
            }
        }
    }
    Ok(())
}
