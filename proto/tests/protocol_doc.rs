//! The worked examples printed in `docs/protocol.md`, checked byte for byte, so the document
//! stays the specification of what the code sends.

use proto::{decode, encode, Hello, Message, Role, StepForces};

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Reads the hex dump between the markers `<!-- NAME -->` and `<!-- /NAME -->` in the doc.
fn doc_hex(name: &str) -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md");
    let doc = std::fs::read_to_string(path).expect("docs/protocol.md");
    let start = doc
        .find(&format!("<!-- {name} -->"))
        .unwrap_or_else(|| panic!("marker {name} in docs/protocol.md"));
    let end = doc.find(&format!("<!-- /{name} -->")).expect("end marker");
    let block = &doc[start..end];
    // keep the hex pairs of lines inside the ``` block, dropping the offset column
    block
        .lines()
        .filter(|l| l.starts_with("0x"))
        .flat_map(|l| {
            l.split_whitespace()
                .skip(1)
                .take_while(|w| !w.starts_with('|'))
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn step_forces_example_matches_doc() {
    let m = Message::StepForces(StepForces {
        step: 42,
        forces: vec![[0.0, -1500.0], [250.5, -1.0]],
    });
    let mut b = Vec::new();
    encode(&m, &mut b).unwrap();
    assert_eq!(b.len(), 60);
    assert_eq!(hex(&b), doc_hex("example-step-forces"));
    assert_eq!(decode(&mut b).unwrap(), Some(m));
}

#[test]
fn hello_example_matches_doc() {
    let m = Message::Hello(Hello {
        role: Role::DemClient,
        protocol_version: 1,
        step: 0,
        dt: 5e-7,
        slice_thickness: 1.3,
        solver_name: "dem".into(),
        units: "SI".into(),
        token: "t0k".into(),
    });
    let mut b = Vec::new();
    encode(&m, &mut b).unwrap();
    assert_eq!(hex(&b), doc_hex("example-hello"));
    assert_eq!(decode(&mut b).unwrap(), Some(m));
}

/// Prints the dumps in the doc's format (run with --nocapture when the format changes).
#[test]
fn print_examples() {
    let m = Message::StepForces(StepForces {
        step: 42,
        forces: vec![[0.0, -1500.0], [250.5, -1.0]],
    });
    let mut b = Vec::new();
    encode(&m, &mut b).unwrap();
    for (i, c) in b.chunks(16).enumerate() {
        println!("0x{:04x}  {}", i * 16, hex(c));
    }
}
