//! The pure codec: bytes in a buffer to messages and back. No I/O.
//!
//! Frame layout (all integers and floats little-endian, no padding anywhere):
//!
//! ```text
//!  0       4       6       8              12             16
//! +-------+-------+-------+--------------+--------------+---------------------+
//! | magic |version| kind  | flags (= 0)  | payload len  | payload (len bytes) |
//! | DFCP  |  u16  |  u16  |     u32      |     u32      |                     |
//! +-------+-------+-------+--------------+--------------+---------------------+
//! ```
//!
//! The payload of each kind is drawn in `docs/protocol.md`.

use crate::{
    is_valid_tag, Checkpoint, Hello, InterfaceDescription, Kind, Message, ProtoError, Role,
    StepForces, StepState, DEFAULT_MAX_PAYLOAD, HEADER_LEN, MAGIC, MAX_STRING, PROTOCOL_VERSION,
};

/// A validated frame header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub kind: Kind,
    pub payload_len: u32,
}

impl Header {
    /// Parses and checks the 16 header bytes: magic, version, kind, zero flags, and the payload
    /// length against `max_payload`. Checked before any payload byte is read, so a bogus
    /// length is refused without allocating.
    pub fn parse(b: &[u8; HEADER_LEN], max_payload: u32) -> Result<Header, ProtoError> {
        let magic = [b[0], b[1], b[2], b[3]];
        if magic != MAGIC {
            return Err(ProtoError::BadMagic { found: magic });
        }
        let version = u16::from_le_bytes([b[4], b[5]]);
        if version != PROTOCOL_VERSION {
            return Err(ProtoError::VersionMismatch {
                found: version,
                expected: PROTOCOL_VERSION,
            });
        }
        let kind_raw = u16::from_le_bytes([b[6], b[7]]);
        let kind = Kind::from_u16(kind_raw).ok_or(ProtoError::UnknownKind { kind: kind_raw })?;
        let flags = u32::from_le_bytes([b[8], b[9], b[10], b[11]]);
        if flags != 0 {
            return Err(ProtoError::ReservedFlags { flags });
        }
        let payload_len = u32::from_le_bytes([b[12], b[13], b[14], b[15]]);
        if payload_len > max_payload {
            return Err(ProtoError::TooLong {
                len: payload_len as u64,
                max: max_payload,
            });
        }
        Ok(Header { kind, payload_len })
    }

    /// The 16 header bytes.
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut h = [0u8; HEADER_LEN];
        h[0..4].copy_from_slice(&MAGIC);
        h[4..6].copy_from_slice(&PROTOCOL_VERSION.to_le_bytes());
        h[6..8].copy_from_slice(&(self.kind as u16).to_le_bytes());
        h[12..16].copy_from_slice(&self.payload_len.to_le_bytes());
        h
    }
}

/// Frame decoder with a payload-length cap, in the shape of tokio-util's `Decoder`.
#[derive(Debug, Clone, Copy)]
pub struct Decoder {
    pub max_payload: u32,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder {
            max_payload: DEFAULT_MAX_PAYLOAD,
        }
    }
}

impl Decoder {
    pub fn new(max_payload: u32) -> Decoder {
        Decoder { max_payload }
    }

    /// Decodes one frame from the front of `buf` and removes its bytes.
    ///
    /// `Ok(None)`: not a whole frame yet, `buf` untouched, read more bytes and call again.
    /// `Err`: the stream is corrupt (bad magic, version, kind, flags, length above the cap,
    /// payload inconsistent with its content, non-finite number, bad string); drop the peer.
    /// The header is checked as soon as its 16 bytes are present, before the payload arrives.
    pub fn decode(&self, buf: &mut Vec<u8>) -> Result<Option<Message>, ProtoError> {
        match self.decode_slice(buf)? {
            None => Ok(None),
            Some((msg, used)) => {
                buf.drain(..used);
                Ok(Some(msg))
            }
        }
    }

    /// Like [`Decoder::decode`] on a borrowed slice: returns the message and the number of
    /// bytes it used.
    pub fn decode_slice(&self, buf: &[u8]) -> Result<Option<(Message, usize)>, ProtoError> {
        if buf.len() < HEADER_LEN {
            return Ok(None);
        }
        let mut hb = [0u8; HEADER_LEN];
        hb.copy_from_slice(&buf[..HEADER_LEN]);
        let header = Header::parse(&hb, self.max_payload)?;
        let total = HEADER_LEN + header.payload_len as usize;
        if buf.len() < total {
            return Ok(None);
        }
        let msg = decode_payload(header.kind, &buf[HEADER_LEN..total])?;
        Ok(Some((msg, total)))
    }
}

/// [`Decoder::decode`] with the default payload cap ([`DEFAULT_MAX_PAYLOAD`]).
pub fn decode(buf: &mut Vec<u8>) -> Result<Option<Message>, ProtoError> {
    Decoder::default().decode(buf)
}

/// Appends the frame of `msg` (header and payload) to `out`.
///
/// Refuses (and leaves `out` as it was) a message the receiver would refuse: a non-finite
/// number, coordinates and velocities of different lengths, a bad segment or tag, a string
/// or array too long for its length field. So nothing invalid ever goes on the wire.
pub fn encode(msg: &Message, out: &mut Vec<u8>) -> Result<(), ProtoError> {
    let start = out.len();
    out.extend_from_slice(&[0u8; HEADER_LEN]);
    let r = write_payload(msg, out);
    if let Err(e) = r {
        out.truncate(start);
        return Err(e);
    }
    let payload_len = out.len() - start - HEADER_LEN;
    let payload_len = match u32::try_from(payload_len) {
        Ok(v) => v,
        Err(_) => {
            out.truncate(start);
            return Err(ProtoError::TooLong {
                len: payload_len as u64,
                max: u32::MAX,
            });
        }
    };
    let h = Header {
        kind: msg.kind(),
        payload_len,
    };
    out[start..start + HEADER_LEN].copy_from_slice(&h.to_bytes());
    Ok(())
}

fn write_payload(msg: &Message, out: &mut Vec<u8>) -> Result<(), ProtoError> {
    let kind = msg.kind().name();
    match msg {
        Message::Hello(h) => {
            check_f64(kind, "dt", 0, h.dt)?;
            check_f64(kind, "slice_thickness", 0, h.slice_thickness)?;
            out.push(h.role as u8);
            out.extend_from_slice(&h.protocol_version.to_le_bytes());
            out.extend_from_slice(&h.step.to_le_bytes());
            out.extend_from_slice(&h.dt.to_le_bytes());
            out.extend_from_slice(&h.slice_thickness.to_le_bytes());
            put_str(kind, "solver_name", &h.solver_name, out)?;
            put_str(kind, "units", &h.units, out)?;
            put_str(kind, "token", &h.token, out)?;
        }
        Message::InterfaceDescription(d) => {
            validate_interface(d)?;
            put_len(kind, "n_points", d.ids.len(), out)?;
            for id in &d.ids {
                out.extend_from_slice(&id.to_le_bytes());
            }
            put_vec2(kind, "coords", &d.coords, out)?;
            put_len(kind, "n_segments", d.segments.len(), out)?;
            for s in &d.segments {
                out.extend_from_slice(&s[0].to_le_bytes());
                out.extend_from_slice(&s[1].to_le_bytes());
            }
        }
        Message::StepState(s) => {
            if s.coords.len() != s.velocities.len() {
                return Err(ProtoError::Invalid {
                    kind,
                    reason: format!(
                        "{} coordinates but {} velocities",
                        s.coords.len(),
                        s.velocities.len()
                    ),
                });
            }
            check_f64(kind, "time", 0, s.time)?;
            out.extend_from_slice(&s.step.to_le_bytes());
            out.extend_from_slice(&s.time.to_le_bytes());
            put_len(kind, "n_points", s.coords.len(), out)?;
            put_vec2(kind, "coords", &s.coords, out)?;
            put_vec2(kind, "velocities", &s.velocities, out)?;
        }
        Message::StepForces(f) => {
            out.extend_from_slice(&f.step.to_le_bytes());
            put_len(kind, "n_points", f.forces.len(), out)?;
            put_vec2(kind, "forces", &f.forces, out)?;
        }
        Message::CheckpointRequest(c) | Message::CheckpointAck(c) => {
            if !is_valid_tag(&c.tag) {
                return Err(ProtoError::InvalidTag { tag: c.tag.clone() });
            }
            out.extend_from_slice(&c.step.to_le_bytes());
            put_str(kind, "tag", &c.tag, out)?;
        }
        Message::Finish { step } => out.extend_from_slice(&step.to_le_bytes()),
        Message::Abort { step, reason } => {
            out.extend_from_slice(&step.to_le_bytes());
            put_str(kind, "reason", reason, out)?;
        }
    }
    Ok(())
}

fn check_f64(
    kind: &'static str,
    field: &'static str,
    index: usize,
    v: f64,
) -> Result<(), ProtoError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ProtoError::NonFinite {
            kind,
            field,
            index,
            value: v,
        })
    }
}

fn put_len(
    kind: &'static str,
    field: &'static str,
    n: usize,
    out: &mut Vec<u8>,
) -> Result<(), ProtoError> {
    let n = u32::try_from(n).map_err(|_| ProtoError::Invalid {
        kind,
        reason: format!("`{field}` = {n} does not fit in a u32"),
    })?;
    out.extend_from_slice(&n.to_le_bytes());
    Ok(())
}

fn put_str(
    kind: &'static str,
    field: &'static str,
    s: &str,
    out: &mut Vec<u8>,
) -> Result<(), ProtoError> {
    if s.len() > MAX_STRING {
        return Err(ProtoError::BadString {
            kind,
            field,
            reason: format!("{} bytes, at most {MAX_STRING} allowed", s.len()),
        });
    }
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
    Ok(())
}

/// Writes `v` as x0, y0, x1, y1, ... after checking every value is finite.
fn put_vec2(
    kind: &'static str,
    field: &'static str,
    v: &[[f64; 2]],
    out: &mut Vec<u8>,
) -> Result<(), ProtoError> {
    check_all_finite(kind, field, v)?;
    let start = out.len();
    out.resize(start + 16 * v.len(), 0);
    for (p, c) in v.iter().zip(out[start..].chunks_exact_mut(16)) {
        c[..8].copy_from_slice(&p[0].to_le_bytes());
        c[8..].copy_from_slice(&p[1].to_le_bytes());
    }
    Ok(())
}

/// Whole-slice check first (the common case), then the first offender for the error.
fn check_all_finite(
    kind: &'static str,
    field: &'static str,
    v: &[[f64; 2]],
) -> Result<(), ProtoError> {
    if v.iter().all(|p| p[0].is_finite() && p[1].is_finite()) {
        return Ok(());
    }
    for (i, p) in v.iter().enumerate() {
        check_f64(kind, field, 2 * i, p[0])?;
        check_f64(kind, field, 2 * i + 1, p[1])?;
    }
    Ok(())
}

fn validate_interface(d: &InterfaceDescription) -> Result<(), ProtoError> {
    let kind = Kind::InterfaceDescription.name();
    let n = d.ids.len();
    if d.coords.len() != n {
        return Err(ProtoError::Invalid {
            kind,
            reason: format!("{n} point ids but {} coordinates", d.coords.len()),
        });
    }
    if n == 0 {
        return Err(ProtoError::Invalid {
            kind,
            reason: "no coupling points".into(),
        });
    }
    let mut sorted = d.ids.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(ProtoError::Invalid {
            kind,
            reason: format!("point id {} appears more than once", w[0]),
        });
    }
    for (i, s) in d.segments.iter().enumerate() {
        if s[0] as usize >= n || s[1] as usize >= n || s[0] == s[1] {
            return Err(ProtoError::Invalid {
                kind,
                reason: format!(
                    "segment {i} = [{}, {}] must join two different points of 0..{n}",
                    s[0], s[1]
                ),
            });
        }
    }
    Ok(())
}

/// Reads fields from a payload, with every read checked against the bytes left.
struct Reader<'a> {
    kind: &'static str,
    b: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, field: &'static str, n: u64) -> Result<&'a [u8], ProtoError> {
        if n > self.b.len() as u64 {
            return Err(ProtoError::Truncated {
                kind: self.kind,
                field,
                need: n,
                have: self.b.len(),
            });
        }
        let (head, tail) = self.b.split_at(n as usize);
        self.b = tail;
        Ok(head)
    }
    fn u8(&mut self, field: &'static str) -> Result<u8, ProtoError> {
        Ok(self.take(field, 1)?[0])
    }
    fn u16(&mut self, field: &'static str) -> Result<u16, ProtoError> {
        let s = self.take(field, 2)?;
        Ok(u16::from_le_bytes([s[0], s[1]]))
    }
    fn u32(&mut self, field: &'static str) -> Result<u32, ProtoError> {
        let s = self.take(field, 4)?;
        Ok(u32::from_le_bytes(s.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, field: &'static str) -> Result<u64, ProtoError> {
        let s = self.take(field, 8)?;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    fn f64(&mut self, field: &'static str) -> Result<f64, ProtoError> {
        let s = self.take(field, 8)?;
        let v = f64::from_le_bytes(s.try_into().expect("8 bytes"));
        check_f64(self.kind, field, 0, v)?;
        Ok(v)
    }
    fn string(&mut self, field: &'static str) -> Result<String, ProtoError> {
        let n = self.u32(field)? as usize;
        if n > MAX_STRING {
            return Err(ProtoError::BadString {
                kind: self.kind,
                field,
                reason: format!("length {n} bytes, at most {MAX_STRING} allowed"),
            });
        }
        let s = self.take(field, n as u64)?;
        String::from_utf8(s.to_vec()).map_err(|e| ProtoError::BadString {
            kind: self.kind,
            field,
            reason: format!("not UTF-8 ({e})"),
        })
    }
    /// `n` pairs of f64, each checked finite. The length is checked against the bytes left
    /// before allocating, so a wrong count cannot make us allocate more than the payload.
    fn vec2(&mut self, field: &'static str, n: u32) -> Result<Vec<[f64; 2]>, ProtoError> {
        let s = self.take(field, 16 * n as u64)?;
        let v: Vec<[f64; 2]> = s
            .chunks_exact(16)
            .map(|c| {
                [
                    f64::from_le_bytes(c[0..8].try_into().expect("8 bytes")),
                    f64::from_le_bytes(c[8..16].try_into().expect("8 bytes")),
                ]
            })
            .collect();
        check_all_finite(self.kind, field, &v)?;
        Ok(v)
    }
    fn finish(self) -> Result<(), ProtoError> {
        if self.b.is_empty() {
            Ok(())
        } else {
            Err(ProtoError::TrailingBytes {
                kind: self.kind,
                extra: self.b.len(),
            })
        }
    }
}

/// Decodes the payload of a frame whose header announced `kind`; `payload` must be exactly
/// the announced length. Used by transports that read header and payload separately.
pub fn decode_payload(kind: Kind, payload: &[u8]) -> Result<Message, ProtoError> {
    let mut r = Reader {
        kind: kind.name(),
        b: payload,
    };
    let msg = match kind {
        Kind::Hello => {
            let role_raw = r.u8("role")?;
            let role = Role::from_u8(role_raw).ok_or(ProtoError::BadRole { value: role_raw })?;
            Message::Hello(Hello {
                role,
                protocol_version: r.u16("protocol_version")?,
                step: r.u64("step")?,
                dt: r.f64("dt")?,
                slice_thickness: r.f64("slice_thickness")?,
                solver_name: r.string("solver_name")?,
                units: r.string("units")?,
                token: r.string("token")?,
            })
        }
        Kind::InterfaceDescription => {
            let n = r.u32("n_points")?;
            let idb = r.take("ids", 4 * n as u64)?;
            let ids = idb
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
                .collect();
            let coords = r.vec2("coords", n)?;
            let m = r.u32("n_segments")?;
            let sb = r.take("segments", 8 * m as u64)?;
            let segments = sb
                .chunks_exact(8)
                .map(|c| {
                    [
                        u32::from_le_bytes(c[0..4].try_into().expect("4 bytes")),
                        u32::from_le_bytes(c[4..8].try_into().expect("4 bytes")),
                    ]
                })
                .collect();
            let d = InterfaceDescription {
                ids,
                coords,
                segments,
            };
            r.finish()?;
            validate_interface(&d)?;
            return Ok(Message::InterfaceDescription(d));
        }
        Kind::StepState => {
            let step = r.u64("step")?;
            let time = r.f64("time")?;
            let n = r.u32("n_points")?;
            let coords = r.vec2("coords", n)?;
            let velocities = r.vec2("velocities", n)?;
            Message::StepState(StepState {
                step,
                time,
                coords,
                velocities,
            })
        }
        Kind::StepForces => {
            let step = r.u64("step")?;
            let n = r.u32("n_points")?;
            let forces = r.vec2("forces", n)?;
            Message::StepForces(StepForces { step, forces })
        }
        Kind::CheckpointRequest | Kind::CheckpointAck => {
            let step = r.u64("step")?;
            let tag = r.string("tag")?;
            if !is_valid_tag(&tag) {
                return Err(ProtoError::InvalidTag { tag });
            }
            let c = Checkpoint { step, tag };
            if kind == Kind::CheckpointRequest {
                Message::CheckpointRequest(c)
            } else {
                Message::CheckpointAck(c)
            }
        }
        Kind::Finish => Message::Finish {
            step: r.u64("step")?,
        },
        Kind::Abort => Message::Abort {
            step: r.u64("step")?,
            reason: r.string("reason")?,
        },
    };
    r.finish()?;
    Ok(msg)
}
