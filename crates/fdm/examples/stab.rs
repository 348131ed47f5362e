use fdm::model::{FIX_X, FIX_Y};
use fdm::verify::elastic;
use fdm::{Grid, LayerSpec, Model};
fn growth(factor: f64, w: f64, nu: f64) -> f64 {
    let mut m = Model::new(
        Grid::layered(
            [0.0, 0.0],
            w,
            20,
            &[LayerSpec {
                name: "a".into(),
                thickness: 1.0,
                rows: 20,
                material: 0,
            }],
        ),
        vec![elastic("a", 100e6, nu, 2000.0)],
    );
    m.fix_group("bottom", FIX_X | FIX_Y).unwrap();
    let mut seed = 12345u64;
    for v in m.v.iter_mut() {
        for c in v.iter_mut() {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *c = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01;
        }
    }
    let dt = factor * m.stable_dt();
    m.step(dt);
    let e0 = m.kinetic_energy();
    let mut emax: f64 = 0.0;
    for _ in 0..4000 {
        m.step(dt);
        emax = emax.max(m.kinetic_energy());
    }
    emax / e0
}
fn main() {
    for (w, nu) in [
        (1.0, 0.25),
        (2.0, 0.25),
        (2.0, 0.3),
        (2.0, 0.45),
        (4.0, 0.3),
        (0.5, 0.3),
    ] {
        let mut lo = 0.1;
        let mut hi = 2.0;
        for _ in 0..14 {
            let mid = 0.5 * (lo + hi);
            if growth(mid, w, nu) < 100.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        println!("aspect {} nu {nu}: critical factor {lo:.3}", w);
    }
}
