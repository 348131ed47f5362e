//! The FDM world: grid, per-zone state and properties, per-grid-point state, boundary
//! conditions and external forces, stepped by [`Model::step`] in named stages.
//!
//! State lives in flat arrays indexed by zone or grid point (`Vec<[f64; 2]>`, `Vec<f64>`), so the
//! hot loops stream memory and rayon can split them. The force assembly is a gather: each zone
//! writes its four corner forces into its own slot, then each grid point sums the corners it owns
//! in the fixed order of [`Grid::gp_corners`]. No two threads ever write the same number, and the
//! order of every floating-point sum is independent of the thread count, so results are identical
//! for any number of threads (tested in `tests/determinism.rs`).

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::kernel::{self, TriRate};
use crate::material::{mean_pressure, Elastic, MohrCoulomb, PressurePower, Stress};
use crate::mesh::Grid;
use crate::FdmError;

/// The stages of one step, in the order of the physics (ARCHITECTURE.md, "The step").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Stage {
    /// Velocities -> strain rates of the four triangles of each zone (mixed discretization).
    StrainRates,
    /// Strain rates -> stresses (Jaumann rotation in large strain, constitutive model).
    Stresses,
    /// Stresses -> corner forces -> grid-point forces (gather), plus gravity, external
    /// forces and boundary springs and dashpots.
    GridpointForces,
    /// Local (static) or Rayleigh mass-proportional damping forces.
    Damping,
    /// Newton's law: velocities, displacements, coordinates.
    Motion,
}

impl Stage {
    /// All stages in step order.
    pub const ALL: [Stage; 5] = [
        Stage::StrainRates,
        Stage::Stresses,
        Stage::GridpointForces,
        Stage::Damping,
        Stage::Motion,
    ];

    /// Name used in logs, benchmarks and progress output.
    pub fn name(self) -> &'static str {
        match self {
            Stage::StrainRates => "strain_rates",
            Stage::Stresses => "stresses",
            Stage::GridpointForces => "gridpoint_forces",
            Stage::Damping => "damping",
            Stage::Motion => "motion",
        }
    }
}

/// Accumulated wall time per stage.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Timers {
    /// Wall time per stage, in [`Stage::ALL`] order.
    pub stage: [Duration; 5],
    /// Steps timed.
    pub steps: u64,
    /// Wall time of the fused zone pass (strain rates, stresses and corner forces together) of
    /// [`Pipeline::Fused`]; the staged pipeline splits it over the first three stages.
    pub zone_pass: Duration,
}

impl Timers {
    fn add(&mut self, s: Stage, t: Instant) {
        self.stage[s as usize] += t.elapsed();
    }

    /// Total time over all stages.
    pub fn total(&self) -> Duration {
        self.stage.iter().sum::<Duration>() + self.zone_pass
    }
}

/// Damping of the grid-point equations of motion.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Damping {
    /// No damping.
    None,
    /// FLAC's local damping for static stages: each force component is reduced by
    /// `alpha |F| sign(v)` (FLAC default alpha = 0.8).
    Local {
        /// Damping coefficient (0.8 in FLAC).
        alpha: f64,
    },
    /// Rayleigh damping C = a M + b K (paper Eq. 11), explicit as in FLAC: the mass term is a
    /// grid-point force `-a m v`, the stiffness term a viscous stress `b D : e_rate` added to the
    /// stress that makes the forces (never accumulated).
    Rayleigh {
        /// Mass-proportional constant a = xi w (Eq. 12), 1/s.
        alpha: f64,
        /// Stiffness-proportional constant b = xi / w (Eq. 13), s.
        beta: f64,
    },
}

impl Damping {
    /// Rayleigh constants for damping ratio `xi` at frequency `f` Hz, paper Eq. (12)-(13).
    pub fn rayleigh(xi: f64, f: f64) -> Damping {
        let w = 2.0 * std::f64::consts::PI * f;
        Damping::Rayleigh {
            alpha: xi * w,
            beta: xi / w,
        }
    }
}

/// How a step is organised in passes over memory. Same arithmetic, same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Pipeline {
    /// One pass per [`Stage`], each timed: the reference, for profiling.
    Staged,
    /// Zone stages fused into one pass, damping and motion into another: fewer bytes moved.
    Fused,
}

/// Small strain (geometry of the reference grid) or large strain (coordinates updated every
/// step, stresses rotated with the Jaumann rate). The paper runs FLAC in large-strain mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StrainMode {
    /// Kernels use the reference coordinates.
    Small,
    /// Kernels use the current coordinates; Jaumann stress rotation.
    Large,
}

/// One grid point of a viscous-spring artificial boundary (Liu and Li 2005; paper Eq. 9-10),
/// already multiplied by the grid point's tributary length.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViscousGp {
    /// Grid point.
    pub gp: u32,
    /// Outward unit normal of the boundary.
    pub normal: [f64; 2],
    /// Normal spring, N/m per m: alpha_N G / R times the tributary length.
    pub kn: f64,
    /// Tangential spring: alpha_T G / R times the tributary length.
    pub kt: f64,
    /// Normal dashpot: rho c_p times the tributary length, N s/m per m.
    pub cn: f64,
    /// Tangential dashpot: rho c_s times the tributary length.
    pub ct: f64,
}

/// A material as the model uses it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Name from the scenario.
    pub name: String,
    /// Density, kg/m3.
    pub density: f64,
    /// Elastic constants (the initial ones for a pressure-dependent layer).
    pub elastic: Elastic,
    /// Poisson's ratio (kept when the modulus law changes E).
    pub poisson: f64,
    /// Mohr-Coulomb strength, or `None` for linear elasticity.
    pub plastic: Option<MohrCoulomb>,
    /// Paper Eq. (8) modulus law, applied after the geostatic stage.
    pub modulus_law: Option<PressurePower>,
}

/// A time-dependent force at one grid point: `force * f(t)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointLoad {
    /// Grid point.
    pub gp: u32,
    /// Force amplitude, N per metre out of plane.
    pub force: [f64; 2],
    /// Time function.
    pub time: TimeFn,
}

/// Time functions of loads.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum TimeFn {
    /// 1 for all t.
    Constant,
    /// 0 before `start`, 1 after.
    Step {
        /// Start time, s.
        start: f64,
    },
    /// Ramp from 0 at t = 0 to 1 at `duration`, then 1 (quasi-static loading).
    Ramp {
        /// Ramp duration, s.
        duration: f64,
    },
    /// sin(pi t / duration) for 0 <= t <= duration, else 0.
    HalfSine {
        /// Pulse duration, s.
        duration: f64,
    },
    /// Ricker wavelet (1 - 2 a) exp(-a), a = (pi f0 (t - t0))^2.
    Ricker {
        /// Central frequency, Hz.
        f0: f64,
        /// Time of the peak, s.
        t0: f64,
    },
}

impl TimeFn {
    /// Value at time t.
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            TimeFn::Constant => 1.0,
            TimeFn::Step { start } => {
                if t >= start {
                    1.0
                } else {
                    0.0
                }
            }
            TimeFn::Ramp { duration } => (t / duration).clamp(0.0, 1.0),
            TimeFn::HalfSine { duration } => {
                if (0.0..=duration).contains(&t) {
                    (std::f64::consts::PI * t / duration).sin()
                } else {
                    0.0
                }
            }
            TimeFn::Ricker { f0, t0 } => {
                let a = (std::f64::consts::PI * f0 * (t - t0)).powi(2);
                (1.0 - 2.0 * a) * (-a).exp()
            }
        }
    }
}

/// Coordinates and velocities of a list of grid points, in the list's order.
pub type GpState = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Fixity bits of a grid point.
pub const FIX_X: u8 = 1;
/// Fixity bit for y.
pub const FIX_Y: u8 = 2;

/// The FDM model: everything a step reads and writes.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Model {
    /// The grid (reference configuration, connectivity, groups).
    pub grid: Grid,
    /// Materials by index.
    pub materials: Vec<Material>,
    /// Elastic constants per zone.
    pub zone_elastic: Vec<Elastic>,
    /// Index into `plastic` per zone, or `u32::MAX` for elastic zones.
    pub zone_plastic: Vec<u32>,
    /// Mohr-Coulomb parameter sets.
    pub plastic: Vec<MohrCoulomb>,
    /// Triangle stresses per zone, overlay A then B.
    pub stress: Vec<[Stress; 4]>,
    /// Current grid-point coordinates, m.
    pub x: Vec<[f64; 2]>,
    /// Displacements since the last reset, m.
    pub u: Vec<[f64; 2]>,
    /// Velocities at the last half step, m/s.
    pub v: Vec<[f64; 2]>,
    /// Accelerations of the last step, m/s2.
    pub acc: Vec<[f64; 2]>,
    /// Unbalanced force of the last step before damping, N/m.
    pub force: Vec<[f64; 2]>,
    /// Lumped grid-point masses, kg/m.
    pub mass: Vec<f64>,
    /// Fixity bits (`FIX_X`, `FIX_Y`).
    pub fix: Vec<u8>,
    /// Velocity imposed on fixed components (zero unless set).
    pub fixed_velocity: Vec<[f64; 2]>,
    /// Constant applied forces (static reactions kept when a support becomes a viscous boundary,
    /// scenario forces), N/m.
    pub applied: Vec<[f64; 2]>,
    /// Forces set from outside every step (the coupling), N/m; part of the one external-force path.
    pub coupling: Vec<[f64; 2]>,
    /// Time-dependent point loads.
    pub loads: Vec<PointLoad>,
    /// Viscous-spring boundary grid points.
    pub viscous: Vec<ViscousGp>,
    /// Gravity vector, m/s2.
    pub gravity: [f64; 2],
    /// Damping in force.
    pub damping: Damping,
    /// Small or large strain.
    pub mode: StrainMode,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Stage timers.
    pub timers: Timers,
    /// Pass organisation of the step (default fused).
    pub pipeline: Pipeline,
    // scratch
    rates: Vec<[TriRate; 4]>,
    corner_f: Vec<[[f64; 2]; 4]>,
    load_f: Vec<(u32, [f64; 2])>,
    /// The fused pipeline zone by zone even where four elastic zones could go in lanes
    /// (`crate::lanes`, the same bits): for the tests that show it.
    #[serde(skip)]
    pub scalar_zones: bool,
}

impl Model {
    /// A model at rest, stress-free, with no boundary conditions.
    pub fn new(grid: Grid, materials: Vec<Material>) -> Model {
        let nz = grid.n_zones();
        let ng = grid.n_gp();
        let mut plastic = Vec::new();
        let mut mat_plastic = Vec::new();
        for m in &materials {
            if let Some(mc) = m.plastic {
                mat_plastic.push(plastic.len() as u32);
                plastic.push(mc);
            } else {
                mat_plastic.push(u32::MAX);
            }
        }
        let zone_elastic = grid
            .zone_material
            .iter()
            .map(|&m| materials[m as usize].elastic)
            .collect();
        let zone_plastic = grid
            .zone_material
            .iter()
            .map(|&m| mat_plastic[m as usize])
            .collect();
        let mut mass = vec![0.0; ng];
        for (z, c) in grid.zones.iter().enumerate() {
            let xc = c.map(|n| grid.x0[n as usize]);
            let rho = materials[grid.zone_material[z] as usize].density;
            let m = kernel::corner_masses(&xc, rho);
            for k in 0..4 {
                mass[c[k] as usize] += m[k];
            }
        }
        Model {
            x: grid.x0.clone(),
            grid,
            materials,
            zone_elastic,
            zone_plastic,
            plastic,
            stress: vec![[[0.0; 4]; 4]; nz],
            u: vec![[0.0; 2]; ng],
            v: vec![[0.0; 2]; ng],
            acc: vec![[0.0; 2]; ng],
            force: vec![[0.0; 2]; ng],
            mass,
            fix: vec![0; ng],
            fixed_velocity: vec![[0.0; 2]; ng],
            applied: vec![[0.0; 2]; ng],
            coupling: vec![[0.0; 2]; ng],
            loads: Vec::new(),
            viscous: Vec::new(),
            gravity: [0.0, 0.0],
            damping: Damping::None,
            mode: StrainMode::Small,
            time: 0.0,
            steps: 0,
            timers: Timers::default(),
            pipeline: Pipeline::Fused,
            rates: vec![[[0.0; 4]; 4]; nz],
            corner_f: vec![[[0.0; 2]; 4]; nz],
            load_f: Vec::new(),
            scalar_zones: false,
        }
    }

    /// Grid points of a named group.
    pub fn group(&self, name: &str) -> Result<&[u32], FdmError> {
        self.grid
            .groups
            .get(name)
            .map(|v| v.as_slice())
            .ok_or_else(|| FdmError::UnknownGroup(name.to_string()))
    }

    /// Fixes the components `bits` of every grid point of a group (zero velocity).
    pub fn fix_group(&mut self, name: &str, bits: u8) -> Result<(), FdmError> {
        let g = self.group(name)?.to_vec();
        for n in g {
            self.fix[n as usize] |= bits;
        }
        Ok(())
    }

    /// Sets the coupling forces (N per metre out of plane) of the listed grid points; they act
    /// from the next step on, through the same external-force path as loads and tractions, until
    /// set again. Other grid points keep their coupling force.
    pub fn apply_nodal_forces(&mut self, gps: &[u32], forces: &[[f64; 2]]) -> Result<(), FdmError> {
        if gps.len() != forces.len() {
            return Err(FdmError::Input(format!(
                "apply_nodal_forces: {} grid points but {} forces",
                gps.len(),
                forces.len()
            )));
        }
        for (&n, f) in gps.iter().zip(forces) {
            let slot = self
                .coupling
                .get_mut(n as usize)
                .ok_or_else(|| FdmError::Input(format!("grid point {n} does not exist")))?;
            if !(f[0].is_finite() && f[1].is_finite()) {
                return Err(FdmError::NonFinite {
                    what: format!("coupling force at grid point {n}"),
                    step: self.steps,
                });
            }
            *slot = *f;
        }
        Ok(())
    }

    /// Current coordinates and velocities of the listed grid points (what the coupling sends).
    pub fn gp_state(&self, gps: &[u32]) -> GpState {
        (
            gps.iter().map(|&n| self.x_current(n as usize)).collect(),
            gps.iter().map(|&n| self.v[n as usize]).collect(),
        )
    }

    /// Current coordinates and velocities of a named grid-point group, in the group's order
    /// (`top` runs in increasing x): what the coupling server sends to the DEM side every step.
    pub fn group_state(&self, name: &str) -> Result<GpState, FdmError> {
        let g = self.group(name)?;
        Ok(self.gp_state(g))
    }

    /// Current position of a grid point: the updated coordinates in large strain, reference plus
    /// displacement in small strain.
    pub fn x_current(&self, n: usize) -> [f64; 2] {
        match self.mode {
            StrainMode::Large => self.x[n],
            StrainMode::Small => [
                self.grid.x0[n][0] + self.u[n][0],
                self.grid.x0[n][1] + self.u[n][1],
            ],
        }
    }

    /// Adds a traction (Pa, force per unit length of boundary per metre out of plane) on the part of
    /// a boundary group with reference x (or y for the sides) in `range`, as point loads with the
    /// tributary lengths of the grid points.
    pub fn add_traction(
        &mut self,
        group: &str,
        range: [f64; 2],
        traction: [f64; 2],
        time: TimeFn,
    ) -> Result<usize, FdmError> {
        let g = self.group(group)?.to_vec();
        let along = if group == "left" || group == "right" {
            1
        } else {
            0
        };
        // restrict to the segment range: clip each boundary segment
        let mut contrib = vec![0.0; g.len()];
        for k in 0..g.len().saturating_sub(1) {
            let a = self.grid.x0[g[k] as usize][along];
            let b = self.grid.x0[g[k + 1] as usize][along];
            let lo = a.max(range[0]);
            let hi = b.min(range[1]);
            if hi > lo {
                // linear shape functions over the clipped part
                let len = b - a;
                let (s0, s1) = ((lo - a) / len, (hi - a) / len);
                let w1 = 0.5 * (s1 * s1 - s0 * s0);
                let w0 = (s1 - s0) - w1;
                contrib[k] += w0 * len;
                contrib[k + 1] += w1 * len;
            }
        }
        let mut count = 0;
        for (k, &n) in g.iter().enumerate() {
            if contrib[k] > 0.0 {
                self.loads.push(PointLoad {
                    gp: n,
                    force: [traction[0] * contrib[k], traction[1] * contrib[k]],
                    time,
                });
                count += 1;
            }
        }
        Ok(count)
    }

    /// FLAC's critical time step of the zones: min over zones of A / (c_p d_max), with A the zone
    /// area, d_max the longer diagonal and c_p = sqrt((K + 4G/3) / rho) (Itasca FLAC 7, Theory,
    /// eq. 1.57), on the current geometry.
    pub fn dt_zones(&self) -> f64 {
        let geom = self.geometry();
        self.grid
            .zones
            .par_iter()
            .enumerate()
            .map(|(z, c)| {
                let xc = c.map(|n| geom[n as usize]);
                let a = kernel::zone_area(&xc);
                let d1 = dist(xc[0], xc[2]);
                let d2 = dist(xc[1], xc[3]);
                let rho = self.materials[self.grid.zone_material[z] as usize].density;
                let cp = (self.zone_elastic[z].p_modulus() / rho).sqrt();
                a / (cp * d1.max(d2))
            })
            .reduce(|| f64::INFINITY, f64::min)
    }

    /// The stable time step of the whole model: the zone limit, reduced for stiffness- and
    /// mass-proportional Rayleigh damping and at every viscous-spring grid point. For a mode of
    /// circular frequency w and damping ratio xi, central differences are stable for
    /// dt <= (2 / w) (sqrt(1 + xi^2) - xi) (Belytschko and Hughes 1983). The zone limit defines
    /// w_max = 2 / dt_zones; Rayleigh gives xi = a / (2 w) + b w / 2 at w_max; a boundary grid point
    /// with mass m, spring k and dashpot c has w^2 = w_max^2 + k / m and xi = c / (2 m w).
    pub fn stable_dt(&self) -> f64 {
        let dtz = self.dt_zones();
        let wmax = 2.0 / dtz;
        let reduce = |w: f64, xi: f64| (2.0 / w) * ((1.0 + xi * xi).sqrt() - xi);
        let (a, b) = match self.damping {
            Damping::Rayleigh { alpha, beta } => (alpha, beta),
            _ => (0.0, 0.0),
        };
        let mut dt = reduce(wmax, a / (2.0 * wmax) + b * wmax / 2.0);
        // sum springs and dashpots per grid point (corner points sit on two boundaries)
        let mut per: std::collections::BTreeMap<u32, (f64, f64)> = Default::default();
        for vb in &self.viscous {
            let e = per.entry(vb.gp).or_insert((0.0, 0.0));
            e.0 += vb.kn.max(vb.kt);
            e.1 += vb.cn.max(vb.ct);
        }
        for (&n, &(k, c)) in &per {
            let m = self.mass[n as usize];
            let w = (wmax * wmax + k / m).sqrt();
            let xi = c / (2.0 * m * w) + a / (2.0 * w) + b * w / 2.0;
            dt = dt.min(reduce(w, xi));
        }
        dt
    }

    /// Checks a requested time step against [`Model::stable_dt`].
    pub fn check_dt(&self, dt: f64) -> Result<(), FdmError> {
        let limit = self.stable_dt();
        if !(dt > 0.0 && dt.is_finite()) || dt > limit {
            return Err(FdmError::TimeStep {
                requested: dt,
                limit,
            });
        }
        Ok(())
    }

    fn geometry(&self) -> &[[f64; 2]] {
        match self.mode {
            StrainMode::Small => &self.grid.x0,
            StrainMode::Large => &self.x,
        }
    }

    /// Advances by one step of `dt` (not checked against the stable limit here: callers use
    /// [`Model::check_dt`] once, when the step is chosen). Runs the [`Pipeline`] in force; both give
    /// the same bits.
    pub fn step(&mut self, dt: f64) {
        match self.pipeline {
            Pipeline::Staged => self.step_staged(dt),
            Pipeline::Fused => self.step_fused(dt),
        }
        self.timers.steps += 1;
        self.time += dt;
        self.steps += 1;
    }

    fn beta(&self) -> Option<f64> {
        match self.damping {
            Damping::Rayleigh { beta, .. } if beta > 0.0 => Some(beta),
            _ => None,
        }
    }

    /// One step as five passes, one per [`Stage`], each timed.
    fn step_staged(&mut self, dt: f64) {
        let large = self.mode == StrainMode::Large;
        // ---- strain_rates
        let t0 = Instant::now();
        {
            let geom: &[[f64; 2]] = if large { &self.x } else { &self.grid.x0 };
            let zones = &self.grid.zones;
            let v = &self.v;
            self.rates
                .par_iter_mut()
                .with_min_len(ZONE_CHUNK)
                .enumerate()
                .for_each(|(z, r)| {
                    let c = zones[z];
                    let xc = c.map(|n| geom[n as usize]);
                    let vc = c.map(|n| v[n as usize]);
                    *r = kernel::strain_rates(&xc, &vc);
                });
        }
        self.timers.add(Stage::StrainRates, t0);
        // ---- stresses
        let t0 = Instant::now();
        {
            let rates = &self.rates;
            let el = &self.zone_elastic;
            let zp = &self.zone_plastic;
            let pl = &self.plastic;
            self.stress
                .par_iter_mut()
                .with_min_len(ZONE_CHUNK)
                .enumerate()
                .for_each(|(z, s)| {
                    let mc = pl.get(zp[z] as usize);
                    let h = el[z].hooke();
                    for t in 0..4 {
                        kernel::update_stress(&mut s[t], &rates[z][t], dt, &h, &el[z], mc, large);
                    }
                });
        }
        self.timers.add(Stage::Stresses, t0);
        // ---- gridpoint_forces
        let t0 = Instant::now();
        {
            let geom: &[[f64; 2]] = if large { &self.x } else { &self.grid.x0 };
            let zones = &self.grid.zones;
            let stress = &self.stress;
            let rates = &self.rates;
            let el = &self.zone_elastic;
            let beta = self.beta();
            self.corner_f
                .par_iter_mut()
                .with_min_len(ZONE_CHUNK)
                .enumerate()
                .for_each(|(z, f)| {
                    let c = zones[z];
                    let xc = c.map(|n| geom[n as usize]);
                    let h = el[z].hooke();
                    *f = kernel::corner_forces(&xc, &stress[z], beta.map(|b| (&rates[z], b, &h)));
                });
        }
        self.gather_forces();
        self.timers.add(Stage::GridpointForces, t0);
        // ---- damping
        let t0 = Instant::now();
        {
            let damping = self.damping;
            let v = &self.v;
            let mass = &self.mass;
            self.acc
                .par_iter_mut()
                .with_min_len(GP_CHUNK)
                .zip(self.force.par_iter())
                .enumerate()
                .for_each(|(n, (a, f))| {
                    // `acc` holds the damped force until the motion stage
                    *a = damped(damping, f, &v[n], mass[n]);
                });
        }
        self.timers.add(Stage::Damping, t0);
        // ---- motion
        let t0 = Instant::now();
        {
            let mass = &self.mass;
            let fix = &self.fix;
            let fv = &self.fixed_velocity;
            self.v
                .par_iter_mut()
                .with_min_len(GP_CHUNK)
                .zip(self.acc.par_iter_mut())
                .zip(self.u.par_iter_mut().zip(self.x.par_iter_mut()))
                .enumerate()
                .for_each(|(n, ((v, a), (u, x)))| {
                    let d = *a;
                    motion(d, mass[n], fix[n], &fv[n], dt, large, v, a, u, x);
                });
        }
        self.timers.add(Stage::Motion, t0);
    }

    /// One step as three passes: zones (strain rates, stresses and corner forces of a zone while its
    /// data is in cache), the grid-point gather, and grid points (damping and motion). Same
    /// arithmetic in the same order as [`Model::step_staged`], so the same bits (tested); the zone
    /// pass is timed as a whole (`Timers::zone_pass`), the gather under `gridpoint_forces`, the last
    /// pass under `motion`.
    fn step_fused(&mut self, dt: f64) {
        let large = self.mode == StrainMode::Large;
        let t0 = Instant::now();
        {
            let zp = ZonePass {
                geom: if large { &self.x } else { &self.grid.x0 },
                zones: &self.grid.zones,
                v: &self.v,
                el: &self.zone_elastic,
                zp: &self.zone_plastic,
                pl: &self.plastic,
                beta: self.beta(),
                dt,
                large,
            };
            if !self.scalar_zones && crate::lanes::avx2() {
                // four zones at a time (crate::lanes): the same bits
                self.stress
                    .par_chunks_mut(4)
                    .zip(self.corner_f.par_chunks_mut(4))
                    .with_min_len(ZONE_CHUNK / 4)
                    .enumerate()
                    .for_each(|(g, (s, f))| zp.group(4 * g, s, f));
            } else {
                self.stress
                    .par_iter_mut()
                    .with_min_len(ZONE_CHUNK)
                    .zip(self.corner_f.par_iter_mut())
                    .enumerate()
                    .for_each(|(z, (s, f))| zp.zone(z, s, f));
            }
        }
        self.timers.zone_pass += t0.elapsed();
        let t0 = Instant::now();
        self.gather_forces();
        self.timers.add(Stage::GridpointForces, t0);
        let t0 = Instant::now();
        {
            let damping = self.damping;
            let mass = &self.mass;
            let fix = &self.fix;
            let fv = &self.fixed_velocity;
            let force = &self.force;
            self.v
                .par_iter_mut()
                .with_min_len(GP_CHUNK)
                .zip(self.acc.par_iter_mut())
                .zip(self.u.par_iter_mut().zip(self.x.par_iter_mut()))
                .enumerate()
                .for_each(|(n, ((v, a), (u, x)))| {
                    let d = damped(damping, &force[n], v, mass[n]);
                    motion(d, mass[n], fix[n], &fv[n], dt, large, v, a, u, x);
                });
        }
        self.timers.add(Stage::Motion, t0);
    }

    /// Grid-point forces: the fixed-order gather of corner forces, gravity, the external forces
    /// (applied, coupling, loads at the current time) and the viscous-spring boundary.
    fn gather_forces(&mut self) {
        self.load_f.clear();
        let t_now = self.time;
        for l in &self.loads {
            let s = l.time.at(t_now);
            self.load_f.push((l.gp, [l.force[0] * s, l.force[1] * s]));
        }
        let off = &self.grid.gp_corner_offsets;
        let corners = &self.grid.gp_corners;
        let cf = &self.corner_f;
        let mass = &self.mass;
        let g = self.gravity;
        let applied = &self.applied;
        let coupling = &self.coupling;
        self.force
            .par_iter_mut()
            .with_min_len(GP_CHUNK)
            .enumerate()
            .for_each(|(n, f)| {
                let mut s = [0.0; 2];
                for &e in &corners[off[n] as usize..off[n + 1] as usize] {
                    let c = cf[(e >> 2) as usize][(e & 3) as usize];
                    s[0] += c[0];
                    s[1] += c[1];
                }
                s[0] += mass[n] * g[0] + applied[n][0] + coupling[n][0];
                s[1] += mass[n] * g[1] + applied[n][1] + coupling[n][1];
                *f = s;
            });
        for &(n, lf) in &self.load_f {
            self.force[n as usize][0] += lf[0];
            self.force[n as usize][1] += lf[1];
        }
        for vb in &self.viscous {
            let n = vb.gp as usize;
            let nn = vb.normal;
            let tt = [-nn[1], nn[0]];
            let (u, v) = (self.u[n], self.v[n]);
            let un = u[0] * nn[0] + u[1] * nn[1];
            let ut = u[0] * tt[0] + u[1] * tt[1];
            let vn = v[0] * nn[0] + v[1] * nn[1];
            let vt = v[0] * tt[0] + v[1] * tt[1];
            let fnn = -vb.kn * un - vb.cn * vn;
            let ftt = -vb.kt * ut - vb.ct * vt;
            self.force[n][0] += fnn * nn[0] + ftt * tt[0];
            self.force[n][1] += fnn * nn[1] + ftt * tt[1];
        }
    }

    /// FLAC's unbalanced-force ratio of the last step: the largest unbalanced force at a free
    /// grid-point component over the mean representative internal force, the latter being the sum
    /// of the magnitudes of the zone corner forces a grid point receives (Itasca FLAC 7, "ratio").
    pub fn unbalanced_ratio(&self) -> f64 {
        let fix = &self.fix;
        let fmax = self
            .force
            .par_iter()
            .enumerate()
            .map(|(n, f)| {
                let mut m: f64 = 0.0;
                for i in 0..2 {
                    if fix[n] & (1 << i) == 0 {
                        m = m.max(f[i].abs());
                    }
                }
                m
            })
            .reduce(|| 0.0, f64::max);
        // serial sum: deterministic and cheap next to a step
        let off = &self.grid.gp_corner_offsets;
        let mut total = 0.0;
        for n in 0..self.grid.n_gp() {
            for &e in &self.grid.gp_corners[off[n] as usize..off[n + 1] as usize] {
                let c = self.corner_f[(e >> 2) as usize][(e & 3) as usize];
                total += (c[0] * c[0] + c[1] * c[1]).sqrt();
            }
        }
        let mean = total / self.grid.n_gp() as f64;
        if mean > 0.0 {
            fmax / mean
        } else if fmax == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }

    /// Time step for a static stage with local damping `alpha`: 0.9 of the stable limit divided by
    /// sqrt(1 + alpha). Local damping multiplies a force that opposes the velocity by (1 + alpha), which
    /// acts like a stiffness (1 + alpha) times larger on the decelerating half of each oscillation and
    /// lowers the stable step by sqrt(1 + alpha) (seen: the paper's block, zones of aspect ratio 2,
    /// diverged at 0.9 of the limit with alpha = 0.8).
    pub fn static_dt(&self, alpha: f64) -> f64 {
        0.9 * self.stable_dt() / (1.0 + alpha).sqrt()
    }

    /// Static stage (FLAC's "solve"): local damping, steps of `dt` until the unbalanced-force ratio
    /// falls below `tol` (checked every 10 steps) or `max_steps` pass. Returns the steps taken.
    /// The damping in force before the call is restored after it.
    pub fn solve_static(
        &mut self,
        dt: f64,
        alpha: f64,
        tol: f64,
        max_steps: u64,
    ) -> Result<u64, FdmError> {
        let saved = self.damping;
        self.damping = Damping::Local { alpha };
        let mut k = 0;
        let res = loop {
            self.step(dt);
            k += 1;
            if k % 10 == 0 {
                let r = self.unbalanced_ratio();
                if !r.is_finite() {
                    break Err(FdmError::NonFinite {
                        what: "unbalanced force in the static stage".into(),
                        step: self.steps,
                    });
                }
                if r < tol {
                    break Ok(k);
                }
            }
            if k >= max_steps {
                break Err(FdmError::NotConverged {
                    steps: k,
                    ratio: self.unbalanced_ratio(),
                    tol,
                });
            }
        };
        self.damping = saved;
        res
    }

    /// Ends a static stage: displacements, velocities and accelerations to zero, time to zero,
    /// coordinates back to the reference grid plus nothing (the equilibrium displacements of a
    /// geostatic stage are not physical and FLAC users reset them before the dynamic stage).
    pub fn reset_motion(&mut self) {
        self.u.iter_mut().for_each(|u| *u = [0.0; 2]);
        self.v.iter_mut().for_each(|v| *v = [0.0; 2]);
        self.acc.iter_mut().for_each(|a| *a = [0.0; 2]);
        self.time = 0.0;
    }

    /// Replaces the fixed components of the listed grid points by their reaction forces (so the
    /// static equilibrium is kept) and frees them: what FLAC users do before putting a viscous
    /// boundary where the static stage had supports.
    pub fn free_with_reactions(&mut self, gps: &[u32], bits: u8) {
        for &n in gps {
            let n = n as usize;
            for i in 0..2 {
                if bits & (1 << i) != 0 && self.fix[n] & (1 << i) != 0 {
                    self.applied[n][i] -= self.force[n][i];
                    self.fix[n] &= !(1 << i);
                }
            }
        }
    }

    /// Adds Liu and Li's viscous-spring boundary (paper Eq. 9-10) on a boundary group with outward
    /// normal `normal`: K = alpha G / R, C = rho c per unit area, times the tributary length of each
    /// grid point, with G, rho, c_p, c_s of the zone next to the grid point.
    pub fn add_viscous_boundary(
        &mut self,
        group: &str,
        normal: [f64; 2],
        alpha_n: f64,
        alpha_t: f64,
        r: f64,
    ) -> Result<(), FdmError> {
        let g = self.group(group)?.to_vec();
        let trib = self.grid.tributary_lengths(&g);
        for (k, &n) in g.iter().enumerate() {
            // the first zone that owns this grid point
            let e = self.grid.gp_corners[self.grid.gp_corner_offsets[n as usize] as usize];
            let z = (e >> 2) as usize;
            let el = self.zone_elastic[z];
            let rho = self.materials[self.grid.zone_material[z] as usize].density;
            let cp = (el.p_modulus() / rho).sqrt();
            let cs = (el.g / rho).sqrt();
            let l = trib[k];
            self.viscous.push(ViscousGp {
                gp: n,
                normal,
                kn: if r.is_finite() {
                    alpha_n * el.g / r * l
                } else {
                    0.0
                },
                kt: if r.is_finite() {
                    alpha_t * el.g / r * l
                } else {
                    0.0
                },
                cn: rho * cp * l,
                ct: rho * cs * l,
            });
        }
        Ok(())
    }

    /// Area-weighted stress of zone `z`.
    pub fn zone_stress(&self, z: usize) -> Stress {
        let c = self.grid.zones[z];
        let xc = c.map(|n| self.geometry()[n as usize]);
        kernel::zone_stress(&xc, &self.stress[z])
    }

    /// Applies paper Eq. (8) to every layer that has a modulus law: E0 from the mean pressure at the
    /// top of the layer, `p_top(material)`, then E = E0 (p/p0)^n per zone from the zone's mean
    /// pressure; Poisson's ratio is kept. Returns (material index, E0) for each law applied.
    pub fn apply_modulus_laws(&mut self, p_top: impl Fn(usize) -> f64) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        for (mi, m) in self.materials.iter().enumerate() {
            if let Some(law) = m.modulus_law {
                out.push((mi, law.e0(p_top(mi))));
            }
        }
        for &(mi, e0) in &out {
            let m = &self.materials[mi];
            let law = m.modulus_law.expect("law present");
            let nu = m.poisson;
            for z in 0..self.grid.n_zones() {
                if self.grid.zone_material[z] as usize == mi {
                    let p = mean_pressure(&self.zone_stress(z));
                    self.zone_elastic[z] = Elastic::from_young(law.modulus(e0, p), nu);
                }
            }
        }
        out
    }

    /// Checks that the grid-point state is finite; names the first bad grid point.
    pub fn check_finite(&self) -> Result<(), FdmError> {
        let bad = self
            .v
            .par_iter()
            .position_first(|v| !(v[0].is_finite() && v[1].is_finite()));
        match bad {
            Some(n) => Err(FdmError::NonFinite {
                what: format!("velocity of grid point {n} at {:?}", self.grid.x0[n]),
                step: self.steps,
            }),
            None => Ok(()),
        }
    }

    /// Kinetic energy, J per metre (serial sum: deterministic).
    pub fn kinetic_energy(&self) -> f64 {
        self.v
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * (v[0] * v[0] + v[1] * v[1]))
            .sum()
    }
}

/// What the fused zone pass reads: geometry, velocities and the zones' materials.
struct ZonePass<'a> {
    geom: &'a [[f64; 2]],
    zones: &'a [[u32; 4]],
    v: &'a [[f64; 2]],
    el: &'a [Elastic],
    zp: &'a [u32],
    pl: &'a [MohrCoulomb],
    beta: Option<f64>,
    dt: f64,
    large: bool,
}

impl ZonePass<'_> {
    /// Strain rates, stresses and corner forces of zone `z`.
    #[inline(always)]
    fn zone(&self, z: usize, s: &mut [Stress; 4], f: &mut [[f64; 2]; 4]) {
        let c = self.zones[z];
        let xc = c.map(|n| self.geom[n as usize]);
        let vc = c.map(|n| self.v[n as usize]);
        let r = kernel::strain_rates(&xc, &vc);
        let mc = self.pl.get(self.zp[z] as usize);
        let el = &self.el[z];
        let h = el.hooke();
        for t in 0..4 {
            kernel::update_stress(&mut s[t], &r[t], self.dt, &h, el, mc, self.large);
        }
        // in large strain the forces use the same (start-of-step) geometry as the rates;
        // recomputing it from the corner coordinates in registers costs fewer instructions
        // than keeping it (callgrind: 1002 against 1045 per zone-step)
        *f = kernel::corner_forces(&xc, s, self.beta.map(|b| (&r, b, &h)));
    }

    /// Zones `z0..z0 + s.len()`: four elastic zones in lanes, any other group zone by zone.
    fn group(&self, z0: usize, s: &mut [[Stress; 4]], f: &mut [[[f64; 2]; 4]]) {
        let n = s.len();
        let elastic = (z0..z0 + n).all(|z| self.pl.get(self.zp[z] as usize).is_none());
        if n == 4 && elastic {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: groups are only formed when `lanes::avx2()` found AVX2 on this processor
            unsafe {
                self.group_avx2(z0, s, f);
                return;
            }
        }
        for (k, (s, f)) in s.iter_mut().zip(f.iter_mut()).enumerate() {
            self.zone(z0 + k, s, f);
        }
    }

    /// Four elastic zones at once, compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn group_avx2(&self, z0: usize, s: &mut [[Stress; 4]], f: &mut [[[f64; 2]; 4]]) {
        use crate::lanes;
        let zones = &self.zones[z0..z0 + 4];
        let xc = lanes::gather(zones, self.geom);
        let vc = lanes::gather(zones, self.v);
        let h = lanes::HookeL::new([0, 1, 2, 3].map(|k| self.el[z0 + k].hooke()));
        let mut sl = lanes::stresses_in(s);
        let fl = lanes::zone_group(&xc, &vc, &mut sl, &h, self.dt, self.beta, self.large);
        lanes::stresses_out(&sl, s);
        lanes::forces_out(&fl, f);
    }
}

/// Zones per rayon task: big enough to amortise scheduling, small enough to balance 2 threads.
const ZONE_CHUNK: usize = 512;
/// Grid points per rayon task.
const GP_CHUNK: usize = 1024;

/// The force after damping (local: `F - alpha |F| sign(v)` per component; Rayleigh: `F - a m v`).
#[inline(always)]
fn damped(damping: Damping, f: &[f64; 2], v: &[f64; 2], m: f64) -> [f64; 2] {
    match damping {
        Damping::None => *f,
        Damping::Local { alpha } => [
            f[0] - alpha * f[0].abs() * sign(v[0]),
            f[1] - alpha * f[1].abs() * sign(v[1]),
        ],
        Damping::Rayleigh { alpha, .. } => [f[0] - alpha * m * v[0], f[1] - alpha * m * v[1]],
    }
}

/// Newton's law at one grid point: fixed components take their prescribed velocity.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn motion(
    d: [f64; 2],
    m: f64,
    fix: u8,
    fv: &[f64; 2],
    dt: f64,
    large: bool,
    v: &mut [f64; 2],
    a: &mut [f64; 2],
    u: &mut [f64; 2],
    x: &mut [f64; 2],
) {
    let inv = 1.0 / m;
    for i in 0..2 {
        if fix & (1 << i) != 0 {
            a[i] = 0.0;
            v[i] = fv[i];
        } else {
            a[i] = d[i] * inv;
            v[i] += a[i] * dt;
        }
        u[i] += v[i] * dt;
        if large {
            x[i] += v[i] * dt;
        }
    }
}

#[inline(always)]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
