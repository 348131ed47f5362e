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
