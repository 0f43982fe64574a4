//! The hand-written decoder (src/fast.rs) against candle's decoder and against finite
//! differences.

use candle_core::{DType, Device, Tensor, Var};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_codec::fast::{DecoderTape, FastDecoder};
use strandhead_codec::{weights, CodecConfig, StrandCodec};

fn random(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.gen_range(-scale..scale)).collect()
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0f64, |m, v| m.max(v.abs())).max(1e-30);
    a.iter().zip(b).fold(0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Forward and backward of the fast path vs candle (decode_local + autograd), f32, for
/// the committed codec and for shapes that exercise every branch (no skip, no hidden
/// layer, one layer, a partial last block).
#[test]
fn fast_decoder_matches_candle() {
    let committed = weights::load_default().unwrap();
    let mut codecs = vec![(committed, 1000usize)];
    for (layers, skip, n) in [(0, true, 70), (1, false, 130), (3, true, 65), (2, false, 1)] {
        let cfg = CodecConfig {
            decoder_hidden: 48,
            decoder_layers: layers,
            encoder_hidden: 32,
            encoder_layers: 1,
            linear_skip: skip,
            ..CodecConfig::default()
        };
        codecs.push((StrandCodec::init(cfg, 3 + layers as u64).unwrap(), n));
    }
    for (codec, n) in codecs {
        let l = codec.latent_dim();
        let z: Vec<f32> = random(n * l, 5, 1.5).into_iter().map(|v| v as f32).collect();
        let g: Vec<f32> = random(n * 297, 6, 1.0).into_iter().map(|v| v as f32).collect();
        // candle reference.
        let zv = Var::from_slice(&z, (n, l), &Device::Cpu).unwrap();
        let p = codec.decode_local(zv.as_tensor()).unwrap();
        let gt = Tensor::from_slice(&g, (n, 3, 99), &Device::Cpu).unwrap();
        let grads = (&p * &gt).unwrap().sum_all().unwrap().backward().unwrap();
        let want_p = p.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
        let want_g = grads.get(zv.as_tensor()).unwrap().to_dtype(DType::F64).unwrap();
        let want_g = want_g.flatten_all().unwrap().to_vec1::<f64>().unwrap();
        // Fast path, twice on the same tape (buffers reused, same result).
        let fast = FastDecoder::<f32>::from_codec(&codec).unwrap();
        let (mut pts, mut gz, mut tape) = (Vec::new(), Vec::new(), DecoderTape::new());
        for _ in 0..2 {
            fast.forward(&z, &mut pts, &mut tape).unwrap();
            fast.backward(&mut tape, &g, &mut gz).unwrap();
            let got_p: Vec<f64> = pts.iter().map(|v| *v as f64).collect();
            let got_g: Vec<f64> = gz.iter().map(|v| *v as f64).collect();
            let (ep, eg) = (max_rel(&got_p, &want_p), max_rel(&got_g, &want_g));
            assert!(ep < 1e-5, "{:?}: forward max relative error {ep}", codec.config());
            assert!(eg < 1e-5, "{:?}: backward max relative error {eg}", codec.config());
        }
    }
}

/// `dL/dz` of the fast path (f64) against central finite differences of
/// `L = Σ g · decode(z)`, on the committed codec's weights.
#[test]
fn fast_decoder_gradient_matches_finite_differences() {
    // The committed codec (linear) and a nonlinear one (two SiLU layers + skip).
    let mlp = CodecConfig { decoder_hidden: 40, encoder_hidden: 16, encoder_layers: 1, ..CodecConfig::default() };
    for codec in [weights::load_default().unwrap(), StrandCodec::init(mlp, 12).unwrap()] {
        fd_check(&codec);
    }
}

fn fd_check(codec: &StrandCodec) {
    let fast = FastDecoder::<f64>::from_codec(codec).unwrap();
    let (n, l) = (3, codec.latent_dim());
    let z = random(n * l, 8, 1.5);
    let g = random(n * 297, 9, 1.0);
    let (mut pts, mut gz, mut tape) = (Vec::new(), Vec::new(), DecoderTape::new());
    fast.forward(&z, &mut pts, &mut tape).unwrap();
    fast.backward(&mut tape, &g, &mut gz).unwrap();
    let loss = |zz: &[f64]| -> f64 {
        let (mut p, mut t) = (Vec::new(), DecoderTape::new());
        fast.forward(zz, &mut p, &mut t).unwrap();
        p.iter().zip(&g).map(|(a, b)| a * b).sum()
    };
    let h = 1e-5;
    let mut worst = 0f64;
    for i in (0..n * l).step_by(7) {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        zp[i] += h;
        zm[i] -= h;
        let fd = (loss(&zp) - loss(&zm)) / (2.0 * h);
        let err = (fd - gz[i]).abs() / gz[i].abs().max(1e-3);
        worst = worst.max(err);
    }
    assert!(worst < 1e-6, "worst relative FD error {worst}");
}

#[test]
fn fast_decoder_rejects_bad_lengths() {
    let codec = weights::load_default().unwrap();
    let fast = FastDecoder::<f32>::from_codec(&codec).unwrap();
    let (mut pts, mut gz, mut tape) = (Vec::new(), Vec::new(), DecoderTape::new());
    assert!(fast.forward(&[0.0; 65], &mut pts, &mut tape).is_err());
    fast.forward(&[0.0; 128], &mut pts, &mut tape).unwrap();
    assert_eq!(pts.len(), 2 * 297);
    assert!(fast.backward(&mut tape, &[0.0; 297], &mut gz).is_err());
}

/// The host L_fit and its hand-written gradient against candle's strand_loss + autograd
/// (f64), on codec-decoded strands vs synthetic targets (curly ones included, so the
/// curvature term's sign flips are exercised).
#[test]
fn host_loss_matches_candle_loss_and_gradient() {
    use strandhead_codec::loss::{fit_loss_host, strand_loss, HostTarget, LossWeights};
    use strandhead_codec::model::local_points_host;
    let data = strandhead_codec::corpus::synthetic(12, 3);
    let codec = weights::load_default().unwrap();
    let recon = codec.reconstruct_local(&data.disp).unwrap();
    let (pred, target) = (local_points_host(&recon), local_points_host(&data.disp));
    let w = LossWeights::default();
    let ht = HostTarget::new(target.clone(), &w);
    let mut grad = Vec::new();
    let got = fit_loss_host(&pred, &ht, &w, &mut grad);
    let n = data.len();
    let to64 = |v: &[f32]| v.iter().map(|x| *x as f64).collect::<Vec<f64>>();
    let pv = Var::from_vec(to64(&pred), (n, 3, 99), &Device::Cpu).unwrap();
    let tt = Tensor::from_vec(to64(&target), (n, 3, 99), &Device::Cpu).unwrap();
    let terms = strand_loss(pv.as_tensor(), &tt, None, &w).unwrap();
    let want = terms.total.to_scalar::<f64>().unwrap();
    assert!((got.total - want).abs() < 1e-6 * want.abs(), "host {} vs candle {want}", got.total);
    let pos = terms.position.to_scalar::<f64>().unwrap();
    assert!((got.position - pos).abs() < 1e-6 * pos, "position {} vs {pos}", got.position);
    let gw = terms.total.backward().unwrap();
    let want_g = gw.get(pv.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
    // The host gradient is rounded to f32 at the end.
    let e = max_rel(&to64(&grad), &want_g);
    assert!(e < 1e-5, "gradient max relative error {e}");
}
