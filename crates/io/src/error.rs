//! [`IoError`]: every failure of a reader or writer, naming the file and where in it.

use std::fmt;
use std::path::PathBuf;

/// Where in a file a problem was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// A byte offset from the start of the file (binary formats).
    Byte(u64),
    /// A 1-based line number (text formats and PLY headers).
    Line(usize),
    /// A point of a strand (0-based indices), with the byte offset where its data starts
    /// when the format is binary.
    Point { strand: usize, point: usize, byte: Option<u64> },
    /// A strand (0-based index), with the byte offset where its record starts when known.
    Strand { strand: usize, byte: Option<u64> },
    /// A problem with the file as a whole.
    File,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::Line(l) => write!(f, "line {l}"),
            Location::Point { strand, point, byte: Some(b) } => write!(f, "strand {strand}, point {point} (byte {b})"),
            Location::Point { strand, point, byte: None } => write!(f, "strand {strand}, point {point}"),
            Location::Strand { strand, byte: Some(b) } => write!(f, "strand {strand} (byte {b})"),
            Location::Strand { strand, byte: None } => write!(f, "strand {strand}"),
            Location::File => write!(f, "whole file"),
        }
    }
}

/// Errors from every reader and writer in this crate.
///
/// Messages always start with the file (its path, or the name given to an in-memory
/// parser) so a user knows which input is wrong.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The operating system refused to open, read, write or rename a path.
    /// (The OS error is part of the message rather than a `source()`, so error chains do
    /// not print it twice.)
    #[error("{}: {cause}", path.display())]
    Os { path: PathBuf, cause: std::io::Error },
    /// The file's contents are malformed.
    #[error("{file}: {at}: {message}")]
    Format { file: String, at: Location, message: String },
    /// The file is well formed but uses a feature this crate does not read.
    #[error("{file}: {at}: unsupported: {what}")]
    Unsupported { file: String, at: Location, what: String },
    /// The path's extension does not name a format this operation handles.
    #[error("{}: unknown or unsupported extension for {operation}; supported: {supported}", path.display())]
    UnknownExtension { path: PathBuf, operation: &'static str, supported: &'static str },
    /// The data handed to a writer cannot be written (mismatched attribute lengths,
    /// counts that overflow the format, non-finite values, ...).
    #[error("{file}: cannot write: {message}")]
    InvalidData { file: String, message: String },
}

impl IoError {
    pub(crate) fn format(file: &str, at: Location, message: impl Into<String>) -> Self {
        IoError::Format { file: file.to_string(), at, message: message.into() }
    }

    pub(crate) fn unsupported(file: &str, at: Location, what: impl Into<String>) -> Self {
        IoError::Unsupported { file: file.to_string(), at, what: what.into() }
    }

    pub(crate) fn invalid(file: &str, message: impl Into<String>) -> Self {
        IoError::InvalidData { file: file.to_string(), message: message.into() }
    }

    /// The location of a format error, if this is one.
    pub fn location(&self) -> Option<&Location> {
        match self {
            IoError::Format { at, .. } | IoError::Unsupported { at, .. } => Some(at),
            _ => None,
        }
    }
}
