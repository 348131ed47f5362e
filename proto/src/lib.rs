//! `proto`: the wire format of the DEM/FDM coupling, and nothing else.
//!
//! The paper couples PFC (DEM, the client) and FLAC (FDM, the server) through socket I/O
//! (section 2.3, Fig. 8): each step the FDM side sends the coordinates and velocities of the
//! coupling grid points, the DEM side answers with the contact forces on them. This crate is the
//! only place in the workspace that knows the bytes of that exchange:
//!
//! * [`Message`] and its payload structs: the eight message kinds of `docs/protocol.md`;
//! * [`encode`] and [`Decoder::decode`]: a pure codec in the shape of tokio-util's `Decoder`
//!   (`Ok(None)` means "need more bytes", `Err` means the stream is corrupt and must be dropped),
//!   with a cap on the payload length so a hostile peer cannot exhaust memory;
//! * [`handshake`]: the checks each side applies to the peer's [`Hello`] (version, role, token,
//!   units, slice thickness, exact dt, start step), each refusal its own error.
//!
//! No sockets, no async runtime, no physics: transports live in the `coupling` crate.
//! Every frame is a 16-byte little-endian header followed by a little-endian payload;
//! `docs/protocol.md` draws each message byte by byte, and `tests/protocol_doc.rs` checks the
//! worked example printed there.

mod codec;
mod error;
pub mod handshake;

pub use codec::{decode, decode_payload, encode, Decoder, Header};
pub use error::ProtoError;

/// First four bytes of every frame: ASCII `DFCP` ("DEM-FDM coupling protocol").
pub const MAGIC: [u8; 4] = *b"DFCP";
/// Protocol version this build speaks; a frame with any other version is refused.
pub const PROTOCOL_VERSION: u16 = 1;
/// Size of the fixed frame header in bytes.
pub const HEADER_LEN: usize = 16;
/// Default cap on a frame's payload length (64 MiB: about two million coupling points in a
/// step state, far above any track model, yet small enough that a bogus length cannot
/// exhaust the memory of the machine).
pub const DEFAULT_MAX_PAYLOAD: u32 = 64 << 20;
/// Longest string accepted in any field (bytes of UTF-8), so a string length cannot be used
/// to make the receiver allocate more than this for one field.
pub const MAX_STRING: usize = 65_536;
/// Longest checkpoint tag (bytes). Tags become file-name parts on both sides, so they are
/// short and restricted to `[A-Za-z0-9._-]` (no path separators: a peer cannot make the other
/// side write outside its checkpoint directory).
pub const MAX_TAG: usize = 128;
/// The only unit system on the wire (ARCHITECTURE.md: SI everywhere, in files and on the wire).
pub const UNITS_SI: &str = "SI";

/// Message kind numbers of the header's `kind` field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum Kind {
    Hello = 1,
    InterfaceDescription = 2,
    StepState = 3,
    StepForces = 4,
    CheckpointRequest = 5,
    CheckpointAck = 6,
    Finish = 7,
    Abort = 8,
}

impl Kind {
    /// The kind for a header value, `None` for numbers this version does not know.
    pub fn from_u16(v: u16) -> Option<Kind> {
        Some(match v {
            1 => Kind::Hello,
            2 => Kind::InterfaceDescription,
            3 => Kind::StepState,
            4 => Kind::StepForces,
            5 => Kind::CheckpointRequest,
            6 => Kind::CheckpointAck,
            7 => Kind::Finish,
            8 => Kind::Abort,
            _ => return None,
        })
    }

    /// Name used in error messages and in `docs/protocol.md`.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Hello => "Hello",
            Kind::InterfaceDescription => "InterfaceDescription",
            Kind::StepState => "StepState",
            Kind::StepForces => "StepForces",
            Kind::CheckpointRequest => "CheckpointRequest",
            Kind::CheckpointAck => "CheckpointAck",
            Kind::Finish => "Finish",
            Kind::Abort => "Abort",
        }
    }
}

/// Which side of the coupling a participant is. The paper's loop has FLAC as the socket
/// server and PFC as the client (section 2.3); the roles are fixed, not negotiated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Role {
    /// The continuum side: owns the coupling points, sends their state, applies the forces.
    FdmServer = 1,
    /// The discrete side: moves its interface walls, returns the contact forces.
    DemClient = 2,
}

impl Role {
    pub fn from_u8(v: u8) -> Option<Role> {
        match v {
            1 => Some(Role::FdmServer),
            2 => Some(Role::DemClient),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Role::FdmServer => "FDM server",
            Role::DemClient => "DEM client",
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// First message of each side. The DEM client sends its hello first; the FDM server checks
/// it and answers with its own hello (or an [`Message::Abort`] giving the reason for refusal).
#[derive(Debug, Clone, PartialEq)]
pub struct Hello {
    pub role: Role,
    /// Protocol version the sender speaks (equal to the header's version in version 1).
    pub protocol_version: u16,
    /// The step the sender's model is at: 0 for a fresh run, n after restoring checkpoint n.
    /// Both sides must agree, so a restart cannot silently pair mismatched states.
    pub step: u64,
    /// Time step in seconds; both sides must use exactly the same value (paper section 2.3).
    pub dt: f64,
    /// Out-of-plane thickness of the DEM slice in metres (paper: 1.3 m of ballast disk
    /// thickness). The DEM side divides its forces by it before sending; the FDM side states
    /// the value its scenario gives, and a difference is refused.
    pub slice_thickness: f64,
    /// Free text naming the solver and its version, printed in logs.
    pub solver_name: String,
    /// Unit system; must be [`UNITS_SI`].
    pub units: String,
    /// The run's token, made by the launcher and handed to both sides; a peer without it is
    /// refused (ARCHITECTURE.md: a stray process cannot join a run).
    pub token: String,
}

/// The coupling points and the interface wall segments between them, sent once by the FDM
/// server after the handshake. Point `i` of every later [`StepState`] and [`StepForces`] is
/// point `i` of this list.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InterfaceDescription {
    /// The FDM's own grid-point ids of the coupling points (for logs and outputs); unique.
    pub ids: Vec<u32>,
    /// Initial coordinates (m), one per point.
    pub coords: Vec<[f64; 2]>,
    /// Wall segments as pairs of point indices (into `ids`), oriented so that the DEM domain
    /// lies to the left of `a -> b` (the left normal points out of the FDM body).
    pub segments: Vec<[u32; 2]>,
}

/// FDM -> DEM, once per step: the state x_n, v_n of the coupling points at step n.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepState {
    pub step: u64,
    /// Simulated time t_n = n dt of the sender (s).
    pub time: f64,
    /// Coordinates x_n (m), one per coupling point.
    pub coords: Vec<[f64; 2]>,
    /// Velocities v_n (m/s), one per coupling point.
    pub velocities: Vec<[f64; 2]>,
}

/// DEM -> FDM, once per step: the forces F_n on the coupling points, in newtons per metre
/// out of plane (already divided by the slice thickness).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepForces {
    pub step: u64,
    pub forces: Vec<[f64; 2]>,
}

/// Coordinated checkpoint: both sides save their full state after `step` steps, under `tag`.
/// Each side derives its own file path from the tag; paths never travel on the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Checkpoint {
    pub step: u64,
    pub tag: String,
}

/// One protocol message (the payload of one frame).
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Hello(Hello),
    InterfaceDescription(InterfaceDescription),
    StepState(StepState),
    StepForces(StepForces),
    CheckpointRequest(Checkpoint),
    CheckpointAck(Checkpoint),
    /// The run is over after `step` steps; the DEM client answers with its own `Finish`.
    Finish {
        step: u64,
    },
    /// The sender gives up at `step`; `reason` is printed by the receiver.
    Abort {
        step: u64,
        reason: String,
    },
}

impl Message {
    pub fn kind(&self) -> Kind {
        match self {
            Message::Hello(_) => Kind::Hello,
            Message::InterfaceDescription(_) => Kind::InterfaceDescription,
            Message::StepState(_) => Kind::StepState,
            Message::StepForces(_) => Kind::StepForces,
            Message::CheckpointRequest(_) => Kind::CheckpointRequest,
            Message::CheckpointAck(_) => Kind::CheckpointAck,
            Message::Finish { .. } => Kind::Finish,
            Message::Abort { .. } => Kind::Abort,
        }
    }
}

/// True when `tag` is a valid checkpoint tag: 1..=[`MAX_TAG`] bytes of `[A-Za-z0-9._-]`,
/// not `.` or `..`.
pub fn is_valid_tag(tag: &str) -> bool {
    !tag.is_empty()
        && tag.len() <= MAX_TAG
        && tag != "."
        && tag != ".."
        && tag
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'_' || b == b'-')
}
