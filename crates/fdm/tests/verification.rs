//! The verification cases of `fdm-server verify`, asserted with the same tolerances
//! (issue 2's table). The slow ones are `#[ignore]`d but run by `fdm-server verify`.

use fdm::verify;
use record::Case;

fn check(c: Case) {
    println!("{:<32} value {:>14.6e} reference {:>14.6e} err {:.4} tol {}", c.name, c.value, c.reference, c.rel_error, c.tolerance);
    assert!(c.pass, "{} failed: value {} reference {} error {} > {}", c.name, c.value, c.reference, c.rel_error, c.tolerance);
}

#[test]
fn pwave_speed() {
    check(verify::pwave_speed(0.05).unwrap());
}

#[test]
fn viscous_boundary_reflection() {
    check(verify::viscous_boundary_reflection().unwrap());
}

#[test]
fn fixed_boundary_reflection() {
    check(verify::fixed_boundary_reflection().unwrap());
}

#[test]
fn geostatic_cases() {
    for c in verify::geostatic_cases().unwrap() {
        check(c);
    }
}

#[test]
fn rayleigh_damping_ratio() {
    check(verify::rayleigh_damping_ratio().unwrap());
}

#[test]
fn large_strain_rigid_rotation() {
    check(verify::large_strain_rigid_rotation().unwrap());
}

#[test]
fn rayleigh_wave_speed() {
    check(verify::rayleigh_wave_speed(0.1).unwrap());
}

#[test]
fn flamant() {
    for c in verify::flamant_cases(0.05).unwrap() {
        check(c);
    }
}
