//! The encoder half of the diffusers AutoencoderKL (`vae/`), built from its config. candle's
//! `AutoEncoderKL` only exposes a posterior sample drawn from an unseeded generator; SDS needs
//! the posterior's mean and standard deviation so that a seeded draw (and a gradient through
//! both) is possible, so the encoder is assembled here from candle's public blocks with the
//! same tensor names (`encoder.*`, `quant_conv`).

use crate::config::VaeSpec;
use candle_core::{Module, Result, Tensor};
use candle_nn::{conv2d, group_norm, Conv2d, Conv2dConfig, GroupNorm, VarBuilder};
use candle_transformers::models::stable_diffusion::unet_2d_blocks::{
    DownEncoderBlock2D, DownEncoderBlock2DConfig, UNetMidBlock2D, UNetMidBlock2DConfig,
};

/// The VAE encoder + quant conv.
pub struct VaeEncoder {
    spec: VaeSpec,
    conv_in: Conv2d,
    down: Vec<DownEncoderBlock2D>,
    mid: UNetMidBlock2D,
    norm_out: GroupNorm,
    conv_out: Conv2d,
    quant_conv: Option<Conv2d>,
}

impl VaeEncoder {
    /// Builds the encoder from the VAE weight file's `VarBuilder`.
    pub fn new(vb: VarBuilder, spec: &VaeSpec) -> Result<Self> {
        let c = &spec.config;
        let e = vb.pp("encoder");
        let pad1 = Conv2dConfig { padding: 1, ..Default::default() };
        let ch = &c.block_out_channels;
        let conv_in = conv2d(spec.in_channels, ch[0], 3, pad1, e.pp("conv_in"))?;
        let down = (0..ch.len())
            .map(|i| {
                let cfg = DownEncoderBlock2DConfig {
                    num_layers: c.layers_per_block,
                    resnet_eps: 1e-6,
                    resnet_groups: c.norm_num_groups,
                    add_downsample: i + 1 < ch.len(),
                    downsample_padding: 0,
                    ..Default::default()
                };
                DownEncoderBlock2D::new(e.pp("down_blocks").pp(i.to_string()), ch[i.saturating_sub(1)], ch[i], cfg)
            })
            .collect::<Result<Vec<_>>>()?;
        let last = ch[ch.len() - 1];
        let mid = UNetMidBlock2D::new(
            e.pp("mid_block"),
            last,
            None,
            UNetMidBlock2DConfig {
                resnet_eps: 1e-6,
                output_scale_factor: 1.0,
                attn_num_head_channels: None,
                resnet_groups: Some(c.norm_num_groups),
                ..Default::default()
            },
        )?;
        let norm_out = group_norm(c.norm_num_groups, last, 1e-6, e.pp("conv_norm_out"))?;
        let conv_out = conv2d(last, 2 * c.latent_channels, 3, pad1, e.pp("conv_out"))?;
        let quant_conv = if c.use_quant_conv {
            let z = 2 * c.latent_channels;
            Some(conv2d(z, z, 1, Conv2dConfig::default(), vb.pp("quant_conv"))?)
        } else {
            None
        };
        Ok(Self { spec: spec.clone(), conv_in, down, mid, norm_out, conv_out, quant_conv })
    }

    /// The VAE's spec.
    pub fn spec(&self) -> &VaeSpec {
        &self.spec
    }

    /// Pixels (B, 3, S, S) in [−1, 1] → posterior (mean, std), each (B, latent, S/f, S/f).
    pub fn posterior(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        let mut h = self.conv_in.forward(x)?;
        for d in &self.down {
            h = d.forward(&h)?;
        }
        let h = self.mid.forward(&h, None)?;
        let h = self.conv_out.forward(&self.norm_out.forward(&h)?.silu()?)?;
        let h = match &self.quant_conv {
            Some(q) => q.forward(&h)?,
            None => h,
        };
        let parts = h.chunk(2, 1)?;
        // diffusers clamps the log-variance to [−30, 20].
        let std = (parts[1].clamp(-30f32, 20f32)? * 0.5)?.exp()?;
        Ok((parts[0].clone(), std))
    }

    /// Scaled latents `scaling_factor · (mean + std · ε)` (ε = `None`: the mean).
    pub fn latents(&self, x: &Tensor, eps: Option<&Tensor>) -> Result<Tensor> {
        let (mean, std) = self.posterior(x)?;
        let z = match eps {
            Some(e) => (mean + (std * e)?)?,
            None => mean,
        };
        z * self.spec.scaling_factor
    }
}
