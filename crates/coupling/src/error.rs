use proto::handshake::HandshakeError;
use proto::{ProtoError, Role};
use std::time::Duration;
use thiserror::Error;

/// Error a solver returns from its side of the coupling (advance, checkpoint, restore).
pub type SideError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A transport could not move a frame.
#[derive(Debug, Error)]
pub enum TransportError {
    #[error("the peer closed the connection (exited or was killed)")]
    Closed,
    #[error("no frame from the peer within {0:?} (peer hung, or the timeout is too short)")]
    Timeout(Duration),
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
    #[error("bad frame: {0}")]
    Proto(#[from] ProtoError),
    #[error("{0}")]
    Setup(String),
}

/// Why a coupled run stopped. Every variant raised during the run names the step.
#[derive(Debug, Error)]
pub enum CouplingError {
    #[error("step {step}: {what}: {source}")]
    Transport {
        step: u64,
        what: &'static str,
        #[source]
        source: TransportError,
    },
    #[error("step {step}: handshake refused: {source}")]
    Handshake {
        step: u64,
        #[source]
        source: HandshakeError,
    },
    #[error("step {step}: the peer aborted: {reason}")]
    PeerAborted { step: u64, reason: String },
    #[error("step {step}: expected {expected} from the peer, received {got}")]
    Unexpected {
        step: u64,
        expected: &'static str,
        got: &'static str,
    },
    #[error(
        "step {step}: the peer's {what} is for step {got}; the strict loop expects step {step}"
    )]
    StepMismatch {
        step: u64,
        got: u64,
        what: &'static str,
    },
    #[error("step {step}: the peer's {what} has {got} points, the interface has {expected}")]
    PointCount {
        step: u64,
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("step {step}: checkpoint acknowledged as (step {got_step}, tag {got_tag:?}), requested (step {step}, tag {want_tag:?})")]
    CheckpointMismatch {
        step: u64,
        got_step: u64,
        got_tag: String,
        want_tag: String,
    },
    #[error("step {step}: {what} is not finite at point {point} ({value:?}); refusing to send it")]
    NonFinite {
        step: u64,
        what: &'static str,
        point: usize,
        value: [f64; 2],
    },
    #[error("step {step}: interface mapping: {reason}")]
    Mapping { step: u64, reason: String },
    #[error("step {step}: the {side} solver failed in {during}: {source}")]
    Solver {
        step: u64,
        side: Role,
        during: &'static str,
        #[source]
        source: SideError,
    },
    #[error("{0}")]
    Config(String),
}

impl CouplingError {
    /// The step the error names (the step being worked on when it happened).
    pub fn step(&self) -> Option<u64> {
        use CouplingError::*;
        match self {
            Transport { step, .. }
            | Handshake { step, .. }
            | PeerAborted { step, .. }
            | Unexpected { step, .. }
            | StepMismatch { step, .. }
            | PointCount { step, .. }
            | CheckpointMismatch { step, .. }
            | NonFinite { step, .. }
            | Mapping { step, .. }
            | Solver { step, .. } => Some(*step),
            Config(_) => None,
        }
    }
}
