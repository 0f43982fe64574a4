//! The pipeline's error. Variants wrapping another crate's error carry it as the source,
//! so `{:#}` (anyhow) prints "building the head: <why>" once, not twice.
use thiserror::Error;

/// Why a run stopped.
#[derive(Debug, Error)]
pub enum PipelineError {
    /// A configuration value or file is unusable (the message names the key).
    #[error("config: {0}")]
    Config(String),
    #[error("reading the prompt")]
    Prompt(#[from] strandhead_spec::SpecError),
    #[error("building the head")]
    Head(#[from] strandhead_head::HeadError),
    #[error("growing the hair")]
    Hair(#[from] strandhead_hair::HairError),
    #[error("strand codec")]
    Codec(#[from] strandhead_codec::CodecError),
    #[error("guidance hook {name}")]
    Guidance { name: String, source: anyhow::Error },
    /// The optimisation produced a non-finite loss or gradient.
    #[error("optimisation diverged at step {step}: {what}")]
    Diverged { step: usize, what: String },
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// The caller asked the run to stop (Ctrl-C).
    #[error("cancelled")]
    Cancelled,
}
