//! The peer benchmark of `bench/README.md`: a settled dense bed of 2D disks run with
//! the law of LAMMPS `gran/hooke/history` (in.bench2d): disks 1 m thick at 2600 kg/m3 with
//! inertia 1/2 m r^2, kn = kt = 3e8 N/m, normal damping m_eff gamma_n v_n with
//! gamma_n = 5000 1/s, no tangential damping, Coulomb 0.7 on the total normal force with a
//! tangential spring history, walls x = 0, x = W, y = 0 with the same law (m_eff = m),
//! g = 9.81, dt = 1e-6, velocities zero at the start.

use crate::pipeline::{DemPipeline, StepParams};
use crate::world::{DemWorld, Material, Motion, WallMotion};
use crate::DemError;
use std::time::Instant;

/// A bed read from a LAMMPS text dump: box and disks.
#[derive(Debug, Clone)]
pub struct Bed {
    /// Box x range (m).
    pub x: [f64; 2],
    /// Box y range (m).
    pub y: [f64; 2],
    /// Disks (centre, radius).
    pub disks: Vec<([f64; 2], f64)>,
}

/// Parses the dump: 9 header lines (ITEM: TIMESTEP, step, ITEM: NUMBER OF ATOMS, n,
/// ITEM: BOX BOUNDS, x range, y range, z range, ITEM: ATOMS x y radius), then `x y r`.
pub fn parse_bed(text: &str, name: &str) -> Result<Bed, DemError> {
    let bad = |line: usize, what: &str| DemError::Scenario(format!("{name}: line {line}: {what}"));
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() < 9 {
        return Err(bad(lines.len(), "fewer than 9 header lines"));
    }
    let n: usize = lines[3]
        .trim()
        .parse()
        .map_err(|_| bad(4, "number of atoms"))?;
    let range = |k: usize| -> Result<[f64; 2], DemError> {
        let v: Vec<f64> = lines[k]
            .split_whitespace()
            .filter_map(|s| s.parse().ok())
            .collect();
        if v.len() < 2 {
            return Err(bad(k + 1, "box bounds"));
        }
        Ok([v[0], v[1]])
    };
    let (x, y) = (range(5)?, range(6)?);
    let mut disks = Vec::with_capacity(n);
    for (k, l) in lines[9..].iter().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = l
            .split_whitespace()
            .filter_map(|s| s.parse().ok())
            .collect();
        if v.len() < 3 || v[2] <= 0.0 {
            return Err(bad(k + 10, "expected `x y radius` with radius > 0"));
        }
        disks.push(([v[0], v[1]], v[2]));
    }
    if disks.len() != n {
        return Err(bad(
            lines.len(),
            &format!("header says {n} disks, found {}", disks.len()),
        ));
    }
    Ok(Bed { x, y, disks })
}

/// The world and step parameters of the benchmark law. The Verlet skin is 0.1 mm (LAMMPS's
/// input uses 1 mm): in the settled bed the list is then rebuilt about 16 times in 20,000
/// steps and holds 17k instead of 23k candidates for 15k contacts. `run_bench_with` takes
/// another skin.
pub fn bench_world(bed: &Bed) -> Result<(DemWorld, StepParams), DemError> {
    let mut w = DemWorld::new();
    let mat = w.add_material(Material {
        density: 2600.0,
        kn: 3e8,
        ks: 3e8,
        friction: 0.7,
        damping_normal: 0.0,
        damping_shear: 0.0,
        gamma_n: 5000.0,
    })?;
    for &(c, r) in &bed.disks {
        w.add_disk(c, r, mat, 1.0, Motion::free())?;
    }
    let (x0, x1) = (bed.x[0], bed.x[1]);
    let h = bed.y[1] - bed.y[0];
    let ylo = bed.y[0] - h;
    let yhi = bed.y[1] + 10.0 * h;
    let pad = x1 - x0;
    for (p0, p1) in [
        ([0.0, ylo], [0.0, yhi]),
        ([x1, ylo], [x1, yhi]),
        ([x0 - pad, 0.0], [x1 + pad, 0.0]),
    ] {
        let id = w.add_wall(p0, p1, 3e8, 3e8, 0.7, [0.0, 0.0], WallMotion::Fixed)?;
        w.walls.gamma_n[id.0 as usize] = 5000.0;
    }
    let params = StepParams {
        dt: 1e-6,
        gravity: [0.0, -9.81],
        local_damping: 0.0,
        skin: 1e-4,
        coulomb_on_total: true,
        min_chunk: 1024,
        keep_contact_forces: false,
        freeze_below: None,
    };
    Ok((w, params))
}

/// What a benchmark run measured.
#[derive(Debug, Clone)]
pub struct BenchResult {
    /// Disks.
    pub n: usize,
    /// Steps.
    pub steps: u64,
    /// Wall-clock seconds of the stepping loop.
    pub seconds: f64,
    /// Translational kinetic energy after `ke_step` steps (J, as LAMMPS `compute ke`).
    pub ke: Option<f64>,
    /// Contacts (touching pairs) at the end.
    pub contacts: usize,
    /// Stage timers.
    pub timers: crate::pipeline::Timers,
}

impl BenchResult {
    /// Particle-steps per second.
    pub fn rate(&self) -> f64 {
        self.n as f64 * self.steps as f64 / self.seconds
    }
}

/// Runs `steps` steps of the bed; records the kinetic energy after `ke_step` steps.
pub fn run_bench(bed: &Bed, steps: u64, ke_step: u64) -> Result<BenchResult, DemError> {
    run_bench_with(bed, steps, ke_step, None)
}

/// [`run_bench`] with an optional Verlet skin (m).
pub fn run_bench_with(
    bed: &Bed,
    steps: u64,
    ke_step: u64,
    skin: Option<f64>,
) -> Result<BenchResult, DemError> {
    let (mut w, mut p) = bench_world(bed)?;
    if let Some(s) = skin {
        crate::world::positive("--skin", s)?;
        p.skin = s;
    }
    let mut pipe = DemPipeline::new();
    let mut ke = None;
    let t0 = Instant::now();
    for s in 1..=steps {
        pipe.step(&p, &mut w)?;
        if s == ke_step {
            ke = Some(w.translational_kinetic_energy());
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    crate::check_finite(&w)?;
    let d = &w.disks;
    let contacts = w
        .contacts
        .disk
        .iter()
        .filter(|c| {
            let (a, b) = (d.pos[c.i as usize], d.pos[c.j as usize]);
            let r = d.radius[c.i as usize] + d.radius[c.j as usize];
            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) < r * r
        })
        .count();
    Ok(BenchResult {
        n: w.disks.len(),
        steps,
        seconds,
        ke,
        contacts,
        timers: pipe.timers,
    })
}
