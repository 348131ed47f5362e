use vtdm::verify::*;
fn main() {
    let mut sc = paper_scenario();
    sc.irregularity = Default::default();
    sc.run.duration = 0.1;
    let (m, _plan) = sc.build().unwrap();
    let py = vtdm::pyramid::pyramid(&m.track);
    println!("{py:?}");
    let nd = m.n_dofs();
    let (md, c, k) = m.assemble_linear();
    let fg = m.gravity_forces();
    let mut rng = vtdm::irregularity::SplitMix64::new(1);
    let x: Vec<f64> = (0..nd).map(|_| rng.next_f64() - 0.5).collect();
    let mut x = x; for j in 0..4 { x[m.vehicle_offset()+6+j] = -10.0; } // lift wheels
    let v: Vec<f64> = (0..nd).map(|_| rng.next_f64() - 0.5).collect();
    let mut a = vec![0.0; nd];
    let mut sc2 = m.scratch();
    m.accelerations(0.0, &x, &v, &mut a, &mut sc2);
    let mut maxerr: f64 = 0.0; let mut arg = 0;
    for i in 0..nd {
        let mut f = fg[i];
        for j in 0..nd { f -= k[i*nd+j]*x[j] + c[i*nd+j]*v[j]; }
        let e = (f/md[i] - a[i]).abs() / (a[i].abs() + 1.0);
        if e > maxerr { maxerr = e; arg = i; }
    }
    println!("max rel err {maxerr:e} at {arg} of {nd} (vehicle offset {})", m.vehicle_offset());
}
