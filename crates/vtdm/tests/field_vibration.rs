//! The excitation sized to the field's vibration (`scenarios/vtdm/paper-hxd1-field.toml`):
//! Zhai's model, which the paper (2.4) says reproduces the field's rail and sleeper
//! vibration, gives the field's rail acceleration (10 g) and sleeper acceleration (2.1 g,
//! low-passed at 500 Hz as in section 3.2.1) within a quarter each, with a peak wheel force
//! inside the field's 140.2-180.3 kN. Fig. 9's excitation (`paper-hxd1.toml`, the
//! 0.04 m wave at 0.04 mm) does not: its rail shakes more than five times the field's.
//! References: the paper's field values (section 3.2.1, 3.2.2), nothing computed here.

use std::path::Path;

use record::signal::{peak_abs, LowPass};
use vtdm::output::Probes;
use vtdm::scenario::Scenario;

/// The field's rail acceleration, 10 g (paper Fig. 19), and sleeper acceleration, 2.1 g (Fig. 20).
const FIELD_RAIL_ACC: f64 = 98.1;
const FIELD_SLEEPER_ACC: f64 = 20.6;

struct Peaks {
    force: f64,
    rail_acc: f64,
    sleeper_acc_500: f64,
}

/// Peaks after the irregularity's fade-in (the statistics of `vtdm verify` skip it too):
/// wheel force, raw rail acceleration and the 500 Hz low-passed sleeper acceleration at the
/// scenario's first sensor (over sleeper 40).
fn peaks(file: &str) -> Peaks {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/vtdm")
        .join(file);
    let sc = Scenario::from_file(&path).unwrap();
    let (model, plan) = sc.build().unwrap();
    let mut probes = Probes::new(&model, &plan.sensors);
    let names: Vec<String> = probes.channels().iter().map(|c| c.0.to_string()).collect();
    let col = |n: &str| names.iter().position(|c| c == n).unwrap();
    let (rail, sleeper) = (col("sleeper40.rail_ay"), col("sleeper40.sleeper_ay"));
    let (mut t, mut rows) = (Vec::new(), Vec::new());
    vtdm::run(
        &model,
        plan.integrator,
        plan.dt,
        plan.steps,
        plan.every,
        &mut |s| {
            t.push(s.time);
            rows.push(probes.row(&model, s).to_vec());
            Ok(())
        },
    )
    .unwrap();
    let rate = 1.0 / (t[1] - t[0]);
    let from = t.iter().position(|&x| x > 0.2).unwrap();
    let series = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let lp = LowPass::butterworth(4, 500.0, rate).unwrap();
    let sleeper_500 = lp.apply(&series(sleeper));
    let force = rows[from..]
        .iter()
        .flat_map(|r| r[..4].iter())
        .fold(0.0f64, |a, &b| a.max(b));
    Peaks {
        force,
        rail_acc: peak_abs(&series(rail)[from..]),
        sleeper_acc_500: peak_abs(&sleeper_500[from..]),
    }
}

#[test]
fn the_field_sized_excitation_gives_the_field_vibration() {
    let p = peaks("paper-hxd1-field.toml");
    assert!(
        (140.2e3..=180.3e3).contains(&p.force),
        "peak wheel force {} N outside the field's 140.2-180.3 kN",
        p.force
    );
    let rail = (p.rail_acc - FIELD_RAIL_ACC).abs() / FIELD_RAIL_ACC;
    let sleeper = (p.sleeper_acc_500 - FIELD_SLEEPER_ACC).abs() / FIELD_SLEEPER_ACC;
    assert!(
        rail <= 0.25,
        "rail acceleration {} m/s2 vs the field's 98.1",
        p.rail_acc
    );
    assert!(
        sleeper <= 0.25,
        "sleeper acceleration {} m/s2 (500 Hz) vs the field's 20.6",
        p.sleeper_acc_500
    );
}

#[test]
fn the_fig9_excitation_shakes_the_rail_beyond_the_field() {
    let p = peaks("paper-hxd1.toml");
    assert!(p.force > 170e3, "Fig. 9's peak near 180 kN: {} N", p.force);
    assert!(
        p.rail_acc > 5.0 * FIELD_RAIL_ACC,
        "rail acceleration {} m/s2",
        p.rail_acc
    );
}
