//! Model-level tests: the explicit force evaluation agrees with the assembled linear system,
//! the defects change what they should, bad input names its key, runs are deterministic.

use vtdm::irregularity::SplitMix64;
use vtdm::scenario::Scenario;
use vtdm::verify::paper_scenario;
use vtdm::{Defect, Layer};

fn short() -> Scenario {
    let mut sc = paper_scenario();
    sc.sensors.clear();
    sc.run.duration = 0.1;
    sc.track.sleeper_count = 0;
    sc
}

/// accelerations() (the explicit hot loop) equals M^-1 (F_g - C v - K x) of the assembled
/// matrices used by Newmark, for a random state with the wheels lifted off.
#[test]
fn explicit_forces_match_assembled_matrices() {
    let (m, _) = short().build().unwrap();
    let nd = m.n_dofs();
    let (md, c, k) = m.assemble_linear();
    let fg = m.gravity_forces();
    let mut rng = SplitMix64::new(1);
    let mut x: Vec<f64> = (0..nd).map(|_| rng.next_f64() - 0.5).collect();
    for j in 0..4 {
        x[m.vehicle_offset() + 6 + j] = -10.0;
    }
    let v: Vec<f64> = (0..nd).map(|_| rng.next_f64() - 0.5).collect();
    let mut a = vec![0.0; nd];
    let mut sc = m.scratch();
    m.accelerations(0.0, &x, &v, &mut a, &mut sc);
    for i in 0..nd {
        let mut f = fg[i];
        for j in 0..nd {
            f -= k[i * nd + j] * x[j] + c[i * nd + j] * v[j];
        }
        let e = (f / md[i] - a[i]).abs() / (a[i].abs() + 1.0);
        assert!(e < 1e-10, "dof {i}: {} vs {}", f / md[i], a[i]);
    }
}

/// The static state is an equilibrium: accelerations vanish at t = 0 on a smooth rail.
#[test]
fn static_state_is_equilibrium() {
    let mut sc = short();
    sc.irregularity = Default::default();
    let (m, _) = sc.build().unwrap();
    let x = m.static_state().unwrap();
    let v = vec![0.0; m.n_dofs()];
    let mut a = vec![0.0; m.n_dofs()];
    let mut s = m.scratch();
    m.accelerations(0.0, &x, &v, &mut a, &mut s);
    let amax = a.iter().fold(0.0f64, |p, q| p.max(q.abs()));
    assert!(amax < 1e-6, "max |a| = {amax}");
    for p in s.contact {
        assert!((p - m.vehicle.static_wheel_load()).abs() < 1e-6 * p);
    }
}

fn peak(sc: &Scenario) -> f64 {
    let (m, plan) = sc.build().unwrap();
    let mut pk = 0.0f64;
    vtdm::run(&m, plan.integrator, plan.dt, plan.steps, 1, &mut |s| {
        pk = s.scratch.contact.iter().fold(pk, |a, &b| a.max(b));
        Ok(())
    })
    .unwrap();
    pk
}

#[test]
fn defects_raise_the_peak_force_and_zero_size_is_absent() {
    let mut base = short();
    base.irregularity = Default::default();
    let p0 = peak(&base);
    let (m, _) = base.build().unwrap();
    let x1 = m.wheel_positions(0.05)[0];
    let cases = vec![
        Defect::DippedJoint {
            position: x1,
            depth: 5e-4,
            length: 0.5,
        },
        Defect::WheelFlat {
            wheel: 1,
            length: 0.05,
            first_contact: x1,
        },
        Defect::Corrugation {
            start: x1 - 0.5,
            extent: 1.0,
            wavelength: 0.05,
            amplitude: 5e-5,
        },
    ];
    for d in cases {
        let mut sc = base.clone();
        sc.defects.push(d.clone());
        assert!(
            peak(&sc) > 1.05 * p0,
            "{d:?} should raise the peak above {p0}"
        );
    }
    let zero = vec![
        Defect::DippedJoint {
            position: x1,
            depth: 0.0,
            length: 0.5,
        },
        Defect::WheelFlat {
            wheel: 1,
            length: 0.0,
            first_contact: x1,
        },
        Defect::HangingSleeper {
            position: x1,
            gap: 0.0,
        },
        Defect::SupportChange {
            layer: Layer::Ballast,
            start: x1,
            length: 2.0,
            stiffness_change: 0.0,
            damping_change: 0.0,
        },
    ];
    for d in zero {
        let mut sc = base.clone();
        sc.defects.push(d.clone());
        assert_eq!(peak(&sc), p0, "{d:?} with zero size must be absent");
    }
}

#[test]
fn runs_are_deterministic() {
    let sc = short();
    assert_eq!(peak(&sc).to_bits(), peak(&sc).to_bits());
}

#[test]
fn bad_input_names_the_key() {
    let bad = [
        ("[track]\npad_stiffness = -1.0\n", "track.pad_stiffness"),
        ("[run]\nspeed_km_h = 900.0\n", "run.speed_km_h"),
        ("[run]\ndt = 1e-3\n", "run.dt"),
        (
            "[[defects]]\nkind = \"wheel_flat\"\nwheel = 7\nlength = 0.05\nfirst_contact = 10.0\n",
            "defects[0].wheel",
        ),
        (
            "[vehicle]\nbogie_pitch_inertia = 0.0\n",
            "vehicle.bogie_pitch_inertia",
        ),
    ];
    for (text, key) in bad {
        let sc: Scenario = toml::from_str(text).unwrap();
        let e = sc.build().expect_err(text).to_string();
        assert!(e.contains(key), "{e} should name {key}");
    }
    assert!(toml::from_str::<Scenario>("[track]\nno_such_key = 1\n").is_err());
}
