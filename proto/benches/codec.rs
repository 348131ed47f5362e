//! Codec cost of one coupling round trip on a 261-point interface (the paper's 25.2 m
//! subgrade surface at about 0.1 m spacing): encoding and decoding a StepState and a
//! StepForces. Seeded values, so runs compare. `cargo bench -p proto --bench codec`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use proto::{decode, encode, Message, StepForces, StepState};
use std::hint::black_box;

const N: usize = 261;

/// xorshift64: deterministic pseudo-random coordinates without a dependency.
fn values(seed: u64, n: usize) -> Vec<[f64; 2]> {
    let mut s = seed;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..n).map(|_| [next(), next()]).collect()
}

fn messages() -> (Message, Message) {
    (
        Message::StepState(StepState {
            step: 12_345,
            time: 12_345.0 * 5e-7,
            coords: values(1, N),
            velocities: values(2, N),
        }),
        Message::StepForces(StepForces {
            step: 12_345,
            forces: values(3, N),
        }),
    )
}

fn bench(c: &mut Criterion) {
    let (state, forces) = messages();
    let mut frames = Vec::new();
    encode(&state, &mut frames).unwrap();
    encode(&forces, &mut frames).unwrap();
    let mut g = c.benchmark_group("codec_261_points");
    g.throughput(Throughput::Bytes(frames.len() as u64));
    g.bench_function("encode_state_and_forces", |b| {
        let mut out = Vec::with_capacity(frames.len());
        b.iter(|| {
            out.clear();
            encode(black_box(&state), &mut out).unwrap();
            encode(black_box(&forces), &mut out).unwrap();
            black_box(out.len())
        })
    });
    g.bench_function("decode_state_and_forces", |b| {
        b.iter(|| {
            let mut buf = frames.clone();
            let a = decode(&mut buf).unwrap().unwrap();
            let f = decode(&mut buf).unwrap().unwrap();
            black_box((a, f))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
