//! Servo walls, prescribed motion and moving wheel loads.

use dem::{DemPipeline, DemWorld, Material, Motion, MovingLoad, StepParams, WallMotion, Wheel};

/// A servo-controlled lid on a column of three disks in a frictionless channel reaches its
/// target stress: the force on the lid over its area equals the target within 1 %.
#[test]
fn servo_wall_holds_target_stress() {
    let mut w = DemWorld::new();
    let m = w
        .add_material(Material {
            friction: 0.0,
            damping_normal: 0.5,
            damping_shear: 0.5,
            ..Material::ballast()
        })
        .unwrap();
    for k in 0..3 {
        w.add_disk(
            [0.0, 0.005 + 0.01 * k as f64],
            0.005,
            m,
            1.0,
            Motion::free(),
        )
        .unwrap();
    }
    w.add_wall(
        [-0.05, 0.0],
        [0.05, 0.0],
        3e8,
        3e8,
        0.0,
        [0.5, 0.5],
        WallMotion::Fixed,
    )
    .unwrap();
    for x in [-0.005, 0.005] {
        w.add_wall(
            [x, -0.01],
            [x, 0.05],
            3e8,
            3e8,
            0.0,
            [0.5, 0.5],
            WallMotion::Fixed,
        )
        .unwrap();
    }
    let (len, t) = (0.02, 1.0);
    let target = 2e5; // Pa: 4 kN on 0.02 m x 1 m
    let lid = w
        .add_wall(
            [0.01, 0.0302],
            [-0.01, 0.0302],
            3e8,
            3e8,
            0.0,
            // no dashpot on the servo wall: its own speed would feed back through it
            [0.0, 0.0],
            WallMotion::Servo {
                target,
                direction: [0.0, -1.0],
                area: len * t,
                alpha: 0.5,
                max_speed: 0.05,
            },
        )
        .unwrap();
    let p = StepParams {
        dt: 1e-6,
        gravity: [0.0, 0.0],
        local_damping: 0.7,
        ..StepParams::default()
    };
    let mut pipe = DemPipeline::new();
    for _ in 0..100_000 {
        pipe.step(&p, &mut w).unwrap();
    }
    let sigma = w.walls.force[lid.0 as usize][1] / (len * t);
    assert!(
        (sigma - target).abs() / target < 0.01,
        "servo stress {sigma} Pa vs {target} Pa"
    );
}

/// A velocity-controlled body keeps its prescribed velocity whatever the forces.
#[test]
fn velocity_controlled_body_moves_as_prescribed() {
    let mut w = DemWorld::new();
    let m = w.add_material(Material::ballast()).unwrap();
    let b = w
        .add_disk([0.0, 0.0], 0.005, m, 1.0, Motion::velocity([0.1, -0.2]))
        .unwrap();
    w.set_applied_force(b, [1e3, 1e3]);
    let p = StepParams {
        dt: 1e-5,
        ..StepParams::default()
    };
    let mut pipe = DemPipeline::new();
    for _ in 0..1000 {
        pipe.step(&p, &mut w).unwrap();
    }
    let x = w.bodies.pos[b.0 as usize];
    assert!(
        (x[0] - 0.001).abs() < 1e-12 && (x[1] + 0.002).abs() < 1e-12,
        "{x:?}"
    );
}

/// A wheel between two rail disks splits its force linearly: at a quarter of the way from
/// disk 1 to disk 2, 3/4 of the force on disk 1 and 1/4 on disk 2 (paper 2.4).
#[test]
fn moving_load_splits_linearly_between_rail_disks() {
    let mut w = DemWorld::new();
    let ids = dem::rail::rail(&mut w, 5, 0.0).unwrap();
    let ml = MovingLoad {
        rail: ids.clone(),
        x0: 0.15,
        speed: 1.0,
        wheels: vec![Wheel {
            offset: 0.0,
            times: vec![0.0, 1.0],
            forces: vec![1e5, 1e5],
        }],
    };
    ml.validate(&w, "moving_load").unwrap();
    let mut loads = vec![[0.0; 2]; w.bodies.len()];
    ml.apply(&w, 0.0375, &mut loads); // x = 0.1875: a quarter of the way from 0.15 to 0.30
    assert!((loads[1][1] + 0.75e5).abs() < 1e-6, "{:?}", loads);
    assert!((loads[2][1] + 0.25e5).abs() < 1e-6, "{:?}", loads);
    let total: f64 = loads.iter().map(|l| l[1]).sum();
    assert!((total + 1e5).abs() < 1e-6);
    // off the rail: nothing
    let mut loads = vec![[0.0; 2]; w.bodies.len()];
    ml.apply(&w, 10.0, &mut loads);
    assert!(loads.iter().all(|l| l[1] == 0.0));
}

/// The coupling interface: an external segment, moved from outside every step, reports its
/// contacts with the contact point on the segment and the force it receives; the lever rule
/// then splits the force between the end points.
#[test]
fn external_wall_reports_contact_point_and_force() {
    let mut w = DemWorld::new();
    let m = w.add_material(Material::ballast()).unwrap();
    w.add_disk([0.025, 0.005], 0.005, m, 1.0, Motion::free())
        .unwrap();
    let seg = w
        .add_wall(
            [0.0, 0.0],
            [0.1, 0.0],
            3e8,
            3e8,
            0.7,
            [0.3, 0.3],
            WallMotion::External,
        )
        .unwrap();
    let p = StepParams {
        dt: 1e-6,
        local_damping: 0.7,
        ..StepParams::default()
    };
    let mut pipe = DemPipeline::new();
    for k in 0..60_000 {
        // the far end sinks slowly, as an FDM boundary node would
        let y1 = -1e-8 * k as f64;
        w.set_wall(seg, [[0.0, 0.0], [0.1, y1]], [[0.0, 0.0], [0.0, -1e-2]]);
        pipe.step(&p, &mut w).unwrap();
    }
    let c = w.wall_contacts(seg);
    assert_eq!(c.len(), 1);
    let (point, force) = c[0];
    let weight = w.bodies.mass[0] * 9.81;
    assert!(
        (force[1] + weight).abs() < 1e-3 * weight,
        "{force:?} vs weight {weight}"
    );
    let s = point[0] / 0.1;
    assert!((s - 0.25).abs() < 0.01, "contact at s = {s}");
    // lever rule: (1 - s) of the force to the first end, s to the second
    let (f0, f1) = ((1.0 - s) * force[1], s * force[1]);
    assert!((f0 + f1 - force[1]).abs() < 1e-12 * weight);
}

/// `freeze_below`: a disk that falls past the line is held where it crossed it (velocity
/// zero, listed as frozen); a disk resting on a wall above the line is not touched.
#[test]
fn bodies_below_the_freeze_line_are_held() {
    let mut w = DemWorld::new();
    let m = w.add_material(Material::ballast()).unwrap();
    let falling = w
        .add_disk([0.0, 0.05], 0.004, m, 1.0, Motion::free())
        .unwrap();
    let resting = w
        .add_disk([0.5, 0.104], 0.004, m, 1.0, Motion::free())
        .unwrap();
    w.add_wall(
        [0.4, 0.1],
        [0.6, 0.1],
        3e8,
        3e8,
        0.7,
        [0.3, 0.3],
        WallMotion::Fixed,
    )
    .unwrap();
    let p = StepParams {
        dt: 1e-5,
        freeze_below: Some(0.0),
        ..StepParams::default()
    };
    let mut pipe = DemPipeline::new();
    for _ in 0..20_000 {
        pipe.step(&p, &mut w).unwrap();
    }
    // free fall from 0.05 m takes 0.101 s: held within one step's fall of the line
    let y = w.bodies.pos[falling.0 as usize][1];
    let v = w.bodies.vel[falling.0 as usize];
    assert!(y < 0.0 && y > -2e-5, "{y}");
    assert_eq!(v, [0.0, 0.0]);
    assert_eq!(pipe.frozen, vec![falling.0]);
    // the resting disk sits on its wall, free
    assert!((w.bodies.pos[resting.0 as usize][1] - 0.104).abs() < 1e-5);
    assert_eq!(w.bodies.motion[resting.0 as usize].fix, [false; 3]);
    // without the line the same disk falls on
    let mut w2 = DemWorld::new();
    let m = w2.add_material(Material::ballast()).unwrap();
    w2.add_disk([0.0, 0.05], 0.004, m, 1.0, Motion::free())
        .unwrap();
    let p2 = StepParams {
        freeze_below: None,
        ..p
    };
    let mut pipe2 = DemPipeline::new();
    for _ in 0..20_000 {
        pipe2.step(&p2, &mut w2).unwrap();
    }
    assert!(w2.bodies.pos[0][1] < -0.1 && pipe2.frozen.is_empty());
}

/// The broad phase finds each wall's near disks through the cell grid (small disks) and a
/// direct check (large disks): the same (disk, wall) list, in the same order, as every disk
/// against every segment. Disks of two sizes (the large ones 12 times the small, as rail disks
/// among ballast disks), walls horizontal, vertical, diagonal, one just outside the disks'
/// bounding box and one far away.
#[test]
fn wall_candidates_equal_the_all_pairs_search() {
    let mut w = DemWorld::new();
    let m = w.add_material(Material::ballast()).unwrap();
    let mut seed: u64 = 12345;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut disks = Vec::new();
    for _ in 0..600 {
        let (x, y) = (rnd(), 0.5 * rnd());
        disks.push(([x, y], 0.004));
    }
    for k in 0..8 {
        disks.push(([0.06 + 0.12 * k as f64, 0.56], 0.05));
    }
    for &(c, r) in &disks {
        w.add_disk(c, r, m, 1.0, Motion::fixed()).unwrap();
    }
    let walls = [
        ([0.0, 0.0], [1.0, 0.0]),
        ([0.0, -0.1], [0.0, 0.7]),
        ([0.1, 0.05], [0.9, 0.45]),
        ([0.2, 0.502], [0.7, 0.502]),
        ([-0.01, 0.3], [-0.003, 0.2]),
        ([0.0, 0.611], [1.0, 0.611]),
        ([5.0, 5.0], [6.0, 6.0]),
    ];
    for (a, b) in walls {
        w.add_wall(a, b, 1e8, 1e8, 0.5, [0.0, 0.0], WallMotion::Fixed)
            .unwrap();
    }
    let params = StepParams {
        dt: 1e-6,
        skin: 0.002,
        ..StepParams::default()
    };
    let mut p = DemPipeline::new();
    p.step(&params, &mut w).unwrap();
    let got: Vec<(u32, u32)> = w.contacts.wall.iter().map(|c| (c.disk, c.wall)).collect();
    let mut want = Vec::new();
    for (k, &(x, r)) in disks.iter().enumerate() {
        for (s, (a, b)) in walls.iter().enumerate() {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((x[0] - a[0]) * dx + (x[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            let q = [a[0] + t * dx, a[1] + t * dy];
            let d2 = (x[0] - q[0]).powi(2) + (x[1] - q[1]).powi(2);
            if d2 < (r + params.skin).powi(2) {
                want.push((k as u32, s as u32));
            }
        }
    }
    assert!(
        want.len() > 20,
        "the test should have wall contacts: {}",
        want.len()
    );
    assert!(
        want.iter().any(|c| c.1 == 5),
        "the large disks touch wall 5"
    );
    assert!(
        want.iter().any(|c| c.1 == 3),
        "wall 3 just above the small disks"
    );
    assert_eq!(got, want);
}
