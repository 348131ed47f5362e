#![no_main]
//! Any byte string fed to the decoder, in two chunks split at the first byte's value:
//! the decoder must return messages, "need more bytes" or an error, never panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dec = proto::Decoder::new(1 << 20);
    let cut = data
        .first()
        .map(|&b| b as usize)
        .unwrap_or(0)
        .min(data.len());
    let mut buf = data[..cut].to_vec();
    while let Ok(Some(_)) = dec.decode(&mut buf) {}
    buf.extend_from_slice(&data[cut..]);
    while let Ok(Some(m)) = dec.decode(&mut buf) {
        // whatever decodes must re-encode to a frame that decodes to the same message
        let mut out = Vec::new();
        proto::encode(&m, &mut out).expect("a decoded message re-encodes");
        assert_eq!(proto::decode(&mut out).unwrap(), Some(m));
    }
});
