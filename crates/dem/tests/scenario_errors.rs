//! Bad scenario values give errors naming the key, the value and the allowed range.

const GOOD: &str = r#"
[run]
dt = 2e-6
duration = 0.001
output_dir = "target/tmp"

[[materials]]
name = "ballast"
density = 2600.0
kn = 3e8
ks = 3e8
friction = 0.7

[[walls]]
name = "floor"
from = [-0.1, 0.0]
to = [0.1, 0.0]
kn = 3e8
ks = 3e8
friction = 0.7

[[lattices]]
material = "ballast"
thickness = 1.3
origin = [0.0, 0.01]
nx = 3
ny = 2
spacing = 0.0125
radius_min = 0.004
radius_max = 0.006
"#;

fn err(text: &str) -> String {
    match dem::scenario::parse(text).and_then(|s| s.build()) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn good_scenario_builds() {
    let m = dem::scenario::parse(GOOD).unwrap().build().unwrap();
    assert_eq!(m.world.disks.len(), 6);
}

#[test]
fn unknown_key_is_named() {
    let e = err(&GOOD.replace(
        "friction = 0.7\n\n[[walls]]",
        "friction = 0.7\nfrction = 1\n\n[[walls]]",
    ));
    assert!(e.contains("frction"), "{e}");
}

#[test]
fn negative_density_names_path_value_and_range() {
    let e = err(&GOOD.replace("density = 2600.0", "density = -1.0"));
    assert!(
        e.contains("materials[0].density") && e.contains("-1") && e.contains("> 0"),
        "{e}"
    );
}

#[test]
fn unknown_material_is_named() {
    let e = err(&GOOD.replace("material = \"ballast\"", "material = \"granite\""));
    assert!(
        e.contains("lattices[0].material") && e.contains("granite"),
        "{e}"
    );
}

#[test]
fn time_step_above_limit_prints_the_limit() {
    let e = err(&GOOD.replace("dt = 2e-6", "dt = 1e-3"));
    assert!(e.contains("stable limit"), "{e}");
}

#[test]
fn bad_wall_motion_lists_choices() {
    let e = err(&GOOD.replace(
        "friction = 0.7\n\n[[lattices]]",
        "friction = 0.7\nmotion = \"wobble\"\n\n[[lattices]]",
    ));
    assert!(e.contains("walls[0].motion") && e.contains("servo"), "{e}");
}

#[test]
fn damping_ratio_above_one_is_rejected() {
    let e = err(&GOOD.replace(
        "friction = 0.7\n\n[[walls]]",
        "friction = 0.7\ndamping_normal = 1.5\n\n[[walls]]",
    ));
    assert!(
        e.contains("materials[0].damping_normal") && e.contains("1.5"),
        "{e}"
    );
}
