//! Behaviour tests of the codec crate: gradients against finite differences, weight-file
//! validation, training and fitting on small problems, determinism.

use candle_core::{DType, Device, Tensor, Var};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_codec::nst::Bilinear;
use strandhead_codec::{
    corpus, frame, model, weights, CodecConfig, FitConfig, Nst, NstKind, RootFrame, StrandCodec, TrainConfig,
};

fn small_config() -> CodecConfig {
    CodecConfig {
        latent: 16,
        decoder_hidden: 48,
        decoder_layers: 2,
        encoder_hidden: 48,
        encoder_layers: 1,
        ..CodecConfig::default()
    }
}

fn random_frames(n: usize, rng: &mut impl Rng) -> Vec<RootFrame> {
    (0..n)
        .map(|_| {
            let nrm = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(0.2..1.0), rng.gen_range(-1.0..1.0));
            let t = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            RootFrame::from_normal_tangent(nrm, t).unwrap()
        })
        .collect()
}

/// NST map → bilinear sample → decoder → world points, in f64: the autograd gradient of a
/// random linear functional of the points must match central finite differences. f64
/// makes the comparison tight (relative 1e-6); in f32 the difference quotient's rounding
/// error (≈ 1e-7 / h) would force a loose tolerance that could hide real bugs.
#[test]
fn decoder_path_gradient_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let codec = StrandCodec::init(small_config(), 5).unwrap().to_dtype(DType::F64).unwrap();
    let (r, c, n) = (4usize, codec.latent_dim(), 6usize);
    let map0: Vec<f64> = (0..r * r * c).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let uvs: Vec<Vec2> = (0..n).map(|_| Vec2::new(rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0))).collect();
    let roots: Vec<Vec3> = (0..n).map(|_| Vec3::new(rng.gen_range(-0.1..0.1), 1.6, 0.0)).collect();
    let frames = random_frames(n, &mut rng);
    let (rt, ft) = model::frames_tensors(&roots, &frames, DType::F64).unwrap();
    let bil = Bilinear::new(&uvs, r, DType::F64).unwrap();
    let probe: Vec<f64> = (0..n * 100 * 3).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let probe = Tensor::from_vec(probe, (n, 100, 3), &Device::Cpu).unwrap();
    let f = |map: &Tensor| -> Tensor {
        let z = bil.sample(map).unwrap();
        let pts = codec.decode_world(&z, &rt, &ft).unwrap();
        // Points in mm so the functional is O(1).
        (pts.affine(1000.0, 0.0).unwrap() * &probe).unwrap().sum_all().unwrap()
    };
    let var = Var::from_vec(map0.clone(), (r * r, c), &Device::Cpu).unwrap();
    let grads = f(var.as_tensor()).backward().unwrap();
    let g = grads.get(var.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
    let h = 1e-5;
    let mut checked = 0;
    for idx in (0..map0.len()).step_by(7) {
        let eval = |delta: f64| {
            let mut m = map0.clone();
            m[idx] += delta;
            f(&Tensor::from_vec(m, (r * r, c), &Device::Cpu).unwrap()).to_scalar::<f64>().unwrap()
        };
        let fd = (eval(h) - eval(-h)) / (2.0 * h);
        let tol = 1e-6 * (1.0 + fd.abs().max(g[idx].abs()));
        assert!((fd - g[idx]).abs() < tol, "texel float {idx}: autograd {} vs finite difference {fd}", g[idx]);
        checked += 1;
    }
    // Some texels are not touched by any root: their gradient must be exactly zero, and
    // the others must carry signal (the check above is not vacuous).
    assert!(checked > 30);
    assert!(g.iter().any(|x| x.abs() > 1e-3));
}

/// The world decode path (tensor) and the slice path agree, and the root is the first point.
#[test]
fn world_decode_matches_slice_decode() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let codec = StrandCodec::init(small_config(), 2).unwrap();
    let n = 5;
    let z: Vec<f32> = (0..n * codec.latent_dim()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let roots: Vec<Vec3> = (0..n).map(|i| Vec3::new(0.01 * i as f32, 1.7, 0.05)).collect();
    let frames = random_frames(n, &mut rng);
    let set = codec.decode(&roots, &frames, &z).unwrap();
    let (rt, ft) = model::frames_tensors(&roots, &frames, DType::F32).unwrap();
    let zt = Tensor::from_vec(z, (n, codec.latent_dim()), &Device::Cpu).unwrap();
    let pts = codec.decode_world(&zt, &rt, &ft).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
    assert_eq!(set.num_points(), n * 100);
    for (i, p) in set.points().iter().enumerate() {
        let q = Vec3::new(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
        assert!((*p - q).length() < 1e-6, "point {i}: {p} vs {q}");
    }
    for (i, r) in roots.iter().enumerate() {
        assert_eq!(set.strand(i)[0], *r);
    }
}

#[test]
fn corrupt_or_mismatched_weight_files_name_file_and_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let codec = StrandCodec::init(small_config(), 1).unwrap();
    let good = dir.path().join("good.safetensors");
    weights::save(&codec, &good).unwrap();
    let back = weights::load(&good).unwrap();
    assert_eq!(weights::to_bytes(&back).unwrap(), weights::to_bytes(&codec).unwrap());

    let bytes = std::fs::read(&good).unwrap();
    let truncated = dir.path().join("truncated.safetensors");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let e = weights::load(&truncated).unwrap_err().to_string();
    assert!(e.contains("truncated.safetensors"), "{e}");

    let garbage = dir.path().join("garbage.safetensors");
    std::fs::write(&garbage, b"\xff\xff\xff\xff\xff\xff\xff\x7fnot json").unwrap();
    let e = weights::load(&garbage).unwrap_err().to_string();
    assert!(e.contains("garbage.safetensors"), "{e}");

    // A file written for another configuration: same tensor names, one shape differs.
    let mut cfg = small_config();
    cfg.decoder_hidden = 40;
    let other = StrandCodec::init(cfg, 1).unwrap();
    let good_cfg = serde_json::to_string(codec.config()).unwrap();
    let other_bytes = weights::to_bytes(&other).unwrap();
    let other_st = safetensors::SafeTensors::deserialize(&other_bytes).unwrap();
    let meta = std::collections::HashMap::from([(weights::CONFIG_KEY.to_string(), good_cfg.clone())]);
    let st_bytes = safetensors::serialize(other_st.tensors(), Some(meta)).unwrap();
    let mismatched = dir.path().join("mismatched.safetensors");
    std::fs::write(&mismatched, &st_bytes).unwrap();
    let e = weights::load(&mismatched).unwrap_err().to_string();
    assert!(e.contains("mismatched.safetensors") && e.contains("decoder.0.weight") && e.contains("shape"), "{e}");

    // Missing tensor and wrong dtype, written with the safetensors crate directly.
    let meta = std::collections::HashMap::from([(weights::CONFIG_KEY.to_string(), good_cfg.clone())]);
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut views: Vec<(String, safetensors::tensor::TensorView)> =
        st.tensors().into_iter().filter(|(n, _)| n != "encoder.1.bias").collect();
    let missing = dir.path().join("missing.safetensors");
    std::fs::write(&missing, safetensors::serialize(views.clone(), Some(meta.clone())).unwrap()).unwrap();
    let e = weights::load(&missing).unwrap_err().to_string();
    assert!(e.contains("missing.safetensors") && e.contains("encoder.1.bias") && e.contains("missing"), "{e}");

    let half = vec![0u8; 2 * 297];
    views.push((
        "encoder.1.bias".into(),
        safetensors::tensor::TensorView::new(safetensors::Dtype::F16, vec![2 * 16], &half[..64]).unwrap(),
    ));
    let f16 = dir.path().join("f16.safetensors");
    std::fs::write(&f16, safetensors::serialize(views, Some(meta)).unwrap()).unwrap();
    let e = weights::load(&f16).unwrap_err().to_string();
    assert!(e.contains("f16.safetensors") && e.contains("encoder.1.bias") && e.contains("dtype"), "{e}");

    let e = weights::load(&dir.path().join("absent.safetensors")).unwrap_err().to_string();
    assert!(e.contains("absent.safetensors"), "{e}");
}

/// A tiny codec trained for a few hundred steps reconstructs held-out strands far better
/// than its initialisation, and training is deterministic for a seed.
#[test]
fn tiny_training_learns_and_is_deterministic() {
    let data = corpus::synthetic(3000, 21);
    let held = corpus::synthetic(400, 22);
    let cfg = TrainConfig {
        codec: small_config(),
        steps: 300,
        batch: 128,
        lr: 3e-3,
        log_every: 100,
        ..TrainConfig::default()
    };
    let init = StrandCodec::init(small_config(), cfg.seed).unwrap();
    let (before, _) = strandhead_codec::train::evaluate(&init, &held).unwrap();
    let (codec, report) = strandhead_codec::train(&cfg, &data, &held, |_| {}).unwrap();
    assert_eq!(report.steps_done, 300);
    assert_eq!(report.curve.len(), 3);
    assert!(
        report.heldout.mean_m < 0.5 * before.mean_m,
        "held-out {} m vs untrained {} m",
        report.heldout.mean_m,
        before.mean_m
    );
    assert!(report.curve[2].loss < report.curve[0].loss);
    let (codec2, _) = strandhead_codec::train(&cfg, &data, &held, |_| {}).unwrap();
    assert_eq!(weights::to_bytes(&codec).unwrap(), weights::to_bytes(&codec2).unwrap());
}

/// Fitting a direct NST lowers the error from its encoder-splat initialisation, the
/// decoded strands keep their roots and order, and the map survives a file round trip.
#[test]
fn nst_fit_improves_and_round_trips() {
    let codec = weights::load_default().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let n = 200;
    let local = corpus::synthetic(n, 31);
    let frames = random_frames(n, &mut rng);
    let roots: Vec<Vec3> = (0..n).map(|i| Vec3::new(0.001 * i as f32, 1.7, 0.0)).collect();
    let strands = frame::from_local(&roots, &frames, &local.disp).unwrap();
    let uvs: Vec<Vec2> = (0..n).map(|_| Vec2::new(rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0))).collect();
    let cfg = FitConfig { resolution: 32, steps: 60, ..FitConfig::default() };
    let (nst, rep) = strandhead_codec::fit_nst(&codec, &strands, &uvs, &frames, &cfg, |_| {}).unwrap();
    assert_eq!(rep.steps_done, 60);
    assert!(rep.final_error.mean_m < rep.initial.mean_m, "{} vs {}", rep.final_error.mean_m, rep.initial.mean_m);
    let dec = nst.decode(&codec, &uvs, &roots, &frames).unwrap();
    for (i, r) in roots.iter().enumerate() {
        assert_eq!(dec.strand(i)[0], *r);
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nst.safetensors");
    nst.save(&p).unwrap();
    assert_eq!(Nst::from_bytes(&std::fs::read(&p).unwrap(), &p).unwrap(), nst);
    // A map with the wrong channel count is refused by decode.
    let wrong = Nst::zeros(8, 3);
    assert!(wrong.decode(&codec, &uvs, &roots, &frames).is_err());
    // Fourier parameterisation runs too.
    let fcfg =
        FitConfig { kind: NstKind::Fourier { frequencies: 4, hidden: 16 }, resolution: 16, steps: 5, ..cfg.clone() };
    let (_, frep) = strandhead_codec::fit_nst(&codec, &strands, &uvs, &frames, &fcfg, |_| {}).unwrap();
    assert_eq!(frep.steps_done, 5);
    // Bad UVs are refused with the root index.
    let mut bad = uvs.clone();
    bad[3] = Vec2::new(1.5, 0.2);
    let e = strandhead_codec::fit_nst(&codec, &strands, &bad, &frames, &cfg, |_| {}).unwrap_err().to_string();
    assert!(e.contains("root 3"), "{e}");
}

/// Held-out reconstruction with the committed weights on synthetic strands from a seed
/// never used in fitting it (the corpus uses seed 1, its held-out set seed 1 000 004). The
/// thresholds are the measured values of the committed codec with a small margin
/// (docs/CODEC.md has the full held-out table, library grooms included).
#[test]
fn committed_codec_heldout_reconstruction() {
    let codec = weights::load_default().unwrap();
    let held = corpus::synthetic(1200, 777);
    let (all, by_class) = strandhead_codec::train::evaluate(&codec, &held).unwrap();
    eprintln!("held-out mean {:.3} mm p95 {:.3} mm", all.mean_m * 1e3, all.p95_m * 1e3);
    for c in &by_class {
        eprintln!(
            "  {:?}: mean {:.3} mm p95 {:.3} mm curvature err {:.4}",
            c.class,
            c.stats.mean_m * 1e3,
            c.stats.p95_m * 1e3,
            c.stats.curvature_abs_err
        );
    }
    // The targets (mean < 2 mm, p95 < 6 mm), per class too.
    assert!(all.mean_m < 0.002 && all.p95_m < 0.006, "held-out mean {} / p95 {} mm", all.mean_m * 1e3, all.p95_m * 1e3);
    // Measured (session 4 committed codec) with a margin: all 0.46 / 2.0 mm.
    assert!(all.mean_m < 0.0006, "held-out mean {} mm", all.mean_m * 1e3);
    assert!(all.p95_m < 0.0025, "held-out p95 {} mm", all.p95_m * 1e3);
    for c in &by_class {
        assert!(c.stats.mean_m < 0.002 && c.stats.p95_m < 0.006, "{:?}: {:?}", c.class, c.stats);
    }
    let straight = by_class.iter().find(|c| c.class == corpus::Curliness::Straight).unwrap();
    assert!(straight.stats.mean_m < 0.0002, "straight mean {} mm", straight.stats.mean_m * 1e3);
    let coily = by_class.iter().find(|c| c.class == corpus::Curliness::Coily).unwrap();
    assert!(coily.stats.curvature_abs_err < 0.2, "coily curvature error {}", coily.stats.curvature_abs_err);
}
