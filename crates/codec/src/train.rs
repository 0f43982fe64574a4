//! Training the codec: Adam on L_fit-style reconstruction + a small KL term, seeded.

use crate::corpus::{Corpus, Curliness};
use crate::frame::{local_points, STRAND_DIM};
use crate::loss::{strand_loss, LossWeights};
use crate::model::{displacements_to_tensor, local_points_tensor, CodecConfig, StrandCodec};
use crate::CodecError;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::optim::{AdamW, Optimizer, ParamsAdamW};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Training settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Network shape.
    pub codec: CodecConfig,
    /// Seed of the weight init, the batch order and the reparameterisation noise.
    pub seed: u64,
    /// Strands per step.
    pub batch: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Initial Adam learning rate.
    pub lr: f64,
    /// Step schedule: at each fraction of `steps`, multiply the learning rate by the factor.
    pub lr_drops: Vec<(f64, f64)>,
    /// Weight of the KL term (per latent dimension, mean over the batch).
    pub kl_weight: f64,
    /// Reconstruction loss weights (L_fit).
    pub loss: LossWeights,
    /// Stop early after this many seconds (the report says so).
    pub max_seconds: f64,
    /// Log the loss every this many steps.
    pub log_every: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            codec: CodecConfig::default(),
            seed: 1,
            batch: 512,
            steps: 20_000,
            lr: 1e-3,
            lr_drops: vec![(0.6, 0.3), (0.85, 0.3)],
            kl_weight: 1e-4,
            loss: LossWeights::default(),
            max_seconds: 840.0,
            log_every: 250,
        }
    }
}

/// One logged point of the loss curve.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Step index.
    pub step: usize,
    /// Seconds since the start.
    pub seconds: f64,
    /// Mean total loss over the logging window.
    pub loss: f64,
    /// Mean point error (mm) over the window (training batches, sampled latents).
    pub position_mm: f64,
    /// Mean KL per latent dimension over the window.
    pub kl: f64,
}

/// Reconstruction error statistics of a set of strands.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Strands measured.
    pub strands: usize,
    /// Mean point distance over the 99 non-root points (m).
    pub mean_m: f64,
    /// 95th percentile of point distance (m).
    pub p95_m: f64,
    /// Largest point distance (m).
    pub max_m: f64,
    /// Mean |c − ĉ| of curvature (stats definition).
    pub curvature_abs_err: f64,
    /// Mean curvature of the targets (for scale).
    pub curvature_mean: f64,
    /// Mean 1 − cos of orientations.
    pub orientation_err: f64,
}

/// Per-class held-out statistics.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ClassStats {
    /// Curliness class.
    pub class: Curliness,
    /// Its errors.
    pub stats: ErrorStats,
}

/// What a training run did.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainReport {
    /// The settings.
    pub config: TrainConfig,
    /// Corpus sources.
    pub sources: Vec<String>,
    /// Training strands.
    pub train_strands: usize,
    /// Steps actually run.
    pub steps_done: usize,
    /// True when `max_seconds` stopped the run before `steps`.
    pub stopped_by_time: bool,
    /// Wall time (s).
    pub seconds: f64,
    /// Loss curve.
    pub curve: Vec<CurvePoint>,
    /// Held-out errors, all strands.
    pub heldout: ErrorStats,
    /// Held-out errors per curliness class.
    pub heldout_by_class: Vec<ClassStats>,
}

/// Point, orientation and curvature errors between target and reconstructed root-local
/// displacements (segment-major, metres), computed in f64 with `strandhead_geom::stats`.
pub fn error_stats(target: &[f32], recon: &[f32]) -> ErrorStats {
    let n = target.len() / STRAND_DIM;
    if n == 0 {
        return ErrorStats::default();
    }
    let mut dists = Vec::with_capacity(n * 99);
    let (mut cerr, mut cmean, mut oerr, mut ccount, mut ocount) = (0f64, 0f64, 0f64, 0usize, 0usize);
    for i in 0..n {
        let a = local_points(target, i);
        let b = local_points(recon, i);
        dists.extend(a.iter().zip(&b).skip(1).map(|(p, q)| p.distance(*q) as f64));
        let (ca, cb) = (strandhead_geom::curvatures(&a), strandhead_geom::curvatures(&b));
        for (x, y) in ca.iter().zip(&cb) {
            cerr += (x - y).abs() as f64;
            cmean += *x as f64;
            ccount += 1;
        }
        let (oa, ob) = (strandhead_geom::orientations(&a), strandhead_geom::orientations(&b));
        for (x, y) in oa.iter().zip(&ob) {
            oerr += 1.0 - x.dot(*y) as f64;
            ocount += 1;
        }
    }
    let mean = dists.iter().sum::<f64>() / dists.len() as f64;
    let max = dists.iter().cloned().fold(0.0, f64::max);
    let k = ((dists.len() as f64 * 0.95) as usize).min(dists.len() - 1);
    let p95 = *dists.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1;
    ErrorStats {
        strands: n,
        mean_m: mean,
        p95_m: p95,
        max_m: max,
        curvature_abs_err: cerr / ccount.max(1) as f64,
        curvature_mean: cmean / ccount.max(1) as f64,
        orientation_err: oerr / ocount.max(1) as f64,
    }
}

/// Held-out errors of a codec on a corpus (encode with the latent mean, decode), overall
/// and per class.
pub fn evaluate(codec: &StrandCodec, corpus: &Corpus) -> Result<(ErrorStats, Vec<ClassStats>), CodecError> {
    let recon = codec.reconstruct_local(&corpus.disp)?;
    let all = error_stats(&corpus.disp, &recon);
    let mut by_class = Vec::new();
    for class in Curliness::ALL {
        let idx: Vec<usize> = (0..corpus.len()).filter(|&i| corpus.class[i] == class).collect();
        if idx.is_empty() {
            continue;
        }
        let pick = |src: &[f32]| {
            idx.iter().flat_map(|&i| src[i * STRAND_DIM..(i + 1) * STRAND_DIM].to_vec()).collect::<Vec<_>>()
        };
        by_class.push(ClassStats { class, stats: error_stats(&pick(&corpus.disp), &pick(&recon)) });
    }
    Ok((all, by_class))
}

/// The learning rate at `step` of the step schedule.
pub fn scheduled_lr(base: f64, drops: &[(f64, f64)], step: usize, steps: usize) -> f64 {
    drops.iter().filter(|(at, _)| step as f64 >= at * steps as f64).fold(base, |lr, (_, f)| lr * f)
}

/// The learning rate of the step schedule at a fraction `progress` of the run.
pub fn lr_at_progress(base: f64, drops: &[(f64, f64)], progress: f64) -> f64 {
    drops.iter().filter(|(at, _)| progress >= *at).fold(base, |lr, (_, f)| lr * f)
}

/// Trains a codec on `train`, evaluates on `heldout`; `progress` receives one line per
/// logged step.
pub fn train(
    cfg: &TrainConfig,
    train: &Corpus,
    heldout: &Corpus,
    mut progress: impl FnMut(&str),
) -> Result<(StrandCodec, TrainReport), CodecError> {
    if train.is_empty() {
        return Err(CodecError::Config("training corpus is empty".into()));
    }
    if cfg.batch == 0 || cfg.steps == 0 {
        return Err(CodecError::Config("batch and steps must be positive".into()));
    }
    let start = Instant::now();
    let init = StrandCodec::init(cfg.codec.clone(), cfg.seed)?;
    let vars = init.weights().iter().map(Var::from_tensor).collect::<Result<Vec<_>, _>>()?;
    let codec = StrandCodec::from_weights(cfg.codec.clone(), vars.iter().map(|v| v.as_tensor().clone()).collect())?;
    let params = ParamsAdamW { lr: cfg.lr, weight_decay: 0.0, ..ParamsAdamW::default() };
    let mut opt = AdamW::new(vars.clone(), params)?;

    let n = train.len();
    let inputs = displacements_to_tensor(&train.disp, cfg.codec.length_scale, DType::F32)?;
    let targets = local_points_tensor(&train.disp, DType::F32)?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed_c0de);
    let batch = cfg.batch.min(n);
    let latent = cfg.codec.latent;
    let mut curve = Vec::new();
    let (mut acc_loss, mut acc_pos, mut acc_kl, mut acc_n) = (0f64, 0f64, 0f64, 0usize);
    let mut steps_done = 0;
    let mut stopped_by_time = false;
    for step in 0..cfg.steps {
        if start.elapsed().as_secs_f64() > cfg.max_seconds {
            stopped_by_time = true;
            break;
        }
        opt.set_learning_rate(scheduled_lr(cfg.lr, &cfg.lr_drops, step, cfg.steps));
        let idx: Vec<u32> = (0..batch).map(|_| rng.gen_range(0..n as u32)).collect();
        let idx = Tensor::from_vec(idx, batch, &Device::Cpu)?;
        let x = inputs.index_select(&idx, 0)?;
        let y = targets.index_select(&idx, 0)?;
        let (mu, logvar) = codec.encode_tensor(&x)?;
        let logvar = logvar.clamp(-12f32, 6f32)?;
        let noise: Vec<f32> = (0..batch * latent).map(|_| gaussian(&mut rng)).collect();
        let noise = Tensor::from_vec(noise, (batch, latent), &Device::Cpu)?;
        let z = (&mu + (logvar.affine(0.5, 0.0)?.exp()? * noise)?)?;
        let pred = codec.decode_local(&z)?;
        let terms = strand_loss(&pred, &y, None, &cfg.loss)?;
        // KL(q || N(0, I)) per dimension: ½ (μ² + σ² − log σ² − 1).
        let kl = ((mu.sqr()? + logvar.exp()?)? - &logvar)?.affine(0.5, -0.5)?.mean_all()?;
        let loss = (&terms.total + kl.affine(cfg.kl_weight, 0.0)?)?;
        let lv = loss.to_scalar::<f32>()? as f64;
        if !lv.is_finite() {
            return Err(CodecError::Diverged("codec training"));
        }
        opt.backward_step(&loss)?;
        acc_loss += lv;
        acc_pos += terms.position.to_scalar::<f32>()? as f64 * cfg.loss.position_unit * 1000.0;
        acc_kl += kl.to_scalar::<f32>()? as f64;
        acc_n += 1;
        steps_done = step + 1;
        if steps_done % cfg.log_every.max(1) == 0 || steps_done == cfg.steps {
            let p = CurvePoint {
                step: steps_done,
                seconds: start.elapsed().as_secs_f64(),
                loss: acc_loss / acc_n as f64,
                position_mm: acc_pos / acc_n as f64,
                kl: acc_kl / acc_n as f64,
            };
            progress(&format!(
                "step {:>6}/{}  {:>6.1}s  loss {:.4}  point err {:.3} mm  kl {:.3}  lr {:.2e}",
                p.step,
                cfg.steps,
                p.seconds,
                p.loss,
                p.position_mm,
                p.kl,
                opt.learning_rate()
            ));
            curve.push(p);
            (acc_loss, acc_pos, acc_kl, acc_n) = (0.0, 0.0, 0.0, 0);
        }
    }
    let codec = codec.detached();
    let (heldout_stats, by_class) =
        if heldout.is_empty() { (ErrorStats::default(), vec![]) } else { evaluate(&codec, heldout)? };
    let report = TrainReport {
        config: cfg.clone(),
        sources: train.sources.clone(),
        train_strands: n,
        steps_done,
        stopped_by_time,
        seconds: start.elapsed().as_secs_f64(),
        curve,
        heldout: heldout_stats,
        heldout_by_class: by_class,
    };
    Ok((codec, report))
}

/// Standard normal sample (Box–Muller), from the seeded generator.
fn gaussian(rng: &mut impl Rng) -> f32 {
    let u1: f32 = rng.gen_range(f32::EPSILON..1.0);
    let u2: f32 = rng.gen_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}
