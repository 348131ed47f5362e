//! Codec tests: round trips over arbitrary chunk splits, refusal of every kind of corrupt
//! frame with its own error, and a proptest fuzz that decoding arbitrary bytes never panics.

use proptest::prelude::*;
use proto::{
    decode, encode, Checkpoint, Decoder, Hello, InterfaceDescription, Message, ProtoError, Role,
    StepForces, StepState, HEADER_LEN, PROTOCOL_VERSION,
};

fn finite() -> impl Strategy<Value = f64> {
    // any finite double, including subnormals, -0.0 and extremes
    any::<f64>().prop_filter("finite", |v| v.is_finite())
}

fn vec2(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec([finite(), finite()], n)
}

fn tag() -> impl Strategy<Value = String> {
    "[A-Za-z0-9_-][A-Za-z0-9._-]{0,40}"
}

fn message() -> impl Strategy<Value = Message> {
    prop_oneof![
        (
            prop_oneof![Just(Role::FdmServer), Just(Role::DemClient)],
            any::<u16>(),
            any::<u64>(),
            finite(),
            finite(),
            ".{0,20}",
            ".{0,5}",
            ".{0,40}"
        )
            .prop_map(|(role, v, step, dt, t, name, units, token)| {
                Message::Hello(Hello {
                    role,
                    protocol_version: v,
                    step,
                    dt,
                    slice_thickness: t,
                    solver_name: name,
                    units,
                    token,
                })
            }),
        (1usize..40)
            .prop_flat_map(|n| (
                Just(n),
                vec2(n..n + 1),
                prop::collection::vec((0..n as u32, 0..n as u32), 0..50)
            ))
            .prop_map(|(n, coords, segs)| {
                let ids = (0..n as u32).map(|i| i * 7 + 3).collect();
                let segments = segs
                    .into_iter()
                    .filter(|(a, b)| a != b)
                    .map(|(a, b)| [a, b])
                    .collect();
                Message::InterfaceDescription(InterfaceDescription {
                    ids,
                    coords,
                    segments,
                })
            }),
        (0usize..50)
            .prop_flat_map(|n| (any::<u64>(), finite(), vec2(n..n + 1), vec2(n..n + 1)))
            .prop_map(
                |(step, time, coords, velocities)| Message::StepState(StepState {
                    step,
                    time,
                    coords,
                    velocities
                })
            ),
        (any::<u64>(), vec2(0..50))
            .prop_map(|(step, forces)| Message::StepForces(StepForces { step, forces })),
        (any::<u64>(), tag())
            .prop_map(|(step, tag)| Message::CheckpointRequest(Checkpoint { step, tag })),
        (any::<u64>(), tag())
            .prop_map(|(step, tag)| Message::CheckpointAck(Checkpoint { step, tag })),
        any::<u64>().prop_map(|step| Message::Finish { step }),
        (any::<u64>(), ".{0,80}").prop_map(|(step, reason)| Message::Abort { step, reason }),
    ]
}

/// Feeds `bytes` to a decoder in chunks whose sizes come from `cuts`, collecting messages.
fn decode_chunked(bytes: &[u8], cuts: &[usize]) -> Result<Vec<Message>, ProtoError> {
    let mut buf = Vec::new();
    let mut out = Vec::new();
    let mut pos = 0;
    let mut k = 0;
    while pos < bytes.len() {
        let step = if cuts.is_empty() {
            1
        } else {
            cuts[k % cuts.len()]
        };
        k += 1;
        let end = (pos + step).min(bytes.len());
        buf.extend_from_slice(&bytes[pos..end]);
        pos = end;
        while let Some(m) = decode(&mut buf)? {
            out.push(m);
        }
    }
    assert!(buf.is_empty(), "bytes left over after the last frame");
    Ok(out)
}

/// Bit-exact comparison (PartialEq treats 0.0 == -0.0; the wire must keep the sign).
fn same_bits(a: &Message, b: &Message) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn round_trip_in_arbitrary_chunks(
        msgs in prop::collection::vec(message(), 1..6),
        cuts in prop::collection::vec(1usize..200, 0..8),
    ) {
        let mut bytes = Vec::new();
        for m in &msgs {
            encode(m, &mut bytes).unwrap();
        }
        let got = decode_chunked(&bytes, &cuts).unwrap();
        prop_assert_eq!(got.len(), msgs.len());
        for (g, m) in got.iter().zip(&msgs) {
            prop_assert_eq!(g, m);
            prop_assert!(same_bits(g, m));
        }
    }

    /// Arbitrary bytes never panic the decoder: they give messages, Ok(None) or an error.
    #[test]
    fn fuzz_arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let mut buf = bytes.clone();
        let _ = Decoder::new(1 << 16).decode(&mut buf);
    }

    /// Valid header, arbitrary payload of the announced length: never a panic.
    #[test]
    fn fuzz_valid_header_random_payload(kind in 0u16..10, payload in prop::collection::vec(any::<u8>(), 0..300)) {
        let mut buf = Vec::new();
        buf.extend_from_slice(b"DFCP");
        buf.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
        buf.extend_from_slice(&kind.to_le_bytes());
        buf.extend_from_slice(&0u32.to_le_bytes());
        buf.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        buf.extend_from_slice(&payload);
        let _ = decode(&mut buf);
    }

    /// A valid frame with one byte flipped: never a panic (mostly an error).
    #[test]
    fn fuzz_mutated_valid_frames(m in message(), pos in any::<prop::sample::Index>(), x in 1u8..=255) {
        let mut bytes = Vec::new();
        encode(&m, &mut bytes).unwrap();
        let i = pos.index(bytes.len());
        bytes[i] ^= x;
        let _ = decode(&mut bytes);
    }

    /// A frame cut short is never a message: always "need more bytes".
    #[test]
    fn truncated_frame_needs_more(m in message(), cut in any::<prop::sample::Index>()) {
        let mut bytes = Vec::new();
        encode(&m, &mut bytes).unwrap();
        let n = cut.index(bytes.len());
        let mut buf = bytes[..n].to_vec();
        prop_assert_eq!(decode(&mut buf).unwrap(), None);
        prop_assert_eq!(buf.len(), n);
    }
}

fn forces_frame() -> Vec<u8> {
    let mut b = Vec::new();
    encode(
        &Message::StepForces(StepForces {
            step: 3,
            forces: vec![[1.0, -2.0], [0.5, 0.0]],
        }),
        &mut b,
    )
    .unwrap();
    b
}

#[test]
fn bad_magic_refused() {
    let mut b = forces_frame();
    b[0] = b'X';
    assert!(matches!(decode(&mut b), Err(ProtoError::BadMagic { .. })));
}

#[test]
fn version_mismatch_refused() {
    let mut b = forces_frame();
    b[4] = 2;
    let e = decode(&mut b).unwrap_err();
    assert_eq!(
        e,
        ProtoError::VersionMismatch {
            found: 2,
            expected: 1
        }
    );
    assert!(e.to_string().contains("version 2"));
}

#[test]
fn unknown_kind_refused() {
    let mut b = forces_frame();
    b[6] = 99;
    assert_eq!(
        decode(&mut b).unwrap_err(),
        ProtoError::UnknownKind { kind: 99 }
    );
}

#[test]
fn reserved_flags_refused() {
    let mut b = forces_frame();
    b[9] = 1;
    assert!(matches!(
        decode(&mut b),
        Err(ProtoError::ReservedFlags { flags: 256 })
    ));
}

#[test]
fn length_above_cap_refused_before_payload_arrives() {
    let mut b = forces_frame();
    b[12..16].copy_from_slice(&(1u32 << 30).to_le_bytes());
    b.truncate(HEADER_LEN); // only the header: refused without waiting for 1 GiB
    assert!(matches!(decode(&mut b), Err(ProtoError::TooLong { .. })));
}

#[test]
fn payload_shorter_than_content_refused() {
    // announce 3 points but carry 2: the length field says the frame ends before the data
    let mut b = forces_frame();
    b[HEADER_LEN + 8] = 3;
    assert!(matches!(
        decode(&mut b),
        Err(ProtoError::Truncated {
            field: "forces",
            ..
        })
    ));
}

#[test]
fn payload_longer_than_content_refused() {
    let mut b = forces_frame();
    b[HEADER_LEN + 8] = 1; // one point announced, two carried
    assert!(matches!(
        decode(&mut b),
        Err(ProtoError::TrailingBytes { extra: 16, .. })
    ));
}

#[test]
fn nan_and_infinity_refused_both_ways() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let m = Message::StepForces(StepForces {
            step: 1,
            forces: vec![[0.0, 0.0], [bad, 1.0]],
        });
        let mut out = vec![7u8];
        let e = encode(&m, &mut out).unwrap_err();
        assert!(matches!(e, ProtoError::NonFinite { index: 2, .. }), "{e}");
        assert_eq!(
            out,
            vec![7u8],
            "a refused encode leaves the buffer as it was"
        );
        // and a peer that sends one anyway is refused
        let mut b = forces_frame();
        let at = HEADER_LEN + 12 + 16;
        b[at..at + 8].copy_from_slice(&bad.to_le_bytes());
        let e = decode(&mut b).unwrap_err();
        assert!(
            matches!(
                e,
                ProtoError::NonFinite {
                    field: "forces",
                    index: 2,
                    ..
                }
            ),
            "{e}"
        );
    }
    let s = Message::StepState(StepState {
        step: 0,
        time: 0.0,
        coords: vec![[0.0, f64::NAN]],
        velocities: vec![[0.0, 0.0]],
    });
    assert!(matches!(
        encode(&s, &mut Vec::new()),
        Err(ProtoError::NonFinite {
            field: "coords",
            index: 1,
            ..
        })
    ));
}

#[test]
fn path_like_tags_refused() {
    for t in ["", "..", "../etc/passwd", "a/b", "a b"] {
        let m = Message::CheckpointRequest(Checkpoint {
            step: 1,
            tag: t.into(),
        });
        assert!(matches!(
            encode(&m, &mut Vec::new()),
            Err(ProtoError::InvalidTag { .. })
        ));
    }
}

#[test]
fn bad_interface_refused() {
    let d = InterfaceDescription {
        ids: vec![1, 2],
        coords: vec![[0.0, 0.0], [1.0, 0.0]],
        segments: vec![[0, 2]],
    };
    let e = encode(&Message::InterfaceDescription(d), &mut Vec::new()).unwrap_err();
    assert!(e.to_string().contains("segment 0"), "{e}");
    let d = InterfaceDescription {
        ids: vec![1, 1],
        coords: vec![[0.0, 0.0], [1.0, 0.0]],
        segments: vec![[0, 1]],
    };
    let e = encode(&Message::InterfaceDescription(d), &mut Vec::new()).unwrap_err();
    assert!(e.to_string().contains("more than once"), "{e}");
}

#[test]
fn two_frames_in_one_buffer() {
    let mut b = forces_frame();
    b.extend(forces_frame());
    assert!(decode(&mut b).unwrap().is_some());
    assert!(decode(&mut b).unwrap().is_some());
    assert!(decode(&mut b).unwrap().is_none());
}
