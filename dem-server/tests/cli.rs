//! The binary end to end: a scenario run writes valid histories and snapshots; bad input
//! exits with the input-error code and names the key; the peer-benchmark energy check.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dem-server"))
}

fn scenario(out: &std::path::Path, extra: &str) -> String {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/dem/settle.toml"
    ))
    .unwrap();
    base.replace("duration = 0.3 ", "duration = 0.02 ")
        .replace("snapshot_every = 25000", "snapshot_every = 5000")
        .replace(
            "output_dir = \"target/runs/dem-settle\"",
            &format!("output_dir = \"{}\"{extra}", out.display()),
        )
}

#[test]
fn settle_scenario_writes_histories_and_snapshots() {
    let dir = std::env::temp_dir().join(format!("dem-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = dir.join("s.toml");
    std::fs::write(&sc, scenario(&dir, "")).unwrap();
    let st = bin().arg("run").arg(&sc).status().unwrap();
    assert!(st.success());
    let h = record::read_history(&dir.join("histories.h5")).unwrap();
    for ch in [
        "kinetic_energy",
        "block_vy",
        "wall_floor_fy",
        "mid_porosity",
        "mid_syy",
    ] {
        assert!(h.channel(ch).is_some(), "channel {ch}");
    }
    assert_eq!(h.time.len(), 21); // every 500 steps of 10,000, plus t = 0
    assert!(dir.join("disks.pvd").exists() && dir.join("contacts_00002.vtu").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_value_exits_with_input_error_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("dem-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = dir.join("s.toml");
    std::fs::write(
        &sc,
        scenario(&dir, "").replace(
            "friction = 0.7\ndamping_normal",
            "friction = -0.7\ndamping_normal",
        ),
    )
    .unwrap();
    let out = bin().arg("run").arg(&sc).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("materials[0].friction") && err.contains("-0.7"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Kinetic energy at step 5,000 of the 10k bed against LAMMPS (bench/README.md).
#[test]
#[ignore = "about 5 s of release-build stepping"]
fn bench_bed10k_kinetic_energy_matches_lammps() {
    let bed = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../bench/beds/bed10k.xyr.gz");
    let out = bin()
        .args(["bench", "--steps", "5000", "--threads", "1", "--bed"])
        .arg(&bed)
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    let ke: f64 = s
        .split("J contacts")
        .next()
        .unwrap()
        .rsplit('=')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(
        (ke - 0.02281).abs() / 0.02281 <= 0.02,
        "KE {ke} J vs LAMMPS 0.02281 J"
    );
}

/// A bench bed that is not there: exit 3 (I/O), naming the file and how paths are read.
#[test]
fn missing_bench_bed_is_an_io_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bed = dir.path().join("no-such-bed.xyr.gz");
    let out = bin()
        .args(["bench", "--steps", "1", "--bed"])
        .arg(&bed)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("no-such-bed.xyr.gz"), "{err}");
}
