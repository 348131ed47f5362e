use vtdm::verify::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut sc = paper_scenario();
    sc.sensors.clear();
    let mode = args.get(1).map(|s| s.as_str()).unwrap_or("smooth");
    if mode == "smooth" {
        sc.irregularity = Default::default();
    }
    if let Some(d) = args.get(2) {
        sc.run.duration = d.parse().unwrap();
    }
    if let Some(d) = args.get(3) {
        sc.run.dt = d.parse().unwrap();
    }
    if let Some(d) = args.get(4) {
        sc.track.mode_half_wavelength = d.parse().unwrap();
    }
    if let Some(d) = args.get(5) {
        sc.irregularity.harmonics[0].amplitude = d.parse().unwrap();
    }
    if std::env::var("NEWMARK").is_ok() {
        sc.run.integrator = vtdm::Integrator::Newmark;
    }
    let (m, plan) = sc.build().unwrap();
    println!(
        "N {} ns {} l {} dt {:e} steps {} limit {:e}",
        m.n_modes,
        m.n_sleepers(),
        m.length,
        plan.dt,
        plan.steps,
        vtdm::integrate::zhai_stable_step(&m)
    );
    let n = m.n_modes;
    let mut k = 0;
    let r = vtdm::run(
        &m,
        plan.integrator,
        plan.dt,
        plan.steps,
        (plan.steps / 20).max(1),
        &mut |s| {
            k += 1;
            println!(
                "t {:.4} P {:?} zs_mid {:.4e} zw1 {:.4e}",
                s.time,
                s.scratch.contact.map(|p| (p / 100.0).round() / 10.0),
                s.x[n + m.n_sleepers() / 2],
                s.x[m.vehicle_offset() + 6]
            );
            Ok(())
        },
    );
    println!("{r:?}");
    let st = run_stats(&m, &plan, fade_end_time(&sc), 0);
    println!("{st:?}");
}
