//! [`SimError`]: why a simulation could not be set up.

/// Errors from building a simulation; the message says which input is wrong and how.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimError {
    /// A solver parameter is out of range.
    #[error("simulation parameter: {0}")]
    Params(String),
    /// The head motion is malformed.
    #[error("head motion: {0}")]
    Motion(String),
    /// The strands handed in are unusable.
    #[error("strands: {0}")]
    Input(String),
}
