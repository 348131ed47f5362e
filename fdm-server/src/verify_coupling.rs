//! `fdm-server verify-coupling`: issue 4's verification table (cases in `coupling::cases`).

use coupling::cases;
use std::path::Path;
use std::time::Instant;

type CaseFn<'a> =
    Box<dyn Fn() -> Result<record::Case, Box<dyn std::error::Error + Send + Sync>> + 'a>;

pub fn run(out: &Path) -> anyhow::Result<u8> {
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
    Ok(if report.all_pass() { 0 } else { 1 })
}
