//! Errors of the codec crate.

use std::path::PathBuf;

/// Everything that can go wrong in encoding, decoding, training, fitting and weight I/O.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    /// A weight file could not be read or parsed as safetensors.
    #[error("{}: {what}", path.display())]
    WeightFile { path: PathBuf, what: String },
    /// A tensor in a weight file is missing or has the wrong shape or dtype.
    #[error("{}: tensor `{tensor}`: {what}", path.display())]
    WeightTensor { path: PathBuf, tensor: String, what: String },
    /// Two inputs disagree in size.
    #[error("{what}: expected {expected}, got {got}")]
    Mismatch { what: &'static str, expected: usize, got: usize },
    /// A root frame is unusable.
    #[error("root frame {index}: {what}")]
    BadFrame { index: usize, what: &'static str },
    /// Strands are unusable (wrong point count, non-finite values).
    #[error("strands: {0}")]
    Strands(String),
    /// A configuration value is out of range.
    #[error("config: {0}")]
    Config(String),
    /// The optimisation produced non-finite values.
    #[error("{0} diverged (non-finite loss)")]
    Diverged(&'static str),
    /// An error from the tensor library.
    #[error("tensor op: {0}")]
    Candle(#[from] candle_core::Error),
    /// Writing a file failed.
    #[error("{}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
}
