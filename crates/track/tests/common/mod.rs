//! What the fdm-server process tests share: the run token, a guard that kills a server left
//! running by a failed test, the `fdm-server` executable, and spawning `fdm-server serve` on an
//! ephemeral port.

// each test file uses part of this module
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

pub const TOKEN: &str = "cli-test-token";

/// The `fdm-server` executable of this build (target/<profile>/fdm-server, beside this test's
/// folder `deps`): these tests run our DEM side in-process against the real server process,
/// which only a crate linking both solvers can (fdm-server itself links no DEM). `cargo test
/// -p fdm-server -p track` or `cargo test --workspace` builds it.
pub fn fdm_server_bin() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("the test executable's path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>/deps/<test>");
    let bin = dir.join(format!("fdm-server{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} not found: build it first (cargo build --release -p fdm-server)",
        bin.display()
    );
    bin
}

/// Kills the child if a test fails before it exits.
pub use coupling::toy::ChildGuard as Guard;

/// Spawns `fdm-server serve` and returns it with the address it listens on.
pub fn serve(scenario: &Path, out: &Path, timeout: f64) -> (Guard, std::net::SocketAddr) {
    serve_with(scenario, out, timeout, &[])
}

/// [`serve`] with more arguments (`--resume`).
pub fn serve_with(
    scenario: &Path,
    out: &Path,
    timeout: f64,
    extra: &[&str],
) -> (Guard, std::net::SocketAddr) {
    let mut child = Command::new(fdm_server_bin())
        .arg("serve")
        .arg(scenario)
        .args(["--listen", "127.0.0.1:0", "--timeout", &timeout.to_string()])
        .arg("--out")
        .arg(out)
        .args(extra)
        .env("DFCP_TOKEN", TOKEN)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let addr = line
        .trim()
        .strip_prefix("LISTENING ")
        .unwrap_or_else(|| panic!("fdm-server printed {line:?}"))
        .parse()
        .unwrap();
    (Guard(Some(child)), addr)
}

/// Waits for the server: its exit code and stderr.
pub fn finish(mut g: Guard) -> (i32, String) {
    let out = g.0.take().unwrap().wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
