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

/// An error and its chain of sources as one line, "outer: inner: ...", leaving out a source
/// whose message the line already holds: many errors here put their source's message in
/// their own ("{path}: {source}") and also chain it, and anyhow's `{:#}` then printed it twice.
pub fn chain_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let m = s.to_string();
        if !out.contains(&m) {
            out.push_str(": ");
            out.push_str(&m);
        }
        src = s.source();
    }
    out
}

#[cfg(test)]
mod chain_tests {
    #[derive(Debug, thiserror::Error)]
    #[error("{path}: {source}")]
    struct Outer {
        path: String,
        source: std::io::Error,
    }

    #[derive(Debug, thiserror::Error)]
    #[error("reading the bed")]
    struct Top {
        #[source]
        inner: Outer,
    }

    #[test]
    fn a_source_already_in_the_message_is_printed_once() {
        let e = Top {
            inner: Outer {
                path: "bed.json".into(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            },
        };
        assert_eq!(
            super::chain_message(&e),
            "reading the bed: bed.json: no such file"
        );
    }
}
