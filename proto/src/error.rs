use thiserror::Error;

/// A frame that cannot be encoded or decoded. After any decode error the byte stream is
/// out of step and the connection must be dropped (there is no resynchronisation).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProtoError {
    #[error("bad frame magic {found:02x?} (expected \"DFCP\" = [44, 46, 43, 50]): the peer does not speak this protocol")]
    BadMagic { found: [u8; 4] },
    #[error("protocol version mismatch: the peer speaks version {found}, this build speaks version {expected}")]
    VersionMismatch { found: u16, expected: u16 },
    #[error("unknown message kind {kind} (known: 1..=8)")]
    UnknownKind { kind: u16 },
    #[error("reserved header flags are {flags:#010x}, must be 0 in protocol version 1")]
    ReservedFlags { flags: u32 },
    #[error("frame payload length {len} bytes is above the cap of {max} bytes")]
    TooLong { len: u64, max: u32 },
    #[error("{kind} payload truncated: field `{field}` needs {need} more bytes, {have} left in the payload")]
    Truncated {
        kind: &'static str,
        field: &'static str,
        need: u64,
        have: usize,
    },
    #[error("{kind} payload has {extra} bytes after its last field (payload length inconsistent with content)")]
    TrailingBytes { kind: &'static str, extra: usize },
    #[error("{kind} field `{field}`[{index}] is not finite ({value}); NaN and infinities are refused on the wire")]
    NonFinite {
        kind: &'static str,
        field: &'static str,
        index: usize,
        value: f64,
    },
    #[error("{kind} field `{field}`: {reason}")]
    BadString {
        kind: &'static str,
        field: &'static str,
        reason: String,
    },
    #[error("Hello field `role` is {value}, allowed: 1 (FDM server) or 2 (DEM client)")]
    BadRole { value: u8 },
    #[error("{kind}: {reason}")]
    Invalid { kind: &'static str, reason: String },
    #[error("checkpoint tag {tag:?} is not allowed: 1..=128 bytes of [A-Za-z0-9._-], not \".\" or \"..\"")]
    InvalidTag { tag: String },
}
