//! The shipped scenarios parse and validate, and bad values give errors naming their key.

use fdm::scenario::Scenario;
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/fdm")
        .join(name);
    Scenario::read(&p).unwrap()
}

#[test]
fn paper_block_is_the_papers_block() {
    let c = scenario("paper-block.toml").check().unwrap();
    let g = c.grid();
    assert_eq!(g.n_zones(), 52_000);
    assert_eq!(g.n_gp(), 52_461);
    let rows: Vec<usize> = c.layers.iter().map(|l| l.rows).collect();
    assert_eq!(rows, vec![12, 38, 62, 88]);
}

#[test]
fn dt_above_the_limit_is_an_error_that_prints_the_limit() {
    let mut s = scenario("lamb.toml");
    s.solver.dt = Some(1.0);
    let c = s.check().unwrap();
    let e = fdm::run::prepare(&c, &mut |_| {})
        .err()
        .expect("dt 1 s must be refused")
        .to_string();
    assert!(e.contains("solver.dt") && e.contains("stable limit"), "{e}");
}

#[test]
fn lamb_runs_and_records() {
    let mut s = scenario("lamb.toml");
    s.solver.duration = 0.05;
    let c = s.check().unwrap();
    let dir = std::env::temp_dir().join(format!("fdm-lamb-test-{}", std::process::id()));
    let sum = fdm::run::run(&c, Some(&dir), &mut |_| {}, &mut |_, _| {}).unwrap();
    assert!(sum.dynamic_steps > 100);
    let h = record::read_history(&dir.join("lamb_history.h5")).unwrap();
    let vy = h.channel("x12.vy").unwrap();
    assert!(
        vy.values.iter().any(|v| v.abs() > 1e-6),
        "the source point moved"
    );
    assert_eq!(h.time.len(), vy.values.len());
    assert!(dir.join("lamb.pvd").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// After the geostatic stage the grid is back at its reference coordinates with the
/// self-weight stresses kept (in large strain it had moved with the settlement, and a coupled
/// DEM bed built on the reference surface started above the interface and fell).
#[test]
fn geostatic_stage_leaves_the_grid_at_its_reference_coordinates() {
    let mut s = scenario("paper-block.toml");
    s.mesh.zones_x = Some(26);
    s.mesh.zone_size_y = Some(0.1);
    let c = s.check().unwrap();
    let p = fdm::run::prepare(&c, &mut |_| {}).unwrap();
    let m = &p.model;
    assert!(p.static_steps > 0);
    let dev =
        m.x.iter()
            .zip(&m.grid.x0)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0, f64::max);
    assert_eq!(dev, 0.0, "grid moved by {dev} m");
    // the self-weight is carried: the vertical stress of the lowest zones is near -rho g H
    let syy = m.zone_stress(0)[1];
    assert!(syy < -1e5, "{syy}");
}

/// A surcharge over the whole top of a laterally confined column adds its pressure to the
/// vertical stress at every depth (closed form of the 1D column: d syy = -p); it is a load of
/// the geostatic stage only, so the dynamic stage starts without it.
#[test]
fn geostatic_surcharge_adds_its_pressure_at_every_depth_and_then_goes() {
    let coarse = || {
        let mut s = scenario("paper-block.toml");
        s.mesh.zones_x = Some(26);
        s.mesh.zone_size_y = Some(0.1);
        s
    };
    let base = fdm::run::prepare(&coarse().check().unwrap(), &mut |_| {}).unwrap();
    let mut s = coarse();
    let p = 17_900.0;
    s.geostatic.surcharge = vec![fdm::scenario::SurchargeSection {
        range: [-1e3, 1e3],
        pressure: p,
    }];
    let mut log = Vec::new();
    let with = fdm::run::prepare(&s.check().unwrap(), &mut |m| log.push(m.to_string())).unwrap();
    assert!(log.iter().any(|l| l.contains("surcharge")), "{log:?}");
    assert_eq!(with.model.loads.len(), base.model.loads.len());
    let nz = with.model.grid.n_zones();
    for z in [0, nz / 2, nz - 13] {
        let d = with.model.zone_stress(z)[1] - base.model.zone_stress(z)[1];
        assert!(
            (d + p).abs() < 0.01 * p,
            "zone {z}: d syy = {d:.1} Pa, want {:.1}",
            -p
        );
    }
}

#[test]
fn a_surcharge_off_the_top_is_an_error_naming_it() {
    let mut s = scenario("paper-block.toml");
    s.geostatic.surcharge = vec![fdm::scenario::SurchargeSection {
        range: [1e3, 2e3],
        pressure: 1e4,
    }];
    let Err(e) = s.clone().check() else {
        panic!("a range off the top must be refused")
    };
    let e = e.to_string();
    assert!(e.contains("geostatic.surcharge[0].range"), "{e}");
    s.geostatic.surcharge[0] = fdm::scenario::SurchargeSection {
        range: [-1.0, 1.0],
        pressure: -1.0,
    };
    let Err(e) = s.check() else {
        panic!("a negative pressure must be refused")
    };
    let e = e.to_string();
    assert!(e.contains("geostatic.surcharge[0].pressure"), "{e}");
}
