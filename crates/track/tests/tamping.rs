//! Tamping (`track::tamp`): on a 1.2 m slice of the quick track's bed under one sleeper, the
//! tines' squeeze densifies the ballast under the sleeper's edges: its seat is stiffer after
//! tamping and the load cycles than after the load cycles alone, the squeeze yields near its
//! force limit, and the sleeper ends within the lift of where it was (in the 2D model the
//! stones, 20-60 mm, do not enter the 10-15 mm the lift opens). The settings' errors name
//! their key.

use ballast::bed::Bed;
use track::tamp::TampSpec;

/// The first 1.2 m of the quick track's shipped bed (8 mm disks, stabilised): its first
/// sleeper, at 0.6 m, with the stones wholly inside [0, 1.2 m].
fn small_bed() -> Bed {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/track/quick-bed.json");
    let mut b = Bed::read(&p).unwrap();
    let width = 1.2;
    b.stones.retain(|s| {
        s.disks
            .iter()
            .all(|d| d[0] - d[2] > 0.0 && d[0] + d[2] < width)
    });
    b.sleepers.truncate(1);
    b.width = width;
    b.stabilised = None;
    b
}

fn sleeper_bottom(b: &Bed) -> f64 {
    b.sleepers[0]
        .disks
        .iter()
        .map(|d| d[1] - d[2])
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn tamping_stiffens_the_sleepers_seat() {
    let mut plain = small_bed();
    let mut tamped = small_bed();
    let force = 30e3;
    assert!(track::build::stabilise(&mut plain, force, 2, None, false)
        .unwrap()
        .is_none());
    let spec = TampSpec {
        lift: 0.015,
        ..TampSpec::default()
    };
    let rep = track::build::stabilise(&mut tamped, force, 2, Some(&spec), false)
        .unwrap()
        .expect("a tamping report");
    let (y0, y1) = (sleeper_bottom(&plain), sleeper_bottom(&tamped));
    eprintln!(
        "sleeper bottom: {y0:.4} m after the load cycles, {y1:.4} m with tamping; {} steps, tine force up to {:.1} kN, {} stones swept; seat stiffness {:?} -> {:?}",
        rep.steps,
        1e-3 * rep.max_tine_force,
        rep.swept,
        plain.seat_stiffness,
        tamped.seat_stiffness
    );
    assert!(rep.max_tine_force > 0.0, "the tines touched no ballast");
    assert!(
        rep.swept * 50 < tamped.stones.len(),
        "the tines threw {} of {} stones out of the crib",
        rep.swept,
        tamped.stones.len()
    );
    assert!(
        rep.max_tine_force < 2.0 * spec.max_force,
        "the squeeze should yield near max_force ({} N): {} N",
        spec.max_force,
        rep.max_tine_force
    );
    let (k0, k1) = (plain.seat_stiffness[0], tamped.seat_stiffness[0]);
    assert!(
        k1 > 1.5 * k0,
        "the squeezed ballast should seat the sleeper more stiffly: {k0:.3e} -> {k1:.3e} N/m"
    );
    assert!(
        (y1 - y0).abs() < spec.lift,
        "the sleeper should come to rest within the lift of where the load cycles left it: {y0:.4} -> {y1:.4} m"
    );
    assert!(tamped.tamped.is_some() && plain.tamped.is_none());
    assert_eq!(tamped.seat_stiffness.len(), 1);
    assert!(tamped.seat_stiffness[0].is_finite() && tamped.seat_stiffness[0] > 0.0);
}

#[test]
fn tamping_settings_name_their_key() {
    let bad = TampSpec {
        squeeze: 0.0,
        ..TampSpec::default()
    };
    let (key, v, why) = bad.check().unwrap_err();
    assert_eq!(key, "track.bed.tamping.squeeze");
    assert_eq!(v, 0.0);
    assert!(why.contains("[0.001, 0.1]"));
    assert!(TampSpec::default().check().is_ok());
    let e = toml::from_str::<TampSpec>("lift = 0.01\nsqueez = 0.03\n").unwrap_err();
    assert!(e.to_string().contains("squeez"), "{e}");
    // the quick track's shipped bed is already stabilised: tamping it is refused
    let quick =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/quick-track.toml");
    let e = track::scenario::TrackScenario::read_with(&quick, &["track.bed.tamping={}".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("track.bed.tamping") && e.contains("bed_file"),
        "{e}"
    );
    assert!(track::scenario::TrackScenario::read(&quick).is_ok());
}
