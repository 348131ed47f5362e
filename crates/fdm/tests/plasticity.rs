//! Mohr-Coulomb at the model level: plane-strain compression of a confined block reaches the
//! closed-form strength |s1| = p N_phi + 2 c sqrt(N_phi) and stays there (perfect plasticity).

use fdm::model::{Damping, TimeFn, FIX_X, FIX_Y};
use fdm::verify::{block, elastic};
use fdm::MohrCoulomb;

#[test]
fn confined_compression_reaches_the_mohr_coulomb_strength() {
    let (c, phi, p) = (10e3, 30.0f64, 100e3);
    let mut mat = elastic("mc", 100e6, 0.3, 2000.0);
    mat.plastic = Some(MohrCoulomb::new(c, phi, 0.0, 1e9));
    let mut m = block([0.0, 0.0], 1.0, 1.0, 2, 2, mat);
    for s in m.stress.iter_mut() {
        *s = [[-p, -p, 0.0, -p]; 4];
    }
    m.fix_group("bottom", FIX_Y).unwrap();
    m.fix_group("left", FIX_X).unwrap();
    m.fix_group("top", FIX_Y).unwrap();
    m.add_traction("right", [0.0, 1.0], [-p, 0.0], TimeFn::Constant)
        .unwrap();
    m.damping = Damping::Local { alpha: 0.8 };
    let dt = m.static_dt(0.8);
    let steps = 20_000;
    let v0 = -0.02 / (steps as f64 * dt); // 2 % vertical strain
    for &n in m.group("top").unwrap().to_vec().iter() {
        m.fixed_velocity[n as usize][1] = v0;
    }
    let mut peak: f64 = 0.0;
    for _ in 0..steps {
        m.step(dt);
        let s = m.zone_stress(0);
        peak = peak.max(-s[1]);
    }
    let n_phi = (1.0 + phi.to_radians().sin()) / (1.0 - phi.to_radians().sin());
    let strength = p * n_phi + 2.0 * c * n_phi.sqrt();
    let end = -m.zone_stress(0)[1];
    assert!(
        (peak - strength).abs() / strength < 0.01,
        "peak {peak} vs {strength}"
    );
    assert!(
        (end - strength).abs() / strength < 0.01,
        "end {end} vs {strength}"
    );
    // the lateral stress stays at the confinement
    let sxx = m.zone_stress(0)[0];
    assert!((sxx + p).abs() / p < 0.02, "sxx {sxx}");
}

#[test]
fn elastic_block_does_not_yield() {
    // same loading without plasticity goes well past the strength: the test above can fail
    let p = 100e3;
    let mut m = block(
        [0.0, 0.0],
        1.0,
        1.0,
        2,
        2,
        elastic("el", 100e6, 0.3, 2000.0),
    );
    for s in m.stress.iter_mut() {
        *s = [[-p, -p, 0.0, -p]; 4];
    }
    m.fix_group("bottom", FIX_Y).unwrap();
    m.fix_group("left", FIX_X).unwrap();
    m.fix_group("top", FIX_Y).unwrap();
    m.add_traction("right", [0.0, 1.0], [-p, 0.0], TimeFn::Constant)
        .unwrap();
    m.damping = Damping::Local { alpha: 0.8 };
    let dt = m.static_dt(0.8);
    let steps = 20_000;
    let v0 = -0.02 / (steps as f64 * dt);
    for &n in m.group("top").unwrap().to_vec().iter() {
        m.fixed_velocity[n as usize][1] = v0;
    }
    for _ in 0..steps {
        m.step(dt);
    }
    assert!(-m.zone_stress(0)[1] > 1e6);
}
