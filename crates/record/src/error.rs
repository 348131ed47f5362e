//! The one error type of the crate: every variant names the file or dataset involved.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("I/O error on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("HDF5 error on {path}: {message}")]
    Hdf5 { path: PathBuf, message: String },
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        what: String,
        expected: usize,
        got: usize,
    },
    #[error("{what} is not finite ({value}) in {context}")]
    NonFinite {
        what: String,
        value: f64,
        context: String,
    },
    #[error("{0}")]
    Invalid(String),
}

impl RecordError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        RecordError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn hdf5(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        RecordError::Hdf5 {
            path: path.into(),
            message: e.to_string(),
        }
    }
}
