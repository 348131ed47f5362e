//! Coupled runs whose DEM side writes its HDF5 history in this test process: a complete run's
//! outputs, and `fdm-server serve --resume` against an uninterrupted run, bit for bit.
//!
//! Their own test binary, one test at a time (`SERIAL`): a server forked by another test
//! while our history file is open inherits the file and HDF5's flock on it, which then
//! outlives our close and the read-back fails ("unable to lock file").

use coupling::run::SideOutputs;
use coupling::toy::Counting;
use coupling::*;
use dem_server::adapter::DemCoupled;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use track::coupled::CoupledScenario;

mod common;
use common::{finish, serve, serve_with, TOKEN};

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fdm-server-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn opts() -> TcpOptions {
    TcpOptions {
        timeout: Duration::from_secs(20),
        connect_timeout: Duration::from_secs(20),
        ..Default::default()
    }
}

fn dem_cfg(sc: &CoupledScenario, d: &DemCoupled) -> SideConfig {
    SideConfig::new("dem-test", d.dt, sc.coupling.slice_thickness, TOKEN)
}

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

/// `--resume`: a full run (checkpoints every 1000 steps) in A; B holds A's outputs as a run
/// stopped after step 1000 would have left them (the step-2000 checkpoint of one side
/// missing, so the newest complete one is 1000). `fdm-server serve --resume` and a DEM side
/// resumed the same way continue in B: B's histories (stitched: the rows before 1000 from the
/// first part, the rest from the continuation) equal A's bit for bit, every channel.
#[test]
fn resume_continues_bit_identically() {
    let _s = serial();
    let a = tmp("resume-a");
    let b = tmp("resume-b");
    let scen = quick_variant(&a, 0.04);
    let text = std::fs::read_to_string(&scen).unwrap().replacen(
        "history_every = 50",
        "checkpoint_every = 1000\nhistory_every = 50",
        1,
    );
    std::fs::write(&scen, text).unwrap();
    let sc = CoupledScenario::read(&scen).unwrap();
    // no complete checkpoint yet: the error names the folder
    let e = coupling::run::newest_checkpoint(&b.join("checkpoints"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("--resume") && e.contains("checkpoints"), "{e}");
    let run = |out: &Path, resume: bool| {
        let extra: &[&str] = if resume { &["--resume"] } else { &[] };
        let (g, addr) = serve_with(&scen, out, 20.0, extra);
        let n = if resume {
            Some(coupling::run::newest_checkpoint(&out.join("checkpoints")).unwrap())
        } else {
            None
        };
        let carried = n.and_then(|n| {
            coupling::run::take_history(out, "dem", n, sc.coupling.history_every).unwrap()
        });
        let mut d = sc.dem_side(Some(out)).unwrap();
        d.checkpoint_dir = Some(out.join("checkpoints"));
        if let Some(n) = n {
            DemSide::restore(&mut d, &checkpoint_tag(n)).unwrap();
            let (t, rows) = carried.unwrap();
            assert_eq!(rows.len(), 20); // steps 0, 50, ..., 950
            d.replay(out, n, &t, &rows).unwrap();
        }
        d.begin().unwrap();
        let cfg = dem_cfg(&sc, &d);
        connect_and_run_dem(addr, &opts(), &mut d, &cfg).unwrap();
        d.finish().unwrap();
        let (code, err) = finish(g);
        assert_eq!(code, 0, "{err}");
        if resume {
            assert!(err.contains("resumed from checkpoint 1000"), "{err}");
        }
    };
    run(&a, false);
    // B: A's outputs, without the step-2000 checkpoint of the DEM side
    std::fs::create_dir_all(b.join("checkpoints")).unwrap();
    for f in ["fdm_history.h5", "dem_history.h5"] {
        std::fs::copy(a.join(f), b.join(f)).unwrap();
    }
    for f in [
        "step-0000001000.fdm",
        "step-0000001000.dem",
        "step-0000002000.fdm",
    ] {
        std::fs::copy(a.join("checkpoints").join(f), b.join("checkpoints").join(f)).unwrap();
    }
    assert_eq!(
        coupling::run::newest_checkpoint(&b.join("checkpoints")).unwrap(),
        1000
    );
    run(&b, true);
    for f in ["fdm_history.h5", "dem_history.h5"] {
        let ha = record::read_history(&a.join(f)).unwrap();
        let hb = record::read_history(&b.join(f)).unwrap();
        assert_eq!(ha.time.len(), 41, "{f}");
        assert_eq!(hb.time.len(), ha.time.len(), "{f}");
        for (k, t) in ha.time.iter().enumerate() {
            assert_eq!(t.to_bits(), hb.time[k].to_bits(), "{f} time row {k}");
        }
        for (ca, cb) in ha.channels.iter().zip(&hb.channels) {
            assert_eq!(ca.name, cb.name);
            for (k, v) in ca.values.iter().enumerate() {
                assert_eq!(
                    v.to_bits(),
                    cb.values[k].to_bits(),
                    "{f} {} row {k}",
                    ca.name
                );
            }
        }
        let aside = f.replace(".h5", ".before-resume-1000.h5");
        assert!(b.join(aside).exists());
    }
    assert!(b.join("fdm_resume1000.pvd").exists());
    assert!(b.join("dem_resume1000.pvd").exists());
    assert!(b.join("dem_contacts_resume1000.pvd").exists());
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}

/// `fdm-server serve` with our DEM client: the run completes and writes both sides' outputs.
#[test]
fn serve_runs_with_our_dem_client_and_writes_outputs() {
    let _s = serial();
    let dir = tmp("ok");
    let scen = quick_variant(&dir, 0.01);
    let (g, addr) = serve(&scen, &dir, 10.0);
    let sc = CoupledScenario::read(&scen).unwrap();
    let mut d = sc.dem_side(Some(&dir)).unwrap();
    d.begin().unwrap();
    let cfg = dem_cfg(&sc, &d);
    let s = connect_and_run_dem(addr, &opts(), &mut d, &cfg).unwrap();
    d.finish().unwrap();
    assert_eq!(s.end_step, 500);
    let (code, err) = finish(g);
    assert_eq!(code, 0, "{err}");
    for f in [
        "fdm_history.h5",
        "fdm_history.csv",
        "fdm.pvd",
        "dem_history.h5",
        "dem.pvd",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let h = record::read_history(&dir.join("fdm_history.h5")).unwrap();
    assert_eq!(h.time.len(), 11);
    assert!(h.channel("surface.syy").is_some());
}

/// The FDM server killed mid-run (200 steps in): our DEM client stops within its timeout,
/// naming the step and the cause; its history stays readable.
#[test]
fn server_killed_mid_run() {
    let _s = serial();
    let dir = tmp("killed-server");
    let scen = quick_variant(&dir, 2.0);
    let (mut g, addr) = serve(&scen, &dir, 10.0);
    let sc = CoupledScenario::read(&scen).unwrap();
    let steps = AtomicU64::new(0);
    let mut side = Counting {
        inner: sc.dem_side(Some(&dir)).unwrap(),
        steps: &steps,
    };
    let cfg = dem_cfg(&sc, &side.inner);
    let (r, el) = std::thread::scope(|s| {
        let h = s.spawn(|| {
            let t0 = Instant::now();
            let r = connect_and_run_dem(addr, &opts(), &mut side, &cfg);
            (r, t0)
        });
        let t0 = Instant::now();
        while steps.load(Ordering::SeqCst) < 200 {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "the run did not start"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        let child = g.0.as_mut().unwrap();
        child.kill().unwrap();
        // Reap it: HDF5 1.10 locks its files, and the kernel drops the lock only once the
        // process is gone, which `kill` does not wait for.
        child.wait().unwrap();
        let (r, t0) = h.join().unwrap();
        (r, t0.elapsed())
    });
    let e = r.unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(e.step().is_some_and(|s| s >= 200), "{msg}");
    assert!(msg.contains("step"), "{msg}");
    assert!(el < Duration::from_secs(40));
    side.inner.finish().unwrap();
    let h = record::read_history(&dir.join("dem_history.h5")).unwrap();
    assert!(h.time.len() >= 2);
    // the killed server's file: valid up to its last flush (step 0 at least)
    let h = record::read_history(&dir.join("fdm_history.h5"))
        .expect("the killed server's history is readable");
    assert!(!h.time.is_empty());
}
