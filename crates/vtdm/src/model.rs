//! The coupled vehicle-track model (Zhai and Sun 1994; Zhai, Wang and Cai 2009): a 10-DOF
//! half vehicle on one rail, the rail an Euler-Bernoulli beam by modal superposition, discrete
//! pads, half-sleeper masses, ballast masses with shear coupling, subgrade springs and dampers,
//! and nonlinear Hertz contact.
//!
//! Conventions: vertical displacements `z` are downward positive (Zhai's convention; outputs
//! flip to the project's upward `uy`), pitch angles positive nose down, x along the track in the
//! direction of travel. The state is one flat vector:
//! `[q_1..q_N | z_s,1..z_s,ns | z_b,1..z_b,ns | z_c, beta_c, z_t1, beta_t1, z_t2, beta_t2, z_w1..z_w4]`,
//! rail modal coordinates first. Track displacements are measured from the track's equilibrium
//! under its own weight; the vehicle carries gravity.
//!
//! Rail (Zhai 2009, Eq. 2.40): with mass-normalised modes Z_k(x) = sqrt(2/(m l)) sin(k pi x / l),
//! q_k'' + (EI/m)(k pi / l)^4 q_k = sum_j P_j Z_k(x_j) - sum_i F_pad,i Z_k(x_i).

use crate::contact::{hertz_compression, hertz_constant, hertz_force};
use crate::defect::{Defect, Layer};
use crate::error::{Result, VtdmError};
use crate::irregularity::RailProfile;
use crate::params::{TrackParams, VehicleParams};
use crate::pyramid::pyramid;
use std::f64::consts::PI;

/// Number of vehicle degrees of freedom (half vehicle).
pub const VEHICLE_DOFS: usize = 10;
/// Largest model (degrees of freedom) accepted: the static solve is dense, 3000^2 x 8 B = 72 MB
/// per matrix; about 450 m of rail at the default mode density.
pub const MAX_DOFS: usize = 3000;
/// Index of wheel 1's DOF within the vehicle block.
pub const WHEEL0: usize = 6;

/// Per-sleeper track properties (each half sleeper carries its own values).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sleepers {
    pub x: Vec<f64>,
    pub mass: Vec<f64>,
    pub pad_k: Vec<f64>,
    pub pad_c: Vec<f64>,
    pub ballast_mass: Vec<f64>,
    pub ballast_k: Vec<f64>,
    pub ballast_c: Vec<f64>,
    pub subgrade_k: Vec<f64>,
    pub subgrade_c: Vec<f64>,
    /// Gap between sleeper and ballast (hanging sleeper), m; 0 = bonded linear support.
    pub gap: Vec<f64>,
}

impl Sleepers {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Index of the sleeper nearest `x`.
    pub fn nearest(&self, x: f64) -> usize {
        let mut best = 0;
        for (i, &xi) in self.x.iter().enumerate() {
            if (xi - x).abs() < (self.x[best] - x).abs() {
                best = i;
            }
        }
        best
    }
}

/// Override of one sleeper's properties (scenario `[[sleepers]]`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SleeperOverride {
    pub index: usize,
    pub mass: Option<f64>,
    pub pad_stiffness: Option<f64>,
    pub pad_damping: Option<f64>,
    pub ballast_mass: Option<f64>,
    pub ballast_stiffness: Option<f64>,
    pub ballast_damping: Option<f64>,
    pub subgrade_stiffness: Option<f64>,
    pub subgrade_damping: Option<f64>,
}

/// One suspension spring-damper between two points of the vehicle (or vehicle and ground).
#[derive(Debug, Clone, Copy)]
struct Spring {
    /// (z dof, pitch dof, offset) of the upper body; the point moves by z + offset beta.
    up: (usize, Option<usize>, f64),
    low: (usize, Option<usize>, f64),
    k: f64,
    c: f64,
}

/// Everything the model is made of; built once, read by the integrators.
#[derive(Debug, Clone)]
pub struct Model {
    pub vehicle: VehicleParams,
    pub track: TrackParams,
    pub sleepers: Sleepers,
    pub defects: Vec<Defect>,
    pub profile: RailProfile,
    /// Rail model length l, m.
    pub length: f64,
    pub n_modes: usize,
    /// omega_k^2 = (EI/m)(k pi/l)^4.
    pub omega2: Vec<f64>,
    /// k pi / l.
    pub wavenumber: Vec<f64>,
    /// sqrt(2 / (m l)).
    pub zscale: f64,
    /// Z_k(x_i) for sleeper i, mode k: row-major `phi[i * n_modes + k]`.
    pub phi: Vec<f64>,
    /// Vehicle speed, m/s.
    pub speed: f64,
    /// Car-centre position at t = 0, m.
    pub car_start: f64,
    /// Hertz constant G.
    pub hertz_g: f64,
    vmass: [f64; VEHICLE_DOFS],
    springs: [Spring; 6],
    /// Shear stiffness and damping between neighbouring ballast masses (0 when switched off).
    pub shear_k: f64,
    pub shear_c: f64,
}

/// Reusable working memory for force evaluation (no allocation in the time loop).
#[derive(Debug, Clone)]
pub struct Scratch {
    pub rail_z_s: Vec<f64>,
    pub rail_v_s: Vec<f64>,
    pub pad_force: Vec<f64>,
    pub ballast_force: Vec<f64>,
    pub subgrade_force: Vec<f64>,
    /// sin(k pi x_j / l) for wheel j, mode k: `wheel_sin[j * n_modes + k]`.
    pub wheel_sin: Vec<f64>,
    pub contact: [f64; 4],
    pub wheel_x: [f64; 4],
    pub elevation: [f64; 4],
}

impl Model {
    /// Builds the model. `speed` m/s, `car_start` the car-centre x at t = 0.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vehicle: VehicleParams,
        track: TrackParams,
        overrides: &[SleeperOverride],
        defects: Vec<Defect>,
        profile: RailProfile,
        speed: f64,
        car_start: f64,
    ) -> Result<Model> {
        vehicle.validate("vehicle")?;
        track.validate("track")?;
        if track.sleeper_count == 0 {
            return Err(VtdmError::invalid(
                "track.sleeper_count",
                0,
                "must be set (>= 10) when building a model directly",
            ));
        }
        let ns = track.sleeper_count;
        let length = ns as f64 * track.sleeper_spacing;
        let n_modes = if track.mode_count > 0 {
            track.mode_count
        } else {
            (length / track.mode_half_wavelength).ceil() as usize
        };
        // the static initialisation (and Newmark) use dense matrices of n_dofs^2 entries
        let nd = n_modes + 2 * ns + VEHICLE_DOFS;
        if nd > MAX_DOFS {
            return Err(VtdmError::invalid(
                "track.sleeper_count",
                ns,
                &format!(
                    "model too large: {n_modes} modes + 2 x {ns} sleepers + 10 = {nd} dofs > {MAX_DOFS} \
                     (dense static solve); shorten the run or raise track.mode_half_wavelength"
                ),
            ));
        }
        let py = pyramid(&track);
        let mb = track.ballast_mass.unwrap_or(py.ballast_mass);
        let kb = track.ballast_stiffness.unwrap_or(py.ballast_stiffness);
        let kf = track.subgrade_stiffness.unwrap_or(py.subgrade_stiffness);
        let mut s = Sleepers::uniform(&track, mb, kb, kf);
        apply_overrides(&mut s, overrides)?;
        apply_defects(&mut s, &defects, length, vehicle.wheel_radius)?;
        let ei = track.rail_youngs_modulus * track.rail_inertia;
        let m = track.rail_mass;
        let zscale = (2.0 / (m * length)).sqrt();
        let wavenumber: Vec<f64> = (1..=n_modes).map(|k| k as f64 * PI / length).collect();
        let omega2: Vec<f64> = wavenumber.iter().map(|b| ei / m * b.powi(4)).collect();
        let mut phi = vec![0.0; ns * n_modes];
        for i in 0..ns {
            for k in 0..n_modes {
                phi[i * n_modes + k] = zscale * (wavenumber[k] * s.x[i]).sin();
            }
        }
        let vmass = vehicle_masses(&vehicle);
        let springs = suspension(&vehicle);
        let (shear_k, shear_c) = if track.shear_coupling {
            (track.shear_stiffness, track.shear_damping)
        } else {
            (0.0, 0.0)
        };
        let hertz_g = hertz_constant(vehicle.wheel_radius);
        let model = Model {
            vehicle,
            track,
            sleepers: s,
            defects,
            profile,
            length,
            n_modes,
            omega2,
            wavenumber,
            zscale,
            phi,
            speed,
            car_start,
            hertz_g,
            vmass,
            springs,
            shear_k,
            shear_c,
        };
        crate::error::check_range("run.speed", speed, 0.0, 150.0)?;
        Ok(model)
    }

    pub fn n_sleepers(&self) -> usize {
        self.sleepers.len()
    }
    /// Total number of degrees of freedom.
    pub fn n_dofs(&self) -> usize {
        self.n_modes + 2 * self.n_sleepers() + VEHICLE_DOFS
    }
    /// Index of the first vehicle DOF.
    pub fn vehicle_offset(&self) -> usize {
        self.n_modes + 2 * self.n_sleepers()
    }
    /// Diagonal of the mass matrix (modal masses are 1).
    pub fn mass_diagonal(&self) -> Vec<f64> {
        let mut m = vec![1.0; self.n_modes];
        m.extend_from_slice(&self.sleepers.mass);
        m.extend_from_slice(&self.sleepers.ballast_mass);
        m.extend_from_slice(&self.vmass);
        m
    }

    /// Wheel positions at time t, m.
    #[inline]
    pub fn wheel_positions(&self, t: f64) -> [f64; 4] {
        let xc = self.car_start + self.speed * t;
        let o = self.vehicle.wheel_offsets();
        [xc + o[0], xc + o[1], xc + o[2], xc + o[3]]
    }

    /// Effective rail-top elevation under wheel `j` at x (profile, rail defects, wheel flats).
    #[inline]
    pub fn wheel_elevation(&self, j: usize, x: f64) -> f64 {
        let travelled = x - (self.car_start + self.vehicle.wheel_offsets()[j]);
        let mut e = self.profile.elevation(x, travelled);
        for d in &self.defects {
            e += d.rail_elevation(x) + d.wheel_elevation(j, x, self.vehicle.wheel_radius);
        }
        e
    }

    pub fn scratch(&self) -> Scratch {
        let ns = self.n_sleepers();
        Scratch {
            rail_z_s: vec![0.0; ns],
            rail_v_s: vec![0.0; ns],
            pad_force: vec![0.0; ns],
            ballast_force: vec![0.0; ns],
            subgrade_force: vec![0.0; ns],
            wheel_sin: vec![0.0; 4 * self.n_modes],
            contact: [0.0; 4],
            wheel_x: [0.0; 4],
            elevation: [0.0; 4],
        }
    }

    /// Fills `out[k] = sin(k' pi x / l)`, k' = k + 1, by the Chebyshev recurrence
    /// sin((k+1)t) = 2 cos t sin(kt) - sin((k-1)t), re-seeded every 64 modes to bound round-off.
    #[inline]
    pub fn mode_sines(&self, x: f64, out: &mut [f64]) {
        let th = PI * x / self.length;
        let c2 = 2.0 * th.cos();
        let (mut s0, mut s1) = (0.0, th.sin());
        for (k, o) in out.iter_mut().enumerate() {
            if k % 64 == 63 {
                s1 = ((k + 1) as f64 * th).sin();
                s0 = (k as f64 * th).sin();
            }
            *o = s1;
            let s2 = c2 * s1 - s0;
            s0 = s1;
            s1 = s2;
        }
    }

    /// Contact forces for the state (rail modal coordinates `q`, wheel displacements) at time t.
    /// Fills `sc.wheel_sin`, `sc.wheel_x`, `sc.elevation`, `sc.contact`.
    #[inline]
    pub fn contact_forces(&self, t: f64, x: &[f64], sc: &mut Scratch) {
        let n = self.n_modes;
        let vo = self.vehicle_offset();
        let q = &x[..n];
        sc.wheel_x = self.wheel_positions(t);
        for j in 0..4 {
            let xj = sc.wheel_x[j];
            let sines = &mut sc.wheel_sin[j * n..(j + 1) * n];
            self.mode_sines(xj, sines);
            let zr = self.zscale * dot(sines, q);
            let e = self.wheel_elevation(j, xj);
            sc.elevation[j] = e;
            let dz = x[vo + WHEEL0 + j] - zr + e;
            sc.contact[j] = hertz_force(dz, self.hertz_g);
        }
    }

    /// Accelerations `a` for state (x, v) at time t (explicit integrators). Allocation free.
    pub fn accelerations(&self, t: f64, x: &[f64], v: &[f64], a: &mut [f64], sc: &mut Scratch) {
        let n = self.n_modes;
        let ns = self.n_sleepers();
        let s = &self.sleepers;
        let (q, rest) = x.split_at(n);
        let (zs, rest) = rest.split_at(ns);
        let (zb, zv) = rest.split_at(ns);
        let (qd, rest) = v.split_at(n);
        let (vs, rest) = rest.split_at(ns);
        let (vb, vv) = rest.split_at(ns);
        // 1-2. per sleeper: rail displacement and velocity under it (two dot products over the
        // modes), then pad, ballast and subgrade forces (downward on the lower body positive)
        let (aq, rest) = a.split_at_mut(n);
        let (as_, rest) = rest.split_at_mut(ns);
        let (ab, av) = rest.split_at_mut(ns);
        for k in 0..n {
            aq[k] = -self.omega2[k] * q[k];
        }
        for i in 0..ns {
            let row = &self.phi[i * n..(i + 1) * n];
            let (z, w) = dot2(row, q, qd);
            sc.rail_z_s[i] = z;
            sc.rail_v_s[i] = w;
            let fp = s.pad_k[i] * (z - zs[i]) + s.pad_c[i] * (w - vs[i]);
            sc.pad_force[i] = fp;
            // 4a. the pad force's modal load, while the row is in cache
            axpy(-fp, row, aq);
            let d = zs[i] - zb[i] - s.gap[i];
            sc.ballast_force[i] = if s.gap[i] > 0.0 {
                if d > 0.0 {
                    (s.ballast_k[i] * d + s.ballast_c[i] * (vs[i] - vb[i])).max(0.0)
                } else {
                    0.0
                }
            } else {
                s.ballast_k[i] * d + s.ballast_c[i] * (vs[i] - vb[i])
            };
            sc.subgrade_force[i] = s.subgrade_k[i] * zb[i] + s.subgrade_c[i] * vb[i];
        }
        // 3. wheel-rail contact
        self.contact_forces(t, x, sc);
        // 4b. the contact forces' modal loads
        for j in 0..4 {
            let p = sc.contact[j] * self.zscale;
            if p != 0.0 {
                axpy(p, &sc.wheel_sin[j * n..(j + 1) * n], aq);
            }
        }
        // 5. sleepers and ballast (shear coupling to neighbours, Zhai 2009 Eq. 2.43)
        for i in 0..ns {
            as_[i] = (sc.pad_force[i] - sc.ballast_force[i]) / s.mass[i];
            let mut shear = 0.0;
            if i > 0 {
                shear += self.shear_k * (zb[i] - zb[i - 1]) + self.shear_c * (vb[i] - vb[i - 1]);
            }
            if i + 1 < ns {
                shear += self.shear_k * (zb[i] - zb[i + 1]) + self.shear_c * (vb[i] - vb[i + 1]);
            }
            ab[i] = (sc.ballast_force[i] - sc.subgrade_force[i] - shear) / s.ballast_mass[i];
        }
        // 6. vehicle: gravity, suspensions, contact
        let g = self.vehicle.gravity;
        for (d, f) in av.iter_mut().enumerate() {
            // pitch dofs carry no gravity moment (symmetric bodies)
            *f = if matches!(d, 1 | 3 | 5) {
                0.0
            } else {
                self.vmass[d] * g
            };
        }
        for sp in &self.springs {
            let pos = |z: &[f64], e: (usize, Option<usize>, f64)| {
                z[e.0] + e.1.map_or(0.0, |b| e.2 * z[b])
            };
            let d = pos(zv, sp.low) - pos(zv, sp.up);
            let dv = pos(vv, sp.low) - pos(vv, sp.up);
            let f = sp.k * d + sp.c * dv; // compression force: pushes upper body down
            av[sp.up.0] += f;
            if let Some(b) = sp.up.1 {
                av[b] += sp.up.2 * f;
            }
            av[sp.low.0] -= f;
            if let Some(b) = sp.low.1 {
                av[b] -= sp.low.2 * f;
            }
        }
        for j in 0..4 {
            av[WHEEL0 + j] -= sc.contact[j];
        }
        for d in 0..VEHICLE_DOFS {
            av[d] /= self.vmass[d];
        }
    }

    /// Rail displacement (m, down) at x from modal coordinates.
    pub fn rail_displacement(&self, x: f64, q: &[f64]) -> f64 {
        let mut acc = 0.0;
        for k in 0..self.n_modes {
            acc += (self.wavenumber[k] * x).sin() * q[k];
        }
        self.zscale * acc
    }

    /// Rail bending moment (N m, sagging positive) at x: the modal series
    /// M = EI sum_k (k pi/l)^2 Z_k(x) q_k plus the static correction of the truncated modes for
    /// the point forces on the rail (mode-acceleration method, Williams 1945): for a point force F
    /// at xi the exact static moment is F G_M(x, xi) (simply supported influence line), of which
    /// the first N modes carry F sum_k (2/l) sin sin / (k pi/l)^2.
    pub fn rail_moment(&self, x: f64, q: &[f64], point_forces: &[(f64, f64)]) -> f64 {
        let ei = self.track.rail_youngs_modulus * self.track.rail_inertia;
        let l = self.length;
        let mut m = 0.0;
        for k in 0..self.n_modes {
            m += self.wavenumber[k].powi(2) * (self.wavenumber[k] * x).sin() * q[k];
        }
        m *= ei * self.zscale;
        for &(xi, f) in point_forces {
            if f == 0.0 {
                continue;
            }
            let exact = if x <= xi {
                x * (l - xi) / l
            } else {
                xi * (l - x) / l
            };
            let mut trunc = 0.0;
            for k in 0..self.n_modes {
                let b = self.wavenumber[k];
                trunc += (b * x).sin() * (b * xi).sin() / (b * b);
            }
            m += f * (exact - 2.0 / l * trunc);
        }
        m
    }

    /// The linear part of the system: mass diagonal, damping and stiffness (dense, n x n,
    /// row-major), without contact and without the unilateral supports of hanging sleepers.
    pub fn assemble_linear(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let nd = self.n_dofs();
        let n = self.n_modes;
        let ns = self.n_sleepers();
        let mut kmat = vec![0.0; nd * nd];
        let mut cmat = vec![0.0; nd * nd];
        let add = |mat: &mut [f64], c: &[(usize, f64)], k: f64| {
            for &(i, a) in c {
                for &(j, b) in c {
                    mat[i * nd + j] += k * a * b;
                }
            }
        };
        for k in 0..n {
            kmat[k * nd + k] += self.omega2[k];
        }
        let s = &self.sleepers;
        let mut coef: Vec<(usize, f64)> = Vec::with_capacity(n + 1);
        for i in 0..ns {
            coef.clear();
            coef.extend((0..n).map(|k| (k, self.phi[i * n + k])));
            coef.push((n + i, -1.0));
            add(&mut kmat, &coef, s.pad_k[i]);
            add(&mut cmat, &coef, s.pad_c[i]);
            if s.gap[i] == 0.0 {
                let c = [(n + i, 1.0), (n + ns + i, -1.0)];
                add(&mut kmat, &c, s.ballast_k[i]);
                add(&mut cmat, &c, s.ballast_c[i]);
            }
            let c = [(n + ns + i, 1.0)];
            add(&mut kmat, &c, s.subgrade_k[i]);
            add(&mut cmat, &c, s.subgrade_c[i]);
            if i + 1 < ns {
                let c = [(n + ns + i, 1.0), (n + ns + i + 1, -1.0)];
                add(&mut kmat, &c, self.shear_k);
                add(&mut cmat, &c, self.shear_c);
            }
        }
        let vo = self.vehicle_offset();
        for sp in &self.springs {
            let mut c = vec![(vo + sp.low.0, 1.0), (vo + sp.up.0, -1.0)];
            if let Some(b) = sp.low.1 {
                c.push((vo + b, sp.low.2));
            }
            if let Some(b) = sp.up.1 {
                c.push((vo + b, -sp.up.2));
            }
            add(&mut kmat, &c, sp.k);
            add(&mut cmat, &c, sp.c);
        }
        (self.mass_diagonal(), cmat, kmat)
    }

    /// Constant external forces: gravity on the vehicle bodies.
    pub fn gravity_forces(&self) -> Vec<f64> {
        let mut f = vec![0.0; self.n_dofs()];
        let vo = self.vehicle_offset();
        for d in [0, 2, 4, 6, 7, 8, 9] {
            f[vo + d] = self.vmass[d] * self.vehicle.gravity;
        }
        f
    }

    /// Static equilibrium at t = 0: the static wheel loads W (statically determinate vehicle)
    /// on the track (dense solve of the track block, active set for hanging sleepers), then the
    /// vehicle placed on the deflected rail with the Hertz compression of W.
    pub fn static_state(&self) -> Result<Vec<f64>> {
        let n = self.n_modes;
        let ns = self.n_sleepers();
        let nt = n + 2 * ns;
        let (_, _, kfull) = self.assemble_linear();
        let nd = self.n_dofs();
        let w = self.vehicle.static_wheel_load();
        let xw = self.wheel_positions(0.0);
        let mut f = vec![0.0; nt];
        let mut sines = vec![0.0; n];
        for &xj in &xw {
            self.mode_sines(xj, &mut sines);
            for k in 0..n {
                f[k] += w * self.zscale * sines[k];
            }
        }
        let s = &self.sleepers;
        let mut active = vec![false; ns];
        let mut u = vec![0.0; nt];
        for _iter in 0..50 {
            let mut kt = nalgebra::DMatrix::<f64>::zeros(nt, nt);
            for i in 0..nt {
                for j in 0..nt {
                    kt[(i, j)] = kfull[i * nd + j];
                }
            }
            let mut rhs = nalgebra::DVector::from_column_slice(&f);
            for i in 0..ns {
                if s.gap[i] > 0.0 && active[i] {
                    let (a, b) = (n + i, n + ns + i);
                    let k = s.ballast_k[i];
                    kt[(a, a)] += k;
                    kt[(b, b)] += k;
                    kt[(a, b)] -= k;
                    kt[(b, a)] -= k;
                    rhs[a] -= k * s.gap[i];
                    rhs[b] += k * s.gap[i];
                }
            }
            let sol = kt.lu().solve(&rhs).ok_or_else(|| VtdmError::Singular {
                what: "static track equilibrium".into(),
            })?;
            u.copy_from_slice(sol.as_slice());
            let mut changed = false;
            for i in 0..ns {
                if s.gap[i] > 0.0 {
                    let closed = u[n + i] - u[n + ns + i] > s.gap[i];
                    if closed != active[i] {
                        active[i] = closed;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let mut x = vec![0.0; nd];
        x[..nt].copy_from_slice(&u);
        let vo = self.vehicle_offset();
        let v = &self.vehicle;
        let dz = hertz_compression(w, self.hertz_g);
        let mut zw = [0.0; 4];
        for j in 0..4 {
            let zr = self.rail_displacement(xw[j], &x[..n]);
            zw[j] = zr - self.wheel_elevation(j, xw[j]) + dz;
            x[vo + WHEEL0 + j] = zw[j];
        }
        let dp = (v.car_mass / 8.0 + v.bogie_mass / 4.0) * v.gravity / v.primary_stiffness;
        let (lt, lc) = (v.axle_semi_spacing, v.bogie_semi_spacing);
        let zt1 = 0.5 * (zw[0] + zw[1]) + dp;
        let zt2 = 0.5 * (zw[2] + zw[3]) + dp;
        x[vo + 2] = zt1;
        x[vo + 3] = (zw[0] - zw[1]) / (2.0 * lt);
        x[vo + 4] = zt2;
        x[vo + 5] = (zw[2] - zw[3]) / (2.0 * lt);
        let ds = v.car_mass / 4.0 * v.gravity / v.secondary_stiffness;
        x[vo] = 0.5 * (zt1 + zt2) + ds;
        x[vo + 1] = (zt1 - zt2) / (2.0 * lc);
        Ok(x)
    }
}

impl Sleepers {
    /// `track.sleeper_count` identical sleepers, centred in their spacings, with the ballast
    /// mass and the ballast and subgrade stiffness `mb`, `kb`, `kf`.
    fn uniform(track: &TrackParams, mb: f64, kb: f64, kf: f64) -> Sleepers {
        let ns = track.sleeper_count;
        let mut s = Sleepers::default();
        for i in 0..ns {
            s.x.push((i as f64 + 0.5) * track.sleeper_spacing);
            s.mass.push(track.sleeper_mass);
            s.pad_k.push(track.pad_stiffness);
            s.pad_c.push(track.pad_damping);
            s.ballast_mass.push(mb);
            s.ballast_k.push(kb);
            s.ballast_c.push(track.ballast_damping);
            s.subgrade_k.push(kf);
            s.subgrade_c.push(track.subgrade_damping);
            s.gap.push(0.0);
        }
        s
    }
}

/// `[[sleepers]]`: per-sleeper values in place of the track's, each range-checked.
fn apply_overrides(s: &mut Sleepers, overrides: &[SleeperOverride]) -> Result<()> {
    let ns = s.x.len();
    for (n, o) in overrides.iter().enumerate() {
        let key = |f: &str| format!("sleepers[{n}].{f}");
        if o.index >= ns {
            return Err(VtdmError::invalid(
                &key("index"),
                o.index,
                &format!("must be < track.sleeper_count = {ns}"),
            ));
        }
        let i = o.index;
        let set = |dst: &mut f64, v: Option<f64>, f: &str, lo: f64, hi: f64| -> Result<()> {
            if let Some(v) = v {
                crate::error::check_range(&key(f), v, lo, hi)?;
                *dst = v;
            }
            Ok(())
        };
        set(&mut s.mass[i], o.mass, "mass", 1e-3, 1e5)?;
        set(&mut s.pad_k[i], o.pad_stiffness, "pad_stiffness", 1.0, 1e12)?;
        set(&mut s.pad_c[i], o.pad_damping, "pad_damping", 0.0, 1e9)?;
        set(
            &mut s.ballast_mass[i],
            o.ballast_mass,
            "ballast_mass",
            1e-3,
            1e6,
        )?;
        set(
            &mut s.ballast_k[i],
            o.ballast_stiffness,
            "ballast_stiffness",
            1.0,
            1e12,
        )?;
        set(
            &mut s.ballast_c[i],
            o.ballast_damping,
            "ballast_damping",
            0.0,
            1e9,
        )?;
        set(
            &mut s.subgrade_k[i],
            o.subgrade_stiffness,
            "subgrade_stiffness",
            1.0,
            1e12,
        )?;
        set(
            &mut s.subgrade_c[i],
            o.subgrade_damping,
            "subgrade_damping",
            0.0,
            1e9,
        )?;
    }
    Ok(())
}

/// The defects that change sleepers: a hanging sleeper's gap, a support change's stiffness and
/// damping over its length.
fn apply_defects(
    s: &mut Sleepers,
    defects: &[Defect],
    length: f64,
    wheel_radius: f64,
) -> Result<()> {
    let ns = s.x.len();
    for (n, d) in defects.iter().enumerate() {
        d.validate(&format!("defects[{n}]"), length, wheel_radius)?;
        match *d {
            Defect::HangingSleeper { position, gap } => {
                let i = s.nearest(position);
                s.gap[i] = gap;
            }
            Defect::SupportChange {
                layer,
                start,
                length: len,
                stiffness_change,
                damping_change,
            } => {
                for i in 0..ns {
                    if s.x[i] >= start && s.x[i] <= start + len {
                        let (k, c) = match layer {
                            Layer::Pad => (&mut s.pad_k[i], &mut s.pad_c[i]),
                            Layer::Ballast => (&mut s.ballast_k[i], &mut s.ballast_c[i]),
                            Layer::Subgrade => (&mut s.subgrade_k[i], &mut s.subgrade_c[i]),
                        };
                        *k *= 1.0 + stiffness_change;
                        *c *= 1.0 + damping_change;
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The vehicle's half masses and pitch inertias, one per vehicle dof (car, two bogies, four
/// wheelsets).
fn vehicle_masses(v: &VehicleParams) -> [f64; VEHICLE_DOFS] {
    [
        v.car_mass / 2.0,
        v.car_pitch_inertia / 2.0,
        v.bogie_mass / 2.0,
        v.bogie_pitch_inertia / 2.0,
        v.bogie_mass / 2.0,
        v.bogie_pitch_inertia / 2.0,
        v.wheelset_mass / 2.0,
        v.wheelset_mass / 2.0,
        v.wheelset_mass / 2.0,
        v.wheelset_mass / 2.0,
    ]
}

/// The secondary (car-bogie) and primary (bogie-wheelset) springs.
fn suspension(v: &VehicleParams) -> [Spring; 6] {
    let (lc, lt) = (v.bogie_semi_spacing, v.axle_semi_spacing);
    let sec = |off: f64, bogie: usize| Spring {
        up: (0, Some(1), off),
        low: (bogie, Some(bogie + 1), 0.0),
        k: v.secondary_stiffness,
        c: v.secondary_damping,
    };
    let pri = |bogie: usize, off: f64, wheel: usize| Spring {
        up: (bogie, Some(bogie + 1), off),
        low: (WHEEL0 + wheel, None, 0.0),
        k: v.primary_stiffness,
        c: v.primary_damping,
    };
    [
        sec(lc, 2),
        sec(-lc, 4),
        pri(2, lt, 0),
        pri(2, -lt, 1),
        pri(4, lt, 2),
        pri(4, -lt, 3),
    ]
}

/// Dot product with four independent partial sums (so that it vectorises); the summation
/// order is fixed, so results are deterministic.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Two dot products of `a` with `b` and `c` in one pass.
#[inline]
pub fn dot2(a: &[f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    let n = a.len().min(b.len()).min(c.len());
    let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
    let (mut s, mut t) = ([0.0; 4], [0.0; 4]);
    let m = n / 4 * 4;
    for k in (0..m).step_by(4) {
        for l in 0..4 {
            s[l] += a[k + l] * b[k + l];
            t[l] += a[k + l] * c[k + l];
        }
    }
    let (mut zs, mut zt) = ((s[0] + s[1]) + (s[2] + s[3]), (t[0] + t[1]) + (t[2] + t[3]));
    for k in m..n {
        zs += a[k] * b[k];
        zt += a[k] * c[k];
    }
    (zs, zt)
}

/// y += alpha x
#[inline]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}
