//! `dem-server connect` as a process against the Python Winkler stand-in server (a solver
//! nobody here wrote, tests/standins/winkler_server.py) with the quick coupled scenario: the
//! bed has the quick scenario's 17 interface points (-0.4..0.4 m at 0.05 m).

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn have_python() -> bool {
    Command::new("python3")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn winkler(dt: &str, steps: u64, out: &std::path::Path) -> (std::process::Child, String) {
    let mut c = Command::new("python3")
        .arg(root().join("tests/standins/winkler_server.py"))
        .args(["--listen", "127.0.0.1:0", "--token", "connect-test"])
        .args(["--dt", dt, "--steps", &steps.to_string()])
        .args([
            "--n",
            "17",
            "--spacing",
            "0.05",
            "--k",
            "1e7",
            "--mass",
            "10",
        ])
        .args(["--damping", "1e4", "--thickness", "2.6", "--timeout", "20"])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(c.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line.trim().strip_prefix("LISTENING ").unwrap().to_string();
    (c, addr)
}

#[test]
fn connect_runs_against_the_python_server() {
    if !have_python() {
        println!("SKIPPED: python3 not found");
        return;
    }
    let dir = std::env::temp_dir().join(format!("dem-connect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mut py, addr) = winkler("2e-5", 300, &dir.join("bed.txt"));
    let out = Command::new(env!("CARGO_BIN_EXE_dem-server"))
        .arg("connect")
        .arg(root().join("scenarios/coupled/quick.toml"))
        .args(["--server", &addr, "--timeout", "20", "--out"])
        .arg(&dir)
        .env("DFCP_TOKEN", "connect-test")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("300 steps"), "{err}");
    assert!(err.contains("python winkler stand-in"), "{err}");
    assert!(py.wait().unwrap().success());
    let h = record::read_history(&dir.join("dem_history.h5")).unwrap();
    assert_eq!(h.time.len(), 7); // steps 0, 50, ..., 300
    assert!(dir.join("dem_history.csv").exists());
}

#[test]
fn connect_refuses_a_server_with_another_dt() {
    if !have_python() {
        println!("SKIPPED: python3 not found");
        return;
    }
    let dir = std::env::temp_dir().join(format!("dem-connect-dt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mut py, addr) = winkler("1e-5", 10, &dir.join("bed.txt"));
    let out = Command::new(env!("CARGO_BIN_EXE_dem-server"))
        .arg("connect")
        .arg(root().join("scenarios/coupled/quick.toml"))
        .args(["--server", &addr, "--timeout", "10", "--out"])
        .arg(&dir)
        .env("DFCP_TOKEN", "connect-test")
        .output()
        .unwrap();
    let _ = py.kill();
    let _ = py.wait();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("time step mismatch"), "{err}");
}

#[test]
fn connect_without_token_is_an_input_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_dem-server"))
        .arg("connect")
        .arg(root().join("scenarios/coupled/quick.toml"))
        .args(["--server", "127.0.0.1:9"])
        .env_remove("DFCP_TOKEN")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("DFCP_TOKEN"), "{err}");
}
