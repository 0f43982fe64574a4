//! `strandhead train-codec [--data DIR...] -o codec.safetensors`: trains the strand codec
//! on a synthetic corpus plus any USC-HairSalon `.data` folders, and writes the weights and
//! a training report (`<out>.report.json`: loss curve, held-out errors per curliness class).
//! `--pca K` fits the linear codec instead (the whitened K-component PCA of the training
//! strands' root-local points, the form of the committed codec: docs/CODEC.md).

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use strandhead_codec::corpus::{self, Corpus};
use strandhead_codec::{frame, weights, CodecConfig, TrainConfig};

#[derive(clap::Args)]
pub struct Args {
    /// Folders of USC-HairSalon `.data` files to add to the corpus (every 8th file, in name
    /// order, is held out whole).
    #[arg(long = "data")]
    pub data: Vec<PathBuf>,
    /// Output weights (safetensors).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Synthetic training strands.
    #[arg(long, default_value_t = 120_000)]
    pub synthetic: usize,
    /// Synthetic held-out strands (generated with a different seed).
    #[arg(long, default_value_t = 8_000)]
    pub heldout: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 20_000)]
    pub steps: usize,
    /// Strands per step.
    #[arg(long, default_value_t = 512)]
    pub batch: usize,
    /// Initial learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Stop after this many seconds.
    #[arg(long, default_value_t = 840.0)]
    pub max_seconds: f64,
    /// Decoder (and encoder) hidden width.
    #[arg(long, default_value_t = 256)]
    pub hidden: usize,
    /// Decoder hidden layers.
    #[arg(long, default_value_t = 2)]
    pub layers: usize,
    /// Seed of corpus, init and batches.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fit the linear codec with a K-dimensional latent (whitened PCA of the training
    /// points, closed form) instead of training the MLP VAE; --steps/--lr/--hidden are unused.
    #[arg(long, value_name = "K")]
    pub pca: Option<usize>,
}

fn data_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("--data {}: cannot list the folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("data")))
        .collect();
    v.sort();
    if v.is_empty() {
        bail!("--data {}: no .data files in the folder", dir.display());
    }
    Ok(v)
}

fn file_corpus(path: &Path) -> Result<Corpus> {
    let strands = strandhead_io::read_strands(path).with_context(|| format!("reading {}", path.display()))?;
    let roots: Vec<glam::Vec3> = strands.iter().map(|s| s.first().copied().unwrap_or(glam::Vec3::ZERO)).collect();
    let frames = frame::frames_from_root_sphere(&roots);
    Corpus::from_world(&strands, &frames, &path.display().to_string())
        .with_context(|| format!("converting {}", path.display()))
}

pub fn run(a: Args) -> Result<()> {
    let codec = CodecConfig {
        decoder_hidden: a.hidden,
        encoder_hidden: a.hidden,
        decoder_layers: a.layers,
        ..CodecConfig::default()
    };
    codec.validate().context("--hidden/--layers")?;
    let mut train = corpus::synthetic(a.synthetic, a.seed);
    let mut held = corpus::synthetic(a.heldout, a.seed.wrapping_add(1_000_003));
    for dir in &a.data {
        for (i, f) in data_files(dir)?.iter().enumerate() {
            let c = file_corpus(f)?;
            eprintln!(
                "train-codec: {} ({} strands{})",
                f.display(),
                c.len(),
                if i % 8 == 7 { ", held out" } else { "" }
            );
            if i % 8 == 7 {
                held.extend(&c);
            } else {
                train.extend(&c);
            }
        }
    }
    if let Some(k) = a.pca {
        return fit_pca(k, &train, &held, &a.out);
    }
    let cfg = TrainConfig {
        codec,
        seed: a.seed,
        batch: a.batch,
        steps: a.steps,
        lr: a.lr,
        max_seconds: a.max_seconds,
        ..TrainConfig::default()
    };
    eprintln!(
        "train-codec: {} training strands, {} held out, {} parameters",
        train.len(),
        held.len(),
        cfg.codec.num_parameters()
    );
    let (codec, report) = strandhead_codec::train(&cfg, &train, &held, |line| eprintln!("train-codec: {line}"))
        .context("training the codec")?;
    weights::save(&codec, &a.out).with_context(|| format!("writing {}", a.out.display()))?;
    let rp = report_path(&a.out);
    let json = serde_json::to_string_pretty(&report)?;
    strandhead_io::write_atomic(&rp, json.as_bytes()).with_context(|| format!("writing {}", rp.display()))?;
    eprintln!(
        "train-codec: held-out mean {:.3} mm, p95 {:.3} mm over {} strands ({} steps, {:.0} s) → {}, {}",
        report.heldout.mean_m * 1e3,
        report.heldout.p95_m * 1e3,
        report.heldout.strands,
        report.steps_done,
        report.seconds,
        a.out.display(),
        rp.display()
    );
    Ok(())
}

/// `--pca K`: the linear codec of the training corpus, written with a held-out report.
fn fit_pca(k: usize, train: &Corpus, held: &Corpus, out: &Path) -> Result<()> {
    use strandhead_codec::pca::{Pca, PcaSpace};
    if k == 0 || k > 3 * (strandhead_codec::POINTS - 1) {
        bail!("--pca {k}: the latent size must be 1..={}", 3 * (strandhead_codec::POINTS - 1));
    }
    eprintln!("train-codec: PCA of {} training strands, {} held out, latent {k}", train.len(), held.len());
    // Same length scale (5 mm) and constant log-variance as the committed codec.
    let pca = Pca::fit(&train.disp, 0.005, PcaSpace::Points).context("--pca: fitting the PCA")?;
    let codec = pca.to_codec(k, -6.0).context("--pca: building the codec")?;
    let (all, by_class) = strandhead_codec::train::evaluate(&codec, held).context("evaluating the held-out set")?;
    weights::save(&codec, out).with_context(|| format!("writing {}", out.display()))?;
    let classes: Vec<serde_json::Value> = by_class
        .iter()
        .map(|c| {
            serde_json::json!({"class": c.class.name(), "strands": c.stats.strands, "mean_mm": c.stats.mean_m * 1e3,
                "p95_mm": c.stats.p95_m * 1e3, "curvature_abs_err": c.stats.curvature_abs_err})
        })
        .collect();
    let report = serde_json::json!({"kind": "pca", "latent": k, "train_strands": train.len(),
        "explained_variance": pca.explained(k), "heldout_mean_mm": all.mean_m * 1e3, "heldout_p95_mm": all.p95_m * 1e3,
        "heldout_by_class": classes});
    let rp = report_path(out);
    strandhead_io::write_atomic(&rp, serde_json::to_string_pretty(&report)?.as_bytes())
        .with_context(|| format!("writing {}", rp.display()))?;
    eprintln!(
        "train-codec: held-out mean {:.3} mm, p95 {:.3} mm over {} strands → {}, {}",
        all.mean_m * 1e3,
        all.p95_m * 1e3,
        all.strands,
        out.display(),
        rp.display()
    );
    Ok(())
}

/// `<out>.report.json` beside the weights.
fn report_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".report.json");
    out.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(out: PathBuf, pca: Option<usize>) -> Args {
        Args {
            data: Vec::new(),
            out,
            synthetic: 4000,
            heldout: 500,
            steps: 1,
            batch: 8,
            lr: 1e-3,
            max_seconds: 10.0,
            hidden: 16,
            layers: 1,
            seed: 3,
            pca,
        }
    }

    /// `--pca K` writes a loadable K-latent codec and a report whose held-out error is the
    /// reloaded codec's; a latent size out of range is refused, naming the flag, with
    /// nothing written.
    #[test]
    fn pca_codec_is_written_and_reloads() {
        let dir = std::env::temp_dir().join(format!("strandhead-train-pca-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("pca.safetensors");
        run(args(out.clone(), Some(24))).unwrap();
        let codec = weights::load(&out).unwrap();
        assert_eq!(codec.latent_dim(), 24);
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(report_path(&out)).unwrap()).unwrap();
        let held = corpus::synthetic(500, 3u64.wrapping_add(1_000_003));
        let (all, _) = strandhead_codec::train::evaluate(&codec, &held).unwrap();
        let reported = report["heldout_mean_mm"].as_f64().unwrap();
        assert!((reported - all.mean_m * 1e3).abs() < 1e-6, "{reported} vs {}", all.mean_m * 1e3);
        assert!(reported > 0.0 && reported < 5.0, "held-out mean {reported} mm");

        let bad = dir.join("bad.safetensors");
        let e = run(args(bad.clone(), Some(0))).unwrap_err().to_string();
        assert!(e.contains("--pca 0"), "{e}");
        assert!(!bad.exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
