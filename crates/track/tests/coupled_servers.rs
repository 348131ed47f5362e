//! The coupled servers: issue 4's verification cases (same tolerances as
//! `track verify-coupling`), and the faults, with `fdm-server serve` spawned as a process
//! on an ephemeral loopback port against our DEM client or the Python stand-in client.

use coupling::run::SideOutputs;
use coupling::*;
use dem_server::adapter::DemCoupled;
use fdm_server::adapter::FdmCoupled;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use track::coupled::CoupledScenario;
use track::coupling_cases as cases;

mod common;
use common::{finish, serve, serve_with, Guard, TOKEN};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn assert_pass(c: record::Case) {
    println!(
        "{}: value {:e}, reference {:e}, error {:e}, tolerance {:e}",
        c.name, c.value, c.reference, c.rel_error, c.tolerance
    );
    assert!(c.pass, "{} failed: {c:?}", c.name);
}

#[test]
fn tcp_equals_in_process() {
    assert_pass(cases::tcp_equals_in_process(&root()).unwrap());
}

#[test]
fn restart_bit_identical() {
    assert_pass(cases::restart_bit_identical(&root()).unwrap());
}

/// The energy case, and its control: with absorbing boundaries and damping the same measure
/// sees the energy leave (so the case can fail).
#[test]
fn coupled_energy_drift() {
    assert_pass(cases::coupled_energy_drift().unwrap());
    let open = cases::energy_drift(false, 1).unwrap().max;
    println!("control (absorbing boundaries, damping): {open}");
    assert!(open > 0.05, "{open}");
}

#[test]
fn static_block_reaction() {
    assert_pass(cases::static_block_reaction().unwrap());
}

/// Multi-rate coupling (FDM at k x the DEM's step): statics and energy as above. The energy
/// measure can fail: a window of DEM steps starting at t_n instead of centred on it (centred
/// on t_n + dt_FDM / 2) drifted 9 % with 10 DEM steps per FDM step.
#[test]
fn multirate_cases() {
    assert_pass(cases::multirate_static_block_reaction().unwrap());
    assert_pass(cases::multirate_energy_drift().unwrap());
    assert_pass(cases::multirate_restart_bit_identical(&root()).unwrap());
}

#[test]
fn python_stand_ins() {
    if !cases::have_python() {
        println!("SKIPPED: python3 not found");
        return;
    }
    assert_pass(cases::python_winkler_settlement(&root()).unwrap());
    assert_pass(cases::python_winkler_period(&root()).unwrap());
    assert_pass(cases::python_pressure_client(&root()).unwrap());
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fdm-server-coupled-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// quick.toml with another duration, written to `dir`.
fn quick_variant(dir: &Path, duration: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/coupled/quick.toml")).unwrap();
    let text = text.replacen(
        "duration = 0.3            # s: ballast",
        &format!("duration = {duration:e} # s: ballast"),
        1,
    );
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn opts() -> TcpOptions {
    TcpOptions {
        timeout: Duration::from_secs(5),
        connect_timeout: Duration::from_secs(10),
        ..Default::default()
    }
}

fn dem_cfg(sc: &CoupledScenario, d: &DemCoupled) -> SideConfig {
    SideConfig::new("test dem", d.dt, sc.coupling.slice_thickness, TOKEN)
}

/// Counts the DEM's completed steps, so a test can act mid-run; optionally poisons a force.
struct Counting<'a> {
    inner: DemCoupled,
    steps: &'a AtomicU64,
    nan_at: Option<u64>,
}

impl DemSide for Counting<'_> {
    fn step(&self) -> u64 {
        self.inner.step()
    }
    fn set_up_interface(&mut self, d: &proto::InterfaceDescription) -> Result<(), SideError> {
        self.inner.set_up_interface(d)
    }
    fn set_interface(&mut self, c: &[[f64; 2]], v: &[[f64; 2]]) {
        self.inner.set_interface(c, v)
    }
    fn advance(&mut self) -> Result<(), SideError> {
        self.steps.fetch_add(1, Ordering::SeqCst);
        self.inner.advance()
    }
    fn interface_contacts(&self) -> Vec<SegmentContact> {
        let mut c = self.inner.interface_contacts();
        if Some(self.inner.step()) == self.nan_at {
            c.push(SegmentContact {
                segment: 0,
                point: [0.0, 0.0],
                force: [f64::NAN, 0.0],
            });
        }
        c
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        self.inner.checkpoint(tag)
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        self.inner.restore(tag)
    }
}

/// The DEM client (the Python stand-in process) killed mid-run: `fdm-server serve` exits
/// within its timeout with an error naming the step and the cause, and its HDF5 history is
/// valid up to the last output step.
#[test]
fn client_killed_mid_run() {
    if !cases::have_python() {
        println!("SKIPPED: python3 not found");
        return;
    }
    let dir = tmp("killed-client");
    let scen = quick_variant(&dir, 5.0);
    let (g, addr) = serve(&scen, &dir, 3.0);
    let mut client = Guard(Some(
        Command::new("python3")
            .arg(root().join("tests/standins/pressure_client.py"))
            .args(["--server", &addr.to_string(), "--token", TOKEN])
            .args(["--dt", "2e-5", "--thickness", "2.6", "--pressure", "1e4"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    ));
    // mid-run: the history file has rows (written and flushed every 50 steps)
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_millis(1500));
    client.0.as_mut().unwrap().kill().unwrap();
    let (code, err) = finish(g);
    println!("{err}");
    assert!(t0.elapsed() < Duration::from_secs(20));
    assert_eq!(code, 6, "{err}");
    assert!(err.contains("step"), "{err}");
    assert!(err.contains("closed") || err.contains("no frame"), "{err}");
    let h = record::read_history(&dir.join("fdm_history.h5")).unwrap();
    assert!(h.time.len() >= 2, "{} rows", h.time.len());
}

/// A DEM dt different from the FDM's is refused at the handshake, on both sides.
#[test]
fn dt_mismatch_refused() {
    let dir = tmp("dt");
    let scen = quick_variant(&dir, 0.01);
    let (g, addr) = serve(&scen, &dir, 5.0);
    // the file states one step for both sides: the DEM side's is changed after reading it
    let mut sc = CoupledScenario::read(&scen).unwrap();
    sc.coupling.dt = 1e-5;
    let mut d = sc.dem_side(None).unwrap();
    let cfg = dem_cfg(&sc, &d);
    let e = connect_and_run_dem(addr, &opts(), &mut d, &cfg).unwrap_err();
    assert!(e.to_string().contains("time step mismatch"), "{e}");
    let (code, err) = finish(g);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("time step mismatch"), "{err}");
}

/// A peer claiming the server's role is refused with a reason.
#[test]
fn wrong_role_refused() {
    let dir = tmp("role");
    let scen = quick_variant(&dir, 0.01);
    let (g, addr) = serve(&scen, &dir, 2.0);
    let mut t = TcpTransport::connect(addr, &opts()).unwrap();
    t.send(&proto::Message::Hello(proto::Hello {
        role: proto::Role::FdmServer,
        protocol_version: proto::PROTOCOL_VERSION,
        step: 0,
        dt: 2e-5,
        slice_thickness: 2.6,
        solver_name: "impostor".into(),
        units: proto::UNITS_SI.into(),
        token: TOKEN.into(),
    }))
    .unwrap();
    let reply = t.recv().unwrap();
    let proto::Message::Abort { reason, .. } = reply else {
        panic!("expected Abort, got {reply:?}")
    };
    assert!(reason.contains("role"), "{reason}");
    drop(t);
    let (code, err) = finish(g);
    assert_ne!(code, 0, "{err}");
}

/// A NaN force from the DEM is refused, naming the step, and the FDM is told why.
#[test]
fn nan_force_refused() {
    let sc = cases::quick_scenario(&root(), 0.01).unwrap();
    let mut f = sc.fdm_side(None, &mut |_| {}).unwrap();
    let steps = AtomicU64::new(0);
    let mut d = Counting {
        inner: sc.dem_side(None).unwrap(),
        steps: &steps,
        nan_at: Some(50),
    };
    let cf = SideConfig::new("f", f.dt, 2.6, TOKEN);
    let cd = SideConfig::new("d", d.inner.dt, 2.6, TOKEN);
    let (a, b) = run_in_process(
        &mut f,
        &mut d,
        &cf,
        &cd,
        &sc.schedule(),
        Duration::from_secs(10),
    );
    let (ea, eb) = (a.unwrap_err().to_string(), b.unwrap_err().to_string());
    println!("fdm: {ea}\ndem: {eb}");
    assert!(eb.contains("step 49") || eb.contains("step 50"), "{eb}");
    assert!(
        eb.to_lowercase().contains("finite") || eb.contains("NaN"),
        "{eb}"
    );
    assert!(ea.contains("step"), "{ea}");
}

/// Non-finite FDM coordinates are never sent; both sides stop naming the step.
#[test]
fn nan_coordinates_refused() {
    struct Poisoned(FdmCoupled);
    impl FdmSide for Poisoned {
        fn interface(&self) -> proto::InterfaceDescription {
            self.0.interface()
        }
        fn step(&self) -> u64 {
            self.0.step()
        }
        fn time(&self) -> f64 {
            self.0.time()
        }
        fn state(&self) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
            let (mut x, v) = self.0.state();
            if self.0.step() == 30 {
                x[3][1] = f64::INFINITY;
            }
            (x, v)
        }
        fn apply_forces(&mut self, f: &[[f64; 2]]) {
            self.0.apply_forces(f)
        }
        fn advance(&mut self) -> Result<(), SideError> {
            self.0.advance()
        }
        fn checkpoint(&mut self, t: &str) -> Result<(), SideError> {
            self.0.checkpoint(t)
        }
        fn restore(&mut self, t: &str) -> Result<(), SideError> {
            self.0.restore(t)
        }
    }
    let sc = cases::quick_scenario(&root(), 0.01).unwrap();
    let mut f = Poisoned(sc.fdm_side(None, &mut |_| {}).unwrap());
    let mut d = sc.dem_side(None).unwrap();
    let cf = SideConfig::new("f", f.0.dt, 2.6, TOKEN);
    let cd = SideConfig::new("d", d.dt, 2.6, TOKEN);
    let (a, b) = run_in_process(
        &mut f,
        &mut d,
        &cf,
        &cd,
        &sc.schedule(),
        Duration::from_secs(10),
    );
    let (ea, eb) = (a.unwrap_err().to_string(), b.unwrap_err().to_string());
    println!("fdm: {ea}\ndem: {eb}");
    assert!(ea.contains("step 30"), "{ea}");
    assert!(eb.contains("step 30"), "{eb}");
}

/// Bad scenario values are refused naming the key.
#[test]
fn bad_scenario_names_the_key() {
    let dir = tmp("bad");
    let text = std::fs::read_to_string(root().join("scenarios/coupled/quick.toml"))
        .unwrap()
        .replacen("slice_thickness = 2.6", "slice_thickness = -1.0", 1);
    let p = dir.join("bad.toml");
    std::fs::write(&p, text).unwrap();
    let out = Command::new(common::fdm_server_bin())
        .arg("serve")
        .arg(&p)
        .env("DFCP_TOKEN", TOKEN)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("coupling.slice_thickness"), "{err}");
}

/// Checkpoints on disk: `fdm-server serve` with checkpoint_every = 1000 (and our DEM client
/// with a checkpoint folder), then both restarted from step 1000 as new sides (a new server
/// process, a new DEM built from the scenario and restored from its file): every history row
/// of both sides from step 1000 on equals the uninterrupted run's, bit for bit.
#[test]
fn restart_from_checkpoint_files_is_bit_identical() {
    let dir = tmp("restart-files");
    let scen = quick_variant(&dir, 0.04);
    let text = std::fs::read_to_string(&scen).unwrap().replacen(
        "history_every = 50",
        "checkpoint_every = 1000\nhistory_every = 50",
        1,
    );
    std::fs::write(&scen, text).unwrap();
    let sc = CoupledScenario::read(&scen).unwrap();
    let run = |restart: Option<u64>| {
        let n_arg = restart.map(|n| n.to_string());
        let extra: Vec<&str> = match &n_arg {
            Some(n) => vec!["--restart", n],
            None => Vec::new(),
        };
        let (g, addr) = serve_with(&scen, &dir, 20.0, &extra);
        let mut d = sc.dem_side(None).unwrap();
        d.checkpoint_dir = Some(dir.join("checkpoints"));
        if let Some(n) = restart {
            DemSide::restore(&mut d, &checkpoint_tag(n)).unwrap();
        }
        d.begin().unwrap();
        let cfg = dem_cfg(&sc, &d);
        connect_and_run_dem(addr, &opts(), &mut d, &cfg).unwrap();
        let (code, err) = finish(g);
        assert_eq!(code, 0, "{err}");
        d.rows
    };
    let full = run(None);
    assert!(dir.join("checkpoints/step-0000001000.fdm").exists());
    assert!(dir.join("checkpoints/step-0000001000.dem").exists());
    let rest = run(Some(1000));
    assert_eq!(rest.first().map(|r| r.0), Some(1000));
    assert_eq!(cases::rows_diff(&full, &rest), 0.0);
    let a = record::read_history(&dir.join("fdm_history.h5")).unwrap();
    let b = record::read_history(&dir.join("restart-0000001000/fdm_history.h5")).unwrap();
    assert_eq!(b.time.len(), 21); // steps 1000, 1050, ..., 2000
    let off = a.time.len() - b.time.len();
    for (ca, cb) in a.channels.iter().zip(&b.channels) {
        for (k, v) in cb.values.iter().enumerate() {
            assert_eq!(
                v.to_bits(),
                ca.values[off + k].to_bits(),
                "{} row {k}",
                ca.name
            );
        }
    }
}
