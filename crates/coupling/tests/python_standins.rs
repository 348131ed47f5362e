//! The Python stand-ins of `tests/standins/` (standard library only, written from
//! `docs/protocol.md`) against our Rust participants, on ephemeral loopback ports. Toy
//! versions of the issue's `python_winkler_settlement`, `python_winkler_period` and
//! `python_pressure_client` cases; they become the real cases once the servers are wired.
//! Skipped, with a message, when `python3` is not installed.

mod common;
use common::*;
use coupling::mapping::uniform_pressure_forces;
use coupling::toy::{ChildGuard as Guard, Counting, WinklerBed};
use coupling::*;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

fn standins() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/standins")
}

fn have_python() -> bool {
    let ok = Command::new("python3")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok {
        println!("SKIPPED: python3 not found; the Python stand-in cases did not run");
    }
    ok
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("coupling-standins-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Waits (at most 20 s) until `c` reaches `n`.
fn wait_for(c: &AtomicU64, n: u64) {
    let t0 = std::time::Instant::now();
    while c.load(Ordering::SeqCst) < n {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

struct PyResult {
    end_step: u64,
    x: Vec<[f64; 2]>,
    v: Vec<[f64; 2]>,
    f: Vec<[f64; 2]>,
}

fn read_result(path: &PathBuf) -> PyResult {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let end_step = lines
        .next()
        .unwrap()
        .strip_prefix("end_step ")
        .unwrap()
        .parse()
        .unwrap();
    let (mut x, mut v, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for l in lines {
        let q: Vec<f64> = l
            .split_whitespace()
            .skip(1)
            .map(|w| f64::from_bits(w.parse().unwrap()))
            .collect();
        x.push([q[0], q[1]]);
        v.push([q[2], q[3]]);
        f.push([q[4], q[5]]);
    }
    PyResult { end_step, x, v, f }
}

/// Starts the Python Winkler server for the bed of `bed_like`, returns its guard and port.
fn spawn_winkler(bed: &WinklerBed, steps: u64, out: &PathBuf) -> (Guard, u16) {
    let mut child = Command::new("python3")
        .arg(standins().join("winkler_server.py"))
        .args(["--listen", "127.0.0.1:0", "--token", TOKEN])
        .args([
            "--dt",
            &format!("{:e}", bed.dt),
            "--steps",
            &steps.to_string(),
        ])
        .args([
            "--n",
            &bed.n.to_string(),
            "--spacing",
            &format!("{:e}", bed.spacing),
        ])
        .args([
            "--k",
            &format!("{:e}", bed.k),
            "--mass",
            &format!("{:e}", bed.mass),
        ])
        .args(["--damping", &format!("{:e}", bed.damping)])
        .args(["--thickness", &format!("{THICKNESS:e}"), "--timeout", "30"])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn python3");
    let stdout = child.stdout.take().unwrap();
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let port = line
        .trim()
        .strip_prefix("LISTENING ")
        .and_then(|a| a.rsplit(':').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("stand-in printed {line:?}"));
    (Guard(Some(child)), port)
}

fn opts() -> TcpOptions {
    TcpOptions {
        timeout: Duration::from_secs(30),
        connect_timeout: Duration::from_secs(10),
        ..TcpOptions::default()
    }
}

/// `python_winkler_settlement` (toy): our rigid-block DEM client on the Python Winkler bed.
/// The settlement matches m g / (t n k) within 1 %, and every number of the Python bed equals
/// the Rust toy bed's bit for bit (the same run in process).
#[test]
fn python_winkler_settlement() {
    if !have_python() {
        return;
    }
    let dt = 2e-5;
    let steps = 15_000;
    let (bed_ref, mut block) = damped(dt);
    let out = tmp("winkler-settlement.txt");
    let (mut guard, port) = spawn_winkler(&bed_ref, steps, &out);
    let (_, cd) = cfgs(dt);
    let addr = format!("127.0.0.1:{port}").parse().unwrap();
    let s = connect_and_run_dem(addr, &opts(), &mut block, &cd)
        .expect("coupled run with the Python server");
    guard.wait_ok("stand-in").unwrap();
    assert_eq!(s.end_step, steps);
    assert_eq!(s.peer.solver_name, "python winkler stand-in");
    let py = read_result(&out);
    assert_eq!(py.end_step, steps);
    let u = -(1..=N_FEET).map(|i| py.x[i][1]).sum::<f64>() / N_FEET as f64;
    let u0 = settlement_closed_form();
    println!("python_winkler_settlement: {u} m / {u0} m = {}", u / u0);
    assert!((u / u0 - 1.0).abs() < 0.01);

    // the same run with both Rust toys in one process: identical bits
    let (mut bed, mut block2) = damped(dt);
    let (cf, cd) = cfgs(dt);
    let (a, b) = run_in_process(
        &mut bed,
        &mut block2,
        &cf,
        &cd,
        &sched(steps),
        Duration::from_secs(30),
    );
    a.unwrap();
    b.unwrap();
    assert_eq!(bits(&py.x), bits(&bed.state.x));
    assert_eq!(bits(&py.v), bits(&bed.state.v));
    assert_eq!(bits(&py.f), bits(&bed.state.f));
    assert_eq!(
        block.trace.last().map(|y| y.to_bits()),
        block2.trace.last().map(|y| y.to_bits())
    );
}

/// `python_winkler_period` (toy): the block released from rest on the undamped Python bed
/// oscillates with 2 pi sqrt(m / (n k_eff)) within 1 %.
#[test]
fn python_winkler_period() {
    if !have_python() {
        return;
    }
    let dt = 1e-5;
    let steps = 20_000;
    let (bed_ref, mut block) = undamped(dt);
    let out = tmp("winkler-period.txt");
    let (mut guard, port) = spawn_winkler(&bed_ref, steps, &out);
    let (_, cd) = cfgs(dt);
    let addr = format!("127.0.0.1:{port}").parse().unwrap();
    connect_and_run_dem(addr, &opts(), &mut block, &cd).expect("coupled run");
    guard.wait_ok("stand-in").unwrap();
    let t = period_of(&block.trace, dt);
    let t0 = period_closed_form();
    println!("python_winkler_period: {t} s / {t0} s = {}", t / t0);
    assert!((t / t0 - 1.0).abs() < 0.01);
}

/// `python_pressure_client` (toy): the Python uniform-pressure DEM client against our FDM
/// server (the Rust Winkler bed); the result equals the same traction applied inside a
/// standalone run (relative difference <= 1e-12; in fact 0), and the settlement of an
/// interior point matches p h / k within 1 %.
#[test]
fn python_pressure_client() {
    if !have_python() {
        return;
    }
    let dt = 2e-5;
    let steps = 5_000u64;
    let p = 5.0e4;
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts()).unwrap();
    let port = server.local_addr().unwrap().port();
    let child = Command::new("python3")
        .arg(standins().join("pressure_client.py"))
        .args(["--server", &format!("127.0.0.1:{port}"), "--token", TOKEN])
        .args([
            "--dt",
            &format!("{dt:e}"),
            "--thickness",
            &format!("{THICKNESS:e}"),
        ])
        .args(["--pressure", &format!("{p:e}")])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn python3");
    let mut guard = Guard(Some(child));
    let (mut bed, _) = damped(dt);
    let (cf, _) = cfgs(dt);
    let sched = Schedule {
        end_step: steps,
        checkpoint_at: vec![2_500],
    };
    let s =
        serve_fdm_tcp(&server, &mut bed, &cf, &sched).expect("coupled run with the Python client");
    guard.wait_ok("stand-in").unwrap();
    assert_eq!(s.checkpoints.len(), 1);

    // standalone: the same traction inside the Rust bed, no coupling
    let (mut alone, _) = damped(dt);
    let segs = FdmSide::interface(&alone).segments;
    let mut f = vec![[0.0; 2]; N_BED];
    for _ in 0..steps {
        let (x, _) = FdmSide::state(&alone);
        uniform_pressure_forces(&x, &segs, p, &mut f);
        alone.apply_forces(&f);
        alone.advance().unwrap();
    }
    let scale = alone.state.x.iter().map(|q| q[1].abs()).fold(0.0, f64::max);
    let diff = bed
        .state
        .x
        .iter()
        .zip(&alone.state.x)
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
        .fold(0.0, f64::max);
    println!("python_pressure_client: largest difference {diff} m (scale {scale} m)");
    assert!(diff <= 1e-12 * scale);
    let u_mid = -bed.state.x[N_BED / 2][1];
    let u0 = p * SPACING / K;
    println!("interior settlement {u_mid} m, p h / k = {u0} m");
    assert!((u_mid / u0 - 1.0).abs() < 0.01);
}

/// A Python client with the wrong dt is refused, and says why.
#[test]
fn python_client_with_wrong_dt_is_refused() {
    if !have_python() {
        return;
    }
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts()).unwrap();
    let port = server.local_addr().unwrap().port();
    let child = Command::new("python3")
        .arg(standins().join("pressure_client.py"))
        .args(["--server", &format!("127.0.0.1:{port}"), "--token", TOKEN])
        .args([
            "--dt",
            "1e-5",
            "--thickness",
            &format!("{THICKNESS:e}"),
            "--pressure",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut guard = Guard(Some(child));
    let (mut bed, _) = damped(2e-5);
    let (cf, _) = cfgs(2e-5);
    let e = serve_fdm_tcp(&server, &mut bed, &cf, &sched(10)).unwrap_err();
    assert!(e.to_string().contains("time step mismatch"), "{e}");
    let out = guard.0.take().unwrap().wait_with_output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("time step mismatch"), "{err}");
}

/// A peer process killed mid-run (SIGKILL of the Python server, 200 steps in): our DEM client
/// stops within its timeout with an error that names the step and says the peer is gone.
#[test]
fn killed_python_server_is_reported_with_the_step() {
    if !have_python() {
        return;
    }
    let dt = 2e-5;
    let (bed_ref, block) = damped(dt);
    let steps = AtomicU64::new(0);
    let mut block = Counting {
        inner: block,
        steps: &steps,
    };
    let out = tmp("winkler-killed.txt");
    let (mut guard, port) = spawn_winkler(&bed_ref, 10_000_000, &out);
    let (_, cd) = cfgs(dt);
    let addr = format!("127.0.0.1:{port}").parse().unwrap();
    let t0 = std::time::Instant::now();
    let e = std::thread::scope(|s| {
        let h = s.spawn(|| connect_and_run_dem(addr, &opts(), &mut block, &cd));
        wait_for(&steps, 200);
        guard.0.as_mut().unwrap().kill().unwrap();
        h.join().unwrap()
    })
    .unwrap_err();
    let msg = e.to_string();
    println!("after the kill: {msg}");
    assert!(e.step().unwrap() > 0, "{msg}");
    assert!(msg.contains("closed"), "{msg}");
    assert!(t0.elapsed() < Duration::from_secs(10));
}

/// The Python client killed mid-run: our FDM server stops naming the step.
#[test]
fn killed_python_client_is_reported_with_the_step() {
    if !have_python() {
        return;
    }
    let dt = 2e-5;
    let server = TcpServer::bind("127.0.0.1:0".parse().unwrap(), opts()).unwrap();
    let port = server.local_addr().unwrap().port();
    let child = Command::new("python3")
        .arg(standins().join("pressure_client.py"))
        .args(["--server", &format!("127.0.0.1:{port}"), "--token", TOKEN])
        .args([
            "--dt",
            &format!("{dt:e}"),
            "--thickness",
            &format!("{THICKNESS:e}"),
        ])
        .args(["--pressure", "1e3"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut guard = Guard(Some(child));
    let (bed, _) = damped(dt);
    let steps = AtomicU64::new(0);
    let mut bed = Counting {
        inner: bed,
        steps: &steps,
    };
    let (cf, _) = cfgs(dt);
    let e = std::thread::scope(|s| {
        let h = s.spawn(|| serve_fdm_tcp(&server, &mut bed, &cf, &sched(10_000_000)));
        wait_for(&steps, 200);
        guard.0.as_mut().unwrap().kill().unwrap();
        h.join().unwrap()
    })
    .unwrap_err();
    let msg = e.to_string();
    println!("after the kill: {msg}");
    assert!(e.step().unwrap() > 0 && msg.contains("closed"), "{msg}");
}

/// The Python implementation of the protocol makes the same bytes as `proto` for the worked
/// examples of docs/protocol.md, and decodes every kind `proto` makes.
#[test]
fn python_codec_matches_proto_bytes() {
    if !have_python() {
        return;
    }
    use proto::{Checkpoint, Hello, InterfaceDescription, Message, Role, StepForces, StepState};
    let msgs = [
        Message::StepForces(StepForces {
            step: 42,
            forces: vec![[0.0, -1500.0], [250.5, -1.0]],
        }),
        Message::Hello(Hello {
            role: Role::DemClient,
            protocol_version: 1,
            step: 0,
            dt: 5e-7,
            slice_thickness: 1.3,
            solver_name: "dem".into(),
            units: "SI".into(),
            token: "t0k".into(),
        }),
        Message::InterfaceDescription(InterfaceDescription {
            ids: vec![7, 9, 11],
            coords: vec![[0.0, 0.0], [0.1, -1e-300], [0.2, 5e300]],
            segments: vec![[0, 1], [1, 2]],
        }),
        Message::StepState(StepState {
            step: u64::MAX,
            time: 1.5,
            coords: vec![[1.0, 2.0], [-0.0, 3.0]],
            velocities: vec![[4.0, 5.0], [6.0, f64::MIN_POSITIVE]],
        }),
        Message::CheckpointAck(Checkpoint {
            step: 3,
            tag: "step-0000000003".into(),
        }),
        Message::Finish { step: 17 },
        Message::Abort {
            step: 2,
            reason: "größer als erlaubt".into(),
        },
    ];
    let script = r#"
import sys
sys.path.insert(0, sys.argv[1])
import dfcp
frames = [
    dfcp.step_forces(42, [(0.0, -1500.0), (250.5, -1.0)]),
    dfcp.hello(dfcp.DEM_CLIENT, 0, 5e-7, 1.3, "dem", "t0k"),
    dfcp.interface([7, 9, 11], [(0.0, 0.0), (0.1, -1e-300), (0.2, 5e300)], [(0, 1), (1, 2)]),
    dfcp.step_state(2**64 - 1, 1.5, [(1.0, 2.0), (-0.0, 3.0)], [(4.0, 5.0), (6.0, sys.float_info.min)]),
    dfcp.checkpoint_ack(3, "step-0000000003"),
    dfcp.finish(17),
    dfcp.abort(2, "größer als erlaubt"),
]
for f in frames:
    # each frame must also decode in Python
    assert dfcp.parse(f[6] | (f[7] << 8), f[16:])["kind"]
    print(f.hex())
"#;
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(standins())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let py: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(py.len(), msgs.len());
    for (m, h) in msgs.iter().zip(&py) {
        let mut b = Vec::new();
        proto::encode(m, &mut b).unwrap();
        let rust: String = b.iter().map(|x| format!("{x:02x}")).collect();
        assert_eq!(&rust, h, "{:?}", m.kind());
    }
}
