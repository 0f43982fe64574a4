//! [`HeadError`]: everything that can go wrong building a head, in words a user can act on.

use std::path::PathBuf;

/// Why a head could not be built or its assets could not be found.
#[derive(Debug, thiserror::Error)]
pub enum HeadError {
    /// The MakeHuman assets are missing and could not be fetched; the message names the
    /// manual step.
    #[error("head assets: {0}")]
    Assets(String),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A malformed asset file (line numbers are 1-based; 0 when not line-oriented).
    #[error("{path}:{line}: {msg}")]
    Parse { path: PathBuf, line: usize, msg: String },
    /// A head spec value out of range or an unknown modifier name.
    #[error("head spec: {0}")]
    Spec(String),
    /// The assembled geometry failed a check it must pass (closedness, a region).
    #[error("head mesh: {0}")]
    Mesh(String),
    /// A user-supplied head model (`.npz`) that cannot be used.
    #[error("head model {path}: {msg}")]
    Model { path: PathBuf, msg: String },
}

impl HeadError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> HeadError {
        HeadError::Io { path: path.into(), source }
    }

    pub(crate) fn parse(path: impl Into<PathBuf>, line: usize, msg: impl Into<String>) -> HeadError {
        HeadError::Parse { path: path.into(), line, msg: msg.into() }
    }
}
