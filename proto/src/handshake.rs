//! Checks each side applies to the peer's [`Hello`]. Each refusal is its own error variant
//! with a message that says what differs and what to do, because a coupled run that starts
//! with mismatched settings produces wrong numbers silently (the paper, section 2.3: "the time
//! step in both softwares must be identical").

use crate::{Hello, Role, PROTOCOL_VERSION, UNITS_SI};
use thiserror::Error;

/// What a side requires of its peer's hello.
#[derive(Debug, Clone)]
pub struct Expected<'a> {
    /// The role the peer must have (the opposite of ours).
    pub peer_role: Role,
    /// Our time step (s); the peer's must be bit-for-bit equal.
    pub dt: f64,
    /// The slice thickness (m) our scenario states; the peer's must be equal.
    pub slice_thickness: f64,
    /// The run token handed to us by the launcher.
    pub token: &'a str,
    /// The step our model is at (0 fresh, n after restoring checkpoint n).
    pub step: u64,
}

/// Why a hello was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum HandshakeError {
    #[error("run token mismatch: the peer did not present this run's token (a stray or foreign process, or a launcher that handed out different tokens)")]
    TokenMismatch,
    #[error("protocol version mismatch: the peer's hello says version {peer}, this build speaks version {ours}")]
    VersionMismatch { peer: u16, ours: u16 },
    #[error("wrong role: expected the peer to be the {expected}, it says it is the {found} (two servers or two clients?)")]
    WrongRole { expected: Role, found: Role },
    #[error("units mismatch: the peer uses {peer:?}, only {ours:?} is allowed on the wire")]
    UnitsMismatch { peer: String, ours: String },
    #[error("time step mismatch: the peer's dt is {peer:e} s, ours is {ours:e} s; both sides must use exactly the same dt (paper section 2.3)")]
    DtMismatch { peer: f64, ours: f64 },
    #[error("time step {value:e} s is not allowed: dt must be finite and > 0")]
    BadDt { value: f64 },
    #[error("slice thickness mismatch: the peer's is {peer:e} m, ours is {ours:e} m; both sides must read the same scenario value")]
    ThicknessMismatch { peer: f64, ours: f64 },
    #[error("slice thickness {value:e} m is not allowed: it must be finite and > 0")]
    BadThickness { value: f64 },
    #[error("start step mismatch: the peer's model is at step {peer}, ours at step {ours}; restart both sides from the same checkpoint")]
    StepMismatch { peer: u64, ours: u64 },
}

/// Compares two byte strings in time independent of where they differ, so the token cannot
/// be guessed byte by byte from response times.
fn same_token(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Checks the peer's hello: token first (a stranger learns nothing else), then version,
/// role, units, dt (exact equality of the f64), slice thickness, start step.
pub fn check_hello(peer: &Hello, ours: &Expected<'_>) -> Result<(), HandshakeError> {
    if !same_token(&peer.token, ours.token) {
        return Err(HandshakeError::TokenMismatch);
    }
    if peer.protocol_version != PROTOCOL_VERSION {
        return Err(HandshakeError::VersionMismatch {
            peer: peer.protocol_version,
            ours: PROTOCOL_VERSION,
        });
    }
    if peer.role != ours.peer_role {
        return Err(HandshakeError::WrongRole {
            expected: ours.peer_role,
            found: peer.role,
        });
    }
    if peer.units != UNITS_SI {
        return Err(HandshakeError::UnitsMismatch {
            peer: peer.units.clone(),
            ours: UNITS_SI.to_string(),
        });
    }
    if !(peer.dt.is_finite() && peer.dt > 0.0) {
        return Err(HandshakeError::BadDt { value: peer.dt });
    }
    if peer.dt.to_bits() != ours.dt.to_bits() {
        return Err(HandshakeError::DtMismatch {
            peer: peer.dt,
            ours: ours.dt,
        });
    }
    if !(peer.slice_thickness.is_finite() && peer.slice_thickness > 0.0) {
        return Err(HandshakeError::BadThickness {
            value: peer.slice_thickness,
        });
    }
    if peer.slice_thickness.to_bits() != ours.slice_thickness.to_bits() {
        return Err(HandshakeError::ThicknessMismatch {
            peer: peer.slice_thickness,
            ours: ours.slice_thickness,
        });
    }
    if peer.step != ours.step {
        return Err(HandshakeError::StepMismatch {
            peer: peer.step,
            ours: ours.step,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hello() -> Hello {
        Hello {
            role: Role::DemClient,
            protocol_version: PROTOCOL_VERSION,
            step: 0,
            dt: 5e-7,
            slice_thickness: 1.3,
            solver_name: "test".into(),
            units: "SI".into(),
            token: "abc123".into(),
        }
    }
    fn expected() -> Expected<'static> {
        Expected {
            peer_role: Role::DemClient,
            dt: 5e-7,
            slice_thickness: 1.3,
            token: "abc123",
            step: 0,
        }
    }

    #[test]
    fn accepts_matching_hello() {
        check_hello(&hello(), &expected()).unwrap();
    }

    #[test]
    fn each_refusal_is_distinct() {
        let e = expected();
        let cases: Vec<(Hello, HandshakeError)> = vec![
            (
                Hello {
                    token: "abc124".into(),
                    ..hello()
                },
                HandshakeError::TokenMismatch,
            ),
            (
                Hello {
                    protocol_version: 2,
                    ..hello()
                },
                HandshakeError::VersionMismatch { peer: 2, ours: 1 },
            ),
            (
                Hello {
                    role: Role::FdmServer,
                    ..hello()
                },
                HandshakeError::WrongRole {
                    expected: Role::DemClient,
                    found: Role::FdmServer,
                },
            ),
            (
                Hello {
                    units: "imperial".into(),
                    ..hello()
                },
                HandshakeError::UnitsMismatch {
                    peer: "imperial".into(),
                    ours: "SI".into(),
                },
            ),
            (
                // one ulp apart: exact equality is required
                Hello {
                    dt: f64::from_bits(5e-7f64.to_bits() + 1),
                    ..hello()
                },
                HandshakeError::DtMismatch {
                    peer: f64::from_bits(5e-7f64.to_bits() + 1),
                    ours: 5e-7,
                },
            ),
            (
                Hello {
                    dt: -1.0,
                    ..hello()
                },
                HandshakeError::BadDt { value: -1.0 },
            ),
            (
                Hello {
                    slice_thickness: 1.0,
                    ..hello()
                },
                HandshakeError::ThicknessMismatch {
                    peer: 1.0,
                    ours: 1.3,
                },
            ),
            (
                Hello {
                    slice_thickness: 0.0,
                    ..hello()
                },
                HandshakeError::BadThickness { value: 0.0 },
            ),
            (
                Hello { step: 7, ..hello() },
                HandshakeError::StepMismatch { peer: 7, ours: 0 },
            ),
        ];
        for (h, want) in cases {
            let got = check_hello(&h, &e).unwrap_err();
            assert_eq!(got, want);
            assert!(!got.to_string().is_empty());
        }
        let msg = check_hello(
            &Hello {
                dt: 1e-6,
                ..hello()
            },
            &e,
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("1e-6") && msg.contains("5e-7"), "{msg}");
    }
}
