//! diffusers `config.json` files → candle configs. Every field is read from the file (with
//! diffusers' own defaults where a key may be absent), so any size of model loads, from the
//! tiny test models to full SD 1.5. Errors name the file and the key.

use crate::sds::{BetaSchedule, NoiseSchedule, Prediction};
use crate::GuideError;
use candle_transformers::models::stable_diffusion::unet_2d::{BlockConfig, UNet2DConditionModelConfig};
use candle_transformers::models::stable_diffusion::vae::AutoEncoderKLConfig;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A parsed JSON object with the path it came from, for error messages.
pub struct JsonFile {
    pub path: PathBuf,
    pub value: Value,
}

impl JsonFile {
    /// Reads and parses `path` (must be a JSON object).
    pub fn read(path: &Path, what: &str) -> Result<Self, GuideError> {
        if !path.is_file() {
            return Err(GuideError::Missing { path: path.to_path_buf(), what: what.to_string() });
        }
        let text = std::fs::read_to_string(path).map_err(|e| GuideError::malformed(path, e.to_string()))?;
        let value: Value =
            serde_json::from_str(&text).map_err(|e| GuideError::malformed(path, format!("not JSON: {e}")))?;
        if !value.is_object() {
            return Err(GuideError::malformed(path, "expected a JSON object"));
        }
        Ok(Self { path: path.to_path_buf(), value })
    }

    fn bad(&self, key: &str, want: &str) -> GuideError {
        GuideError::malformed(&self.path, format!("key {key:?}: expected {want}, found {}", self.value[key]))
    }

    /// An unsigned integer, `default` when absent.
    pub fn usize_or(&self, key: &str, default: Option<usize>) -> Result<usize, GuideError> {
        match self.value.get(key) {
            None | Some(Value::Null) => default.ok_or_else(|| self.bad(key, "an unsigned integer (required)")),
            Some(v) => v.as_u64().map(|v| v as usize).ok_or_else(|| self.bad(key, "an unsigned integer")),
        }
    }

    pub fn f64_or(&self, key: &str, default: Option<f64>) -> Result<f64, GuideError> {
        match self.value.get(key) {
            None | Some(Value::Null) => default.ok_or_else(|| self.bad(key, "a number (required)")),
            Some(v) => v.as_f64().ok_or_else(|| self.bad(key, "a number")),
        }
    }

    pub fn bool_or(&self, key: &str, default: bool) -> Result<bool, GuideError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(default),
            Some(v) => v.as_bool().ok_or_else(|| self.bad(key, "true or false")),
        }
    }

    pub fn str_or(&self, key: &str, default: Option<&str>) -> Result<String, GuideError> {
        match self.value.get(key) {
            None | Some(Value::Null) => default.map(str::to_string).ok_or_else(|| self.bad(key, "a string (required)")),
            Some(v) => v.as_str().map(str::to_string).ok_or_else(|| self.bad(key, "a string")),
        }
    }

    pub fn usize_list(&self, key: &str) -> Result<Vec<usize>, GuideError> {
        let a = self.value.get(key).and_then(Value::as_array).ok_or_else(|| self.bad(key, "a list of integers"))?;
        a.iter().map(|v| v.as_u64().map(|v| v as usize).ok_or_else(|| self.bad(key, "a list of integers"))).collect()
    }

    pub fn str_list(&self, key: &str) -> Result<Vec<String>, GuideError> {
        let a = self.value.get(key).and_then(Value::as_array).ok_or_else(|| self.bad(key, "a list of strings"))?;
        a.iter().map(|v| v.as_str().map(str::to_string).ok_or_else(|| self.bad(key, "a list of strings"))).collect()
    }

    /// An integer or a per-block list of integers (`attention_head_dim`,
    /// `transformer_layers_per_block`), expanded to `n` entries.
    pub fn per_block(&self, key: &str, n: usize, default: usize) -> Result<Vec<usize>, GuideError> {
        match self.value.get(key) {
            None | Some(Value::Null) => Ok(vec![default; n]),
            Some(Value::Number(x)) => Ok(vec![x.as_u64().ok_or_else(|| self.bad(key, "an integer"))? as usize; n]),
            Some(Value::Array(_)) => {
                let v = self.usize_list(key)?;
                if v.len() != n {
                    return Err(self.bad(key, &format!("{n} entries (one per block)")));
                }
                Ok(v)
            }
            _ => Err(self.bad(key, "an integer or a list")),
        }
    }
}

/// What the UNet (and the ControlNet, which shares its encoder) is built from.
#[derive(Clone, Debug)]
pub struct UNetSpec {
    pub config: UNet2DConditionModelConfig,
    pub in_channels: usize,
    pub out_channels: usize,
    pub sample_size: usize,
}

fn check_groups(f: &JsonFile, channels: &[usize], groups: usize) -> Result<(), GuideError> {
    if groups == 0 || channels.iter().any(|c| *c == 0 || c % groups != 0) {
        return Err(GuideError::malformed(
            &f.path,
            format!("block_out_channels {channels:?} must be positive multiples of norm_num_groups {groups}"),
        ));
    }
    Ok(())
}

/// Parses a UNet2DConditionModel (or ControlNetModel) `config.json`.
pub fn unet_spec(f: &JsonFile) -> Result<UNetSpec, GuideError> {
    let channels = f.usize_list("block_out_channels")?;
    if channels.is_empty() {
        return Err(f.bad("block_out_channels", "at least one block"));
    }
    let n = channels.len();
    let types = f.str_list("down_block_types")?;
    if types.len() != n {
        return Err(f.bad("down_block_types", &format!("{n} entries (as block_out_channels)")));
    }
    // diffusers' `attention_head_dim` is, for SD 1.x, the number of heads (a historical
    // misnomer); newer configs may say so explicitly with `num_attention_heads`.
    let heads = match f.value.get("num_attention_heads") {
        None | Some(Value::Null) => f.per_block("attention_head_dim", n, 8)?,
        Some(_) => f.per_block("num_attention_heads", n, 8)?,
    };
    let layers = f.per_block("transformer_layers_per_block", n, 1)?;
    let mut blocks = Vec::with_capacity(n);
    for i in 0..n {
        let cross = match types[i].as_str() {
            "CrossAttnDownBlock2D" => Some(layers[i]),
            "DownBlock2D" => None,
            other => {
                return Err(GuideError::malformed(&f.path, format!("down block type {other:?} is not supported")));
            }
        };
        if cross.is_some() && (heads[i] == 0 || channels[i] % heads[i] != 0) {
            return Err(GuideError::malformed(
                &f.path,
                format!("block {i}: {} channels do not split into {} attention heads", channels[i], heads[i]),
            ));
        }
        blocks.push(BlockConfig { out_channels: channels[i], use_cross_attn: cross, attention_head_dim: heads[i] });
    }
    let groups = f.usize_or("norm_num_groups", Some(32))?;
    check_groups(f, &channels, groups)?;
    if groups != 32 {
        // Found by the diffusers parity fixtures: candle's DownBlock2D / UpBlock2D build their
        // resnets with its default 32 groups whatever the config says, so any other value
        // would silently compute something else than diffusers does.
        return Err(GuideError::malformed(
            &f.path,
            format!(
                "norm_num_groups {groups}: only 32 (SD 1.5's) is supported; candle's UNet blocks build their \
                 resnets with 32 groups whatever the config says, so {groups} would not compute what diffusers computes"
            ),
        ));
    }
    if f.value.get("up_block_types").is_some() {
        // candle mirrors the down blocks; a model whose up blocks differ cannot be built.
        let up = f.str_list("up_block_types")?;
        let want: Vec<String> = types.iter().rev().map(|t| t.replace("Down", "Up")).collect();
        if up != want {
            return Err(GuideError::malformed(&f.path, format!("up_block_types {up:?} do not mirror {types:?}")));
        }
    }
    let config = UNet2DConditionModelConfig {
        center_input_sample: f.bool_or("center_input_sample", false)?,
        flip_sin_to_cos: f.bool_or("flip_sin_to_cos", true)?,
        freq_shift: f.f64_or("freq_shift", Some(0.0))?,
        blocks,
        layers_per_block: f.usize_or("layers_per_block", Some(2))?,
        downsample_padding: f.usize_or("downsample_padding", Some(1))?,
        mid_block_scale_factor: f.f64_or("mid_block_scale_factor", Some(1.0))?,
        norm_num_groups: groups,
        norm_eps: f.f64_or("norm_eps", Some(1e-5))?,
        cross_attention_dim: f.usize_or("cross_attention_dim", Some(1280))?,
        sliced_attention_size: None,
        use_linear_projection: f.bool_or("use_linear_projection", false)?,
    };
    Ok(UNetSpec {
        config,
        in_channels: f.usize_or("in_channels", Some(4))?,
        out_channels: f.usize_or("out_channels", Some(4))?,
        sample_size: f.usize_or("sample_size", Some(64))?,
    })
}

/// What the VAE is built from.
#[derive(Clone, Debug)]
pub struct VaeSpec {
    pub config: AutoEncoderKLConfig,
    pub in_channels: usize,
    pub scaling_factor: f64,
    /// Image side the VAE works at (`sample_size`).
    pub sample_size: usize,
}

impl VaeSpec {
    /// Pixel → latent downscale: 2^(blocks − 1).
    pub fn downscale(&self) -> usize {
        1 << (self.config.block_out_channels.len() - 1)
    }
}

/// Parses an AutoencoderKL `config.json`.
pub fn vae_spec(f: &JsonFile) -> Result<VaeSpec, GuideError> {
    let channels = f.usize_list("block_out_channels")?;
    if channels.is_empty() {
        return Err(f.bad("block_out_channels", "at least one block"));
    }
    let groups = f.usize_or("norm_num_groups", Some(32))?;
    check_groups(f, &channels, groups)?;
    let config = AutoEncoderKLConfig {
        block_out_channels: channels,
        layers_per_block: f.usize_or("layers_per_block", Some(1))?,
        latent_channels: f.usize_or("latent_channels", Some(4))?,
        norm_num_groups: groups,
        use_quant_conv: f.bool_or("use_quant_conv", true)?,
        use_post_quant_conv: f.bool_or("use_post_quant_conv", true)?,
    };
    let in_channels = f.usize_or("in_channels", Some(3))?;
    if in_channels != 3 {
        return Err(f.bad("in_channels", "3 (RGB renders)"));
    }
    let spec = VaeSpec {
        config,
        in_channels,
        scaling_factor: f.f64_or("scaling_factor", Some(0.18215))?,
        sample_size: f.usize_or("sample_size", Some(512))?,
    };
    if spec.sample_size == 0 || !spec.sample_size.is_multiple_of(spec.downscale()) {
        return Err(f.bad("sample_size", &format!("a positive multiple of {}", spec.downscale())));
    }
    Ok(spec)
}

/// The CLIP text encoder's shape (`text_encoder/config.json`, CLIPTextModel).
#[derive(Clone, Debug, PartialEq)]
pub struct ClipSpec {
    pub vocab_size: usize,
    pub hidden_size: usize,
    pub intermediate_size: usize,
    pub num_hidden_layers: usize,
    pub num_attention_heads: usize,
    pub max_position_embeddings: usize,
    pub layer_norm_eps: f64,
    /// "quick_gelu" (SD 1.5) or "gelu".
    pub quick_gelu: bool,
}

/// Parses a CLIPTextModel `config.json`.
pub fn clip_spec(f: &JsonFile) -> Result<ClipSpec, GuideError> {
    let act = f.str_or("hidden_act", Some("quick_gelu"))?;
    let quick_gelu = match act.as_str() {
        "quick_gelu" => true,
        "gelu" => false,
        other => return Err(GuideError::malformed(&f.path, format!("hidden_act {other:?} is not supported"))),
    };
    let s = ClipSpec {
        vocab_size: f.usize_or("vocab_size", None)?,
        hidden_size: f.usize_or("hidden_size", None)?,
        intermediate_size: f.usize_or("intermediate_size", None)?,
        num_hidden_layers: f.usize_or("num_hidden_layers", None)?,
        num_attention_heads: f.usize_or("num_attention_heads", None)?,
        max_position_embeddings: f.usize_or("max_position_embeddings", Some(77))?,
        layer_norm_eps: f.f64_or("layer_norm_eps", Some(1e-5))?,
        quick_gelu,
    };
    if s.num_attention_heads == 0 || !s.hidden_size.is_multiple_of(s.num_attention_heads) {
        return Err(GuideError::malformed(
            &f.path,
            format!("hidden_size {} does not split into {} heads", s.hidden_size, s.num_attention_heads),
        ));
    }
    if s.max_position_embeddings < 2 {
        return Err(f.bad("max_position_embeddings", "at least 2"));
    }
    Ok(s)
}

/// Parses `scheduler/scheduler_config.json` into the training noise schedule.
pub fn noise_schedule(f: &JsonFile) -> Result<NoiseSchedule, GuideError> {
    let kind = match f.str_or("beta_schedule", Some("linear"))?.as_str() {
        "linear" => BetaSchedule::Linear,
        "scaled_linear" => BetaSchedule::ScaledLinear,
        "squaredcos_cap_v2" => BetaSchedule::SquaredCosCapV2,
        other => return Err(GuideError::malformed(&f.path, format!("beta_schedule {other:?} is not supported"))),
    };
    let prediction = match f.str_or("prediction_type", Some("epsilon"))?.as_str() {
        "epsilon" => Prediction::Epsilon,
        "v_prediction" => Prediction::VPrediction,
        other => return Err(GuideError::malformed(&f.path, format!("prediction_type {other:?} is not supported"))),
    };
    NoiseSchedule::from_betas(
        f.f64_or("beta_start", Some(0.0001))?,
        f.f64_or("beta_end", Some(0.02))?,
        kind,
        f.usize_or("num_train_timesteps", Some(1000))?,
        prediction,
    )
    .map_err(|e| GuideError::malformed(&f.path, e.to_string()))
}
