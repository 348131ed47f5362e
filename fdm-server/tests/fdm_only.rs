//! A coupled scenario with only `[coupling]` and `[fdm]` is a whole input to `fdm-server
//! serve`: the server needs nothing of the DEM side, so a third-party DEM (here the Python
//! stand-in `tests/standins/pressure_client.py`, written from docs/protocol.md alone) can be
//! coupled to it without writing a configuration for our DEM.

use coupling::toy::ChildGuard as Guard;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const TOKEN: &str = "fdm-only-test-token";
const DT: f64 = 2e-5;
const STEPS: u64 = 500;
const PRESSURE: f64 = 5e4;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Waits for a guarded child: its exit code and standard error.
fn finish(mut g: Guard) -> (i32, String) {
    let out = g.wait_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The shipped FDM-only example, `extra` appended to its `[fdm.solver]` table.
fn scenario(solver_extra: &str) -> String {
    let text = std::fs::read_to_string(root().join("scenarios/coupled/fdm-only.toml")).unwrap();
    // the example's step and length are the ones the stand-in client is given below
    let v: toml::Table = text.parse().unwrap();
    assert_eq!(v["coupling"]["dt"].as_float(), Some(DT));
    assert_eq!(
        v["coupling"]["duration"].as_float(),
        Some(STEPS as f64 * DT)
    );
    text.replace("[fdm.solver]\n", &format!("[fdm.solver]\n{solver_extra}\n"))
}

fn serve(path: &Path, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fdm-server"));
    c.arg("serve")
        .arg(path)
        .args(["--listen", "127.0.0.1:0", "--timeout", "30"])
        .arg("--out")
        .arg(out)
        .env("DFCP_TOKEN", TOKEN);
    c
}

#[test]
fn fdm_only_file_runs_against_the_python_pressure_client() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fdm-only.toml");
    std::fs::write(&path, scenario("")).unwrap();
    let out = dir.path().join("out");
    let mut child = serve(&path, &out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let server = Guard(Some(child));
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let addr = line
        .trim()
        .strip_prefix("LISTENING ")
        .unwrap_or_else(|| panic!("fdm-server printed {line:?}"))
        .to_string();
    let client = Command::new("python3")
        .arg(root().join("tests/standins/pressure_client.py"))
        .args(["--server", &addr, "--token", TOKEN])
        .args(["--dt", &format!("{DT:e}"), "--thickness", "1.3"])
        .args(["--pressure", &format!("{PRESSURE:e}")])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs the stand-in client");
    let (ccode, cerr) = finish(Guard(Some(client)));
    let (scode, serr) = finish(server);
    assert_eq!(ccode, 0, "pressure client: {cerr}");
    assert_eq!(scode, 0, "fdm-server: {serr}");
    // the run went to its end: a row every 10 steps from step 0, the last one under the
    // stand-in's whole pressure (5e4 Pa on the 1.2 m interface: -6e4 N/m)
    let h = record::read_history(&out.join("fdm_history.h5")).unwrap();
    assert_eq!(h.time.len() as u64, STEPS / 10 + 1);
    let fy = h
        .channel("interface_fy")
        .unwrap()
        .values
        .last()
        .copied()
        .unwrap();
    let expected = -PRESSURE * 1.2;
    assert!(
        ((fy - expected) / expected).abs() < 1e-3,
        "interface_fy {fy} N/m, expected {expected}"
    );
    assert!(out.join("fdm_history.csv").exists());
}

/// The FDM's step is `coupling.dt`'s: a coupled file stating `fdm.solver.dt` is refused with
/// the key and where the value now lives, before the server listens.
#[test]
fn fdm_solver_dt_in_a_coupled_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, scenario("dt = 2e-5")).unwrap();
    let out = serve(&path, &dir.path().join("out")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("fdm.solver.dt") && err.contains("coupling.dt"),
        "{err}"
    );
}
