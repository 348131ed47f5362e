//! A standalone run of a scenario: build, geostatic stage, dynamic stage, outputs.
//!
//! 1. Geostatic stage (when gravity is on): supports in place of the viscous boundaries (fixed
//!    base, rollers on the sides), FLAC's local damping until the unbalanced-force ratio is below
//!    `geostatic.ratio`; then the modulus law of Eq. (8) where a material has one, and motion reset
//!    (displacements, velocities, time to zero, the grid back at its reference coordinates;
//!    stresses kept).
//! 2. Dynamic stage: supports that become viscous-spring boundaries are replaced by their static
//!    reactions (constant forces) plus the springs and dashpots of Eq. (9)-(10); Rayleigh damping
//!    (Eq. 11-13); loads; histories at probes (HDF5) and snapshots (VTU/PVD) at the scenario's
//!    intervals, written as the run goes so an interrupted run leaves valid files.

use std::path::{Path, PathBuf};
use std::time::Instant;

use record::{CellKind, Field, HistoryWriter, Piece, PvdSeries};

use crate::model::{Damping, Model, PointLoad, TimeFn, FIX_X, FIX_Y};
use crate::scenario::{geostatic_p_top, BoundaryKind, Checked, Line, Probe};
use crate::FdmError;

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Steps of the geostatic stage.
    pub static_steps: u64,
    /// Steps of the dynamic stage.
    pub dynamic_steps: u64,
    /// Time step of the dynamic stage, s.
    pub dt: f64,
    /// Its stable limit, s.
    pub dt_limit: f64,
    /// E0 of each modulus law applied: (material name, E0 in Pa).
    pub e0: Vec<(String, f64)>,
    /// Wall time of the dynamic stage, s.
    pub wall: f64,
    /// Zones.
    pub zones: usize,
    /// Output files written.
    pub files: Vec<PathBuf>,
}

/// A model after the geostatic stage, with the dynamic stage's boundaries, damping and loads set.
pub struct Prepared {
    /// The model.
    pub model: Model,
    /// Dynamic time step, s.
    pub dt: f64,
    /// Its stable limit, s.
    pub dt_limit: f64,
    /// Probes.
    pub probes: Vec<Probe>,
    /// Lines.
    pub lines: Vec<Line>,
    /// Geostatic steps.
    pub static_steps: u64,
    /// E0 per modulus law.
    pub e0: Vec<(String, f64)>,
}

fn fixity(kind: BoundaryKind, normal_bit: u8, dynamic: bool) -> u8 {
    match kind {
        BoundaryKind::Free => 0,
        BoundaryKind::Fixed => FIX_X | FIX_Y,
        BoundaryKind::Roller => normal_bit,
        BoundaryKind::Viscous if dynamic => 0,
        // during the geostatic stage a viscous base is fixed and viscous sides are rollers
        BoundaryKind::Viscous => {
            if normal_bit == FIX_Y {
                FIX_X | FIX_Y
            } else {
                FIX_X
            }
        }
    }
}

const SIDES: [(&str, u8, [f64; 2]); 4] = [
    ("bottom", FIX_Y, [0.0, -1.0]),
    ("left", FIX_X, [-1.0, 0.0]),
    ("right", FIX_X, [1.0, 0.0]),
    ("top", FIX_Y, [0.0, 1.0]),
];

fn fixities(c: &Checked, m: &Model, dynamic: bool) -> Vec<u8> {
    let mut fix = vec![0u8; m.grid.n_gp()];
    for (k, (name, bit, _)) in SIDES.iter().enumerate() {
        let f = fixity(c.sides[k], *bit, dynamic);
        for &n in &m.grid.groups[*name] {
            fix[n as usize] |= f;
        }
    }
    fix
}

/// Builds the model and runs the geostatic stage; sets the dynamic stage's conditions.
pub fn prepare(c: &Checked, log: &mut dyn FnMut(&str)) -> Result<Prepared, FdmError> {
    let s = &c.scenario;
    let mut m = c.model();
    let probes = c.probes(&m.grid)?;
    let lines = c.lines(&m.grid)?;
    let geostatic = geostatic_wanted(c)?;
    m.fix = fixities(c, &m, false);
    if let Some(dt) = s.solver.dt {
        early_dt_check(c, &mut m, dt)?;
    }
    let (static_steps, e0) = if geostatic {
        geostatic_stage(c, &mut m, log)?
    } else {
        (0, Vec::new())
    };
    m.reset_motion();
    // The geostatic stage is an initial state (FLAC computes it in small strain before the
    // dynamic stage goes large): the grid goes back to its reference coordinates with the
    // stresses kept. In large strain it had moved with the self-weight settlement (13 mm at the
    // surface of the paper's 10 m block), so a coupled DEM bed built on y = 0 started 13 mm
    // above the interface and fell.
    m.x.copy_from_slice(&m.grid.x0);
    dynamic_boundaries(c, &mut m)?;
    add_loads(c, &mut m)?;
    let dt_limit = m.stable_dt();
    let dt = match s.solver.dt {
        Some(dt) => {
            if dt > dt_limit {
                return Err(FdmError::Scenario {
                    path: "solver.dt".into(),
                    msg: format!("{dt:.4e} s is above the stable limit {dt_limit:.4e} s"),
                });
            }
            dt
        }
        None => s.solver.safety * dt_limit,
    };
    m.check_dt(dt)?;
    m.timers = Default::default();
    Ok(Prepared {
        model: m,
        dt,
        dt_limit,
        probes,
        lines,
        static_steps,
        e0,
    })
}

/// Whether the run has a geostatic stage (`geostatic.enabled`, by default when gravity is on),
/// and that the modulus laws and surcharges, which belong to that stage, have one.
fn geostatic_wanted(c: &Checked) -> Result<bool, FdmError> {
    let s = &c.scenario;
    let gravity_on = s.gravity.g[0] != 0.0 || s.gravity.g[1] != 0.0;
    let geostatic = s.geostatic.enabled.unwrap_or(gravity_on);
    let has_law = c.materials.iter().any(|m| m.modulus_law.is_some());
    if has_law && !(geostatic && gravity_on) {
        return Err(FdmError::Scenario {
            path: "materials[].modulus_law".into(),
            msg: "the modulus law of Eq. (8) needs the geostatic stage with gravity".into(),
        });
    }
    if !geostatic && !s.geostatic.surcharge.is_empty() {
        return Err(FdmError::Scenario {
            path: "geostatic.surcharge".into(),
            msg: "a surcharge is a load of the geostatic stage, which is off (geostatic.enabled = false or no gravity)".into(),
        });
    }
    Ok(geostatic)
}

/// Fails a step that is above the stable limit of the initial moduli (the final check, after
/// the modulus law, boundaries and damping are in place, is in [`prepare`]), so a hopeless step
/// fails before the static stage.
fn early_dt_check(c: &Checked, m: &mut Model, dt: f64) -> Result<(), FdmError> {
    let s = &c.scenario;
    let saved = m.damping;
    if s.damping.ratio > 0.0 {
        m.damping = Damping::rayleigh(s.damping.ratio, s.damping.frequency.unwrap_or(1.0));
    }
    let early = m.stable_dt();
    m.damping = saved;
    if dt > early {
        return Err(FdmError::Scenario {
            path: "solver.dt".into(),
            msg: format!("{dt:.4e} s is above the stable limit {early:.4e} s"),
        });
    }
    Ok(())
}

/// The geostatic stage: settles the model under gravity (and the surcharges) with local damping,
/// then applies the modulus laws; returns the steps it took and each law's E0 (Pa).
fn geostatic_stage(
    c: &Checked,
    m: &mut Model,
    log: &mut dyn FnMut(&str),
) -> Result<(u64, Vec<(String, f64)>), FdmError> {
    let s = &c.scenario;
    let mut e0 = Vec::new();
    let dt = m.static_dt(s.geostatic.local_damping);
    log(&format!(
        "geostatic stage: {} zones, dt {dt:.3e} s, local damping {}, ratio {:e}",
        m.grid.n_zones(),
        s.geostatic.local_damping,
        s.geostatic.ratio
    ));
    // the surcharge (the weight a coupled DEM bed will put on the surface) is a load of the
    // geostatic stage only: the coupled side's contact forces take its place
    let n_loads = m.loads.len();
    for (i, sc) in s.geostatic.surcharge.iter().enumerate() {
        let n = m.add_traction("top", sc.range, [0.0, -sc.pressure], TimeFn::Constant)?;
        if n == 0 {
            return Err(FdmError::Scenario {
                path: format!("geostatic.surcharge[{i}].range"),
                msg: format!("{:?} covers no part of the top boundary", sc.range),
            });
        }
        log(&format!(
            "geostatic stage: surcharge {:.4e} Pa on x = {:?} (removed when the stage ends)",
            sc.pressure, sc.range
        ));
    }
    let t = Instant::now();
    let static_steps = m.solve_static(
        dt,
        s.geostatic.local_damping,
        s.geostatic.ratio,
        s.geostatic.max_steps,
    )?;
    log(&format!(
        "geostatic stage: equilibrium after {static_steps} steps ({:.1} s), ratio {:.2e}",
        t.elapsed().as_secs_f64(),
        m.unbalanced_ratio()
    ));
    m.loads.truncate(n_loads);
    let g = (s.gravity.g[0].powi(2) + s.gravity.g[1].powi(2)).sqrt();
    let laws = m.apply_modulus_laws(|mi| {
        let li = c.layers.iter().position(|l| l.material == mi).unwrap_or(0);
        geostatic_p_top(&c.layers, &c.materials, li, g)
    });
    for (mi, v) in laws {
        log(&format!(
            "modulus law of {}: E0 = {v:.4e} Pa (E = e_top at the layer top)",
            c.materials[mi].name
        ));
        e0.push((c.materials[mi].name.clone(), v));
    }
    Ok((static_steps, e0))
}

/// The dynamic stage's boundaries: supports that go away leave their reactions as constant
/// forces, viscous boundaries take their place, and Rayleigh damping is switched on.
fn dynamic_boundaries(c: &Checked, m: &mut Model) -> Result<(), FdmError> {
    let s = &c.scenario;
    let fix_dyn = fixities(c, m, true);
    for n in 0..m.grid.n_gp() {
        for (i, bit) in [FIX_X, FIX_Y].iter().enumerate() {
            if m.fix[n] & bit != 0 && fix_dyn[n] & bit == 0 {
                m.applied[n][i] -= m.force[n][i];
            }
        }
    }
    m.fix = fix_dyn;
    let b = &s.boundaries;
    let bounds = m.grid.bounds();
    let (width, height) = (bounds[2] - bounds[0], bounds[3] - bounds[1]);
    for (k, (name, _, normal)) in SIDES.iter().enumerate() {
        if c.sides[k] == BoundaryKind::Viscous {
            let r = b
                .source_distance
                .unwrap_or(if *name == "bottom" || *name == "top" {
                    height
                } else {
                    0.5 * width
                });
            m.add_viscous_boundary(name, *normal, b.alpha_n, b.alpha_t, r)?;
        }
    }
    if s.damping.ratio > 0.0 {
        m.damping = Damping::rayleigh(s.damping.ratio, s.damping.frequency.unwrap_or(1.0));
    }
    Ok(())
}

/// The scenario's point loads and tractions.
fn add_loads(c: &Checked, m: &mut Model) -> Result<(), FdmError> {
    let s = &c.scenario;
    for (i, l) in s.loads.iter().enumerate() {
        let time = c.loads[i];
        match l.kind.as_str() {
            "point" => {
                let at = l.at.expect("checked");
                let gp = m.grid.nearest_gp(at);
                m.loads.push(PointLoad {
                    gp,
                    force: l.force.expect("checked"),
                    time,
                });
            }
            _ => {
                let group = l.group.clone().unwrap_or_else(|| "top".into());
                let n = m.add_traction(
                    &group,
                    l.range.expect("checked"),
                    l.traction.expect("checked"),
                    time,
                )?;
                if n == 0 {
                    return Err(FdmError::Scenario {
                        path: format!("loads[{i}].range"),
                        msg: format!("{:?} covers no part of the {group} boundary", l.range),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The stable time step of the dynamic stage of a scenario (s), without the safety factor:
/// [`Model::stable_dt`] of the prepared model (zones after the geostatic stage and the modulus
/// law of Eq. (8), FLAC's A / (c_p d_max), reduced for Rayleigh damping and for the springs and
/// dashpots of the viscous boundary, Eq. (9)-(10)). Runs [`prepare`] (the geostatic stage) with
/// `solver.dt` unset; the scenario's own `solver.dt` is ignored.
pub fn critical_dt(c: &Checked, log: &mut dyn FnMut(&str)) -> Result<f64, FdmError> {
    let mut c = c.clone();
    c.scenario.solver.dt = None;
    Ok(prepare(&c, log)?.dt_limit)
}

/// What a probe records, with its unit: the grid point's displacement, velocity and
/// acceleration and the zone's stresses, in the order of the history columns.
const PROBE_QUANTITIES: [(&str, &str); 10] = [
    ("ux", "m"),
    ("uy", "m"),
    ("vx", "m/s"),
    ("vy", "m/s"),
    ("ax", "m/s2"),
    ("ay", "m/s2"),
    ("sxx", "Pa"),
    ("syy", "Pa"),
    ("sxy", "Pa"),
    ("szz", "Pa"),
];

/// History channels of the probes: per probe ux, uy, vx, vy, ax, ay (grid point) and sxx, syy,
/// sxy, szz (zone).
pub fn probe_channels(probes: &[Probe]) -> Vec<(String, &'static str)> {
    let mut ch = Vec::new();
    for p in probes {
        for (q, u) in PROBE_QUANTITIES {
            ch.push((format!("{}.{q}", p.name), u));
        }
    }
    ch
}

/// Values of [`probe_channels`] now.
pub fn probe_values(m: &Model, probes: &[Probe], out: &mut Vec<f64>) {
    out.clear();
    for p in probes {
        let n = p.gp as usize;
        out.extend_from_slice(&[
            m.u[n][0],
            m.u[n][1],
            m.v[n][0],
            m.v[n][1],
            m.acc[n][0],
            m.acc[n][1],
        ]);
        let s = m.zone_stress(p.zone as usize);
        out.extend_from_slice(&[s[0], s[1], s[2], s[3]]);
    }
}

/// History channels of the lines: `<name>.<kkk>.syy` (Pa), k zero-padded to 3 digits.
pub fn line_channels(lines: &[Line]) -> Vec<(String, &'static str)> {
    let mut ch = Vec::new();
    for l in lines {
        for k in 0..l.zones.len() {
            ch.push((format!("{}.{k:03}.syy", l.name), "Pa"));
        }
    }
    ch
}

/// Appends the values of [`line_channels`] now (the area-weighted syy of each zone).
pub fn line_values(m: &Model, lines: &[Line], out: &mut Vec<f64>) {
    for l in lines {
        for &z in &l.zones {
            out.push(m.zone_stress(z as usize)[1]);
        }
    }
}

/// A ParaView piece of the current state: deformed grid, displacement and velocity vectors at grid
/// points, zone stresses and material index per zone.
pub fn snapshot(m: &Model) -> Piece {
    let nz = m.grid.n_zones();
    let points = (0..m.grid.n_gp()).map(|n| m.x_current(n)).collect();
    let cells = m
        .grid
        .zones
        .iter()
        .flat_map(|z| z.iter().copied())
        .collect();
    let mut comp: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(nz)).collect();
    for z in 0..nz {
        let s = m.zone_stress(z);
        for k in 0..4 {
            comp[k].push(s[k]);
        }
    }
    let [sxx, syy, sxy, szz]: [Vec<f64>; 4] = comp.try_into().expect("four components");
    Piece {
        points,
        kind: CellKind::Quad,
        cells,
        point_data: vec![
            Field::vector2("displacement", &m.u),
            Field::vector2("velocity", &m.v),
            Field::vector2("acceleration", &m.acc),
        ],
        cell_data: vec![
            Field::scalar("sxx", sxx),
            Field::scalar("syy", syy),
            Field::scalar("sxy", sxy),
            Field::scalar("szz", szz),
            Field::scalar(
                "material",
                m.grid.zone_material.iter().map(|&x| x as f64).collect(),
            ),
        ],
    }
}

/// Runs a checked scenario: geostatic stage, dynamic stage with outputs in `out_dir`
/// (default `output.dir` or `out/NAME`). `progress` is called with (steps done, total).
pub fn run(
    c: &Checked,
    out_dir: Option<&Path>,
    log: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Summary, FdmError> {
    let s = &c.scenario;
    let mut p = prepare(c, log)?;
    let dir = out_dir.map(|d| d.to_path_buf()).unwrap_or_else(|| {
        PathBuf::from(
            s.output
                .dir
                .clone()
                .unwrap_or_else(|| format!("out/{}", s.name)),
        )
    });
    let dt = p.dt;
    let total = (s.solver.duration / dt).ceil() as u64;
    log(&format!(
        "dynamic stage: {} zones, dt {dt:.3e} s (stable limit {:.3e} s), {total} steps to {} s",
        p.model.grid.n_zones(),
        p.dt_limit,
        s.solver.duration
    ));
    let mut files = Vec::new();
    let mut chans = probe_channels(&p.probes);
    chans.extend(line_channels(&p.lines));
    let mut hist = if chans.is_empty() {
        None
    } else {
        let path = dir.join(format!("{}_history.h5", s.name));
        let refs: Vec<(&str, &str)> = chans.iter().map(|(a, b)| (a.as_str(), *b)).collect();
        let mut h = HistoryWriter::create(&path, &refs)?;
        h.set_attr("scenario", &s.name)?;
        h.set_attr("solver", "fdm (FLAC-style explicit finite differences)")?;
        h.set_attr("dt", &format!("{dt:e}"))?;
        files.push(path);
        Some(h)
    };
    let hist_every = s
        .output
        .history_interval
        .map(|h| ((h / dt).round() as u64).max(1))
        .unwrap_or(1);
    let snap_every = if s.output.snapshot_interval > 0.0 {
        ((s.output.snapshot_interval / dt).round() as u64).max(1)
    } else {
        0
    };
    let mut pvd = if snap_every > 0 {
        let mut series = PvdSeries::new(&dir, &s.name)?;
        series.add(0.0, &snapshot(&p.model))?;
        files.push(series.pvd_path());
        Some(series)
    } else {
        None
    };
    let mut vals = Vec::new();
    if let Some(h) = hist.as_mut() {
        probe_values(&p.model, &p.probes, &mut vals);
        line_values(&p.model, &p.lines, &mut vals);
        h.append(0.0, &vals)?;
    }
    let t0 = Instant::now();
    let flush_every = (total / 100).max(1);
    for k in 1..=total {
        p.model.step(dt);
        if k % 1000 == 0 || k == total {
            p.model.check_finite()?;
        }
        if let Some(h) = hist.as_mut() {
            if k % hist_every == 0 || k == total {
                probe_values(&p.model, &p.probes, &mut vals);
                line_values(&p.model, &p.lines, &mut vals);
                h.append(p.model.time, &vals)?;
            }
            if k % flush_every == 0 {
                h.flush()?;
            }
        }
        if let Some(series) = pvd.as_mut() {
            if k % snap_every == 0 {
                series.add(p.model.time, &snapshot(&p.model))?;
            }
        }
        if k % 64 == 0 || k == total {
            progress(k, total);
        }
    }
    if let Some(h) = hist {
        h.finish()?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let zones = p.model.grid.n_zones();
    if total > 0 {
        log(&format!(
            "dynamic stage: {total} steps in {wall:.2} s, {:.2} M zone-steps/s",
            (zones as f64 * total as f64) / wall / 1e6
        ));
        let tm = &p.model.timers;
        let tot = tm.total().as_secs_f64().max(1e-12);
        let mut parts: Vec<String> = Vec::new();
        if tm.zone_pass.as_secs_f64() > 0.0 {
            parts.push(format!(
                "zone_pass (strain_rates + stresses + corner forces) {:.0} %",
                100.0 * tm.zone_pass.as_secs_f64() / tot
            ));
        }
        for st in crate::model::Stage::ALL {
            let t = tm.stage[st as usize].as_secs_f64();
            if t > 0.0 {
                parts.push(format!("{} {:.0} %", st.name(), 100.0 * t / tot));
            }
        }
        log(&format!("stage times: {}", parts.join(", ")));
    }
    Ok(Summary {
        static_steps: p.static_steps,
        dynamic_steps: total,
        dt,
        dt_limit: p.dt_limit,
        e0: p.e0,
        wall,
        zones,
        files,
    })
}
