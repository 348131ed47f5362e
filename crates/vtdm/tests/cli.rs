//! The binary end to end: `vtdm run` on the shipped paper scenario (shortened) writes an HDF5
//! history that `record` reads back with the moving-load channels, plus the CSV; bad input
//! exits with the input-error code and names the key.

use std::process::Command;

#[test]
fn run_writes_moving_loads_readable_by_record() {
    let dir = std::env::temp_dir().join(format!("vtdm-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("loads.h5");
    let scen = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/vtdm/paper-hxd1.toml"
    );
    let st = Command::new(env!("CARGO_BIN_EXE_vtdm"))
        .args(["run", scen, "--out"])
        .arg(&out)
        .args(["--duration", "0.05", "--no-plot"])
        .status()
        .unwrap();
    assert!(st.success());
    let h = record::read_history(&out).unwrap();
    assert_eq!(h.time.len(), 501, "0.05 s at 1e-4 s plus t = 0");
    for name in [
        "P1",
        "P2",
        "P3",
        "P4",
        "x1",
        "x4",
        "sleeper40.pad_force",
        "span40.rail_moment",
    ] {
        assert!(h.channel(name).is_some(), "channel {name} missing");
    }
    let x1 = &h.channel("x1").unwrap().values;
    let x2 = &h.channel("x2").unwrap().values;
    assert!((x1[0] - x2[0] - 2.8).abs() < 1e-12, "P1-P2 spacing 2.8 m");
    let p1 = &h.channel("P1").unwrap().values;
    assert!(
        (p1[0] - 121_799.7).abs() < 1.0,
        "starts at the static wheel load"
    );
    assert!(out.with_extension("csv").exists());

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[track]\npad_stiffness = -5.0\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_vtdm"))
        .args(["run"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("bad.h5"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("track.pad_stiffness"));
}
