//! The coupling's entry points: forces set with `apply_nodal_forces` act exactly like any other
//! external force (one path), and `group_state` reports what the DEM side needs.

use fdm::model::{PointLoad, TimeFn, FIX_X, FIX_Y};
use fdm::verify::{block, halfspace_material};
use fdm::Model;

fn base() -> Model {
    let mut m = block([0.0, -2.0], 4.0, 2.0, 20, 10, halfspace_material());
    m.fix_group("bottom", FIX_X | FIX_Y).unwrap();
    m
}

#[test]
fn coupling_forces_take_the_external_force_path() {
    let mut a = base();
    let mut b = base();
    let top = a.group("top").unwrap().to_vec();
    let f: Vec<[f64; 2]> = top.iter().map(|&n| [0.1 * n as f64, -1e3]).collect();
    a.apply_nodal_forces(&top, &f).unwrap();
    for (&n, f) in top.iter().zip(&f) {
        b.loads.push(PointLoad {
            gp: n,
            force: *f,
            time: TimeFn::Constant,
        });
    }
    let dt = 0.5 * a.stable_dt();
    for _ in 0..200 {
        a.step(dt);
        b.step(dt);
    }
    let (xa, va) = a.group_state("top").unwrap();
    let (xb, vb) = b.group_state("top").unwrap();
    for k in 0..xa.len() {
        for i in 0..2 {
            let (p, q) = (va[k][i], vb[k][i]);
            assert!(
                (p - q).abs() <= 1e-12 * p.abs().max(1e-12),
                "v differs at {k}: {p} vs {q}"
            );
            assert!((xa[k][i] - xb[k][i]).abs() < 1e-12);
        }
    }
    // the top moved down under the push, and the state lists the top in increasing x
    assert!(va[10][1] != 0.0);
    assert!(xa.windows(2).all(|w| w[0][0] < w[1][0]));
}

#[test]
fn bad_coupling_input_is_refused() {
    let mut m = base();
    assert!(m.apply_nodal_forces(&[0, 1], &[[0.0, 1.0]]).is_err());
    assert!(m.apply_nodal_forces(&[1_000_000], &[[0.0, 1.0]]).is_err());
    assert!(m.apply_nodal_forces(&[3], &[[f64::NAN, 1.0]]).is_err());
    assert!(m.group_state("nowhere").is_err());
}
