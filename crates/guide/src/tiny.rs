//! Tiny randomly initialised HumanNorm-layout weights: the same architectures as SD 1.5 (UNet
//! with cross-attention and plain blocks, VAE, CLIP text encoder, BPE tokenizer files, DDPM
//! scheduler config, normal ControlNet) at a few dozen channels, written as diffusers folders
//! exactly as `--weights DIR` expects them. They let tests and users check the whole wiring
//! (loading by name, SDS through VAE, UNet and ControlNet, gradients to strand points)
//! without the real weights. Values are seeded: same seed ⇒ same bytes.
//!
//! Tensor names come from building each model over an empty `VarMap` (so they are exactly the
//! names the loaders ask for); the VAE attention is renamed to the current diffusers names
//! (`to_q`, `to_k`, `to_v`, `to_out.0`), which is what released SD 1.5 folders contain.

use crate::clip::ClipText;
use crate::config::{self, JsonFile};
use crate::controlnet::{controlnet_spec, ControlNet};
use crate::humannorm::{seeded_normal, CONTROLNET_NORMAL, DEPTH_ADAPTED, NORMAL_ADAPTED, NORMAL_ALIGNED};
use crate::vae::VaeEncoder;
use crate::GuideError;
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use candle_transformers::models::stable_diffusion::unet_2d::UNet2DConditionModel;
use candle_transformers::models::stable_diffusion::vae::AutoEncoderKL;
use rand::SeedableRng;
use serde_json::json;
use std::collections::HashMap;
use std::path::Path;

/// Settings of [`write_tiny_weights`].
#[derive(Clone, Copy, Debug, Default)]
pub struct TinyOptions {
    pub seed: u64,
    /// Store tensors as fp16 (as released SD fine-tunes often are).
    pub fp16: bool,
    /// Zero the ControlNet's zero convolutions and conditioning output, as a freshly
    /// initialised ControlNet has them (its residuals are then exactly zero).
    pub zero_controlnet: bool,
}

/// Image side of the tiny models.
pub const TINY_IMAGE: usize = 32;

fn unet_config(controlnet: bool) -> serde_json::Value {
    let mut v = json!({
        "_class_name": if controlnet { "ControlNetModel" } else { "UNet2DConditionModel" },
        "in_channels": 4,
        "out_channels": 4,
        "sample_size": TINY_IMAGE / 4,
        "block_out_channels": [32, 64],
        "down_block_types": ["CrossAttnDownBlock2D", "DownBlock2D"],
        "up_block_types": ["UpBlock2D", "CrossAttnUpBlock2D"],
        "layers_per_block": 1,
        "attention_head_dim": 2,
        "cross_attention_dim": 32,
        "norm_num_groups": 32,
        "norm_eps": 1e-5,
        "flip_sin_to_cos": true,
        "freq_shift": 0,
        "downsample_padding": 1,
        "mid_block_scale_factor": 1,
        "center_input_sample": false,
        "use_linear_projection": false
    });
    if controlnet {
        let o = v.as_object_mut().expect("object");
        o.remove("up_block_types");
        o.remove("out_channels");
        o.insert("conditioning_embedding_out_channels".into(), json!([8, 16, 16]));
        o.insert("conditioning_channels".into(), json!(3));
    }
    v
}

fn vae_config() -> serde_json::Value {
    json!({
        "_class_name": "AutoencoderKL",
        "in_channels": 3,
        "out_channels": 3,
        "block_out_channels": [16, 32, 32],
        "down_block_types": ["DownEncoderBlock2D", "DownEncoderBlock2D", "DownEncoderBlock2D"],
        "up_block_types": ["UpDecoderBlock2D", "UpDecoderBlock2D", "UpDecoderBlock2D"],
        "layers_per_block": 1,
        "latent_channels": 4,
        "norm_num_groups": 8,
        "sample_size": TINY_IMAGE,
        "scaling_factor": 0.18215
    })
}

fn scheduler_config() -> serde_json::Value {
    json!({
        "_class_name": "DDIMScheduler",
        "beta_start": 0.00085,
        "beta_end": 0.012,
        "beta_schedule": "scaled_linear",
        "num_train_timesteps": 1000,
        "prediction_type": "epsilon",
        "clip_sample": false,
        "set_alpha_to_one": false,
        "steps_offset": 1
    })
}

/// GPT-2's byte → printable character map (the byte-level BPE alphabet).
pub fn byte_alphabet() -> Vec<char> {
    let mut keep: Vec<u32> = (33..=126).chain(161..=172).chain(174..=255).collect();
    let mut extra = 0;
    let mut map = vec!['\0'; 256];
    for b in 0..256u32 {
        if keep.contains(&b) {
            map[b as usize] = char::from_u32(b).expect("latin-1");
        } else {
            map[b as usize] = char::from_u32(256 + extra).expect("valid");
            extra += 1;
        }
    }
    keep.clear();
    map
}

/// Tiny CLIP BPE files: the byte alphabet (with and without `</w>`), the special tokens and a
/// few merges ("hair" is one token). Returns (vocab.json, merges.txt, vocabulary size).
pub fn tiny_tokenizer_files() -> (String, String, usize) {
    let mut vocab: Vec<String> = Vec::new();
    for c in byte_alphabet() {
        vocab.push(c.to_string());
    }
    for c in byte_alphabet() {
        vocab.push(format!("{c}</w>"));
    }
    let merges = [("h", "a"), ("i", "r</w>"), ("ha", "ir</w>"), ("c", "u"), ("cu", "r"), ("l", "y</w>")];
    for (a, b) in merges {
        vocab.push(format!("{a}{b}"));
    }
    vocab.push("<|startoftext|>".into());
    vocab.push("<|endoftext|>".into());
    let map: serde_json::Map<String, serde_json::Value> =
        vocab.iter().enumerate().map(|(i, t)| (t.clone(), json!(i))).collect();
    let mut m = String::from("#version: 0.2\n");
    for (a, b) in merges {
        m.push_str(&format!("{a} {b}\n"));
    }
    (serde_json::to_string(&map).expect("json"), m, vocab.len())
}

fn clip_config(vocab: usize) -> serde_json::Value {
    json!({
        "architectures": ["CLIPTextModel"],
        "vocab_size": vocab,
        "hidden_size": 32,
        "intermediate_size": 64,
        "num_hidden_layers": 2,
        "num_attention_heads": 2,
        "max_position_embeddings": 16,
        "hidden_act": "quick_gelu",
        "layer_norm_eps": 1e-5
    })
}

fn write(path: &Path, text: &str) -> Result<(), GuideError> {
    if let Some(p) = path.parent() {
        std::fs::create_dir_all(p).map_err(|e| GuideError::malformed(p, e.to_string()))?;
    }
    std::fs::write(path, text).map_err(|e| GuideError::malformed(path, e.to_string()))
}

fn write_json(path: &Path, v: &serde_json::Value) -> Result<(), GuideError> {
    write(path, &serde_json::to_string_pretty(v).expect("json"))
}

/// Replaces every variable of `vm` by seeded values (fan-in scaled normal weights, unit norm
/// scales, small biases), renames legacy attention names, and saves the safetensors file.
fn save_varmap(vm: &VarMap, path: &Path, seed: u64, fp16: bool, zero: &dyn Fn(&str) -> bool) -> Result<(), GuideError> {
    let data = vm.data().lock().expect("var map lock");
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out: HashMap<String, Tensor> = HashMap::new();
    for name in names {
        let var = &data[name];
        let dims = var.dims().to_vec();
        let n: usize = dims.iter().product();
        let is_norm = name.contains("norm") && dims.len() == 1;
        let values: Vec<f32> = if zero(name) {
            vec![0.0; n]
        } else if is_norm && name.ends_with("weight") {
            seeded_normal(&mut rng, n).iter().map(|v| 1.0 + 0.05 * v).collect()
        } else if dims.len() >= 2 {
            let fan_in: usize = dims[1..].iter().product();
            let s = 1.0 / (fan_in.max(1) as f32).sqrt();
            seeded_normal(&mut rng, n).iter().map(|v| v * s).collect()
        } else {
            seeded_normal(&mut rng, n).iter().map(|v| 0.02 * v).collect()
        };
        let t = Tensor::from_vec(values, dims, &Device::Cpu)?;
        let t = if fp16 { t.to_dtype(DType::F16)? } else { t };
        let renamed = name
            .replace("attentions.0.query.", "attentions.0.to_q.")
            .replace("attentions.0.key.", "attentions.0.to_k.")
            .replace("attentions.0.value.", "attentions.0.to_v.")
            .replace("attentions.0.proj_attn.", "attentions.0.to_out.0.");
        let vae_mid = name.starts_with("encoder.mid_block") || name.starts_with("decoder.mid_block");
        let renamed = if vae_mid { renamed } else { name.clone() };
        out.insert(renamed, t);
    }
    if let Some(p) = path.parent() {
        std::fs::create_dir_all(p).map_err(|e| GuideError::malformed(p, e.to_string()))?;
    }
    candle_core::safetensors::save(&out, path).map_err(|e| GuideError::malformed(path, e.to_string()))
}

fn weight_name(fp16: bool, base: &str) -> String {
    if fp16 {
        format!("{base}.fp16.safetensors")
    } else {
        format!("{base}.safetensors")
    }
}

/// Writes one tiny Stable Diffusion folder (unet, vae, text_encoder, tokenizer, scheduler).
pub fn write_tiny_sd(folder: &Path, opts: &TinyOptions) -> Result<(), GuideError> {
    let cpu = Device::Cpu;
    write_json(&folder.join("model_index.json"), &json!({"_class_name": "StableDiffusionPipeline"}))?;
    write_json(&folder.join("scheduler/scheduler_config.json"), &scheduler_config())?;
    let (vocab, merges, vocab_size) = tiny_tokenizer_files();
    write(&folder.join("tokenizer/vocab.json"), &vocab)?;
    write(&folder.join("tokenizer/merges.txt"), &merges)?;
    write_json(
        &folder.join("tokenizer/special_tokens_map.json"),
        &json!({"bos_token": "<|startoftext|>", "eos_token": "<|endoftext|>", "pad_token": "<|endoftext|>", "unk_token": "<|endoftext|>"}),
    )?;
    let no_zero = |_: &str| false;

    let p = folder.join("unet/config.json");
    write_json(&p, &unet_config(false))?;
    let spec = config::unet_spec(&JsonFile::read(&p, "")?)?;
    let vm = VarMap::new();
    UNet2DConditionModel::new(
        VarBuilder::from_varmap(&vm, DType::F32, &cpu),
        spec.in_channels,
        spec.out_channels,
        false,
        spec.config,
    )?;
    save_varmap(
        &vm,
        &folder.join("unet").join(weight_name(opts.fp16, "diffusion_pytorch_model")),
        opts.seed ^ 1,
        opts.fp16,
        &no_zero,
    )?;

    let p = folder.join("vae/config.json");
    write_json(&p, &vae_config())?;
    let spec = config::vae_spec(&JsonFile::read(&p, "")?)?;
    let vm = VarMap::new();
    VaeEncoder::new(VarBuilder::from_varmap(&vm, DType::F32, &cpu), &spec)?;
    // The decoder half too (real folders have it; MSDS decodes).
    AutoEncoderKL::new(VarBuilder::from_varmap(&vm, DType::F32, &cpu), 3, 3, spec.config.clone())?;
    save_varmap(
        &vm,
        &folder.join("vae").join(weight_name(opts.fp16, "diffusion_pytorch_model")),
        opts.seed ^ 2,
        opts.fp16,
        &no_zero,
    )?;

    let p = folder.join("text_encoder/config.json");
    write_json(&p, &clip_config(vocab_size))?;
    let spec = config::clip_spec(&JsonFile::read(&p, "")?)?;
    let vm = VarMap::new();
    ClipText::new(VarBuilder::from_varmap(&vm, DType::F32, &cpu), &spec)?;
    save_varmap(
        &vm,
        &folder.join("text_encoder").join(weight_name(opts.fp16, "model")),
        opts.seed ^ 3,
        opts.fp16,
        &no_zero,
    )
}

/// Writes the tiny normal ControlNet folder.
pub fn write_tiny_controlnet(folder: &Path, opts: &TinyOptions) -> Result<(), GuideError> {
    let p = folder.join("config.json");
    write_json(&p, &unet_config(true))?;
    let spec = controlnet_spec(&JsonFile::read(&p, "")?)?;
    let vm = VarMap::new();
    ControlNet::new(VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu), &spec)?;
    let zero_init = opts.zero_controlnet;
    let zero = move |n: &str| {
        zero_init
            && (n.starts_with("controlnet_down_blocks.")
                || n.starts_with("controlnet_mid_block.")
                || n.starts_with("controlnet_cond_embedding.conv_out."))
    };
    save_varmap(&vm, &folder.join(weight_name(opts.fp16, "diffusion_pytorch_model")), opts.seed ^ 4, opts.fp16, &zero)
}

/// Writes all four HumanNorm folders under `dir`, atomically: everything is written to a
/// sibling temporary folder that is renamed to `dir` at the end. `dir` must not exist or be
/// an empty folder. Each model folder gets its own seed.
pub fn write_tiny_weights(dir: &Path, opts: &TinyOptions) -> Result<(), GuideError> {
    if dir.exists() {
        let empty = std::fs::read_dir(dir).map_err(|e| GuideError::malformed(dir, e.to_string()))?.next().is_none();
        if !dir.is_dir() || !empty {
            return Err(GuideError::malformed(dir, "exists and is not an empty folder; refusing to overwrite"));
        }
    }
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "weights".into());
    let tmp = dir.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let result = (|| {
        for (i, model) in [NORMAL_ADAPTED, DEPTH_ADAPTED, NORMAL_ALIGNED].iter().enumerate() {
            let o = TinyOptions { seed: opts.seed.wrapping_add(100 * (i as u64 + 1)), ..*opts };
            write_tiny_sd(&tmp.join(model), &o)?;
        }
        write_tiny_controlnet(&tmp.join(CONTROLNET_NORMAL), opts)?;
        if dir.exists() {
            std::fs::remove_dir(dir).map_err(|e| GuideError::malformed(dir, e.to_string()))?;
        }
        std::fs::rename(&tmp, dir)
            .map_err(|e| GuideError::malformed(dir, format!("rename from {}: {e}", tmp.display())))
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}
