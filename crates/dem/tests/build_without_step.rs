//! `Scenario::build_without_step` builds the model `build` builds without checking the step
//! and the duration: `track build` estimates the stable step on it before any step is known.

use dem::scenario::parse;

fn rail() -> dem::scenario::Scenario {
    let path = format!(
        "{}/../../scenarios/dem/rail_moving_load.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    parse(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn the_model_without_a_step_is_the_model_with_one() {
    let good = rail();
    let with = good.build().expect("the shipped scenario builds");
    let limit = dem::stable_dt(&with.world, with.params.skin);
    // no step yet, no duration: build refuses, build_without_step builds the same world
    let mut none = good.clone();
    none.run.dt = 0.0;
    none.run.duration = 0.0;
    let e = none.build().unwrap_err().to_string();
    assert!(e.contains("run.dt"), "{e}");
    let without = none.build_without_step().expect("no step is read");
    assert_eq!(without.world.disks.pos, with.world.disks.pos);
    assert_eq!(without.world.bonds.len(), with.world.bonds.len());
    assert_eq!(dem::stable_dt(&without.world, without.params.skin), limit);
    // a step above the limit: refused by build only
    let mut big = good.clone();
    big.run.dt = 10.0 * limit;
    assert!(matches!(
        big.build().unwrap_err(),
        dem::DemError::TimeStep { .. }
    ));
    assert!(big.build_without_step().is_ok());
}

#[test]
fn the_other_checks_still_apply_without_a_step() {
    let mut sc = rail();
    sc.run.skin = -1.0;
    let e = sc.build_without_step().unwrap_err().to_string();
    assert!(e.contains("run.skin"), "{e}");
    let mut sc = rail();
    sc.rail.as_mut().unwrap().n = 1;
    let e = sc.build_without_step().unwrap_err().to_string();
    assert!(e.contains("rail.n"), "{e}");
}
