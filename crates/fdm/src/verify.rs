//! Verification cases of `fdm-server verify` (issue 2's table): each builds a reduced model, runs it
//! and compares one number with a closed form nobody here wrote. The same functions back the tests
//! in `tests/verification.rs`, which assert the same tolerances.

use record::Case;

use crate::material::{Elastic, PressurePower};
use crate::mesh::{Grid, LayerSpec};
use crate::model::{Damping, Material, Model, StrainMode, TimeFn, FIX_X, FIX_Y};
use crate::scenario::geostatic_p_top;
use crate::FdmError;

/// Standard gravity used by the paper's overburden (101,632 Pa at the subgrade base needs 9.81).
pub const G: f64 = 9.81;

/// An elastic material from E, nu, rho.
pub fn elastic(name: &str, e: f64, nu: f64, rho: f64) -> Material {
    Material {
        name: name.into(),
        density: rho,
        elastic: Elastic::from_young(e, nu),
        poisson: nu,
        plastic: None,
        modulus_law: None,
    }
}

/// A homogeneous block `width x height` with `nx x ny` zones, bottom-left at `origin`.
pub fn block(
    origin: [f64; 2],
    width: f64,
    height: f64,
    nx: usize,
    ny: usize,
    m: Material,
) -> Model {
    let g = Grid::layered(
        origin,
        width,
        nx,
        &[LayerSpec {
            name: m.name.clone(),
            thickness: height,
            rows: ny,
            material: 0,
        }],
    );
    Model::new(g, vec![m])
}

/// Half-space material of the table: E 100 MPa, nu 0.25, rho 2000 kg/m3.
pub fn halfspace_material() -> Material {
    elastic("halfspace", 100e6, 0.25, 2000.0)
}

/// Time of the largest |value| in `y` over `t` in `[t0, t1]`, refined by a parabola through the
/// three samples around the peak; also returns the peak |value|.
pub fn peak_time(t: &[f64], y: &[f64], t0: f64, t1: f64) -> Option<(f64, f64)> {
    let mut best: Option<usize> = None;
    for i in 0..t.len() {
        if t[i] >= t0 && t[i] <= t1 && best.is_none_or(|b| y[i].abs() > y[b].abs()) {
            best = Some(i);
        }
    }
    let i = best?;
    if i == 0 || i + 1 >= t.len() {
        return Some((t[i], y[i].abs()));
    }
    let (a, b, c) = (y[i - 1].abs(), y[i].abs(), y[i + 1].abs());
    let den = a - 2.0 * b + c;
    let off = if den != 0.0 { 0.5 * (a - c) / den } else { 0.0 };
    let dt = t[i + 1] - t[i];
    Some((t[i] + off * dt, b - 0.25 * (a - c) * off))
}

/// Outcome of the 1D column: sampled times and vertical velocities at the probes.
pub struct ColumnRun {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Vertical velocity per probe, m/s.
    pub vy: Vec<Vec<f64>>,
    /// Wave speed of the column, m/s (constrained modulus).
    pub cp: f64,
}

/// Bottom condition of the wave column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bottom {
    /// Viscous-spring boundary (paper Eq. 9-10).
    Viscous,
    /// Fixed.
    Fixed,
}

/// 1D column (one zone wide, lateral rollers) of the half-space material, `length` m tall with zones
/// of `dy`, a Ricker traction pulse (f0 Hz, peak at 1.2 / f0) on the top, vertical velocity recorded
/// at the given depths until `t_end`.
pub fn wave_column(
    length: f64,
    dy: f64,
    f0: f64,
    depths: &[f64],
    bottom: Bottom,
    t_end: f64,
) -> Result<ColumnRun, FdmError> {
    let ny = (length / dy).round() as usize;
    let mut m = block([0.0, -length], dy, length, 1, ny, halfspace_material());
    m.fix_group("all", FIX_X)?;
    match bottom {
        Bottom::Fixed => m.fix_group("bottom", FIX_Y)?,
        Bottom::Viscous => m.add_viscous_boundary("bottom", [0.0, -1.0], 1.33, 0.67, length)?,
    }
    m.add_traction(
        "top",
        [-1.0, 1.0],
        [0.0, -1e3],
        TimeFn::Ricker { f0, t0: 1.2 / f0 },
    )?;
    let dt = 0.5 * m.stable_dt();
    let probes: Vec<u32> = depths
        .iter()
        .map(|d| m.grid.nearest_gp([0.0, -d]))
        .collect();
    let mut out = ColumnRun {
        t: Vec::new(),
        vy: vec![Vec::new(); depths.len()],
        cp: (m.zone_elastic[0].p_modulus() / 2000.0).sqrt(),
    };
    while m.time < t_end {
        m.step(dt);
        out.t.push(m.time - 0.5 * dt); // velocities live at half steps
        for (k, &p) in probes.iter().enumerate() {
            out.vy[k].push(m.v[p as usize][1]);
        }
    }
    m.check_finite()?;
    Ok(out)
}

/// `pwave_speed`: arrival times of the pulse peak at 5 m and 10 m depth in the column.
pub fn pwave_speed(dy: f64) -> Result<Case, FdmError> {
    let f0 = 40.0;
    let r = wave_column(30.0, dy, f0, &[5.0, 10.0], Bottom::Viscous, 0.12)?;
    let (t1, _) =
        peak_time(&r.t, &r.vy[0], 0.0, 0.09).ok_or_else(|| FdmError::Input("no peak".into()))?;
    let (t2, _) =
        peak_time(&r.t, &r.vy[1], 0.0, 0.12).ok_or_else(|| FdmError::Input("no peak".into()))?;
    let speed = 5.0 / (t2 - t1);
    Ok(Case::relative(
        "pwave_speed",
        speed,
        (120e6f64 / 2000.0).sqrt(),
        0.02,
        "m/s",
        "1D P wave, c = sqrt((K + 4G/3) / rho), E 100 MPa, nu 0.25, rho 2000",
    ))
}

/// Reflected over incident peak of the column pulse at 5 m depth, for a bottom condition.
pub fn reflection_ratio(bottom: Bottom, dy: f64) -> Result<f64, FdmError> {
    let f0 = 40.0;
    let length = 30.0;
    let r = wave_column(length, dy, f0, &[5.0], bottom, 0.28)?;
    let t0 = 1.2 / f0;
    let t_inc = t0 + 5.0 / r.cp;
    let t_ref = t0 + (2.0 * length - 5.0) / r.cp;
    let t_top = t0 + (2.0 * length + 5.0) / r.cp;
    let (_, a_inc) = peak_time(&r.t, &r.vy[0], 0.0, 0.5 * (t_inc + t_ref))
        .ok_or_else(|| FdmError::Input("no incident peak".into()))?;
    let (_, a_ref) = peak_time(&r.t, &r.vy[0], 0.5 * (t_inc + t_ref), 0.5 * (t_ref + t_top))
        .ok_or_else(|| FdmError::Input("no reflected peak".into()))?;
    Ok(a_ref / a_inc)
}

/// `viscous_boundary_reflection`.
pub fn viscous_boundary_reflection() -> Result<Case, FdmError> {
    let v = reflection_ratio(Bottom::Viscous, 0.05)?;
    Ok(Case::absolute(
        "viscous_boundary_reflection",
        v,
        0.0,
        0.05,
        "-",
        "a perfectly absorbing boundary reflects nothing (Lysmer and Kuhlemeyer 1969; Liu and Li 2005 springs)",
    ))
}

/// `fixed_boundary_reflection`.
pub fn fixed_boundary_reflection() -> Result<Case, FdmError> {
    let v = reflection_ratio(Bottom::Fixed, 0.05)?;
    Ok(Case::absolute(
        "fixed_boundary_reflection",
        v,
        1.0,
        0.05,
        "-",
        "a fixed end reflects a 1D wave with |R| = 1 (velocity changes sign)",
    ))
}

/// Lamb's problem on the half-space: a vertical Ricker line force (20 Hz) at x = 0 on the surface of
/// a half-model 40 m x 20 m (symmetry plane x = 0 on rollers, viscous-spring right side and base),
/// vertical surface velocity at x = 8 m and 24 m. Each record is windowed (Hann, +-1.5 / f0) around
/// the Rayleigh arrival expected at 0.92 c_s, which keeps the P and S arrivals out; the Rayleigh speed
/// is the distance over the delay of the cross-correlation peak.
pub fn rayleigh_wave_speed(dx: f64) -> Result<Case, FdmError> {
    let (w, d) = (40.0, 20.0);
    let nx = (w / dx).round() as usize;
    let ny = (d / dx).round() as usize;
    let mut m = block([0.0, -d], w, d, nx, ny, halfspace_material());
    m.fix_group("left", FIX_X)?;
    m.add_viscous_boundary("right", [1.0, 0.0], 1.33, 0.67, w)?;
    m.add_viscous_boundary("bottom", [0.0, -1.0], 1.33, 0.67, d)?;
    let f0 = 20.0;
    let t0 = 1.2 / f0;
    let src = m.grid.nearest_gp([0.0, 0.0]);
    m.loads.push(crate::model::PointLoad {
        gp: src,
        force: [0.0, -0.5e3], // half of the line load on the half-model
        time: TimeFn::Ricker { f0, t0 },
    });
    let xs = [8.0, 24.0];
    let probes: Vec<u32> = xs.iter().map(|&x| m.grid.nearest_gp([x, 0.0])).collect();
    let dt = 0.5 * m.stable_dt();
    let cs = (m.zone_elastic[0].g / 2000.0).sqrt();
    let mut sig = vec![Vec::new(); 2];
    let mut times = Vec::new();
    let t_end = t0 + xs[1] / (0.92 * cs) + 2.0 / f0;
    while m.time < t_end {
        m.step(dt);
        times.push(m.time - 0.5 * dt);
        for k in 0..2 {
            sig[k].push(m.v[probes[k] as usize][1]);
        }
    }
    m.check_finite()?;
    let half = 1.5 / f0;
    for k in 0..2 {
        let tc = t0 + m.grid.x0[probes[k] as usize][0] / (0.92 * cs);
        for (i, &t) in times.iter().enumerate() {
            let r = (t - tc) / half;
            let wgt = if r.abs() < 1.0 {
                0.5 * (1.0 + (std::f64::consts::PI * r).cos())
            } else {
                0.0
            };
            sig[k][i] *= wgt;
        }
    }
    let lag = xcorr_lag(&sig[0], &sig[1]) * dt;
    let dist = m.grid.x0[probes[1] as usize][0] - m.grid.x0[probes[0] as usize][0];
    Ok(Case::relative(
        "rayleigh_wave_speed",
        dist / lag,
        0.9194 * cs,
        0.03,
        "m/s",
        "Lamb (1904): Rayleigh speed 0.9194 c_s for nu = 0.25 (Viktorov 1967)",
    ))
}

/// Lag (in samples, sub-sample by a parabola) that maximises sum a[i] b[i + lag].
pub fn xcorr_lag(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let c = |lag: usize| -> f64 { (0..n - lag).map(|i| a[i] * b[i + lag]).sum() };
    let vals: Vec<f64> = (0..n / 2).map(c).collect();
    let mut k = 0;
    for i in 0..vals.len() {
        if vals[i] > vals[k] {
            k = i;
        }
    }
    if k == 0 || k + 1 >= vals.len() {
        return k as f64;
    }
    let (y0, y1, y2) = (vals[k - 1], vals[k], vals[k + 1]);
    let den = y0 - 2.0 * y1 + y2;
    k as f64
        + if den != 0.0 {
            0.5 * (y0 - y2) / den
        } else {
            0.0
        }
}

/// Flamant's problem: a vertical line load P = 100 kN/m on the half-space, static; half-model with
/// the symmetry plane on rollers and springs of the viscous-spring boundary (K = alpha G / R) on the
/// far sides to stand for the rest of the half-space. Returns sigma_yy directly below the load at
/// the given depths (zone centroid values, extrapolated to x = 0 with the even expansion
/// s(x) = s0 + a x^2 from the first two zone columns, interpolated linearly in depth).
pub fn flamant(dx: f64, depths: &[f64]) -> Result<Vec<f64>, FdmError> {
    let (w, d) = (10.0, 10.0);
    let nx = (w / dx).round() as usize;
    let ny = (d / dx).round() as usize;
    let mut m = block([0.0, -d], w, d, nx, ny, halfspace_material());
    m.fix_group("left", FIX_X)?;
    m.add_viscous_boundary("right", [1.0, 0.0], 1.33, 0.67, w)?;
    m.add_viscous_boundary("bottom", [0.0, -1.0], 1.33, 0.67, d)?;
    let p = 100e3;
    let src = m.grid.nearest_gp([0.0, 0.0]);
    m.applied[src as usize][1] = -0.5 * p;
    let dt = m.static_dt(0.8);
    m.solve_static(dt, 0.8, 1e-6, 400_000)?;
    let nxz = m.grid.nx;
    let col = |i: usize, depth: f64| -> f64 {
        // zone rows from the top: centroid depth (j + 1/2) dx
        let jf = depth / dx - 0.5;
        let j0 = jf.floor().max(0.0) as usize;
        let fr = jf - j0 as f64;
        let zrow = |jt: usize| ny - 1 - jt; // zone row index from the bottom
        let s0 = m.zone_stress(i + zrow(j0) * nxz)[1];
        let s1 = m.zone_stress(i + zrow(j0 + 1) * nxz)[1];
        s0 + fr * (s1 - s0)
    };
    Ok(depths
        .iter()
        .map(|&z| (9.0 * col(0, z) - col(1, z)) / 8.0)
        .collect())
}

/// The three `flamant_syy_z*` cases.
pub fn flamant_cases(dx: f64) -> Result<Vec<Case>, FdmError> {
    let depths = [0.5, 1.0, 2.0];
    let names = ["flamant_syy_z0.5", "flamant_syy_z1", "flamant_syy_z2"];
    let vals = flamant(dx, &depths)?;
    Ok(depths
        .iter()
        .zip(names)
        .zip(vals)
        .map(|((&z, name), v)| {
            Case::relative(
                name,
                v,
                -2.0 * 100e3 / (std::f64::consts::PI * z),
                0.05,
                "Pa",
                "Flamant (1892): sigma_yy = -2P/(pi z) below a line load P on an elastic half-space",
            )
        })
        .collect())
}

/// The paper's subgrade layers (Table 4) over the foundation (E0 law of Eq. 8), as a column of
/// `nx` zones 0.05 m tall, rows as in the paper's block (0.6 / 1.9 / 3.1 / 4.4 m).
/// Foundation density and Poisson's ratio are not in the paper: 1800 kg/m3 and 0.3 (those of the
/// subgrade body, a medium-strength sand silt), documented in docs/physics.md.
pub fn paper_layers() -> (Vec<LayerSpec>, Vec<Material>) {
    let mats = vec![
        elastic("surface_layer", 180e6, 0.25, 1950.0),
        elastic("bottom_layer", 110e6, 0.25, 1900.0),
        elastic("subgrade_body", 80e6, 0.3, 1800.0),
        Material {
            modulus_law: Some(PressurePower {
                e_top: 60e6,
                n: 0.8,
                p0: 101_325.0,
                p_min: 1e3,
            }),
            ..elastic("foundation", 60e6, 0.3, 1800.0)
        },
    ];
    let layers = [(0.6, 12), (1.9, 38), (3.1, 62), (4.4, 88)]
        .iter()
        .enumerate()
        .map(|(i, &(t, r))| LayerSpec {
            name: mats[i].name.clone(),
            thickness: t,
            rows: r,
            material: i,
        })
        .collect();
    (layers, mats)
}

/// Geostatic stage of the paper's layered column: fixed bottom, rollers on the sides, gravity,
/// local damping to an unbalanced ratio of 1e-7, then the foundation modulus law. Returns
/// (sigma_yy at the base of the subgrade body, E in the top zone row of the foundation).
pub fn geostatic_column() -> Result<(f64, f64), FdmError> {
    let (layers, mats) = paper_layers();
    let grid = Grid::layered([0.0, 0.0], 0.1, 2, &layers);
    let mut m = Model::new(grid, mats.clone());
    m.gravity = [0.0, -G];
    m.fix_group("bottom", FIX_X | FIX_Y)?;
    m.fix_group("left", FIX_X)?;
    m.fix_group("right", FIX_X)?;
    let dt = m.static_dt(0.8);
    m.solve_static(dt, 0.8, 1e-7, 500_000)?;
    // base of the subgrade body: extrapolate the body's two lowest zone rows linearly
    let nx = m.grid.nx;
    let base_row = 88; // first row above the foundation, counting from the bottom
    let (y1, y2) = (
        m.grid.zone_centroid(base_row * nx)[1],
        m.grid.zone_centroid((base_row + 1) * nx)[1],
    );
    let (s1, s2) = (
        m.zone_stress(base_row * nx)[1],
        m.zone_stress((base_row + 1) * nx)[1],
    );
    let y_base = 4.4;
    let syy = s1 + (s2 - s1) * (y_base - y1) / (y2 - y1);
    let laws = m.apply_modulus_laws(|mi| {
        let li = layers
            .iter()
            .position(|l| l.material == mi)
            .expect("layer of material");
        geostatic_p_top(&layers, &mats, li, G)
    });
    debug_assert_eq!(laws.len(), 1);
    let top_foundation_row = 87;
    let e_top = m.zone_elastic[top_foundation_row * nx].young();
    Ok((syy, e_top))
}

/// `gravity_syy_subgrade_base` and `foundation_modulus_top` from one geostatic column.
pub fn geostatic_cases() -> Result<Vec<Case>, FdmError> {
    let (syy, e) = geostatic_column()?;
    let reference = -G * (1950.0 * 0.6 + 1900.0 * 1.9 + 1800.0 * 3.1);
    Ok(vec![
        Case::relative(
            "gravity_syy_subgrade_base",
            syy,
            reference,
            0.01,
            "Pa",
            "overburden -g sum(rho h) of paper Table 4 (0.6/1.9/3.1 m, 1950/1900/1800 kg/m3, g 9.81)",
        ),
        Case::relative(
            "foundation_modulus_top",
            e,
            60e6,
            0.02,
            "Pa",
            "paper Eq. (8): E = E0 (p/p0)^0.8 with 60 MPa at the foundation top",
        ),
    ])
}

/// `rayleigh_damping_ratio`: a fixed-base column (lateral rollers) whose first P mode, c / (4 H), is
/// near 11 Hz, released with the first mode's velocity shape, Rayleigh 3 % at 11 Hz (Eq. 11-13);
/// damping ratio from the logarithmic decrement of the top velocity over the positive peaks.
pub fn rayleigh_damping_ratio() -> Result<Case, FdmError> {
    let dy = 0.05;
    let c = (120e6f64 / 2000.0).sqrt();
    let h_target = c / (4.0 * 11.0);
    let ny = (h_target / dy).round() as usize;
    let h = ny as f64 * dy;
    let mut m = block([0.0, 0.0], dy, h, 1, ny, halfspace_material());
    m.fix_group("all", FIX_X)?;
    m.fix_group("bottom", FIX_Y)?;
    m.damping = Damping::rayleigh(0.03, 11.0);
    for n in 0..m.grid.n_gp() {
        let y = m.grid.x0[n][1];
        m.v[n][1] = 0.01 * (std::f64::consts::FRAC_PI_2 * y / h).sin();
    }
    let top = m.grid.nearest_gp([0.0, h]) as usize;
    let dt = 0.5 * m.stable_dt();
    let mut ys = Vec::new();
    while m.time < 1.0 {
        m.step(dt);
        ys.push(m.v[top][1]);
    }
    m.check_finite()?;
    // positive peaks
    let peaks: Vec<f64> = (1..ys.len() - 1)
        .filter(|&i| ys[i] > ys[i - 1] && ys[i] >= ys[i + 1] && ys[i] > 0.0)
        .map(|i| ys[i])
        .collect();
    if peaks.len() < 3 {
        return Err(FdmError::Input(format!(
            "rayleigh_damping_ratio: only {} velocity peaks in 1 s, expected about 11",
            peaks.len()
        )));
    }
    let n = peaks.len().min(9) - 1;
    let delta = (peaks[0] / peaks[n]).ln() / n as f64;
    let xi = delta / (4.0 * std::f64::consts::PI.powi(2) + delta * delta).sqrt();
    Ok(Case::relative(
        "rayleigh_damping_ratio",
        xi,
        0.03,
        0.10,
        "-",
        "Rayleigh damping, paper Eq. (11)-(13): xi = (a/w + b w)/2 = 3 % at 11 Hz; log decrement",
    ))
}

/// `large_strain_rigid_rotation`: a stress-free 1 m block (10 x 10 zones, E 100 MPa) turned rigidly by
/// 30 degrees in large-strain mode by prescribing the exact rotation increment at every grid point
/// (`steps` increments). Value: the largest stress component it creates over the stress of a 1 %
/// uniaxial strain (E / 100). `mode` lets the test show that small strain fails this.
pub fn rigid_rotation(
    mode: StrainMode,
    steps: usize,
    prestress: [f64; 4],
) -> Result<(Model, f64), FdmError> {
    let mut m = block([-0.5, -0.5], 1.0, 1.0, 10, 10, halfspace_material());
    m.mode = mode;
    m.fix_group("all", FIX_X | FIX_Y)?;
    for s in m.stress.iter_mut() {
        *s = [prestress; 4];
    }
    let theta = 30f64.to_radians();
    let dth = theta / steps as f64;
    let dt = 0.5 * m.stable_dt();
    let (c, s) = (dth.cos(), dth.sin());
    for _ in 0..steps {
        for n in 0..m.grid.n_gp() {
            let p = m.x_current(n);
            let q = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
            m.fixed_velocity[n] = [(q[0] - p[0]) / dt, (q[1] - p[1]) / dt];
        }
        m.step(dt);
    }
    m.check_finite()?;
    // largest deviation from the rotated prestress
    let (cr, sr) = (theta.cos(), theta.sin());
    let (a, b, cxy) = (prestress[0], prestress[1], prestress[2]);
    let rot = [
        cr * cr * a + sr * sr * b - 2.0 * sr * cr * cxy,
        sr * sr * a + cr * cr * b + 2.0 * sr * cr * cxy,
        sr * cr * (a - b) + (cr * cr - sr * sr) * cxy,
        prestress[3],
    ];
    let mut worst: f64 = 0.0;
    for z in 0..m.grid.n_zones() {
        for t in 0..4 {
            for k in 0..4 {
                worst = worst.max((m.stress[z][t][k] - rot[k]).abs());
            }
        }
    }
    Ok((m, worst / (100e6 * 0.01)))
}

/// The verify case for rigid rotation.
pub fn large_strain_rigid_rotation() -> Result<Case, FdmError> {
    let (_, v) = rigid_rotation(StrainMode::Large, 20_000, [0.0; 4])?;
    Ok(Case::absolute(
        "large_strain_rigid_rotation",
        v,
        0.0,
        0.01,
        "-",
        "a rigid rotation strains nothing (objective stress rate, Jaumann)",
    ))
}

/// Every case of the suite, in the order.
pub fn all_cases() -> Result<Vec<Case>, FdmError> {
    let mut v = flamant_cases(0.1)?;
    v.push(pwave_speed(0.05)?);
    v.push(viscous_boundary_reflection()?);
    v.push(fixed_boundary_reflection()?);
    v.push(rayleigh_wave_speed(0.2)?);
    v.extend(geostatic_cases()?);
    v.push(rayleigh_damping_ratio()?);
    v.push(large_strain_rigid_rotation()?);
    // put foundation_modulus_top after rayleigh_damping_ratio as in the table
    let i = v
        .iter()
        .position(|c| c.name == "foundation_modulus_top")
        .expect("present");
    let c = v.remove(i);
    let j = v
        .iter()
        .position(|c| c.name == "rayleigh_damping_ratio")
        .expect("present");
    v.insert(j + 1, c);
    Ok(v)
}
