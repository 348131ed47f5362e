//! A coupled scenario with `[coupling]`, `[dem]` and `[wheel]` and no `[fdm]` is a whole input
//! to `dem-server connect`: the client needs nothing of the FDM side, so it couples to an FDM
//! written by someone else (here the Python Winkler stand-in, tests/standins/winkler_server.py).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// scenarios/coupled/quick.toml without its FDM part.
fn dem_only() -> String {
    let q = std::fs::read_to_string(root().join("scenarios/coupled/quick.toml")).unwrap();
    let a = q
        .find("# ---------------------------------------------------------------- FDM")
        .unwrap();
    let b = q
        .find("# ---------------------------------------------------------------- DEM")
        .unwrap();
    let text = format!("{}{}", &q[..a], &q[b..]);
    assert!(
        !text.contains("\n[fdm") && !text.contains("\n[[fdm"),
        "the FDM part is cut"
    );
    text
}

fn connect(path: &Path, addr: &str, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dem-server"))
        .arg("connect")
        .arg(path)
        .args(["--server", addr, "--timeout", "20", "--out"])
        .arg(out)
        .env("DFCP_TOKEN", "dem-only-test")
        .output()
        .unwrap()
}

#[test]
fn dem_only_file_runs_against_the_python_winkler_server() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dem-only.toml");
    std::fs::write(&path, dem_only()).unwrap();
    // the bed of the quick scenario's interface: 17 points, -0.4..0.4 m
    let mut py = Command::new("python3")
        .arg(root().join("tests/standins/winkler_server.py"))
        .args(["--listen", "127.0.0.1:0", "--token", "dem-only-test"])
        .args([
            "--dt",
            "2e-5",
            "--steps",
            "100",
            "--n",
            "17",
            "--spacing",
            "0.05",
        ])
        .args(["--k", "1e7", "--mass", "10", "--damping", "1e4"])
        .args(["--thickness", "2.6", "--timeout", "20", "--out"])
        .arg(dir.path().join("bed.txt"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs the stand-in server");
    let mut line = String::new();
    BufReader::new(py.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .strip_prefix("LISTENING ")
        .unwrap_or_else(|| panic!("winkler_server.py printed {line:?}"))
        .to_string();
    let out = connect(&path, &addr, &dir.path().join("out"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(py.wait().unwrap().success(), "the stand-in server failed");
    assert!(err.contains("100 steps"), "{err}");
    let h = record::read_history(&dir.path().join("out/dem_history.h5")).unwrap();
    assert_eq!(h.time.len(), 3); // steps 0, 50, 100
}

/// The DEM's step is `coupling.dt`'s: a coupled file stating `dem.run.dt` is refused with the
/// key and where the value now lives, before connecting.
#[test]
fn dem_run_dt_in_a_coupled_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let text = dem_only().replacen("[dem.run]\n", "[dem.run]\ndt = 2e-5\n", 1);
    std::fs::write(&path, text).unwrap();
    let out = connect(&path, "127.0.0.1:9", &dir.path().join("out"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("dem.run.dt") && err.contains("coupling.dt"),
        "{err}"
    );
}
