//! Invariants of the contact kernels and the pipeline.

use dem::law::{linear_slip_disks, Kin};
use dem::world::{DiskContact, NONE};
use dem::{DemPipeline, DemWorld, Material, Motion, StepParams, WallMotion};

/// Newton's third law about the contact: forces equal and opposite, and the torques about
/// the two centres balance the moment of the force pair, for many seeded configurations.
#[test]
fn forces_equal_and_opposite_and_moments_balance() {
    let mut s = 3u64;
    for _ in 0..1000 {
        let mut rnd = || dem::rng::splitmix(&mut s) - 0.5;
        let xi = [rnd() * 0.01, rnd() * 0.01];
        let ang = rnd() * 6.0;
        let ri = 0.005 + 0.002 * rnd();
        let rj = 0.005 + 0.002 * rnd();
        let d = (ri + rj) * (1.0 - 0.01 * (rnd() + 0.5));
        let xj = [xi[0] + d * ang.cos(), xi[1] + d * ang.sin()];
        let ki = Kin {
            x: xi,
            v: [rnd(), rnd()],
            w: 100.0 * rnd(),
        };
        let kj = Kin {
            x: xj,
            v: [rnd(), rnd()],
            w: 100.0 * rnd(),
        };
        let mut c = DiskContact {
            i: 0,
            j: 1,
            bond: NONE,
            prop: 0,
            cn: 100.0,
            cs: 50.0,
            fs: 1e3 * rnd(),
        };
        let f = linear_slip_disks(
            &mut c,
            &[3e8, 3e8, 0.7],
            xi,
            ri,
            &ki,
            xj,
            rj,
            &kj,
            1e-6,
            false,
            None,
        );
        // both torques come from one force at one point: tq_i + tq_j = (x_i - x_j) x f_j
        let m_pair = (xi[0] - xj[0]) * f[1] - (xi[1] - xj[1]) * f[0];
        let sum = f[2] + f[3];
        assert!(
            (sum - m_pair).abs() <= 1e-9 * (f[0].abs() + f[1].abs()) * d,
            "moments {sum} vs {m_pair}"
        );
        // shear force within the Coulomb cone of the elastic normal force
        let fn_el = 3e8 * (ri + rj - d);
        assert!(c.fs.abs() <= 0.7 * fn_el * (1.0 + 1e-9) + 1e-3);
    }
}

/// A disk resting on a floor with a point force: equilibrium overlap = (m g + F) / kn.
#[test]
fn point_force_and_wall_equilibrium() {
    let mut w = DemWorld::new();
    let m = w.add_material(Material::ballast()).unwrap();
    let b = w
        .add_disk([0.0, 0.0049], 0.005, m, 1.0, Motion::free())
        .unwrap();
    w.add_wall(
        [-0.1, 0.0],
        [0.1, 0.0],
        3e8,
        3e8,
        0.7,
        [0.3, 0.3],
        WallMotion::Fixed,
    )
    .unwrap();
    w.set_applied_force(b, [0.0, -100.0]);
    let p = StepParams {
        dt: 1e-6,
        local_damping: 0.7,
        ..StepParams::default()
    };
    let mut pipe = DemPipeline::new();
    for _ in 0..50_000 {
        pipe.step(&p, &mut w).unwrap();
    }
    let mass = w.bodies.mass[0];
    let expect = 0.005 - (mass * 9.81 + 100.0) / 3e8;
    assert!(
        (w.bodies.pos[0][1] - expect).abs() < 1e-10,
        "{} vs {}",
        w.bodies.pos[0][1],
        expect
    );
    let contacts = w.wall_contacts(dem::WallId(0));
    assert_eq!(contacts.len(), 1);
    assert!((contacts[0].1[1] + mass * 9.81 + 100.0).abs() < 1e-6 * 100.0);
}

/// A contact bond holds two disks together under tension below its strength and breaks
/// above it.
#[test]
fn contact_bond_breaks_at_strength() {
    for (pull, breaks) in [(50.0, false), (150.0, true)] {
        let mut w = DemWorld::new();
        let m = w
            .add_material(Material {
                damping_normal: 0.7,
                ..Material::ballast()
            })
            .unwrap();
        let ids = w
            .add_cluster(
                &[([0.0, 0.0], 0.005), ([0.01, 0.0], 0.005)],
                m,
                1.0,
                100.0,
                100.0,
            )
            .unwrap();
        w.bodies.motion[ids[0].0 as usize] = Motion::fixed();
        w.set_applied_force(ids[1], [pull, 0.0]);
        let p = StepParams {
            dt: 1e-6,
            gravity: [0.0, 0.0],
            local_damping: 0.7,
            ..StepParams::default()
        };
        let mut pipe = DemPipeline::new();
        for _ in 0..20_000 {
            pipe.step(&p, &mut w).unwrap();
        }
        assert_eq!(w.bonds.state[0].broken, breaks, "pull {pull}");
    }
}

/// The broad phase sizes its cells for the small disks and searches the few large ones (rail
/// disks among ballast) separately: its candidate list must be exactly the brute-force set of
/// pairs of different bodies closer than the skin, for a mixture of 4 mm disks, clumps of
/// them, 20 mm and 75 mm disks scattered over a long strip.
#[test]
fn broad_phase_with_large_disks_finds_every_close_pair() {
    let mut w = DemWorld::new();
    let m = w.add_material(Material::ballast()).unwrap();
    let mut s = 11u64;
    let mut rnd = || dem::rng::splitmix(&mut s);
    for k in 0..3000 {
        let c = [rnd() * 6.0 - 3.0, rnd() * 0.5];
        if k % 10 == 0 {
            let d = [(c, 0.004), ([c[0] + 0.005, c[1]], 0.004)];
            w.add_clump(&d, m, 1.0, Motion::free()).unwrap();
        } else {
            w.add_disk(c, 0.004, m, 1.0, Motion::free()).unwrap();
        }
    }
    for k in 0..40 {
        let r = if k % 3 == 0 { 0.02 } else { 0.075 };
        let c = [-3.0 + 0.15 * k as f64, 0.25 + 0.2 * (rnd() - 0.5)];
        w.add_disk(c, r, m, 1.0, Motion::free()).unwrap();
    }
    let skin = 0.0004;
    let p = StepParams {
        dt: 1e-7,
        skin,
        ..StepParams::default()
    };
    let mut pipe = DemPipeline::new();
    pipe.step(&p, &mut w).unwrap();
    let d = &w.disks;
    let mut brute = Vec::new();
    for i in 0..d.len() {
        for j in i + 1..d.len() {
            let (a, b) = (d.pos[i], d.pos[j]);
            let r = d.radius[i] + d.radius[j] + skin;
            if d.body[i] != d.body[j] && (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) < r * r {
                brute.push((i as u32, j as u32));
            }
        }
    }
    let found: Vec<(u32, u32)> = w.contacts.disk.iter().map(|c| (c.i, c.j)).collect();
    assert!(brute
        .iter()
        .any(|&(i, j)| d.radius[i as usize] > 0.01 || d.radius[j as usize] > 0.01));
    assert_eq!(found, brute);
}
