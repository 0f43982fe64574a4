//! The normal ControlNet (diffusers' `ControlNetModel`), which candle does not ship: a copy of
//! the UNet's encoder (conv_in, time embedding, down blocks, mid block) whose input adds an
//! embedding of the conditioning image (a small strided conv stack), and one 1×1 "zero
//! convolution" per encoder residual plus one for the mid block. Its outputs, scaled by the
//! conditioning scale, are added to the UNet's skip connections through candle's
//! `UNet2DConditionModel::forward_with_additional_residuals`.
//!
//! Tensor names follow diffusers (`controlnet_cond_embedding.*`, `controlnet_down_blocks.{i}`,
//! `controlnet_mid_block`, and the UNet's own names for the encoder copy).

use crate::config::{JsonFile, UNetSpec};
use crate::GuideError;
use candle_core::{Module, Result, Tensor};
use candle_nn::{conv2d, Conv2d, Conv2dConfig, VarBuilder};
use candle_transformers::models::stable_diffusion::embeddings::{TimestepEmbedding, Timesteps};
use candle_transformers::models::stable_diffusion::unet_2d_blocks::{
    CrossAttnDownBlock2D, CrossAttnDownBlock2DConfig, DownBlock2D, DownBlock2DConfig, UNetMidBlock2DCrossAttn,
    UNetMidBlock2DCrossAttnConfig,
};

/// What a ControlNet is built from (its `config.json`).
#[derive(Clone, Debug)]
pub struct ControlNetSpec {
    pub unet: UNetSpec,
    /// `conditioning_embedding_out_channels` (SD 1.5 ControlNets: 16, 32, 96, 256).
    pub cond_channels: Vec<usize>,
    /// Channels of the conditioning image (3).
    pub conditioning_channels: usize,
}

impl ControlNetSpec {
    /// Conditioning image → latent downscale: 2^(embedding blocks − 1).
    pub fn downscale(&self) -> usize {
        1 << (self.cond_channels.len() - 1)
    }
}

/// Parses a ControlNetModel `config.json`.
pub fn controlnet_spec(f: &JsonFile) -> std::result::Result<ControlNetSpec, GuideError> {
    let unet = crate::config::unet_spec(f)?;
    let cond_channels = match f.value.get("conditioning_embedding_out_channels") {
        None | Some(serde_json::Value::Null) => vec![16, 32, 96, 256],
        Some(_) => f.usize_list("conditioning_embedding_out_channels")?,
    };
    if cond_channels.is_empty() || cond_channels.contains(&0) {
        return Err(GuideError::malformed(&f.path, "conditioning_embedding_out_channels must be positive"));
    }
    Ok(ControlNetSpec { unet, cond_channels, conditioning_channels: f.usize_or("conditioning_channels", Some(3))? })
}

enum Down {
    Basic(DownBlock2D),
    CrossAttn(CrossAttnDownBlock2D),
}

struct CondEmbedding {
    conv_in: Conv2d,
    blocks: Vec<Conv2d>,
    conv_out: Conv2d,
}

impl CondEmbedding {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = self.conv_in.forward(x)?.silu()?;
        for b in &self.blocks {
            h = b.forward(&h)?.silu()?;
        }
        self.conv_out.forward(&h)
    }
}

/// A ControlNet.
pub struct ControlNet {
    spec: ControlNetSpec,
    conv_in: Conv2d,
    time_proj: Timesteps,
    time_embedding: TimestepEmbedding,
    cond: CondEmbedding,
    down: Vec<Down>,
    mid: UNetMidBlock2DCrossAttn,
    zero_down: Vec<Conv2d>,
    zero_mid: Conv2d,
}

/// The residuals a ControlNet adds to the UNet.
pub struct ControlResiduals {
    pub down: Vec<Tensor>,
    pub mid: Tensor,
}

impl ControlNet {
    /// Builds the network from `vb` and its spec.
    pub fn new(vb: VarBuilder, spec: &ControlNetSpec) -> Result<Self> {
        let cfg = &spec.unet.config;
        let n = cfg.blocks.len();
        let b0 = cfg.blocks[0].out_channels;
        let temb = b0 * 4;
        let pad1 = Conv2dConfig { padding: 1, ..Default::default() };
        let conv_in = conv2d(spec.unet.in_channels, b0, 3, pad1, vb.pp("conv_in"))?;
        let time_proj = Timesteps::new(b0, cfg.flip_sin_to_cos, cfg.freq_shift);
        let time_embedding = TimestepEmbedding::new(vb.pp("time_embedding"), b0, temb)?;
        let ce = vb.pp("controlnet_cond_embedding");
        let cc = &spec.cond_channels;
        let mut blocks = Vec::new();
        for i in 0..cc.len() - 1 {
            blocks.push(conv2d(cc[i], cc[i], 3, pad1, ce.pp("blocks").pp((2 * i).to_string()))?);
            let s2 = Conv2dConfig { padding: 1, stride: 2, ..Default::default() };
            blocks.push(conv2d(cc[i], cc[i + 1], 3, s2, ce.pp("blocks").pp((2 * i + 1).to_string()))?);
        }
        let cond = CondEmbedding {
            conv_in: conv2d(spec.conditioning_channels, cc[0], 3, pad1, ce.pp("conv_in"))?,
            blocks,
            conv_out: conv2d(cc[cc.len() - 1], b0, 3, pad1, ce.pp("conv_out"))?,
        };
        let one = Conv2dConfig::default();
        let zb = vb.pp("controlnet_down_blocks");
        let mut zero_down = vec![conv2d(b0, b0, 1, one, zb.pp("0"))?];
        let mut down = Vec::with_capacity(n);
        for i in 0..n {
            let bc = cfg.blocks[i];
            let in_ch = if i > 0 { cfg.blocks[i - 1].out_channels } else { b0 };
            let db = DownBlock2DConfig {
                num_layers: cfg.layers_per_block,
                resnet_eps: cfg.norm_eps,
                resnet_groups: cfg.norm_num_groups,
                add_downsample: i < n - 1,
                downsample_padding: cfg.downsample_padding,
                ..Default::default()
            };
            let vbd = vb.pp("down_blocks").pp(i.to_string());
            down.push(match bc.use_cross_attn {
                Some(layers) => Down::CrossAttn(CrossAttnDownBlock2D::new(
                    vbd,
                    in_ch,
                    bc.out_channels,
                    Some(temb),
                    false,
                    CrossAttnDownBlock2DConfig {
                        downblock: db,
                        attn_num_head_channels: bc.attention_head_dim,
                        cross_attention_dim: cfg.cross_attention_dim,
                        sliced_attention_size: None,
                        use_linear_projection: cfg.use_linear_projection,
                        transformer_layers_per_block: layers,
                    },
                )?),
                None => Down::Basic(DownBlock2D::new(vbd, in_ch, bc.out_channels, Some(temb), db)?),
            });
            let residuals = cfg.layers_per_block + usize::from(i < n - 1);
            for _ in 0..residuals {
                let k = zero_down.len();
                zero_down.push(conv2d(bc.out_channels, bc.out_channels, 1, one, zb.pp(k.to_string()))?);
            }
        }
        let last = cfg.blocks[n - 1];
        let mid = UNetMidBlock2DCrossAttn::new(
            vb.pp("mid_block"),
            last.out_channels,
            Some(temb),
            false,
            UNetMidBlock2DCrossAttnConfig {
                resnet_eps: cfg.norm_eps,
                output_scale_factor: cfg.mid_block_scale_factor,
                cross_attn_dim: cfg.cross_attention_dim,
                attn_num_head_channels: last.attention_head_dim,
                resnet_groups: Some(cfg.norm_num_groups),
                use_linear_projection: cfg.use_linear_projection,
                transformer_layers_per_block: last.use_cross_attn.unwrap_or(1),
                ..Default::default()
            },
        )?;
        let zero_mid = conv2d(last.out_channels, last.out_channels, 1, one, vb.pp("controlnet_mid_block"))?;
        Ok(Self { spec: spec.clone(), conv_in, time_proj, time_embedding, cond, down, mid, zero_down, zero_mid })
    }

    /// The spec the network was built from.
    pub fn spec(&self) -> &ControlNetSpec {
        &self.spec
    }

    /// Residuals for latents `x` (B, C, h, w) at timestep `t`, text states (B, L, D) and the
    /// conditioning image `cond` (B, 3, h·s, w·s) in [0, 1], multiplied by `scale`.
    pub fn forward(&self, x: &Tensor, t: f64, text: &Tensor, cond: &Tensor, scale: f64) -> Result<ControlResiduals> {
        let b = x.dims4()?.0;
        let emb = (Tensor::ones(b, x.dtype(), x.device())? * t)?;
        let emb = self.time_embedding.forward(&self.time_proj.forward(&emb)?)?;
        let mut h = (self.conv_in.forward(x)? + self.cond.forward(cond)?)?;
        let mut res = vec![h.clone()];
        for d in &self.down {
            let (next, r) = match d {
                Down::Basic(blk) => blk.forward(&h, Some(&emb))?,
                Down::CrossAttn(blk) => blk.forward(&h, Some(&emb), Some(text))?,
            };
            res.extend(r);
            h = next;
        }
        let h = self.mid.forward(&h, Some(&emb), Some(text))?;
        let down = res.iter().zip(&self.zero_down).map(|(r, z)| z.forward(r)? * scale).collect::<Result<Vec<_>>>()?;
        Ok(ControlResiduals { down, mid: (self.zero_mid.forward(&h)? * scale)? })
    }
}
