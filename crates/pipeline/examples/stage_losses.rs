//! Runs the pipeline on every prompt of a file and prints, per prompt, the loss terms at the
//! start of the optimisation, after each post-optimisation stage (`Report::stage_losses`)
//! and whether the final guides pass the acceptance checks: the quickest way to see which
//! stage raises which term. Metrics are measured on the guides, so the dense hair is kept
//! small (100 strands) to save time.
//!
//! `cargo run --release -p strandhead-pipeline --example stage_losses -- PROMPTS.txt [GUIDES] [CONFIG.toml]`

use anyhow::{Context, Result};
use strandhead_pipeline::{generate, Config, Hooks, LossRecord, Request};

fn row(name: &str, l: &LossRecord) -> String {
    format!(
        "  {name:>8}: total {:>10.3}  ori {:>9.3}  cur {:>8.3}  bbox {:>8.3}  face {:>8.3}  colli {:>8.3}",
        l.total, l.ori, l.cur, l.bbox, l.face, l.colli
    )
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let file = args.first().context("usage: stage_losses PROMPTS.txt [GUIDES] [CONFIG.toml]")?;
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {file}"))?;
    let mut cfg = match args.get(2) {
        Some(p) => Config::from_toml(&std::fs::read_to_string(p).with_context(|| format!("reading {p}"))?, p)?,
        None => Config::default(),
    };
    if let Some(g) = args.get(1) {
        cfg.guides.strands = g.parse().with_context(|| format!("GUIDES {g:?} is not a number"))?;
    }
    cfg.dense.strands = 100;
    let assets = strandhead_head::Assets::locate_or_fetch(None).context("locating the head assets")?;
    let (mut passed, mut total) = (0, 0);
    for prompt in text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')) {
        let t = std::time::Instant::now();
        let g =
            generate(Request { prompt, seed: 0, config: cfg.clone(), assets: &assets, codec: None }, Hooks::default())
                .with_context(|| format!("generating {prompt:?}"))?;
        let r = &g.report;
        let m = &r.metrics;
        total += 1;
        passed += r.acceptance.all() as usize;
        println!(
            "{prompt}\n  {}: C_mean {:.4} (init {:.4}, target {:.3}), CS_ori {:.3}, collision {:.4}, face {:.4}; projected {} points; {:.1} s; {}",
            r.spec.hair.style.name(),
            m.c_mean,
            r.init_metrics.c_mean,
            m.c_target,
            m.cs_ori,
            m.collision_fraction,
            m.face_fraction,
            r.projected_points,
            t.elapsed().as_secs_f64(),
            if r.acceptance.all() { "PASS".to_string() } else { format!("FAIL {:?}", r.acceptance) }
        );
        println!("{}", row("init", &r.losses_init));
        for s in &r.stage_losses {
            println!("{}", row(&s.stage, &s.losses));
        }
        if let Some(c) = &r.curvature_search {
            println!("  line search: {c:?}");
        }
    }
    println!("{passed} of {total} pass");
    Ok(())
}
