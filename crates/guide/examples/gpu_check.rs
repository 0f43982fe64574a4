//! Times one hair-geometry SDS step and one texture step at 512² with full-size SD 1.5
//! random weights, and prints one JSON line. Run by `bench/gpu_check.sh` on a CUDA machine:
//!
//! ```text
//! cargo run --release -p strandhead-guide --features cuda --example gpu_check -- \
//!     --device cuda --dtype f16 --weights OUT/weights
//! ```
//!
//! The weights are generated locally (no network) when `--weights DIR` does not hold them
//! yet: every key and shape of `tests/fixtures/diffusers/manifest_sd15.json` (the official SD
//! 1.5 UNet/VAE/CLIP and ControlNet state dicts), N(0, 1/fan_in) matrices, unit norm scales,
//! zero biases, stored as `.fp16.safetensors` in the diffusers layout, with the fixture's real
//! CLIP BPE tokenizer. One SD folder serves as all three HumanNorm models (symlinks): the
//! timings do not depend on the values. `--tiny` uses the tiny test models instead (to check
//! the script on a CPU in seconds).

use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use strandhead_guide::humannorm::{
    HumanNormGuidance, HumanNormOptions, CONTROLNET_NORMAL, DEPTH_ADAPTED, NORMAL_ADAPTED, NORMAL_ALIGNED,
};
use strandhead_guide::texture_stage::{HairTextureStage, TextureStageOptions};
use strandhead_guide::{DType, Device, Guidance, HairGeometrySds, HairSdsOptions, MsdsLoss};
use strandhead_render::shapes::{groom_on_ellipsoid, standin_head};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diffusers")
}

/// Random tensors for every key of `model` in the manifest, written as fp16 safetensors.
fn write_random(manifest: &serde_json::Value, model: &str, path: &Path) -> Res<()> {
    let mut out = HashMap::new();
    for (k, v) in manifest["models"][model].as_object().ok_or("manifest without models")? {
        let shape: Vec<usize> =
            v["shape"].as_array().ok_or("shape")?.iter().map(|x| x.as_u64().unwrap_or(0) as usize).collect();
        let t = if shape.len() >= 2 {
            let fan_in: usize = shape[1..].iter().product();
            candle_core::Tensor::randn(0f32, 1.0 / (fan_in.max(1) as f32).sqrt(), shape.as_slice(), &Device::Cpu)?
        } else if k.contains("norm") && k.ends_with("weight") {
            candle_core::Tensor::ones(shape.as_slice(), DType::F32, &Device::Cpu)?
        } else {
            candle_core::Tensor::zeros(shape.as_slice(), DType::F32, &Device::Cpu)?
        };
        out.insert(k.clone(), t.to_dtype(DType::F16)?);
    }
    std::fs::create_dir_all(path.parent().ok_or("path")?)?;
    candle_core::safetensors::save(&out, path)?;
    Ok(())
}

fn write_config(manifest: &serde_json::Value, model: &str, class: &str, path: &Path) -> Res<()> {
    let mut cfg = manifest["configs"][model].clone();
    cfg["_class_name"] = class.into();
    std::fs::create_dir_all(path.parent().ok_or("path")?)?;
    std::fs::write(path, serde_json::to_string_pretty(&cfg)?)?;
    Ok(())
}

/// Full-size random SD 1.5 + ControlNet folders under `dir` (skipped when already there).
fn full_size_weights(dir: &Path) -> Res<()> {
    let sd = dir.join("sd15-random");
    if dir.join(CONTROLNET_NORMAL).join("diffusion_pytorch_model.fp16.safetensors").is_file() {
        return Ok(());
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("manifest_sd15.json"))?)?;
    let t = Instant::now();
    for (model, class, file) in [
        ("unet", "UNet2DConditionModel", "diffusion_pytorch_model.fp16.safetensors"),
        ("vae", "AutoencoderKL", "diffusion_pytorch_model.fp16.safetensors"),
        ("text_encoder", "CLIPTextModel", "model.fp16.safetensors"),
    ] {
        write_config(&manifest, model, class, &sd.join(model).join("config.json"))?;
        write_random(&manifest, model, &sd.join(model).join(file))?;
    }
    let fixture_sd = fixtures().join("weights/normal-aligned-sd1.5");
    for sub in ["tokenizer", "scheduler"] {
        std::fs::create_dir_all(sd.join(sub))?;
        for e in std::fs::read_dir(fixture_sd.join(sub))? {
            let e = e?;
            std::fs::copy(e.path(), sd.join(sub).join(e.file_name()))?;
        }
    }
    for name in [NORMAL_ADAPTED, DEPTH_ADAPTED, NORMAL_ALIGNED] {
        let link = dir.join(name);
        if !link.exists() {
            std::os::unix::fs::symlink("sd15-random", &link)?;
        }
    }
    let cn = dir.join(CONTROLNET_NORMAL);
    write_config(&manifest, "controlnet", "ControlNetModel", &cn.join("config.json"))?;
    write_random(&manifest, "controlnet", &cn.join("diffusion_pytorch_model.fp16.safetensors"))?;
    eprintln!("gpu_check: full-size random weights written to {} in {:.0} s", dir.display(), t.elapsed().as_secs_f64());
    Ok(())
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let flag = |f: &str| args.iter().position(|a| a == f).and_then(|i| args.get(i + 1)).cloned();
    let tiny = args.iter().any(|a| a == "--tiny");
    let device_name = flag("--device").unwrap_or_else(|| "cpu".into());
    let device = strandhead_guide::device_from_name(&device_name)?;
    let dtype = match flag("--dtype").as_deref().unwrap_or("f32") {
        "f16" => DType::F16,
        "f32" => DType::F32,
        other => return Err(format!("--dtype {other}: use f16 or f32").into()),
    };
    let keep = tempfile::tempdir()?;
    let dir = match flag("--weights") {
        Some(d) => PathBuf::from(d),
        None => keep.path().join("weights"),
    };
    if tiny {
        if !dir.join(NORMAL_ADAPTED).is_dir() {
            strandhead_guide::tiny::write_tiny_weights(&dir, &Default::default())?;
        }
    } else {
        full_size_weights(&dir)?;
    }
    let (strands, points) = (3000, 100);
    let head = standin_head();
    let guides = groom_on_ellipsoid(Vec3::new(0.0, 1.72, 0.0), Vec3::new(0.078, 0.115, 0.098), strands, points, 7);
    let opts = HumanNormOptions { device: device.clone(), dtype, ..Default::default() };
    let prompt = "a man with long wavy hair";

    let t = Instant::now();
    let sds_opts = HairSdsOptions { humannorm: opts.clone(), ..HairSdsOptions::for_scalp_area(0.03) };
    let mut sds = HairGeometrySds::from_weights(&dir, prompt, &head, sds_opts)?;
    let load_geometry = secs(t);
    let mut grad = vec![Vec3::ZERO; guides.num_points()];
    sds.add_gradients(0, 5000, &guides, &mut grad)?; // warm-up (kernels, embeddings)
    let t = Instant::now();
    let loss = sds.add_gradients(1, 5000, &guides, &mut grad)?;
    let geometry_step = secs(t);
    drop(sds);

    let t = Instant::now();
    let g = HumanNormGuidance::texture(&dir, &opts)?;
    let size = g.preferred_size();
    let load_texture = secs(t);
    let uv: Vec<Vec2> = (0..strands).map(|i| Vec2::new((i % 60) as f32 / 60.0, (i / 60) as f32 / 50.0)).collect();
    let topts = TextureStageOptions { fine_steps: 2, coarse_steps: 2, ..TextureStageOptions::for_scalp_area(0.03) };
    let mut stage = HairTextureStage::new(Box::new(g), prompt, &head, &guides, &uv, topts, &device)?;
    stage.sds_step(0, 2000)?; // warm-up
    let t = Instant::now();
    stage.sds_step(1, 2000)?;
    let texture_step = secs(t);
    let l1 = MsdsLoss::l1(&Default::default());
    let t = Instant::now();
    stage.msds_step(0, &l1)?; // a new target: encode, 21 DDIM steps with ControlNet + CFG, decode
    let msds_new_target = secs(t);
    let t = Instant::now();
    stage.msds_step(1, &l1)?;
    let msds_cached = secs(t);
    let line = serde_json::json!({
        "device": device_name,
        "dtype": format!("{dtype:?}").to_lowercase(),
        "weights": if tiny { "tiny" } else { "full-size random SD 1.5 + ControlNet" },
        "resolution": size,
        "guides": strands,
        "points_per_guide": points,
        "load_geometry_s": load_geometry,
        "geometry_sds_step_s": geometry_step,
        "geometry_loss": loss,
        "load_texture_s": load_texture,
        "texture_sds_step_s": texture_step,
        "msds_step_new_target_s": msds_new_target,
        "msds_step_cached_target_s": msds_cached,
    });
    println!("{line}");
    Ok(())
}
