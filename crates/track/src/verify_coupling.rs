//! `track verify-coupling`: the coupling verification table (cases in
//! [`crate::coupling_cases`], both sides in one process through the servers' adapters), and
//! `track bench-coupled`: the communication share of a coupled step.

use crate::coupled::CoupledScenario;
use crate::coupling_cases as cases;
use anyhow::Context;
use std::path::Path;
use std::time::{Duration, Instant};

type CaseFn<'a> =
    Box<dyn Fn() -> Result<record::Case, Box<dyn std::error::Error + Send + Sync>> + 'a>;

/// Runs the suite, prints its table and writes its JSON report to `out`; true when every
/// case passes.
pub fn run(out: &Path) -> anyhow::Result<bool> {
    let t = Instant::now();
    let root = Path::new(".");
    let mut report = record::Report::new("coupling");
    let mut list: Vec<(&str, CaseFn)> = vec![
        (
            "tcp_equals_in_process",
            Box::new(|| cases::tcp_equals_in_process(root)),
        ),
        (
            "static_block_reaction",
            Box::new(cases::static_block_reaction),
        ),
        (
            "coupled_energy_drift",
            Box::new(cases::coupled_energy_drift),
        ),
        (
            "multirate_static_block_reaction",
            Box::new(cases::multirate_static_block_reaction),
        ),
        (
            "multirate_energy_drift",
            Box::new(cases::multirate_energy_drift),
        ),
        (
            "restart_bit_identical",
            Box::new(|| cases::restart_bit_identical(root)),
        ),
        (
            "multirate_restart_bit_identical",
            Box::new(|| cases::multirate_restart_bit_identical(root)),
        ),
    ];
    if cases::have_python() {
        list.push((
            "python_winkler_settlement",
            Box::new(|| cases::python_winkler_settlement(root)),
        ));
        list.push((
            "python_winkler_period",
            Box::new(|| cases::python_winkler_period(root)),
        ));
        list.push((
            "python_pressure_client",
            Box::new(|| cases::python_pressure_client(root)),
        ));
    } else {
        eprintln!("verify-coupling: python3 not found; the Python stand-in cases fail");
        for name in [
            "python_winkler_settlement",
            "python_winkler_period",
            "python_pressure_client",
        ] {
            report.push(record::Case::absolute(
                name,
                f64::NAN,
                0.0,
                0.0,
                "-",
                "not run: python3 not found",
            ));
        }
    }
    for (name, f) in list {
        let t0 = Instant::now();
        let case = f().unwrap_or_else(|e| {
            record::Case::absolute(name, f64::NAN, 0.0, 0.0, "-", &format!("error: {e}"))
        });
        eprintln!("{name}: {:.1} s", t0.elapsed().as_secs_f64());
        report.push(case);
    }
    print!("{}", report.table());
    report.write_json(out)?;
    eprintln!(
        "wrote {} ({:.1} s)",
        out.display(),
        t.elapsed().as_secs_f64()
    );
    Ok(report.all_pass())
}

/// `bench-coupled`: per-step solver and wire time of both sides, and the communication share
/// (fdm.wire - dem.solver) / (fdm.solver + fdm.wire) of a coupled step.
pub fn bench(path: &Path, steps: u64) -> anyhow::Result<()> {
    let sc = CoupledScenario::read(path).with_context(|| format!("scenario {}", path.display()))?;
    let t0 = Instant::now();
    let (f, d, zones, disks) = cases::bench_tcp(&sc, steps)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("scenario {}", path.display()))?;
    let per = |x: Duration, n: u64| 1e6 * x.as_secs_f64() / n.max(1) as f64;
    let (ft, dt) = (f.timings, d.timings);
    let step = per(ft.solver + ft.wire, ft.steps);
    let comm = per(ft.wire, ft.steps) - per(dt.solver, dt.steps);
    println!(
        "{}: {zones} zones, {disks} disks, {} steps over loopback TCP in {:.1} s (with set-up)",
        path.display(),
        ft.steps,
        t0.elapsed().as_secs_f64()
    );
    println!(
        "per step: coupled {step:.1} us = FDM solver {:.1} us + DEM solver {:.1} us + communication {comm:.1} us ({:.1} %); DEM wire {:.1} us",
        per(ft.solver, ft.steps),
        per(dt.solver, dt.steps),
        100.0 * comm / step,
        per(dt.wire, dt.steps)
    );
    Ok(())
}
