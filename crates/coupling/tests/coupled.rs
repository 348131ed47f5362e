//! Coupled runs of the toy solvers: physics against closed forms, TCP against the in-process
//! channel bit for bit, and a restart from a coordinated checkpoint bit for bit.

mod common;
use common::*;
use coupling::toy::{RigidBlock, WinklerBed};
use coupling::*;
use std::time::Duration;

const T_OUT: Duration = Duration::from_secs(20);

fn run_mem(
    bed: &mut WinklerBed,
    block: &mut RigidBlock,
    dt: f64,
    sched: &Schedule,
) -> (RunSummary, RunSummary) {
    let (cf, cd) = cfgs(dt);
    let (a, b) = run_in_process(bed, block, &cf, &cd, sched, T_OUT);
    (a.expect("fdm side"), b.expect("dem side"))
}

fn run_tcp(
    bed: &mut WinklerBed,
    block: &mut RigidBlock,
    dt: f64,
    sched: &Schedule,
) -> (RunSummary, RunSummary) {
    let (cf, cd) = cfgs(dt);
    let opts = TcpOptions {
        timeout: T_OUT,
        connect_timeout: T_OUT,
        ..TcpOptions::default()
    };
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts.clone()).unwrap();
    let addr = server.local_addr().unwrap();
    std::thread::scope(|s| {
        let h = s.spawn(|| serve_fdm_tcp(&server, bed, &cf, sched));
        let d = connect_and_run_dem(addr, &opts, block, &cd).expect("dem side");
        (h.join().unwrap().expect("fdm side"), d)
    })
}

/// Toy `static_block_reaction`: the total vertical force the bed receives at equilibrium,
/// times the slice thickness, equals the block weight; the settlement is m g / (t n k).
#[test]
fn static_block_reaction_and_settlement() {
    let dt = 2e-5;
    let (mut bed, mut block) = damped(dt);
    let (f, d) = run_mem(&mut bed, &mut block, dt, &sched(15_000));
    assert_eq!((f.end_step, d.end_step), (15_000, 15_000));
    assert_eq!(f.peer.solver_name, "block-toy");
    let fy: f64 = bed.state.f.iter().map(|p| p[1]).sum();
    let ratio = -fy * THICKNESS / (BLOCK_MASS * G);
    println!("static reaction / W = {ratio}");
    assert!((ratio - 1.0).abs() < 0.005, "reaction/W = {ratio}");
    let u = loaded_settlement(&bed);
    let u0 = settlement_closed_form();
    println!(
        "settlement {u} m, closed form {u0} m, rel {}",
        (u - u0) / u0
    );
    assert!(((u - u0) / u0).abs() < 0.01);
    // unloaded end points carry nothing
    assert_eq!(bed.state.f[0], [0.0, 0.0]);
    assert_eq!(bed.state.f[N_BED - 1], [0.0, 0.0]);
}

/// Toy `python_winkler_period` in Rust: the undamped block oscillates with
/// 2 pi sqrt(m / (n k_eff)).
#[test]
fn block_period_on_undamped_bed() {
    let dt = 1e-5;
    let (mut bed, mut block) = undamped(dt);
    run_mem(&mut bed, &mut block, dt, &sched(20_000));
    let t = period_of(&block.trace, dt);
    let t0 = period_closed_form();
    println!("period {t} s, closed form {t0} s, rel {}", (t - t0) / t0);
    assert!(((t - t0) / t0).abs() < 0.01);
}

/// `tcp_equals_in_process`: the same run over loopback TCP and over the in-memory channel
/// gives the same bits everywhere.
#[test]
fn tcp_equals_in_process_bit_for_bit() {
    let dt = 2e-5;
    let s = sched(3_000);
    let (mut bed_m, mut block_m) = damped(dt);
    run_mem(&mut bed_m, &mut block_m, dt, &s);
    let (mut bed_t, mut block_t) = damped(dt);
    run_tcp(&mut bed_t, &mut block_t, dt, &s);
    assert_eq!(bits(&bed_m.state.x), bits(&bed_t.state.x));
    assert_eq!(bits(&bed_m.state.v), bits(&bed_t.state.v));
    assert_eq!(bits(&bed_m.state.f), bits(&bed_t.state.f));
    let tb = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(tb(&block_m.trace), tb(&block_t.trace));
    assert_eq!(block_m.trace.len(), 3_000);
    // and the run moved: the comparison is not between two resting states
    assert!(loaded_settlement(&bed_m) > 1e-4);
}

/// `restart_bit_identical`: a coordinated checkpoint at half the run; both sides restored
/// from it (here: over TCP, the first half in process) continue to the same bits.
#[test]
fn restart_from_coordinated_checkpoint_is_bit_identical() {
    let dt = 2e-5;
    let full = Schedule {
        end_step: 2_000,
        checkpoint_at: vec![1_000],
    };
    let (mut bed, mut block) = damped(dt);
    let (f, d) = run_mem(&mut bed, &mut block, dt, &full);
    let tag = checkpoint_tag(1_000);
    assert_eq!(f.checkpoints.len(), 1);
    assert_eq!(f.checkpoints, d.checkpoints);
    assert_eq!(f.checkpoints[0].tag, tag);
    assert_eq!(bed.store[&tag].step, 1_000);
    assert_eq!(block.store[&tag].step, 1_000);

    // a new pair of solvers, restored from the saved states
    let (mut bed2, mut block2) = damped(dt);
    bed2.store = bed.store.clone();
    block2.store = block.store.clone();
    FdmSide::restore(&mut bed2, &tag).unwrap();
    DemSide::restore(&mut block2, &tag).unwrap();
    let rest = sched(2_000);
    let (f2, _) = run_tcp(&mut bed2, &mut block2, dt, &rest);
    assert_eq!(f2.end_step, 2_000);
    // the closing line counts the steps each run made, and names the end of the restarted one
    assert_eq!(f.steps_done(), "2000 steps");
    assert_eq!(f2.steps_done(), "1000 steps (to step 2000)");
    assert_eq!(bits(&bed.state.x), bits(&bed2.state.x));
    assert_eq!(bits(&bed.state.v), bits(&bed2.state.v));
    assert_eq!(
        block.state.pos.map(f64::to_bits),
        block2.state.pos.map(f64::to_bits)
    );
    assert_eq!(
        block.state.vel.map(f64::to_bits),
        block2.state.vel.map(f64::to_bits)
    );
    // the restarted run's last 1000 heights equal the uninterrupted run's
    let tail: Vec<u64> = block.trace[1_000..].iter().map(|x| x.to_bits()).collect();
    let t2: Vec<u64> = block2.trace.iter().map(|x| x.to_bits()).collect();
    assert_eq!(tail, t2);
}

/// A restart where only one side restored is refused at the handshake, naming both steps.
#[test]
fn restart_with_mismatched_steps_is_refused() {
    let dt = 2e-5;
    let (mut bed, mut block) = damped(dt);
    block.state.step = 1_000;
    let (cf, cd) = cfgs(dt);
    let (a, b) = run_in_process(&mut bed, &mut block, &cf, &cd, &sched(2_000), T_OUT);
    let fe = a.unwrap_err().to_string();
    let de = b.unwrap_err().to_string();
    assert!(
        fe.contains("start step mismatch") && fe.contains("1000"),
        "{fe}"
    );
    assert!(
        de.contains("aborted") && de.contains("start step mismatch"),
        "{de}"
    );
}

/// The step-by-step participants (the solver keeps its own loop, preCICE's shape) give the
/// same bits as the trait-driven run, checkpoints included.
#[test]
fn stepwise_participants_equal_the_trait_driven_run() {
    let dt = 2e-5;
    let s = Schedule {
        end_step: 1_500,
        checkpoint_at: vec![0, 700, 1_500],
    };
    let (mut bed_ref, mut block_ref) = damped(dt);
    let (f_ref, _) = run_mem(&mut bed_ref, &mut block_ref, dt, &s);
    assert_eq!(f_ref.checkpoints.len(), 3);

    let (mut bed, mut block) = damped(dt);
    let (cf, cd) = cfgs(dt);
    let (tf, td) = mem_pair(T_OUT);
    let summary = std::thread::scope(|sc| {
        let bed = &mut bed;
        let h = sc.spawn(move || -> Result<RunSummary, CouplingError> {
            let mut p = FdmParticipant::initialize(tf, &cf, FdmSide::interface(bed), 0, &s)?;
            loop {
                if p.checkpoint_due().is_some() {
                    p.checkpoint(|tag| FdmSide::checkpoint(bed, tag))?;
                }
                if !p.is_coupling_ongoing() {
                    break;
                }
                let (x, v) = FdmSide::state(bed);
                let f = p.exchange(FdmSide::time(bed), x, v)?;
                bed.apply_forces(f);
                if let Err(e) = bed.advance() {
                    return Err(p.fail("advance", e));
                }
            }
            p.finalize()
        });
        let mut p = DemParticipant::initialize(td, &cd, 0).unwrap();
        block.set_up_interface(p.interface()).unwrap();
        loop {
            match p.next_event().unwrap() {
                DemEvent::Step(st) => {
                    block.set_interface(&st.coords, &st.velocities);
                    block.advance().unwrap();
                    let c = block.interface_contacts();
                    p.send_contacts(&c).unwrap();
                }
                DemEvent::Checkpoint(c) => {
                    let tag = c.tag.clone();
                    DemSide::checkpoint(&mut block, &tag).unwrap();
                    p.ack_checkpoint().unwrap();
                }
                DemEvent::Finish => break,
            }
        }
        let d = p.into_summary();
        (h.join().unwrap().unwrap(), d)
    });
    assert_eq!(summary.0.end_step, 1_500);
    assert_eq!(summary.1.checkpoints, f_ref.checkpoints);
    assert_eq!(summary.0.timings.steps, 1_500);
    assert_eq!(bits(&bed.state.x), bits(&bed_ref.state.x));
    assert_eq!(bits(&bed.state.f), bits(&bed_ref.state.f));
    assert_eq!(block.store.len(), 3);
}

/// Misuse of the step-by-step API is an error naming the step, and the peer is told.
#[test]
fn stepwise_misuse_is_an_error() {
    let dt = 2e-5;
    let (bed, _) = damped(dt);
    let (cf, cd) = cfgs(dt);
    let (tf, td) = mem_pair(T_OUT);
    std::thread::scope(|sc| {
        let h = sc.spawn(|| {
            let mut p =
                FdmParticipant::initialize(tf, &cf, FdmSide::interface(&bed), 0, &sched(10))
                    .unwrap();
            let (x, v) = FdmSide::state(&bed);
            p.exchange(0.0, x[..3].to_vec(), v[..3].to_vec())
                .unwrap_err()
        });
        let mut p = DemParticipant::initialize(td, &cd, 0).unwrap();
        let e = p.send_contacts(&[]).unwrap_err();
        assert!(e.to_string().contains("without a StepState"), "{e}");
        let fe = h.join().unwrap();
        assert!(fe.to_string().contains("3 coordinates"), "{fe}");
    });
}
