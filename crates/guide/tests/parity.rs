//! Parity with the reference implementations (diffusers 0.43, transformers 5.27, torch 2.16):
//! `tests/fixtures/diffusers/` holds reduced-width SD 1.5-architecture models saved with
//! `save_pretrained` and the reference libraries' outputs for fixed inputs, written once by
//! `bench/diffusers_parity.py`. Everything here loads through the normal loading code
//! (`SdModel::load_with`, `load_controlnet`) and must match to 1e-4 (f32), relative to the
//! reference's largest magnitude when that exceeds 1.
#![cfg(feature = "diffusion")]

use candle_core::{DType, Device, Tensor};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use strandhead_guide::humannorm::{load_controlnet, SdModel};
use strandhead_guide::msds::ddim_step;

const TOL: f32 = 1e-4;

/// Where the comparisons run: `STRANDHEAD_PARITY_DEVICE` (cpu, cuda, cuda:N; bench/gpu_check.sh
/// sets cuda), CPU by default.
fn dev() -> Device {
    let name = std::env::var("STRANDHEAD_PARITY_DEVICE").unwrap_or_else(|_| "cpu".into());
    strandhead_guide::device_from_name(&name).expect("STRANDHEAD_PARITY_DEVICE")
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diffusers")
}

fn sd_dir() -> PathBuf {
    fixtures().join("weights/normal-aligned-sd1.5")
}

fn refs() -> HashMap<String, Tensor> {
    candle_core::safetensors::load(fixtures().join("reference.safetensors"), &dev()).unwrap()
}

fn meta() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixtures().join("reference.json")).unwrap()).unwrap()
}

/// Largest |a − b| and the reference's largest |b|.
fn max_diff(a: &Tensor, b: &Tensor) -> (f32, f32) {
    assert_eq!(a.dims(), b.dims(), "shapes differ");
    let a: Vec<f32> = a.to_dtype(DType::F32).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    let b: Vec<f32> = b.to_dtype(DType::F32).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    let d = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    (d, b.iter().map(|y| y.abs()).fold(0.0f32, f32::max))
}

fn assert_close(what: &str, ours: &Tensor, reference: &Tensor, tol: f32) {
    let (d, scale) = max_diff(ours, reference);
    let bound = tol * scale.max(1.0);
    assert!(d <= bound, "{what}: max |ours − diffusers| = {d:e} > {bound:e} (reference max |x| = {scale})");
}

/// The UNet path (UNet, ControlNet) against diffusers run with tanh-approximated GELU in GEGLU,
/// which is what candle's transformer blocks compute, to TOL; and against stock diffusers
/// (exact erf GELU) to the gap that one difference makes (measured 2.8e-4 at |x| ≈ 2).
fn assert_unet_close(what: &str, ours: &Tensor, r: &HashMap<String, Tensor>, key: &str) {
    assert_close(what, ours, &r[&format!("{key}_tanh")], TOL);
    let (d, scale) = max_diff(ours, &r[key]);
    eprintln!("{what}: max |ours − stock diffusers (erf GELU)| = {d:e} (reference max {scale})");
    assert!(d <= 1e-3 * scale.max(1.0), "{what}: {d:e} from stock diffusers");
}

fn model() -> SdModel {
    SdModel::load_with(&sd_dir(), &dev(), DType::F32, true).unwrap()
}

#[test]
fn real_bpe_token_ids_match_transformers() {
    let m = model();
    let r = refs();
    let ids = &r["token_ids"];
    let prompts = meta()["prompts"].as_array().unwrap().clone();
    for (i, p) in prompts.iter().enumerate() {
        let want: Vec<i64> = ids.get(i).unwrap().to_vec1().unwrap();
        let got: Vec<i64> = m.tokenizer().encode(p.as_str().unwrap(), 77).unwrap().iter().map(|&x| x as i64).collect();
        assert_eq!(got, want, "token ids of {p}");
    }
}

#[test]
fn text_encoder_last_hidden_state_matches_transformers() {
    let m = model();
    let r = refs();
    let (ids, hidden) = (&r["token_ids"], &r["last_hidden_state"]);
    let ids = ids.to_dtype(DType::U32).unwrap();
    let ours = m.text_encoder().forward(&ids).unwrap();
    assert_close("last_hidden_state", &ours, hidden, TOL);
}

#[test]
fn vae_posterior_and_decoder_match_diffusers() {
    let m = model();
    let r = refs();
    let (mean, std) = m.vae_encoder().posterior(&r["vae_input"]).unwrap();
    assert_close("VAE posterior mean", &mean, &r["vae_mean"], TOL);
    assert_close("VAE posterior std", &std, &r["vae_std"], TOL);
    // decode() takes scaled latents and returns pixels in [0, 1].
    let scaled = (&r["vae_mean"] * m.vae_encoder().spec().scaling_factor).unwrap();
    let ours = m.decode(&scaled).unwrap();
    let want = ((&r["vae_decoded"] + 1.0).unwrap() * 0.5).unwrap().clamp(0f32, 1f32).unwrap();
    assert_close("VAE decoder", &ours, &want, TOL);
}

#[test]
fn unet_epsilon_matches_diffusers_at_two_timesteps() {
    let m = model();
    let r = refs();
    let hidden = &r["last_hidden_state"];
    let (uncond, cond) = (hidden.narrow(0, 0, 1).unwrap(), hidden.narrow(0, 1, 1).unwrap());
    for t in meta()["timesteps"].as_array().unwrap() {
        let t = t.as_u64().unwrap() as usize;
        let (u, c) = m.predict(&r["x_t"], t, &uncond, &cond, None).unwrap();
        assert_unet_close(&format!("UNet ε uncond t={t}"), &u, &r, &format!("unet_uncond_t{t}"));
        assert_unet_close(&format!("UNet ε cond t={t}"), &c, &r, &format!("unet_cond_t{t}"));
    }
}

#[test]
fn controlnet_residuals_and_controlled_unet_match_diffusers() {
    let m = model();
    let r = refs();
    let meta = meta();
    let (net, notes) =
        load_controlnet(&fixtures().join("weights/controlnet-normal-sd1.5"), &dev(), DType::F32).unwrap();
    assert!(notes.is_empty(), "{notes:?}");
    let cond = r["last_hidden_state"].narrow(0, 1, 1).unwrap();
    let t = meta["control_t"].as_f64().unwrap();
    let scale = meta["control_scale"].as_f64().unwrap();
    let res = net.forward(&r["x_t"], t, &cond, &r["control_image"], scale).unwrap();
    assert_eq!(res.down.len() as u64, meta["control_down"].as_u64().unwrap());
    for (i, d) in res.down.iter().enumerate() {
        assert_unet_close(&format!("ControlNet down residual {i}"), d, &r, &format!("control_down_{i}"));
    }
    assert_unet_close("ControlNet mid residual", &res.mid, &r, "control_mid");
    let out = m.unet().forward_with_additional_residuals(&r["x_t"], t, &cond, Some(&res.down), Some(&res.mid)).unwrap();
    assert_unet_close("UNet with ControlNet residuals", &out, &r, "unet_controlled");
}

#[test]
fn ddim_step_and_schedule_match_diffusers() {
    let m = model();
    let r = refs();
    let meta = meta();
    let want: Vec<f64> = r["alphas_cumprod"].to_vec1().unwrap();
    let d = m.schedule.alphas_cumprod.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert_eq!(m.schedule.len(), want.len());
    assert!(d < 1e-6, "ᾱ_t differs from DDIMScheduler's by {d:e}");
    let (t, prev) = (meta["ddim_t"].as_u64().unwrap() as usize, meta["ddim_prev_t"].as_u64().unwrap() as usize);
    let hidden = &r["last_hidden_state"];
    let (uncond, cond) = (hidden.narrow(0, 0, 1).unwrap(), hidden.narrow(0, 1, 1).unwrap());
    let (u, c) = m.predict(&r["x_t"], t, &uncond, &cond, None).unwrap();
    let eps = strandhead_guide::sds::classifier_free(&u, &c, meta["ddim_cfg"].as_f64().unwrap()).unwrap();
    assert_unet_close("CFG ε of the DDIM step", &eps, &r, "ddim_eps");
    let (x_prev, x0) = ddim_step(&m.schedule, &r["x_t"], &r["ddim_eps"], t, Some(prev)).unwrap();
    assert_close("DDIM prev_sample", &x_prev, &r["ddim_prev_sample"], TOL);
    assert_close("DDIM pred_original_sample", &x0, &r["ddim_pred_original"], TOL);
}

/// Copies the SD folder into a temp dir so that a test can break one thing in it.
fn copy_sd(to: &Path) -> PathBuf {
    fn copy(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            if p.is_dir() {
                copy(&p, &to.join(e.file_name()));
            } else {
                std::fs::copy(&p, to.join(e.file_name())).unwrap();
            }
        }
    }
    let dst = to.join("normal-aligned-sd1.5");
    copy(&sd_dir(), &dst);
    dst
}

#[test]
fn a_renamed_key_fails_the_load_naming_the_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let sd = copy_sd(dir.path());
    let file = sd.join("unet/diffusion_pytorch_model.fp16.safetensors");
    let mut t = candle_core::safetensors::load(&file, &Device::Cpu).unwrap();
    let name = "down_blocks.1.attentions.0.transformer_blocks.0.attn2.to_k.weight";
    let v = t.remove(name).expect("the fixture has the key");
    t.insert(name.replace("to_k", "to_key"), v);
    candle_core::safetensors::save(&t, &file).unwrap();
    let e = SdModel::load(&sd, &Device::Cpu, DType::F32).err().expect("renamed key must fail").to_string();
    assert!(e.contains(name) && e.contains("missing"), "{e}");
}

#[test]
fn a_changed_layer_fails_the_comparison() {
    // The GroupNorm ε of every UNet resnet (norm_eps 1e-5 → 1e-1) changes one layer's math;
    // the parity comparison must see it.
    let dir = tempfile::tempdir().unwrap();
    let sd = copy_sd(dir.path());
    let cfg = sd.join("unet/config.json");
    let text = std::fs::read_to_string(&cfg).unwrap().replace("\"norm_eps\": 1e-05", "\"norm_eps\": 0.1");
    std::fs::write(&cfg, text).unwrap();
    let m = SdModel::load(&sd, &dev(), DType::F32).unwrap();
    let r = refs();
    let hidden = &r["last_hidden_state"];
    let (uncond, cond) = (hidden.narrow(0, 0, 1).unwrap(), hidden.narrow(0, 1, 1).unwrap());
    let (_, c) = m.predict(&r["x_t"], 781, &uncond, &cond, None).unwrap();
    let (d, scale) = max_diff(&c, &r["unet_cond_t781_tanh"]);
    eprintln!("norm_eps 0.1: max diff {d:e} (reference max {scale})");
    assert!(d > 10.0 * TOL * scale.max(1.0), "a changed layer went unnoticed: max diff {d:e}");
}
