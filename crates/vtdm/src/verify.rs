//! The verification suite (`vtdm verify`): each case compares the model with a closed form, an
//! independent implementation (the direct-stiffness beam of `dsm`, the Newmark integrator) or
//! the paper's figures. Tests in `tests/verify.rs` assert the same tolerances.

use crate::contact::{hertz_constant, hertz_force};
use crate::dsm::beam_on_springs;
use crate::error::Result;
use crate::integrate::{run, Integrator};
use crate::model::Model;
use crate::params::TrackParams;
use crate::scenario::{Plan, Scenario};
use record::{Case, Report};
use std::f64::consts::PI;
use std::time::Instant;

/// The shipped paper scenario (HXD1, 25 t, 80 km/h), embedded so verify needs no file paths.
pub const PAPER_SCENARIO: &str = include_str!("../../../scenarios/vtdm/paper-hxd1.toml");

pub fn paper_scenario() -> Scenario {
    toml::from_str(PAPER_SCENARIO).expect("the shipped paper scenario parses")
}

/// The paper scenario without its sensors.
fn paper_variant() -> Scenario {
    let mut sc = paper_scenario();
    sc.sensors.clear();
    sc
}

/// A shortened variant: the rail model sized to the shorter run (fewer sleepers and modes).
fn short_variant(paper: &Scenario, duration: f64) -> Scenario {
    let mut sc = paper.clone();
    sc.run.duration = duration;
    sc.track.sleeper_count = 0;
    sc
}

/// Wheel-force statistics of a run over t >= `from`.
#[derive(Debug, Clone, Copy)]
pub struct ForceStats {
    pub mean: f64,
    pub max: f64,
    pub min: f64,
    /// Largest downward displacement of each tracked sleeper (index given to `run_stats`).
    pub sleeper_peak: f64,
    pub wall: f64,
}

/// Runs and collects force statistics (every step) and the peak downward displacement of
/// sleeper `track_sleeper`.
pub fn run_stats(
    model: &Model,
    plan: &Plan,
    from: f64,
    track_sleeper: usize,
) -> Result<ForceStats> {
    let (mut sum, mut cnt, mut max, mut min, mut sp) = (0.0, 0usize, f64::MIN, f64::MAX, f64::MIN);
    let n = model.n_modes;
    let t0 = Instant::now();
    run(model, plan.integrator, plan.dt, plan.steps, 1, &mut |s| {
        if s.time >= from {
            for &p in &s.scratch.contact {
                sum += p;
                cnt += 1;
                max = max.max(p);
                min = min.min(p);
            }
            sp = sp.max(s.x[n + track_sleeper]);
        }
        Ok(())
    })?;
    Ok(ForceStats {
        mean: sum / cnt.max(1) as f64,
        max,
        min,
        sleeper_peak: sp,
        wall: t0.elapsed().as_secs_f64(),
    })
}

/// Time at which the whole vehicle runs on the fully faded-in irregularity.
pub fn fade_end_time(sc: &Scenario) -> f64 {
    sc.irregularity.fade_in / sc.speed().max(1e-9)
}

/// The rail-only static solve with the sleepers held fixed: (omega^2 + sum_i k_p Z_i Z_i^T) q = P Z(x0).
/// Returns (centre share, deflection under the load, moment under the load).
pub fn pad_only_static(model: &Model, x0: f64, p: f64) -> Result<(f64, f64, f64)> {
    let n = model.n_modes;
    let (_, _, k) = model.assemble_linear();
    let nd = model.n_dofs();
    let kq = nalgebra::DMatrix::from_fn(n, n, |i, j| k[i * nd + j]);
    let mut sines = vec![0.0; n];
    model.mode_sines(x0, &mut sines);
    let rhs = nalgebra::DVector::from_iterator(n, sines.iter().map(|s| p * model.zscale * s));
    let q = kq
        .lu()
        .solve(&rhs)
        .ok_or_else(|| crate::VtdmError::Singular {
            what: "pad-only static rail".into(),
        })?;
    let q = q.as_slice();
    let ic = model.sleepers.nearest(x0);
    let zr = |x: f64| model.rail_displacement(x, q);
    let share = model.sleepers.pad_k[ic] * zr(model.sleepers.x[ic]) / p;
    let mut forces = vec![(x0, p)];
    for i in 0..model.n_sleepers() {
        let xi = model.sleepers.x[i];
        forces.push((xi, -model.sleepers.pad_k[i] * zr(xi)));
    }
    Ok((share, zr(x0), model.rail_moment(x0, q, &forces)))
}

fn hanging_case(base: &Scenario) -> Result<(f64, f64, f64)> {
    let mut sc = base.clone();
    // the sleeper nearest the middle of the run's wheel path, passed by all four wheels
    let (m0, plan) = sc.build()?;
    let xs = 0.5 * (m0.wheel_positions(0.0)[0] + m0.wheel_positions(sc.run.duration)[3]);
    let i = m0.sleepers.nearest(xs);
    let x = m0.sleepers.x[i];
    let healthy = run_stats(&m0, &plan, 0.0, i)?;
    sc.defects.push(crate::Defect::HangingSleeper {
        position: x,
        gap: 1e-3,
    });
    let (m1, plan1) = sc.build()?;
    let hanging = run_stats(&m1, &plan1, 0.0, i)?;
    Ok((
        hanging.sleeper_peak / healthy.sleeper_peak,
        healthy.sleeper_peak,
        hanging.sleeper_peak,
    ))
}

/// Runs every case.
pub fn run_all() -> Result<Report> {
    let mut rep = Report::new("vtdm");
    let paper = paper_variant();
    let w_ref = paper.vehicle.static_wheel_load();
    let cases = [
        static_wheel_load(&paper, w_ref)?,
        hertz_compression(&paper)?,
        rail_mode_frequencies(&paper)?,
        pad_only(&paper)?,
        static_rail_deflection(&paper, w_ref)?,
        zhai_vs_newmark(&paper)?,
        mode_count_convergence(&paper)?,
        paper_case_forces(&paper, w_ref)?,
        hanging_sleeper(&paper)?,
        rose_cases(TrackParams::default().mode_half_wavelength)?,
    ];
    for c in cases.into_iter().flatten() {
        rep.push(c);
    }
    Ok(rep)
}

/// static_wheel_load: smooth rail, 0.36 km/h
fn static_wheel_load(paper: &Scenario, w_ref: f64) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let mut sc = short_variant(paper, 0.5);
    sc.irregularity = Default::default();
    sc.run.speed_km_h = 0.36;
    let (m, plan) = sc.build()?;
    let st = run_stats(&m, &plan, 0.0, 0)?;
    rep.push(Case::relative(
        "static_wheel_load",
        st.mean,
        w_ref,
        0.005,
        "N",
        "(Mc/8 + Mt/4 + Mw/2) g, Table A1 masses, g = 9.81 (statically determinate vehicle)",
    ));
    Ok(rep)
}

/// hertz_compression_125kN: invert the coded contact law by bisection, compare with G P^(2/3)
fn hertz_compression(paper: &Scenario) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let g = hertz_constant(paper.vehicle.wheel_radius);
    let (mut lo, mut hi) = (0.0f64, 1e-2f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if hertz_force(mid, g) < 125e3 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let reference = 4.57e-8 * 0.43f64.powf(-0.149) * 125e3f64.powf(2.0 / 3.0);
    rep.push(Case::relative(
        "hertz_compression_125kN",
        0.5 * (lo + hi),
        reference,
        1e-6,
        "m",
        "closed form dz = G P^(2/3), G = 4.57e-8 R^-0.149, R = 0.43 m (issue: 1.2956e-4 m)",
    ));
    Ok(rep)
}

/// rail_mode_frequency_k1/_k10: from the assembled stiffness and mass of the model
fn rail_mode_frequencies(paper: &Scenario) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let (pm, _) = paper.build()?;
    let (mdiag, _, k) = pm.assemble_linear();
    let nd = pm.n_dofs();
    let ei = pm.track.rail_youngs_modulus * pm.track.rail_inertia;
    let l = pm.length;
    for kk in [1usize, 10] {
        // rail-only block (pads removed): K_kk minus the pad contributions
        let mut kq = k[(kk - 1) * nd + (kk - 1)];
        for i in 0..pm.n_sleepers() {
            kq -= pm.sleepers.pad_k[i] * pm.phi[i * pm.n_modes + kk - 1].powi(2);
        }
        let f = (kq / mdiag[kk - 1]).sqrt() / (2.0 * PI);
        let reference = (kk * kk) as f64 * PI / (2.0 * l * l) * (ei / pm.track.rail_mass).sqrt();
        rep.push(Case::relative(
            &format!("rail_mode_frequency_k{kk}"),
            f,
            reference,
            1e-9,
            "Hz",
            &format!(
                "simply supported Euler-Bernoulli beam, f_k = k^2 pi/(2 l^2) sqrt(EI/m), l = {l} m"
            ),
        ));
    }
    Ok(rep)
}

/// pad_only_*: static 100 kN over the middle sleeper, sleepers fixed
fn pad_only(paper: &Scenario) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let mut sc = paper.clone();
    sc.track.rail_inertia = 3.217e-5;
    sc.track.rail_youngs_modulus = 2.14e11;
    sc.track.pad_stiffness = 1.2e8;
    let (m, _) = sc.build()?;
    let x0 = m.sleepers.x[m.n_sleepers() / 2];
    let (share, defl, mom) = pad_only_static(&m, x0, 1e5)?;
    let d = beam_on_springs(2.14e11 * 3.217e-5, 1.2e8, 0.6, 1e5, 100);
    let src = |what: &str, v: f64| {
        format!(
            "exact beam on discrete elastic supports (issue value); independent direct-stiffness \
             beam (dsm.rs) gives {what} = {v:.6e}; modal model {} modes, l = {} m",
            m.n_modes, m.length
        )
    };
    rep.push(Case::relative(
        "pad_only_centre_share",
        share,
        0.48773,
        0.02,
        "-",
        &src("share", d.centre_share),
    ));
    rep.push(Case::relative(
        "pad_only_deflection",
        defl,
        4.0644e-4,
        0.02,
        "m",
        &src("deflection", d.deflection),
    ));
    rep.push(Case::relative(
        "pad_only_moment",
        mom,
        12566.0,
        0.02,
        "N m",
        &src("moment", d.moment),
    ));
    Ok(rep)
}

/// static_rail_deflection_series_support: the model's static state (four wheel loads, shear
/// coupling off so each support is pad, ballast and subgrade in series) against the
/// direct-stiffness beam on discrete springs of the series stiffness
fn static_rail_deflection(paper: &Scenario, w_ref: f64) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let mut sc = paper.clone();
    sc.irregularity = Default::default();
    sc.track.shear_coupling = false;
    let (m, _) = sc.build()?;
    let x = m.static_state()?;
    let xw = m.wheel_positions(0.0);
    let q = &x[..m.n_modes];
    let s = &m.sleepers;
    let sup: Vec<(f64, f64)> = (0..m.n_sleepers())
        .map(|i| {
            let k = 1.0 / (1.0 / s.pad_k[i] + 1.0 / s.ballast_k[i] + 1.0 / s.subgrade_k[i]);
            (s.x[i], k)
        })
        .collect();
    let loads: Vec<(f64, f64)> = xw.iter().map(|&xj| (xj, w_ref)).collect();
    let ei = m.track.rail_youngs_modulus * m.track.rail_inertia;
    let dsm = crate::dsm::beam_on_springs_general(ei, &sup, &loads);
    let model_mean = xw.iter().map(|&xj| m.rail_displacement(xj, q)).sum::<f64>() / 4.0;
    let dsm_mean = dsm.iter().sum::<f64>() / 4.0;
    rep.push(Case::relative(
        "static_rail_deflection_series_support",
        model_mean,
        dsm_mean,
        0.01,
        "m",
        &format!(
            "independent direct-stiffness beam on {} springs of the series pad-ballast-subgrade \
             stiffness ({:.4e} N/m), four static wheel loads; mean rail deflection under the wheels",
            m.n_sleepers(),
            sup[0].1
        ),
    ));
    Ok(rep)
}

/// zhai_vs_newmark_peak_force: the paper's case, 0.3 s, dt = 1e-5 s with both integrators
fn zhai_vs_newmark(paper: &Scenario) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let mut sc = short_variant(paper, 0.3);
    sc.run.dt = 1e-5;
    let from = 0.0;
    sc.run.integrator = Integrator::Zhai;
    let (m, plan) = sc.build()?;
    let a = run_stats(&m, &plan, from, 0)?;
    sc.run.integrator = Integrator::Newmark;
    let (m, plan) = sc.build()?;
    let b = run_stats(&m, &plan, from, 0)?;
    rep.push(Case::absolute(
        "zhai_vs_newmark_peak_force",
        (a.max - b.max).abs() / b.max,
        0.0,
        0.01,
        "-",
        &format!(
            "implicit Newmark average acceleration (independent integrator, fixed-point contact): \
             peak {:.1} N (Zhai {:.1} N), 0.3 s of the paper case, dt = 1e-5 s",
            b.max, a.max
        ),
    ));
    Ok(rep)
}

/// mode_count_convergence: N and 2N modes at the same step
fn mode_count_convergence(paper: &Scenario) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let mut sc = short_variant(paper, 0.5);
    let (m1, _) = sc.build()?;
    let n1 = m1.n_modes;
    sc.track.mode_count = 2 * n1;
    let (m2, plan2) = sc.build()?;
    let mut p1 = plan2.clone();
    p1.dt = plan2.dt;
    let from = fade_end_time(&sc);
    let a = run_stats(&m1, &p1, from, 0)?;
    let b = run_stats(&m2, &plan2, from, 0)?;
    rep.push(Case::absolute(
        "mode_count_convergence",
        (a.max - b.max).abs() / b.max,
        0.0,
        0.01,
        "-",
        &format!(
            "peak wheel force with N = {n1} ({:.1} N) vs 2N = {} ({:.1} N) modes, dt = {:.2e} s, 0.5 s of the paper case",
            a.max, 2 * n1, b.max, plan2.dt
        ),
    ));
    Ok(rep)
}

/// paper case: mean and max wheel force
fn paper_case_forces(paper: &Scenario, w_ref: f64) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let (m, plan) = paper.build()?;
    let st = run_stats(&m, &plan, fade_end_time(paper), 0)?;
    rep.push(Case::relative(
        "paper_case_mean_force",
        st.mean,
        w_ref,
        0.02,
        "N",
        "static wheel load (Mc/8 + Mt/4 + Mw/2) g; paper Fig. 9 fluctuates about it",
    ));
    rep.push(Case::relative(
        "paper_case_max_force",
        st.max,
        180e3,
        0.12,
        "N",
        "paper Fig. 9 maximum about 180 kN (field 140.2 to 180.3 kN, Fig. 16); irregularity in scenarios/vtdm/paper-hxd1.toml",
    ));
    Ok(rep)
}

/// hanging_sleeper_gap_effect
fn hanging_sleeper(paper: &Scenario) -> Result<Vec<Case>> {
    let mut rep = Vec::new();
    let (ratio, a, b) = hanging_case(paper)?;
    let mut c = Case::absolute(
        "hanging_sleeper_gap_effect",
        ratio,
        1.0,
        f64::INFINITY,
        "-",
        &format!(
            "peak sleeper displacement with a 1 mm gap ({b:.4e} m) / without ({a:.4e} m); pass = value > 1"
        ),
    );
    c.rel_error = ratio - 1.0;
    c.tolerance = 0.0;
    c.pass = ratio > 1.0;
    rep.push(c);
    Ok(rep)
}

/// The comparison setting of the peer code ROSE (an independent finite-element rail with
/// implicit integration): the paper's vehicle (Table A1) and track (Table A2) at 80 km/h with
/// the ballast shear coupling off and the support values stated in issue 23 given directly (not
/// from the pyramid model), so both codes see the same springs. The rear wheel starts 10 m from
/// the rail's left end and the front wheel ends at least 10 m from its right end, so the
/// simply supported ends do not reach the wheels. Only the rail resolution is left free.
pub fn rose_scenario(mode_half_wavelength: f64, duration: f64) -> Scenario {
    let mut sc = Scenario::default();
    sc.sensors.clear();
    sc.irregularity = Default::default();
    sc.run.speed_km_h = 80.0;
    sc.run.duration = duration;
    sc.run.start = Some(ROSE_END_DISTANCE);
    sc.run.margin = ROSE_END_DISTANCE;
    let t = &mut sc.track;
    t.shear_coupling = false;
    t.ballast_stiffness = Some(1.086e8);
    t.ballast_mass = Some(815.0);
    t.ballast_damping = 5.88e4;
    t.subgrade_stiffness = Some(1.074e8);
    t.subgrade_damping = 3.115e4;
    t.pad_stiffness = 1.2e8;
    t.pad_damping = 5.0e4;
    t.sleeper_count = 0;
    t.mode_count = 0;
    t.mode_half_wavelength = mode_half_wavelength;
    sc
}

/// Distance of the wheels from the rail model's ends in the ROSE setting, m.
const ROSE_END_DISTANCE: f64 = 10.0;
/// The front wheel rolls this far on smooth rail before the dip starts, m: the start from the
/// static state has settled by then.
const ROSE_DIP_LEAD_IN: f64 = 4.0;
/// Depth and length of the ROSE cosine dip, m.
const ROSE_DIP: (f64, f64) = (2e-3, 1.0);
/// Smooth-rail run of the ripple case: the first `ROSE_RIPPLE_SETTLE` s are dropped, the rest
/// (about 17 sleeper bays) folded.
const ROSE_RIPPLE_DURATION: f64 = 0.55;
const ROSE_RIPPLE_SETTLE: f64 = 0.1;
/// Position bins per sleeper bay in the fold (1 cm at 0.6 m spacing).
const ROSE_RIPPLE_BINS: usize = 60;

/// The leading wheel's largest wheel-rail force over the ROSE cosine dip,
/// r = (d/2)(1 - cos 2 pi (x - x0)/L), d = 2 mm, L = 1 m, centred at the mid-span between two
/// sleepers about 4 m ahead of the leading wheel's start. Returns (peak N, model).
pub fn rose_dip_peak(mode_half_wavelength: f64) -> Result<(f64, Model)> {
    let (d, l) = ROSE_DIP;
    let v = 80.0 / 3.6;
    // the run ends when the front wheel is one dip length past the dip's end
    let duration = (ROSE_DIP_LEAD_IN + 2.0 * l) / v;
    let mut sc = rose_scenario(mode_half_wavelength, duration);
    let front0 = ROSE_END_DISTANCE + {
        let o = sc.vehicle.wheel_offsets();
        o[0] - o[3]
    };
    // mid-spans lie at whole multiples of the spacing (sleeper i at (i + 1/2) spacing)
    let s = sc.track.sleeper_spacing;
    let centre = ((front0 + ROSE_DIP_LEAD_IN + 0.5 * l) / s).round() * s;
    sc.defects.push(crate::Defect::DippedJoint {
        position: centre,
        depth: d,
        length: l,
    });
    let (m, plan) = sc.build()?;
    let mut peak = f64::MIN;
    run(&m, plan.integrator, plan.dt, plan.steps, 1, &mut |s| {
        peak = peak.max(s.scratch.contact[0]);
        Ok(())
    })?;
    Ok((peak, m))
}

/// Peak-to-peak of the leading wheel's smooth-rail force averaged over its position in the
/// sleeper bay: the steady-state force is folded by x mod spacing into `ROSE_RIPPLE_BINS` bins,
/// averaged per bin, and max - min taken. The average removes the vehicle's slow motion and
/// leaves the parametric excitation of the discrete supports. Returns (ripple N, model).
pub fn rose_sleeper_ripple(mode_half_wavelength: f64) -> Result<(f64, Model)> {
    let sc = rose_scenario(mode_half_wavelength, ROSE_RIPPLE_DURATION);
    let (m, plan) = sc.build()?;
    let s = m.track.sleeper_spacing;
    let mut sum = [0.0f64; ROSE_RIPPLE_BINS];
    let mut cnt = [0usize; ROSE_RIPPLE_BINS];
    run(&m, plan.integrator, plan.dt, plan.steps, 1, &mut |smp| {
        if smp.time >= ROSE_RIPPLE_SETTLE {
            let x = smp.scratch.wheel_x[0].rem_euclid(s);
            let b = ((x / s * ROSE_RIPPLE_BINS as f64) as usize).min(ROSE_RIPPLE_BINS - 1);
            sum[b] += smp.scratch.contact[0];
            cnt[b] += 1;
        }
        Ok(())
    })?;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (s, &c) in sum.iter().zip(&cnt) {
        if c == 0 {
            return Err(crate::VtdmError::invalid(
                "rose_sleeper_ripple",
                c,
                "a position bin of the sleeper bay received no sample (step too long)",
            ));
        }
        let mean = s / c as f64;
        lo = lo.min(mean);
        hi = hi.max(mean);
    }
    Ok((hi - lo, m))
}

/// rose_dip_peak_p1, rose_sleeper_ripple: the model against the peer code ROSE at the given
/// rail resolution (the suite passes `vtdm`'s default).
fn rose_cases(mode_half_wavelength: f64) -> Result<Vec<Case>> {
    let (peak, m) = rose_dip_peak(mode_half_wavelength)?;
    let (ripple, m2) = rose_sleeper_ripple(mode_half_wavelength)?;
    let setting = "ROSE (independent FE rail code, implicit integration) as stated in issue 23: \
                   Table A1/A2 vehicle and track, shear coupling off, Kb 1.086e8 N/m, Mb 815 kg, \
                   Cb 5.88e4 N s/m, Kf 1.074e8 N/m, Cf 3.115e4 N s/m, pad 1.2e8 N/m and \
                   5e4 N s/m, 80 km/h, wheels >= 10 m from the rail's ends";
    Ok(vec![
        Case::relative(
            "rose_dip_peak_p1",
            peak,
            237_260.0,
            0.01,
            "N",
            &format!(
                "{setting}; leading wheel's peak force over a cosine dip d = 2 mm, L = 1 m \
                 centred at mid-span; {} modes (half wavelength {mode_half_wavelength} m), l = {} m",
                m.n_modes, m.length
            ),
        ),
        Case::relative(
            "rose_sleeper_ripple",
            ripple,
            942.0,
            0.05,
            "N",
            &format!(
                "{setting}; peak-to-peak of the smooth-rail leading-wheel force averaged over its \
                 position in the sleeper bay ({ROSE_RIPPLE_BINS} bins, t >= {ROSE_RIPPLE_SETTLE} s); \
                 {} modes (half wavelength {mode_half_wavelength} m), l = {} m",
                m2.n_modes, m2.length
            ),
        ),
    ])
}

/// CPU time of this process (user + system), s, from /proc/self/stat (Linux; 0 elsewhere).
/// Reported beside wall time because the benchmark machine is shared.
fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // field 14 is index 11 after the state field (index 0 = field 3); clock ticks at 100 Hz
    (ticks(11) + ticks(12)) / 100.0
}

/// Times a 1 s passage of the paper case (no per-step output), best of `repeat`.
pub fn bench(repeat: usize) -> Result<String> {
    let mut sc = paper_variant();
    sc.run.duration = 1.0;
    let t_build = Instant::now();
    let (m, plan) = sc.build()?;
    let build = t_build.elapsed().as_secs_f64();
    let mut best = f64::MAX;
    let mut best_cpu = f64::MAX;
    let mut peak = 0.0;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let c0 = process_cpu_seconds();
        let mut pk = 0.0f64;
        run(&m, plan.integrator, plan.dt, plan.steps, 100, &mut |s| {
            pk = s.scratch.contact.iter().fold(pk, |a, &b| a.max(b));
            Ok(())
        })?;
        best = best.min(t0.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(process_cpu_seconds() - c0);
        peak = pk;
    }
    Ok(format!(
        "vtdm bench: 1 s passage, {} modes, {} sleepers ({} dofs), dt = {:.3e} s, {} steps: \
         best of {repeat}: {best:.3} s wall, {best_cpu:.2} s CPU (model build {build:.3} s); \
         peak force (sampled) {:.1} kN",
        m.n_modes,
        m.n_sleepers(),
        m.n_dofs(),
        plan.dt,
        plan.steps,
        peak / 1e3
    ))
}
