//! strandhead-guide owns score-distillation guidance: the [`Guidance`] trait (rendered images →
//! loss and dL/dimages), the SDS arithmetic (noise schedule, timestep range, w(t), classifier-free
//! guidance, the `0.5‖z − sg(z − grad)‖²` surrogate), a differentiable image resize, and — behind
//! the `diffusion` cargo feature (on by default) — HumanNorm's Stable Diffusion 1.5 fine-tunes
//! loaded from diffusers folders with candle (UNet, VAE, CLIP text encoder and tokenizer, plus a
//! normal ControlNet written here). It also owns the adapter that turns guide strands into
//! prism meshes, renders the normal and depth passes and carries image gradients back to the
//! strand points ([`HairGeometrySds`]).
//!
//! It must not know about prompt parsing, hairstyles, the optimiser loop or file formats other
//! than diffusers folders (config.json, safetensors, tokenizer files).

pub mod adapter;
pub mod device;
pub mod guidance;
pub mod hashgrid;
pub mod msds;
pub mod resize;
pub mod sds;
pub mod texture;
pub mod texture_stage;
pub mod vgg;
pub mod weights;

#[cfg(feature = "diffusion")]
pub mod clip;
#[cfg(feature = "diffusion")]
pub mod config;
#[cfg(feature = "diffusion")]
pub mod controlnet;
#[cfg(feature = "diffusion")]
pub mod humannorm;
#[cfg(feature = "diffusion")]
pub mod tiny;
#[cfg(feature = "diffusion")]
pub mod tokenizer;
#[cfg(feature = "diffusion")]
pub mod vae;

pub use adapter::{HairGeometrySds, HairSdsOptions};
pub use candle_core::{DType, Device};
pub use device::device_from_name;
pub use guidance::{Guidance, GuidanceOutput, GuidanceRequest, ImageBatch, PassKind};
pub use msds::{MsdsLoss, MsdsOptions, TargetRequest};
pub use sds::{NoiseSchedule, Prediction, TimestepRange};
pub use texture::{
    fit_root_tip, strand_root_tip, FieldAdam, FieldInputs, GridLookup, RootTip, TextureField, TextureFieldConfig,
};
pub use texture_stage::{HairTextureStage, MsdsCameras, TextureStageOptions, TextureStepReport};

use std::path::PathBuf;

/// Errors of the guidance crate. Every variant that concerns a file names it.
#[derive(Debug, thiserror::Error)]
pub enum GuideError {
    #[error("{path}: missing (expected {what})")]
    Missing { path: PathBuf, what: String },
    #[error("{path}: {message}")]
    Malformed { path: PathBuf, message: String },
    #[error("{path}: tensor {tensor}: {message}")]
    Tensor { path: PathBuf, tensor: String, message: String },
    #[error("invalid input: {0}")]
    Input(String),
    #[error("rendering: {0}")]
    Render(#[from] strandhead_render::RenderError),
    #[error("prismatization: {0}")]
    Prism(#[from] strandhead_geom::StrandMeshError),
    #[error("tensor computation: {0}")]
    Candle(#[from] candle_core::Error),
}

impl GuideError {
    #[cfg_attr(not(feature = "diffusion"), allow(dead_code))]
    pub(crate) fn malformed(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        GuideError::Malformed { path: path.into(), message: message.into() }
    }
}
