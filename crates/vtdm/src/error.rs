//! Errors of the vtdm library. Every input error names the key (path), the value and the
//! allowed range, so a scenario fails at load time with a message a user can act on.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum VtdmError {
    /// A scenario or parameter value outside its allowed range.
    #[error("invalid input `{key}` = {value}: {allowed}")]
    Invalid {
        key: String,
        value: String,
        allowed: String,
    },
    /// A file could not be read or parsed.
    #[error("file {path}: {reason}")]
    File { path: String, reason: String },
    /// The state became non-finite during integration.
    #[error("non-finite state at step {step} (t = {time} s): {what}")]
    NonFinite {
        step: usize,
        time: f64,
        what: String,
    },
    /// A linear solve failed (singular system).
    #[error("singular system in {what}")]
    Singular { what: String },
    /// An output could not be written.
    #[error(transparent)]
    Record(#[from] record::RecordError),
}

impl VtdmError {
    pub fn invalid(key: &str, value: impl std::fmt::Display, allowed: &str) -> VtdmError {
        VtdmError::Invalid {
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}

/// Checks `lo <= v <= hi` and finiteness; error names the key.
pub fn check_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(VtdmError::invalid(
            key,
            v,
            &format!("must be finite and in [{lo:e}, {hi:e}]"),
        ));
    }
    Ok(())
}

/// Checks `v > 0` and finite (upper bound `hi`).
pub fn check_positive(key: &str, v: f64, hi: f64) -> Result<()> {
    if !v.is_finite() || v <= 0.0 || v > hi {
        return Err(VtdmError::invalid(
            key,
            v,
            &format!("must be finite, > 0 and <= {hi:e}"),
        ));
    }
    Ok(())
}

pub type Result<T> = std::result::Result<T, VtdmError>;
