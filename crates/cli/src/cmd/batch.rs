//! `strandhead batch PROMPTS.txt -o DIR [--shard I/N]`: one `generate` folder per prompt
//! (`DIR/NNN-slug`, NNN = the prompt's 0-based line index among the non-empty, non-`#`
//! lines), so a scheduler can give shard I of N to each machine (Slurm array index,
//! Kubernetes Job completion index). A failed prompt is reported and the batch goes on;
//! the exit status says whether all succeeded. `DIR/summary-I-of-N.json` lists each result.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// `strandhead batch`'s arguments: the prompts file, the output folder, the shard, and the
/// same run options as `generate` (applied to every prompt).
#[derive(clap::Args)]
pub struct Args {
    /// Text file, one prompt per line (empty lines and lines starting with # are skipped).
    pub prompts: PathBuf,
    /// Output folder holding one folder per prompt.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Run only the prompts with index % N == I (0-based I).
    #[arg(long, default_value = "0/1")]
    pub shard: String,
    #[command(flatten)]
    pub opts: super::generate::GenerateOptions,
}

/// Parses "I/N".
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').with_context(|| format!("--shard {s:?}: expected I/N, e.g. 0/4"))?;
    let i: usize = i.trim().parse().with_context(|| format!("--shard {s:?}: I is not a number"))?;
    let n: usize = n.trim().parse().with_context(|| format!("--shard {s:?}: N is not a number"))?;
    if n == 0 || i >= n {
        bail!("--shard {s}: need N ≥ 1 and 0 ≤ I < N");
    }
    Ok((i, n))
}

/// A folder name from a prompt: lower-case ASCII words joined by '-', at most 48 bytes.
pub fn slug(prompt: &str) -> String {
    let mut s = String::new();
    for w in prompt.split(|c: char| !c.is_ascii_alphanumeric()).filter(|w| !w.is_empty()) {
        if s.len() + w.len() + 1 > 48 {
            break;
        }
        if !s.is_empty() {
            s.push('-');
        }
        s.push_str(&w.to_ascii_lowercase());
    }
    if s.is_empty() {
        "prompt".into()
    } else {
        s
    }
}

pub fn run(a: Args) -> Result<()> {
    let (shard, shards) = parse_shard(&a.shard)?;
    let text = std::fs::read_to_string(&a.prompts).with_context(|| format!("reading {}", a.prompts.display()))?;
    let prompts: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).collect();
    if prompts.is_empty() {
        bail!("{}: no prompts (one per line; # starts a comment line)", a.prompts.display());
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }
    let mut results = Vec::new();
    let mut failed = 0usize;
    for (idx, prompt) in prompts.iter().enumerate().filter(|(i, _)| i % shards == shard) {
        if cancel.load(Ordering::Relaxed) {
            bail!("interrupted after {} prompts", results.len());
        }
        let dir = a.out.join(format!("{idx:03}-{}", slug(prompt)));
        if a.opts.resume && dir.join("report.json").is_file() {
            results.push(serde_json::json!({"index": idx, "prompt": prompt, "dir": dir, "status": "skipped (done)"}));
            continue;
        }
        let ga = super::generate::Args { prompt: prompt.to_string(), out: dir.clone(), opts: a.opts.clone() };
        // The hook is built per prompt: the SDS text conditioning is the prompt's.
        let run = super::generate::guidance_hook(&a.opts, prompt)
            .and_then(|hook| super::generate::run_with(&ga, hook, &cancel));
        match run {
            Ok(g) => {
                let r = &g.report;
                results.push(serde_json::json!({
                    "index": idx, "prompt": prompt, "dir": dir, "status": "ok",
                    "metrics": r.metrics, "acceptance": r.acceptance,
                    "seconds": r.timings_s.values().sum::<f64>(),
                }));
            }
            Err(e) => {
                failed += 1;
                eprintln!("batch: prompt {idx} ({prompt:?}) failed: {e:#}");
                results.push(
                    serde_json::json!({"index": idx, "prompt": prompt, "dir": dir, "status": format!("error: {e:#}")}),
                );
            }
        }
    }
    let p = a.out.join(format!("summary-{shard}-of-{shards}.json"));
    let text = serde_json::to_string_pretty(&results)? + "\n";
    strandhead_io::write_atomic(&p, text.as_bytes()).with_context(|| format!("writing {}", p.display()))?;
    eprintln!("batch: shard {shard}/{shards}: {} prompts, {failed} failed → {}", results.len(), p.display());
    if failed > 0 {
        bail!("{failed} of {} prompts failed", results.len());
    }
    Ok(())
}
