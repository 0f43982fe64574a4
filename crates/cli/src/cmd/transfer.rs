//! `strandhead transfer HAIR_DIR --to HEAD_DIR_OR_PROMPT -o OUT_DIR`: moves a groom onto
//! another head (by scalp UV and root frames, then a short L_colli / L_face / L_ori fit) and
//! writes a folder with the same layout as `generate`.

use anyhow::{Context, Result};
use std::path::PathBuf;
use strandhead_edit::{transfer, Groom, TransferOptions};
use strandhead_head::Head;

#[derive(clap::Args)]
pub struct Args {
    /// The folder whose hair moves (written by generate / edit / transfer).
    pub hair_dir: PathBuf,
    /// The new head: a folder with head.json, or a prompt ("a child", "an elderly woman").
    #[arg(long = "to")]
    pub to: String,
    /// Output folder (written atomically).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Adam steps of the fit to the new skull.
    #[arg(long, default_value_t = 150)]
    pub steps: usize,
    /// Folder with the unpacked head assets (default: $STRANDHEAD_ASSETS, the cache, or fetch).
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

pub fn run(a: Args) -> Result<()> {
    if a.steps > 20_000 {
        anyhow::bail!("--steps {}: use at most 20000", a.steps);
    }
    let assets = strandhead_head::Assets::locate_or_fetch(a.assets.as_deref()).context("locating the head assets")?;
    let src = strandhead_folder::ReadFolder::read(&a.hair_dir, &assets)?;
    let to_dir = PathBuf::from(&a.to);
    let (dst_spec, what) = if to_dir.is_dir() {
        (strandhead_folder::read_head_spec(&to_dir)?, format!("the head of {}", to_dir.display()))
    } else {
        let spec = strandhead_spec::parse_prompt(&a.to).map_err(|e| anyhow::anyhow!("--to {:?}: {e:?}", a.to))?;
        (spec.head, format!("the prompt {:?}", a.to))
    };
    let dst = Head::build(&dst_spec, &assets).with_context(|| format!("building {what}"))?;
    let before = strandhead_pipeline::metrics::measure_guides(&src.head, &src.guides, &src.spec.hair, None);
    let groom = Groom::new(&src.head, src.guides, src.spec.hair.color.clone());
    let opts = TransferOptions { steps: a.steps, fringe: src.spec.hair.fringe, ..Default::default() };
    let (moved, rep) = transfer(&src.head, &dst, &groom, &opts)?;
    if !a.quiet {
        eprintln!(
            "transfer: {} strands onto {what}; {} points were inside the new head before the fit, {} moved by the final projection",
            rep.strands, rep.points_inside_before_fit, rep.projected_points
        );
    }
    let mut spec = src.spec;
    spec.head = dst_spec;
    let json =
        serde_json::to_string_pretty(&serde_json::json!({ "from": a.hair_dir, "to": a.to, "transfer": rep }))? + "\n";
    let r = strandhead_pipeline::Regroom {
        spec,
        head: dst,
        groom: &moved,
        dense_count: src.dense_count,
        config: &src.config,
        seed: src.seed,
        metrics_before: before,
        projected_points: rep.projected_points,
        made_by: "transfer",
    };
    super::edit::write_regroomed(&a.out, r, vec![("transfer.json".into(), json)], a.quiet)
}
