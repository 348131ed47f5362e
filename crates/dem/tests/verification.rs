//! The verification cases of `dem-server verify`, with the same tolerances. Slow ones are
//! `#[ignore]` (run them with `cargo test --release -p dem -- --ignored`); the verify
//! command always runs them.

use dem::verify::{self, CaseResult};

fn check(c: &CaseResult) {
    assert!(
        c.pass(),
        "{}: value {} vs reference {} ({}), error {:.3e} > tolerance {:.3e}",
        c.name,
        c.value,
        c.reference,
        c.unit,
        c.error(),
        c.tolerance
    );
}

#[test]
fn impact_restitution_and_duration() {
    let v = verify::impact().unwrap();
    assert_eq!(v[0].name, "impact_restitution");
    assert_eq!(v[1].name, "impact_duration");
    v.iter().for_each(check);
}

#[test]
fn incline_slide_accel() {
    check(&verify::incline_slide().unwrap());
}

#[test]
fn incline_stick_speed() {
    check(&verify::incline_stick().unwrap());
}

#[test]
fn rail_simply_supported_and_first_mode() {
    let (c, w) = verify::rail_simply_supported().unwrap();
    check(&c);
    check(&verify::rail_first_mode(w).unwrap());
}

#[test]
fn rail_support_shares() {
    let v = verify::rail_support_shares().unwrap();
    assert_eq!(v.len(), 4);
    v.iter().for_each(check);
}

#[test]
fn sleeper_clump_mass() {
    let c = verify::sleeper_mass().unwrap();
    assert_eq!(dem::sleeper::stacked_rows(0.0, 0.0).len(), 548);
    check(&c);
}

#[test]
fn clump_spin_angular_momentum_drift() {
    check(&verify::clump_spin().unwrap());
}

#[test]
#[ignore = "about 15 s: 5,000 disks settling"]
fn settled_base_force() {
    check(&verify::settled_base_force().unwrap());
}

#[test]
fn threads_identical() {
    check(&verify::threads_identical().unwrap());
}

/// The check must be able to fail: a wrong reference is caught.
#[test]
fn a_wrong_reference_fails() {
    let mut c = verify::sleeper_mass().unwrap();
    c.reference = 300.0;
    assert!(!c.pass());
}

/// Not a verification case: prints the pin-pin variant for the documentation.
#[test]
#[ignore = "documentation study"]
fn rail_pin_pin_study() {
    let (c, _) = verify::rail_simply_supported_with(false).unwrap();
    println!(
        "pin-pin mid-span deflection {} m vs linear {} m",
        c.value, c.reference
    );
}
