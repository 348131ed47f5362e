//! Errors of the ballast library. Every variant names the file or scenario key, the value
//! and what was allowed, so that bad input is reported, never a panic.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum BallastError {
    // the io error is in the message and not chained as a source: printed with its chain
    // (`{:#}` in the binaries) it would appear twice
    #[error("{path}: {err}")]
    Io { path: PathBuf, err: std::io::Error },
    #[error("{path}: cannot decode PNG: {message}")]
    Png { path: PathBuf, message: String },
    #[error("{path}: cannot read scenario: {message}")]
    Scenario { path: PathBuf, message: String },
    /// A value outside its allowed range: `key` is the scenario path or argument name.
    #[error("{key} = {value}: {allowed}")]
    Invalid {
        key: String,
        value: String,
        allowed: String,
    },
    #[error("{0}")]
    Record(#[from] record::RecordError),
}

impl BallastError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> BallastError {
        BallastError::Io {
            path: path.to_path_buf(),
            err: source,
        }
    }

    pub(crate) fn invalid(key: &str, value: impl std::fmt::Display, allowed: &str) -> BallastError {
        BallastError::Invalid {
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}
