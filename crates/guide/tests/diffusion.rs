//! Tests with tiny randomly initialised HumanNorm-layout models written by the tests
//! themselves (real loading code, real SDS math).
#![cfg(feature = "diffusion")]

use candle_core::{DType, Device, Tensor};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use strandhead_guide::config::JsonFile;
use strandhead_guide::controlnet::{controlnet_spec, ControlNet};
use strandhead_guide::guidance::{Guidance, GuidanceRequest, ImageBatch, PassKind};
use strandhead_guide::humannorm::*;
use strandhead_guide::sds::sds_on_latents;
use strandhead_guide::tiny::{write_tiny_controlnet, write_tiny_weights, TinyOptions, TINY_IMAGE};
use strandhead_guide::tokenizer::ClipTokenizer;
use strandhead_guide::weights::WeightFile;
use strandhead_guide::GuideError;
use strandhead_render::ViewWord;

fn tiny_dir() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        write_tiny_weights(d.path(), &TinyOptions::default()).unwrap();
        d
    })
    .path()
}

fn random_image(seed: u64, size: usize) -> ImageBatch {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // Smooth-ish content: a gradient plus noise, in [0, 1].
    let data = (0..size * size * 3)
        .map(|i| {
            let (p, c) = (i / 3, i % 3);
            let (y, x) = ((p / size) as f32 / size as f32, (p % size) as f32 / size as f32);
            (0.3 + 0.3 * x + 0.2 * y * c as f32 + 0.2 * rng.gen::<f32>()).clamp(0.0, 1.0)
        })
        .collect();
    ImageBatch::single(size, size, data).unwrap()
}

#[test]
fn tokenizer_loads_from_bpe_files_and_pads() {
    let tk = ClipTokenizer::from_folder(&tiny_dir().join(NORMAL_ADAPTED).join("tokenizer")).unwrap();
    assert_eq!(tk.tokens("Hair").unwrap(), vec!["hair</w>".to_string()]);
    assert_eq!(tk.tokens("curly hair").unwrap(), vec!["cur", "ly</w>", "hair</w>"]);
    let ids = tk.encode("hair", 16).unwrap();
    assert_eq!(ids.len(), 16);
    assert_eq!(ids[0], tk.bos);
    assert_eq!(ids[2], tk.eos);
    assert!(ids[3..].iter().all(|&i| i == tk.pad));
    // A long prompt is cut but still ends with EOS.
    let long = tk.encode("a man with very long wavy black hair, black background, normal map", 16).unwrap();
    assert_eq!(long.len(), 16);
    assert_eq!(long[15], tk.eos);
}

#[test]
fn all_four_folders_load_and_embeddings_are_cached() {
    let opts = HumanNormOptions::default();
    let g = HumanNormGuidance::all(tiny_dir(), &opts).unwrap();
    assert_eq!(g.preferred_size(), TINY_IMAGE);
    assert!(g.name().contains(CONTROLNET_NORMAL));
    let mut m = SdModel::load(&tiny_dir().join(NORMAL_ADAPTED), &Device::Cpu, DType::F32).unwrap();
    let a = m.embed("a man, front view").unwrap();
    let b = m.embed("a man, front view").unwrap();
    let c = m.embed("a man, back view").unwrap();
    assert_eq!(m.cached_embeddings(), 2);
    assert_eq!(a.dims(), &[1, 16, 32]);
    let d = |x: &Tensor, y: &Tensor| (x - y).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    assert_eq!(d(&a, &b), 0.0);
    assert!(d(&a, &c) > 1e-4, "different view words must give different embeddings");
}

/// Fixed draw helper.
fn draw(model: &SdModel, seed: u64, t: usize) -> SdsDraw {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut d = SdsDraw::sample(model, 1, &strandhead_guide::TimestepRange::geometry(), 0, 1, &mut rng).unwrap();
    d.t = t;
    d
}

#[test]
fn sds_pixel_gradient_matches_finite_differences_through_resize_and_vae() {
    // f64 so that central differences resolve the gradient. candle's fused LayerNorm (CLIP,
    // UNet transformers) has no f64 kernel, so the UNet is replaced by a fixed predictor that
    // depends on x_t; the pixel chain under test (resize, VAE posterior draw, SDS surrogate,
    // backward) is the one `sds_images` runs.
    let m = SdModel::load(&tiny_dir().join(DEPTH_ADAPTED), &Device::Cpu, DType::F64).unwrap();
    let dev = Device::Cpu;
    let shape = m.latent_shape(1);
    let bu = Tensor::randn(0f64, 1.0, shape, &dev).unwrap();
    let bc = Tensor::randn(0f64, 1.0, shape, &dev).unwrap();
    let predict = |x: &Tensor, _t: usize| Ok((((x * 0.3)? + &bu)?, ((x * -0.2)? + &bc)?));
    // Rendered at 48 px and resized to the model's 32 px, so the resize is in the chain.
    let img = random_image(7, 48);
    let dr = draw(&m, 3, 500);
    let (loss, grad) = sds_images_with(&m, &img, 50.0, &dr, predict).unwrap();
    assert!(loss.is_finite() && loss > 0.0);
    assert_eq!(grad.len(), img.data.len());
    // The target z − grad at the current image, held fixed (the stop-gradient).
    let to_t = |im: &ImageBatch| {
        Tensor::from_slice(&im.data, (1, 48, 48, 3), &dev)
            .unwrap()
            .to_dtype(DType::F64)
            .unwrap()
            .permute((0, 3, 1, 2))
            .unwrap()
    };
    let z0 = m.encode(&to_t(&img), dr.posterior.as_ref()).unwrap();
    let terms = sds_on_latents(&z0, &dr.noise, dr.t, &m.schedule, 50.0, predict).unwrap();
    let target = (&z0 - &terms.grad).unwrap();
    let surrogate = |im: &ImageBatch| -> f64 {
        let z = m.encode(&to_t(im), dr.posterior.as_ref()).unwrap();
        ((z - &target).unwrap().sqr().unwrap().sum_all().unwrap().to_scalar::<f64>().unwrap()) * 0.5
    };
    assert!((surrogate(&img) - loss).abs() < 1e-9 * loss.max(1.0));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let h = 1e-3f32;
    let mut worst = 0.0f64;
    let gmax = grad.iter().fold(0.0f32, |a, g| a.max(g.abs())) as f64;
    for _ in 0..12 {
        let i = rng.gen_range(0..img.data.len());
        let mut a = img.clone();
        let mut b = img.clone();
        a.data[i] += h;
        b.data[i] -= h;
        let step = a.data[i] as f64 - b.data[i] as f64;
        let fd = (surrogate(&a) - surrogate(&b)) / step;
        let err = (fd - grad[i] as f64).abs() / gmax;
        worst = worst.max(err);
    }
    assert!(worst < 1e-3, "worst error {worst} relative to max |g| {gmax}");
}

#[test]
fn sds_with_an_exact_denoiser_moves_the_image_toward_its_target() {
    let m = SdModel::load(&tiny_dir().join(NORMAL_ADAPTED), &Device::Cpu, DType::F64).unwrap();
    let dev = Device::Cpu;
    let to_t = |d: &[f32]| {
        Tensor::from_slice(d, (1, 32, 32, 3), &dev)
            .unwrap()
            .to_dtype(DType::F64)
            .unwrap()
            .permute((0, 3, 1, 2))
            .unwrap()
    };
    let target = random_image(21, 32);
    let z_star = m.encode(&to_t(&target.data), None).unwrap();
    let mut x = random_image(22, 32);
    let dist = |x: &ImageBatch| {
        let z = m.encode(&to_t(&x.data), None).unwrap();
        (z - &z_star).unwrap().sqr().unwrap().sum_all().unwrap().to_scalar::<f64>().unwrap().sqrt()
    };
    let d0 = dist(&x);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for step in 0..40 {
        let t = rng.gen_range(20..=800);
        let a = m.schedule.alpha_bar(t);
        let noise = Tensor::randn(0f64, 1.0, m.latent_shape(1), &dev).unwrap();
        let var = candle_core::Var::from_tensor(&to_t(&x.data)).unwrap();
        let z = m.encode(var.as_tensor(), None).unwrap();
        // ε̂(x_t) = (x_t − √ᾱ z*)/√(1 − ᾱ): the exact noise for the target latent.
        let exact = |x_t: &Tensor, _t: usize| {
            let e = ((x_t - (&z_star * a.sqrt())?)? / (1.0 - a).sqrt())?;
            Ok((e.clone(), e))
        };
        let terms = sds_on_latents(&z, &noise, t, &m.schedule, 7.5, exact).unwrap();
        let g = terms.loss.backward().unwrap();
        let gx: Vec<f64> =
            g.get(var.as_tensor()).unwrap().permute((0, 2, 3, 1)).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        let gn = gx.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
        let lr = 0.5 / (1.0 + step as f64 * 0.05);
        for (p, gv) in x.data.iter_mut().zip(&gx) {
            *p = (*p as f64 - lr * gv / gn).clamp(0.0, 1.0) as f32;
        }
    }
    let d1 = dist(&x);
    assert!(d1 < 0.6 * d0, "latent distance to the target {d0} → {d1}");
}

#[test]
fn zero_initialised_controlnet_leaves_the_unet_output_unchanged() {
    let mut m = SdModel::load(&tiny_dir().join(NORMAL_ALIGNED), &Device::Cpu, DType::F32).unwrap();
    let (u, c) = (m.embed("").unwrap(), m.embed("a woman, front view").unwrap());
    let dev = Device::Cpu;
    let x_t = Tensor::randn(0f32, 1.0, m.latent_shape(1), &dev).unwrap();
    let cond = Tensor::rand(0f32, 1.0, (1, 3, TINY_IMAGE, TINY_IMAGE), &dev).unwrap();
    let load = |dir: &Path| {
        let spec = controlnet_spec(&JsonFile::read(&dir.join("config.json"), "").unwrap()).unwrap();
        let w = WeightFile::find(dir).unwrap();
        ControlNet::new(WeightFile::open(&w, &dev).unwrap().var_builder(DType::F32, &dev), &spec).unwrap()
    };
    let zdir = tempfile::tempdir().unwrap();
    write_tiny_controlnet(zdir.path(), &TinyOptions { zero_controlnet: true, ..Default::default() }).unwrap();
    let zero_net = load(zdir.path());
    let trained_net = load(&tiny_dir().join(CONTROLNET_NORMAL));
    let (pu, pc) = m.predict(&x_t, 400, &u, &c, None).unwrap();
    let (zu, zc) = m.predict(&x_t, 400, &u, &c, Some((&zero_net, &cond, 1.0))).unwrap();
    let (tu, _) = m.predict(&x_t, 400, &u, &c, Some((&trained_net, &cond, 1.0))).unwrap();
    let d = |a: &Tensor, b: &Tensor| (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
    assert_eq!(d(&pu, &zu), 0.0);
    assert_eq!(d(&pc, &zc), 0.0);
    assert!(d(&pu, &tu) > 1e-3, "non-zero ControlNet residuals must change the prediction");
    // Residual count = 1 (conv_in) + per block layers (+1 downsample).
    let r = trained_net
        .forward(
            &Tensor::cat(&[&x_t, &x_t], 0).unwrap(),
            400.0,
            &Tensor::cat(&[&u, &c], 0).unwrap(),
            &Tensor::cat(&[&cond, &cond], 0).unwrap(),
            1.0,
        )
        .unwrap();
    assert_eq!(r.down.len(), 1 + 2 + 1);
}

#[test]
fn colour_guidance_runs_through_the_controlnet() {
    let mut g = HumanNormGuidance::texture(tiny_dir(), &HumanNormOptions::default()).unwrap();
    let img = random_image(1, 32);
    let normal = random_image(2, 32);
    let req = GuidanceRequest {
        images: &img,
        kind: PassKind::Colour,
        control: Some(&normal),
        view: ViewWord::Front,
        prompt: "a man with red hair",
        step: 3,
        steps: 10,
    };
    let out = g.guide(&req).unwrap();
    assert!(out.loss.is_finite() && out.grad.iter().all(|v| v.is_finite()));
    assert!(out.grad.iter().any(|v| *v != 0.0));
    assert!((20..=800).contains(&out.timestep));
    // Same request ⇒ same bytes.
    let again = g.guide(&req).unwrap();
    assert_eq!(out, again);
    // Without the control image the colour pass refuses.
    let err = g.guide(&GuidanceRequest { control: None, ..req }).unwrap_err();
    assert!(err.to_string().contains("control"), "{err}");
}

#[test]
fn fp16_weights_load_and_agree_with_fp32() {
    let d16 = tempfile::tempdir().unwrap();
    let d32 = tempfile::tempdir().unwrap();
    write_tiny_weights(d16.path(), &TinyOptions { fp16: true, ..Default::default() }).unwrap();
    write_tiny_weights(d32.path(), &TinyOptions { fp16: false, ..Default::default() }).unwrap();
    let f16_file = d16.path().join(NORMAL_ADAPTED).join("unet/diffusion_pytorch_model.fp16.safetensors");
    assert!(f16_file.is_file());
    let opts = HumanNormOptions::default();
    let mut a = HumanNormGuidance::geometry(d16.path(), &opts).unwrap();
    let mut b = HumanNormGuidance::geometry(d32.path(), &opts).unwrap();
    let img = random_image(4, 32);
    let req = GuidanceRequest {
        images: &img,
        kind: PassKind::Normal,
        control: None,
        view: ViewWord::LeftSide,
        prompt: "a man",
        step: 0,
        steps: 1,
    };
    let (ga, gb) = (a.guide(&req).unwrap(), b.guide(&req).unwrap());
    assert_eq!(ga.timestep, gb.timestep);
    // fp16 storage rounds the weights (rel. 1e-3); the gradients follow within a few percent.
    let dot: f64 = ga.grad.iter().zip(&gb.grad).map(|(x, y)| (*x as f64) * (*y as f64)).sum();
    let na: f64 = ga.grad.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    let nb: f64 = gb.grad.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    assert!(dot / (na * nb) > 0.99, "cosine {}", dot / (na * nb));
    assert!((na / nb - 1.0).abs() < 0.05);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &p);
        } else {
            std::fs::copy(e.path(), p).unwrap();
        }
    }
}

fn broken_copy() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    copy_dir(&tiny_dir().join(NORMAL_ADAPTED), &d.path().join(NORMAL_ADAPTED));
    copy_dir(&tiny_dir().join(DEPTH_ADAPTED), &d.path().join(DEPTH_ADAPTED));
    let p = d.path().to_path_buf();
    (d, p)
}

fn rewrite_tensors(file: &Path, edit: impl FnOnce(&mut std::collections::HashMap<String, Tensor>)) {
    let mut t = candle_core::safetensors::load(file, &Device::Cpu).unwrap();
    edit(&mut t);
    candle_core::safetensors::save(&t, file).unwrap();
}

fn load_err(dir: &Path) -> GuideError {
    match HumanNormGuidance::geometry(dir, &HumanNormOptions::default()) {
        Ok(_) => panic!("loading a broken folder succeeded"),
        Err(e) => e,
    }
}

#[test]
fn broken_folders_fail_with_errors_naming_file_and_tensor() {
    // Missing model folder.
    let (_d, dir) = broken_copy();
    std::fs::remove_dir_all(dir.join(DEPTH_ADAPTED)).unwrap();
    let e = load_err(&dir).to_string();
    assert!(e.contains(DEPTH_ADAPTED) && e.contains("missing"), "{e}");

    // Missing tensor.
    let (_d, dir) = broken_copy();
    let f = dir.join(NORMAL_ADAPTED).join("unet/diffusion_pytorch_model.safetensors");
    rewrite_tensors(&f, |t| {
        t.remove("mid_block.resnets.0.conv1.weight").unwrap();
    });
    let e = load_err(&dir).to_string();
    assert!(e.contains("mid_block.resnets.0.conv1.weight") && e.contains("diffusion_pytorch_model.safetensors"), "{e}");
    assert!(e.contains("missing"), "{e}");

    // Wrong shape.
    let (_d, dir) = broken_copy();
    let f = dir.join(NORMAL_ADAPTED).join("vae/diffusion_pytorch_model.safetensors");
    rewrite_tensors(&f, |t| {
        t.insert("encoder.conv_in.weight".into(), Tensor::zeros((16, 3, 5, 5), DType::F32, &Device::Cpu).unwrap());
    });
    let e = load_err(&dir).to_string();
    assert!(e.contains("encoder.conv_in.weight") && e.contains("vae") && e.contains("shape"), "{e}");

    // Wrong dtype.
    let (_d, dir) = broken_copy();
    let f = dir.join(DEPTH_ADAPTED).join("text_encoder/model.safetensors");
    rewrite_tensors(&f, |t| {
        t.insert("text_model.final_layer_norm.weight".into(), Tensor::zeros(32, DType::I64, &Device::Cpu).unwrap());
    });
    // A non-float tensor the model needs is refused when the model asks for it (unused
    // non-float tensors such as an int64 `position_ids` are skipped): the error names the
    // file, the tensor and the dtype problem.
    let e = load_err(&dir).to_string();
    assert!(
        e.contains("text_encoder/model.safetensors")
            && e.contains("final_layer_norm.weight")
            && e.contains("not a float type"),
        "{e}"
    );

    // Malformed config (a key of the wrong type) and missing tokenizer file.
    let (_d, dir) = broken_copy();
    let cfg = dir.join(NORMAL_ADAPTED).join("unet/config.json");
    let text =
        std::fs::read_to_string(&cfg).unwrap().replace("\"layers_per_block\": 1", "\"layers_per_block\": \"one\"");
    std::fs::write(&cfg, text).unwrap();
    let e = load_err(&dir).to_string();
    assert!(e.contains("unet/config.json") && e.contains("layers_per_block"), "{e}");
    let (_d, dir) = broken_copy();
    std::fs::remove_file(dir.join(NORMAL_ADAPTED).join("tokenizer/merges.txt")).unwrap();
    let e = load_err(&dir).to_string();
    assert!(e.contains("merges.txt"), "{e}");

    // Inconsistent shapes between models of one folder.
    let (_d, dir) = broken_copy();
    let cfg = dir.join(DEPTH_ADAPTED).join("unet/config.json");
    let text =
        std::fs::read_to_string(&cfg).unwrap().replace("\"cross_attention_dim\": 32", "\"cross_attention_dim\": 48");
    std::fs::write(&cfg, text).unwrap();
    let e = load_err(&dir).to_string();
    assert!(e.contains("cross_attention_dim"), "{e}");
}

#[test]
fn tiny_weights_are_reproducible_and_never_overwrite() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    write_tiny_weights(&a.path().join("w"), &TinyOptions::default()).unwrap();
    write_tiny_weights(&b.path().join("w"), &TinyOptions::default()).unwrap();
    for f in ["unet/diffusion_pytorch_model.safetensors", "text_encoder/model.safetensors", "tokenizer/vocab.json"] {
        let read = |d: &Path| std::fs::read(d.join("w").join(NORMAL_ADAPTED).join(f)).unwrap();
        assert!(read(a.path()) == read(b.path()), "{f} differs between runs with the same seed");
    }
    // The two geometry models get different seeds.
    let unet =
        |m: &str| std::fs::read(a.path().join("w").join(m).join("unet/diffusion_pytorch_model.safetensors")).unwrap();
    assert!(unet(NORMAL_ADAPTED) != unet(DEPTH_ADAPTED));
    // A non-empty destination is refused and left alone; no temporary folder stays behind.
    let e = write_tiny_weights(&a.path().join("w"), &TinyOptions::default()).unwrap_err();
    assert!(e.to_string().contains("refusing"), "{e}");
    let names: Vec<_> = std::fs::read_dir(a.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
}
