//! `strandhead batch PROMPTS.txt -o DIR [--shard I/N | --shard auto [--shards N]]`: one
//! `generate` folder per prompt of the shard, an index line per finished prompt, and
//! `batch --merge` to combine the shards' indexes (layout and bookkeeping:
//! strandhead_folder::batch; docs/SCALE.md for Slurm and Kubernetes). A failed prompt is
//! recorded and the batch goes on; the exit status says whether all succeeded. A shard run
//! again (after a kill or a requeue) skips the prompts it already finished.

use anyhow::{bail, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use strandhead_folder::batch::{self, Finished, Shard};

/// `strandhead batch`'s arguments: the prompts file, the output folder, the shard, and the
/// same run options as `generate` (applied to every prompt).
#[derive(clap::Args)]
pub struct Args {
    /// Text file, one prompt per line (empty lines and lines starting with # are skipped).
    pub prompts: PathBuf,
    /// Output folder holding one folder per prompt and the indexes.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Run only the prompts with index % N == I (0-based I), or `auto`: I and N from a Slurm
    /// job array (SLURM_ARRAY_TASK_ID / _COUNT / _MIN) or a Kubernetes Indexed Job
    /// (JOB_COMPLETION_INDEX, with N from --shards or STRANDHEAD_SHARDS).
    #[arg(long, default_value = "0/1")]
    pub shard: String,
    /// The shard count for `--shard auto` (Kubernetes: the Job's completions).
    #[arg(long)]
    pub shards: Option<usize>,
    /// Combine the shards' indexes into DIR/index.jsonl and report missing or failed prompts
    /// (runs nothing).
    #[arg(long)]
    pub merge: bool,
    /// Run every prompt of the shard again, also those its index lists as finished.
    #[arg(long)]
    pub redo: bool,
    #[command(flatten)]
    pub opts: super::generate::GenerateOptions,
}

pub fn run(a: Args) -> Result<()> {
    let prompts = batch::read_prompts(&a.prompts)?;
    if a.merge {
        let m = batch::merge(&a.out, &prompts)?;
        for (i, e) in &m.failed {
            eprintln!("batch --merge: prompt {i} failed: {e}");
        }
        if !m.missing.is_empty() {
            eprintln!("batch --merge: {} prompts not run yet: {:?}", m.missing.len(), m.missing);
        }
        eprintln!(
            "batch --merge: {} of {} prompts done, {} failed, {} missing → {}",
            m.ok,
            prompts.len(),
            m.failed.len(),
            m.missing.len(),
            m.path.display()
        );
        if !m.failed.is_empty() || !m.missing.is_empty() {
            bail!("{} prompts failed and {} are missing", m.failed.len(), m.missing.len());
        }
        return Ok(());
    }
    let shard = Shard::parse(&a.shard, a.shards, &|k| std::env::var(k).ok())?;
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }
    let quiet = a.opts.quiet;
    let mut run_one = |p: &batch::Prompt, dir: &std::path::Path| -> Result<Finished> {
        let ga = super::generate::Args { prompt: p.text.clone(), out: dir.to_path_buf(), opts: a.opts.clone() };
        // The hook is built per prompt: the SDS text conditioning is the prompt's.
        let hook = super::generate::guidance_hook(&a.opts, &p.text)?;
        let g = super::generate::run_with(&ga, hook, &cancel).inspect_err(|e| {
            if !quiet {
                eprintln!("batch: prompt {} ({:?}) failed: {e:#}", p.index, p.text);
            }
        })?;
        let r = &g.report;
        Ok(Finished {
            spec: strandhead_folder::batch::spec_summary(&r.spec),
            metrics: serde_json::to_value(&r.metrics)?,
            hair_groups: serde_json::to_value(&r.hair_groups)?,
            timings_s: r.timings_s.clone(),
        })
    };
    let s = batch::run_shard(&prompts, shard, &a.out, a.redo, &|| cancel.load(Ordering::Relaxed), &mut run_one)?;
    if !quiet {
        eprintln!(
            "batch: shard {}/{}: {} prompts run, {} failed, {} finished before → {}",
            shard.index,
            shard.count,
            s.ran,
            s.failed,
            s.done_before,
            a.out.join("index").join(shard.index_file()).display()
        );
    }
    if s.failed > 0 {
        bail!("{} of {} prompts failed", s.failed, s.ran);
    }
    Ok(())
}
