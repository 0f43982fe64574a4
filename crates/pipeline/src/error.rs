use thiserror::Error;

/// Why a run stopped.
#[derive(Debug, Error)]
pub enum PipelineError {
    /// A configuration value or file is unusable (the message names the key).
    #[error("config: {0}")]
    Config(String),
    #[error("prompt: {0}")]
    Prompt(#[from] strandhead_spec::SpecError),
    #[error("head: {0}")]
    Head(#[from] strandhead_head::HeadError),
    #[error("hair: {0}")]
    Hair(#[from] strandhead_hair::HairError),
    #[error("strand codec: {0}")]
    Codec(#[from] strandhead_codec::CodecError),
    #[error("guidance hook {name}: {source:#}")]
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
