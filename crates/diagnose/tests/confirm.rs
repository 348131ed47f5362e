//! `--confirm coupled`: the map of a verdict onto the quick track, the scenario edits, the
//! vehicle-track scenario with the defect written and read back, and the comparison rule.
//! The end-to-end run (two coupled quick-track runs, a few minutes) is `--ignored`.

use diagnose::confirm::{
    agrees, compare, plan, quick_middle, quick_scenario, Edit, Mapping, AGREE,
};
use diagnose::mechanism::Mechanism;
use diagnose::sensors::{Column, Quantity, Recording, SensorSpec};
use std::path::{Path, PathBuf};
use vtdm::Defect;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn map() -> Mapping {
    Mapping {
        site_centre: 24.3,
        quick_middle: 10.0,
        quick_middle_rear: 19.0,
        circumference: 2.7,
        length: 60.0,
        wheel_start: [14.0, 11.2, 5.0, 2.2],
    }
}

#[test]
fn load_mechanisms_move_to_the_quick_tracks_middle_sleeper() {
    let m = map();
    // a dipped joint 0.6 m past the site centre lands 0.6 m past the quick middle
    match plan(
        &Mechanism::DippedJoint {
            x_m: 24.9,
            depth_m: 2e-3,
            length_m: 1.0,
        },
        &m,
    ) {
        Edit::Load {
            defect: Defect::DippedJoint {
                position, depth, ..
            },
            wheels,
        } => {
            assert!((position - 10.6).abs() < 1e-12, "{position}");
            assert_eq!((depth, wheels), (2e-3, [1, 2]));
        }
        e => panic!("{e:?}"),
    }
    // a flat on wheel 3: impacts keep their place relative to the sensors (site impacts at
    // 20.71 + k 2.7, one of them 0.89 m before the centre), mapped with the rear wheels' map;
    // the first contact is the earliest impact after the wheel's start
    match plan(
        &Mechanism::WheelFlat {
            wheel: 3,
            length_m: 0.07,
            first_contact_m: 20.71,
        },
        &m,
    ) {
        Edit::Load {
            defect:
                Defect::WheelFlat {
                    first_contact,
                    wheel,
                    length,
                },
            wheels,
        } => {
            assert_eq!((wheel, length, wheels), (3, 0.07, [3, 4]));
            assert!((5.0..5.0 + 2.7).contains(&first_contact), "{first_contact}");
            let k = ((19.0 - 0.89 - first_contact) / 2.7).round();
            assert!((first_contact + k * 2.7 - (19.0 - 0.89)).abs() < 1e-9);
        }
        e => panic!("{e:?}"),
    }
    // corrugation: the phase follows the shift, modulo the wavelength
    match plan(
        &Mechanism::Corrugation {
            wavelength_m: 0.08,
            amplitude_m: 3e-5,
            phase_m: 0.02,
        },
        &m,
    ) {
        Edit::Load {
            defect: Defect::Corrugation { start, extent, .. },
            ..
        } => {
            let want = (0.02f64 + 10.0 - 24.3).rem_euclid(0.08);
            assert!((start - want).abs() < 1e-12 && start < 0.08);
            assert!((extent - (60.0 - start)).abs() < 1e-12);
        }
        e => panic!("{e:?}"),
    }
    for (mech, why) in [
        (Mechanism::None, "none"),
        (
            Mechanism::SensorResonance {
                sensor: "rail_acc".into(),
                freq_hz: 300.0,
                damping_ratio: 0.05,
            },
            "recording chain",
        ),
        (
            Mechanism::HangingSleeper {
                sleeper: 40,
                gap_m: 1e-3,
            },
            "sleeper",
        ),
    ] {
        match plan(&mech, &m) {
            Edit::NotApplicable(r) => assert!(r.contains(why), "{r}"),
            e => panic!("{e:?}"),
        }
    }
    // the map itself: the first carried wheel at the rail's first disk when the load starts
    let x = quick_middle(0.0, -3.6, 0.3, 22.2, 14.0);
    assert!((x - (3.6 + 14.0 + 22.2 * 0.3)).abs() < 1e-12);
}

#[test]
fn quick_scenario_edits_fasteners_damping_wheels_and_paths() {
    let dir = root().join("scenarios");
    let quick = std::fs::read_to_string(dir.join("quick-track.toml")).unwrap();
    let v: toml::Table = quick.parse().unwrap();
    let kn0 = v["track"]["fasteners"]["kn"].as_float().unwrap();
    let d0 = v["track"]["bed"]["damping"].as_float().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let vt_path = tmp.path().join("vtdm.toml");
    let vt = vt_path.as_path();
    let text = quick_scenario(&quick, &dir, &Edit::Fastener(2.5), vt, "c1").unwrap();
    let t: toml::Table = text.parse().unwrap();
    assert_eq!(t["name"].as_str(), Some("c1"));
    assert!((t["track"]["fasteners"]["kn"].as_float().unwrap() - 2.5 * kn0).abs() < 1.0);
    assert!((t["track"]["fasteners"]["ks"].as_float().unwrap() - 2.5 * kn0).abs() < 1.0);
    assert_eq!(t["track"]["load"]["vtdm"].as_str(), vt.to_str());
    let bed = t["track"]["bed"]["bed_file"].as_str().unwrap();
    assert!(Path::new(bed).is_absolute() || bed.starts_with(dir.to_str().unwrap()));
    assert!(Path::new(bed).exists(), "{bed}");
    let text = quick_scenario(&quick, &dir, &Edit::BallastDamping(400.0), vt, "c2").unwrap();
    let t: toml::Table = text.parse().unwrap();
    assert!(d0 < 0.99 && t["track"]["bed"]["damping"].as_float().unwrap() == 0.99);
    let e = Edit::Load {
        defect: Defect::DippedJoint {
            position: 10.0,
            depth: 1e-3,
            length: 0.5,
        },
        wheels: [3, 4],
    };
    let t: toml::Table = quick_scenario(&quick, &dir, &e, vt, "c3")
        .unwrap()
        .parse()
        .unwrap();
    let w: Vec<i64> = t["track"]["load"]["wheels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_integer().unwrap())
        .collect();
    assert_eq!(w, vec![3, 4]);
    // the edited scenario is still a track scenario the builder accepts
    let p = tmp.path().join("c3.toml");
    std::fs::write(
        &p,
        quick_scenario(&quick, &dir, &e, &dir.join("vtdm/paper-hxd1.toml"), "c3").unwrap(),
    )
    .unwrap();
    let sc = track_scenario_reads(&p);
    assert!(sc, "the edited scenario does not read back");
}

fn track_scenario_reads(p: &Path) -> bool {
    // the diagnose crate does not link the track crate: read it back as TOML and check the
    // keys the builder needs are where it looks
    let t: toml::Table = std::fs::read_to_string(p).unwrap().parse().unwrap();
    [
        "sleepers",
        "bed",
        "rail",
        "fasteners",
        "subgrade",
        "interface",
        "time",
        "load",
    ]
    .iter()
    .all(|k| t["track"].get(k).is_some())
}

#[test]
fn vehicle_track_scenario_with_a_defect_is_written_and_read_back() {
    let p = root().join("scenarios/vtdm/paper-hxd1.toml");
    let mut sc = vtdm::Scenario::from_file(&p).unwrap();
    sc.defects.push(Defect::WheelFlat {
        wheel: 2,
        length: 0.07,
        first_contact: 12.5,
    });
    let text = toml::to_string(&sc).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("vtdm.toml");
    std::fs::write(&out, text).unwrap();
    let back = vtdm::Scenario::from_file(&out).unwrap();
    assert_eq!(back.defects, sc.defects);
    assert_eq!(back.vehicle.wheel_radius, sc.vehicle.wheel_radius);
}

fn rec(peaks: &[(&str, Quantity, f64)]) -> Recording {
    Recording {
        sensors: peaks
            .iter()
            .map(|(n, q, _)| SensorSpec {
                name: n.to_string(),
                quantity: *q,
                position_m: 24.3,
                depth_m: 0.0,
                unit: q.unit().into(),
                sampling_rate_hz: 1000.0,
                filters: Vec::new(),
            })
            .collect(),
        columns: peaks
            .iter()
            .map(|(_, _, p)| Column {
                t: vec![0.0, 0.1, 0.2, 0.3],
                y: vec![0.0, 100.0, -*p, 0.5 * p],
            })
            .collect(),
    }
}

#[test]
fn comparison_confirms_follows_and_rejects() {
    let m = Mechanism::PadStiffness { factor: 2.0 };
    let site = rec(&[
        ("sleeper_acc", Quantity::SleeperAcceleration, 1.0),
        ("sleeper_disp", Quantity::SleeperDisplacement, 1.0),
        ("P1", Quantity::WheelForce, 1.0),
    ]);
    // vehicle-track model: sleeper acceleration +50 %, displacement -2 % (does not decide)
    let base = vec![vec![20.0, -10.0], vec![1.0e-3], vec![1.2e5]];
    let expl = vec![vec![30.0], vec![0.98e-3], vec![1.8e5]];
    let cb = rec(&[
        ("sleeper_acc", Quantity::SleeperAcceleration, 400.0),
        ("sleeper_disp", Quantity::SleeperDisplacement, 1.2e3),
        ("P1", Quantity::WheelForce, 1e5),
    ]);
    let up = rec(&[
        ("sleeper_acc", Quantity::SleeperAcceleration, 520.0),
        ("sleeper_disp", Quantity::SleeperDisplacement, 0.6e3),
        ("P1", Quantity::WheelForce, 9e5),
    ]);
    let c = compare(&m, "e", &site, &base, &expl, &cb, &up, 0.05).unwrap();
    assert_eq!(c.result, "confirmed", "{c:?}");
    // the wheel force is an input of the coupled run, never compared
    assert!(c.quantities.iter().all(|q| q.quantity != "wheel_force"));
    let sa = c
        .quantities
        .iter()
        .find(|q| q.quantity == "sleeper_acceleration")
        .unwrap();
    assert!((sa.vtdm_change - 0.5).abs() < 1e-12 && (sa.coupled_change - 0.3).abs() < 1e-12);
    assert!(sa.significant && sa.agrees);
    // the coupled sleeper acceleration falls: not confirmed, naming the quantity
    let down = rec(&[
        ("sleeper_acc", Quantity::SleeperAcceleration, 380.0),
        ("sleeper_disp", Quantity::SleeperDisplacement, 1.2e3),
        ("P1", Quantity::WheelForce, 1e5),
    ]);
    let c = compare(&m, "e", &site, &base, &expl, &cb, &down, 0.05).unwrap();
    assert_eq!(c.result, "not confirmed");
    assert!(c.reason.contains("sleeper_acceleration"), "{}", c.reason);
    // a mechanism that changes nothing by 10 %: inconclusive
    let c = compare(&m, "e", &site, &base, &base, &cb, &up, 0.05).unwrap();
    assert_eq!(c.result, "inconclusive");
}

#[test]
fn large_changes_agree_as_factors() {
    // the dipped joint of the end-to-end case: ballast acceleration x 35.7 in the
    // vehicle-track model, x 9.8 in the coupled bed (an order of magnitude each)
    assert!(agrees(34.7, 8.8));
    // as relative changes, 30 % of +3,470 % would have asked for more than x 11
    let as_relative = |rv: f64, rc: f64| rc >= AGREE * rv;
    assert!(!as_relative(34.7, 8.8));
    // x 1.5 against x 35.7 does not follow, nor does a fall against a rise
    assert!(!agrees(34.7, 0.5));
    assert!(!agrees(34.7, -0.2));
    // small changes read as before: +50 % against +16.5 % agrees, against +15 % not
    assert!(agrees(0.5, 0.165) && !agrees(0.5, 0.10));
    assert!(agrees(-0.4, -0.2) && !agrees(-0.4, -0.1));
}

/// The whole confirmation on a made dipped-joint case (the suite's dipped_joint_a): two
/// coupled quick-track runs.
/// `cargo test --release -p diagnose --test confirm -- --ignored` (needs the track and server
/// binaries built in the same target folder).
#[test]
#[ignore]
fn confirm_coupled_end_to_end_on_a_dipped_joint_case() {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_diagnose"));
    let sc = root().join("scenarios/diagnose/paper-site.toml");
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let st = std::process::Command::new(&exe)
        .args(["make-case", "--scenario"])
        .arg(&sc)
        .args([
            "--mechanism",
            "dipped_joint",
            "--param",
            "x_m=24",
            "--param",
            "depth_m=0.001",
        ])
        .args(["--param", "length_m=0.6", "--seed", "51", "--out"])
        .arg(d)
        .status()
        .unwrap();
    assert!(st.success());
    let out = d.join("diagnosis");
    let o = std::process::Command::new(&exe)
        .args(["run", "--scenario"])
        .arg(&sc)
        .arg("--recording")
        .arg(d)
        .arg("--out")
        .arg(&out)
        .args(["--confirm", "coupled"])
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{so}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("confirm.json")).unwrap()).unwrap();
    println!("{}", serde_json::to_string_pretty(&j).unwrap());
    assert_eq!(j["mechanism"], "dipped_joint", "{j}");
    assert!(
        j["quantities"].as_array().is_some_and(|q| !q.is_empty()),
        "{j}"
    );
    // the dip raises the sleeper and ballast accelerations and the sleeper displacement in
    // both models (docs/verification.md, "--confirm coupled")
    assert_eq!(j["result"], "confirmed", "{j}");
}
