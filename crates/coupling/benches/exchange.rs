//! The exchange alone: a 261-point interface (the paper's 25.2 m subgrade surface at about
//! 0.1 m spacing), both sides doing no physics (`toy::NullFdm`, `toy::NullDem`: the DEM side
//! still maps one contact per segment). Prints round trips per second on loopback TCP and
//! over the in-memory channel, and the cost of encoding and decoding one round trip's frames.
//!
//! `cargo bench -p coupling --bench exchange` (steps per run: `EXCHANGE_STEPS`, default 20000).

use coupling::toy::{NullDem, NullFdm};
use coupling::*;
use proto::{Message, StepForces, StepState};
use std::time::{Duration, Instant};

const N_POINTS: usize = 261;

fn cfg() -> SideConfig {
    SideConfig::new("bench", 5e-7, 1.3, "bench-token")
}

fn mem(steps: u64) -> (f64, Timings) {
    let (mut f, mut d) = (NullFdm::new(N_POINTS), NullDem::default());
    let sched = Schedule {
        end_step: steps,
        checkpoint_at: vec![],
    };
    let t0 = Instant::now();
    let (a, b) = run_in_process(
        &mut f,
        &mut d,
        &cfg(),
        &cfg(),
        &sched,
        Duration::from_secs(30),
    );
    let dt = t0.elapsed().as_secs_f64();
    b.unwrap();
    (steps as f64 / dt, a.unwrap().timings)
}

fn tcp(steps: u64) -> (f64, Timings) {
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), TcpOptions::default()).unwrap();
    let addr = server.local_addr().unwrap();
    let sched = Schedule {
        end_step: steps,
        checkpoint_at: vec![],
    };
    let h = std::thread::spawn(move || {
        let mut f = NullFdm::new(N_POINTS);
        let t0 = Instant::now();
        let s = serve_fdm_tcp(&server, &mut f, &cfg(), &sched).unwrap();
        (t0.elapsed().as_secs_f64(), s.timings)
    });
    let mut d = NullDem::default();
    connect_and_run_dem(addr, &TcpOptions::default(), &mut d, &cfg()).unwrap();
    let (dt, timings) = h.join().unwrap();
    (steps as f64 / dt, timings)
}

fn codec(reps: u32) -> f64 {
    let f = NullFdm::new(N_POINTS);
    let (coords, velocities) = FdmSide::state(&f);
    let state = Message::StepState(StepState {
        step: 1,
        time: 5e-7,
        coords,
        velocities,
    });
    let forces = Message::StepForces(StepForces {
        step: 1,
        forces: vec![[0.5, -100.0]; N_POINTS],
    });
    let mut buf = Vec::new();
    let t0 = Instant::now();
    for _ in 0..reps {
        buf.clear();
        proto::encode(&state, &mut buf).unwrap();
        proto::encode(&forces, &mut buf).unwrap();
        let a = proto::decode(&mut buf).unwrap().unwrap();
        let b = proto::decode(&mut buf).unwrap().unwrap();
        std::hint::black_box((a, b));
    }
    t0.elapsed().as_secs_f64() / reps as f64 * 1e6
}

fn main() {
    let steps: u64 = std::env::var("EXCHANGE_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    println!(
        "exchange benchmark: {N_POINTS}-point interface, {steps} round trips per run, no physics"
    );
    println!(
        "codec (encode + decode StepState and StepForces): {:.2} us per round trip",
        codec(20_000)
    );
    let us = |t: &Timings, d: std::time::Duration| d.as_secs_f64() / t.steps as f64 * 1e6;
    for run in 1..=3 {
        for (name, (rate, t)) in [
            ("in-memory channel", mem(steps)),
            ("loopback TCP     ", tcp(steps)),
        ] {
            println!(
                "run {run}: {name}: {rate:>8.0} round trips/s  (FDM side per step: wire {:.2} us, solver {:.2} us)",
                us(&t, t.wire),
                us(&t, t.solver)
            );
        }
    }
}
