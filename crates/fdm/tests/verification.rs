//! The verification cases of `fdm-server verify`, asserted with the same tolerances
//! (issue 2's table). The slow ones are `#[ignore]`d but run by `fdm-server verify`.

use fdm::verify;
use record::Case;

fn check(c: Case) {
    println!(
        "{:<32} value {:>14.6e} reference {:>14.6e} err {:.4} tol {}",
        c.name, c.value, c.reference, c.rel_error, c.tolerance
    );
    assert!(
        c.pass,
        "{} failed: value {} reference {} error {} > {}",
        c.name, c.value, c.reference, c.rel_error, c.tolerance
    );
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
    check(verify::rayleigh_wave_speed(0.2).unwrap());
}

/// The verify suite's resolution (0.1 m zones, 10,000 zones static).
#[test]
fn flamant() {
    for c in verify::flamant_cases(0.1).unwrap() {
        check(c);
    }
}

/// Refined (0.05 m zones): slow, a static solve on 40,000 zones; the refinement study in
/// docs/verification.md.
#[test]
#[ignore]
fn flamant_refined() {
    for c in verify::flamant_cases(0.05).unwrap() {
        check(c);
    }
}

/// The same rigid rotation in small-strain mode strains the block (cos 30 - 1 = -13 %): the case can fail.
#[test]
fn small_strain_mode_fails_the_rigid_rotation() {
    let (_, v) = verify::rigid_rotation(fdm::StrainMode::Small, 2_000, [0.0; 4]).unwrap();
    assert!(
        v > 1.0,
        "small strain should create large spurious stress, got {v}"
    );
}

/// Jaumann rotation: a prestressed block turned by 30 degrees carries the rotated prestress.
#[test]
fn prestress_rotates_with_the_body() {
    let s0 = [-1e6, -0.2e6, 0.1e6, -0.36e6];
    let (_, v) = verify::rigid_rotation(fdm::StrainMode::Large, 20_000, s0).unwrap();
    // deviation relative to E/100 = 1 MPa, the prestress magnitude
    assert!(v < 0.01, "rotated prestress off by {v} MPa");
}
