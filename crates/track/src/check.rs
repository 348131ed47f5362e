//! The validation cases of issue 7: the run's recordings and envelopes against the paper's
//! figures (section 3.2, Figs. 17-24) and the field values it cites, with the issue's
//! tolerances (`docs/targets.md`).
//!
//! What each value is computed from (all peaks over t >= the load start t0):
//! - rail moments: the raw `rail_m.<k>` history of every rail bond over the ballast bed
//!   (between its end walls; Fig. 17 is a simulation output, not a field sensor), largest
//!   positive (sagging) and largest negative (hogging, reported as a magnitude); the maxima of
//!   the whole rail, over the springs beyond the bed too, are given in the cases' sources;
//! - sleeper displacement: the `sleeper_disp` recording (relative to the subgrade surface,
//!   downward positive, 1000 Hz, anti-alias low-pass 400 Hz), largest value;
//! - sleeper acceleration: `sleeper_acc` (the paper's 500 Hz low-pass, 5000 Hz), largest |a|;
//! - rail acceleration: `rail_acc` (5000 Hz, anti-alias 2000 Hz; the field's rail record is not
//!   said to be filtered), largest |a|;
//! - subgrade stress: `subgrade_stress` (dynamic, compression positive, 1000 Hz), largest value;
//! - subgrade acceleration: `subgrade_acc` (5000 Hz, anti-alias 2000 Hz), largest |a|;
//! - mean of the maximum surface stress: the FDM surface line through the `subgrade_stress`
//!   chain, mean over the points from 1 m to (bed length - 1 m) measured from the bed's left
//!   end wall (the paper's x = 1 m to 7.4 m of its 8.4 m bed; the DEM's own x origin is not the
//!   paper's, `track-meta.json` gives the bed's end walls);
//! - when the rail moments or the surface line are missing from the histories, their cases
//!   fail with value NaN and the cause (file and channel) in their source; the recordings'
//!   sensors must all be present (an error otherwise);
//! - ballast order: 1 when the peak |a| of `ballast_acc_015` (300 Hz low-pass) exceeds that of
//!   `ballast_acc_030`, else 0.

use crate::recordings::{
    compute, mean_window, moment_envelope, surface_max_stress, PostError, Recordings, Run,
};
use record::{Case, Report};
use std::path::Path;

/// Reference value, tolerance (relative unless stated), unit and source of each case.
pub const RAIL_MOMENT_POS: (f64, f64) = (32_000.0, 0.25);
pub const RAIL_MOMENT_NEG: (f64, f64) = (10_000.0, 0.40);
pub const SLEEPER_DISP: (f64, f64) = (1.2e-3, 0.25);
pub const SLEEPER_ACC: (f64, f64) = (20.6, 0.40);
pub const RAIL_ACC: (f64, f64) = (98.1, 0.50);
pub const SUBGRADE_STRESS: (f64, f64) = (75_000.0, 0.33);
pub const SUBGRADE_ACC: (f64, f64) = (4.0, 0.50);
pub const SURFACE_MEAN: (f64, f64) = (61_500.0, 0.25);

/// Reads the run in `out` and evaluates the cases (suite "track").
pub fn check(out: &Path) -> Result<Report, PostError> {
    check_until(out, None)
}

/// [`check`] on the rows at t <= `until` only ([`Run::until`]) when it is given.
pub fn check_until(out: &Path, until: Option<f64>) -> Result<Report, PostError> {
    let mut run = Run::load(out)?;
    if let Some(t) = until {
        run = run.until(t)?;
    }
    let rec = compute(&run)?;
    cases(&run, &rec)
}

/// The cases of a run whose recordings are computed already.
pub fn cases(run: &Run, rec: &Recordings) -> Result<Report, PostError> {
    let t0 = rec.load_start_time;
    let mut r = Report::new("track");
    let (pos, neg) = moment_maxima(run);
    r.push(Case::relative(
        "rail_moment_max_positive",
        pos.0,
        RAIL_MOMENT_POS.0,
        RAIL_MOMENT_POS.1,
        "N m",
        &format!(
            "paper Fig. 17: M+max about 32 kN m under the wheels (close to Nielsen and Oscarsson \
             2004); {}",
            pos.1
        ),
    ));
    r.push(Case::relative(
        "rail_moment_max_negative",
        neg.0,
        RAIL_MOMENT_NEG.0,
        RAIL_MOMENT_NEG.1,
        "N m",
        &format!(
            "paper Fig. 17: M-max about 10 kN m between the wheels (close to Fallah Nafari et al. \
             2018); {}",
            neg.1
        ),
    ));
    r.push(Case::relative(
        "sleeper_displacement_max",
        rec.get("sleeper_disp")?.max_after(t0),
        SLEEPER_DISP.0,
        SLEEPER_DISP.1,
        "m",
        "paper Fig. 18: about 1.2 mm, sim and field; ours: max of the sleeper_disp recording \
         (sleeper relative to the subgrade surface, downward, 1000 Hz)",
    ));
    r.push(Case::relative(
        "sleeper_acceleration_max",
        rec.get("sleeper_acc")?.peak_abs_after(t0),
        SLEEPER_ACC.0,
        SLEEPER_ACC.1,
        "m/s2",
        "paper Fig. 20: about 2.1 g, sim and field; ours: peak |a| of sleeper_acc (low-pass \
         500 Hz, 5000 Hz)",
    ));
    r.push(Case::relative(
        "rail_acceleration_max",
        rec.get("rail_acc")?.peak_abs_after(t0),
        RAIL_ACC.0,
        RAIL_ACC.1,
        "m/s2",
        "paper Fig. 19: field 10 g (paper sim 15 g); ours: peak |a| of rail_acc (5000 Hz, \
         anti-alias 2000 Hz)",
    ));
    r.push(Case::relative(
        "subgrade_stress_peak",
        rec.get("subgrade_stress")?.max_after(t0),
        SUBGRADE_STRESS.0,
        SUBGRADE_STRESS.1,
        "Pa",
        "paper Fig. 22 and 3.2.3: field 50 to 100 kPa (Mei et al. 2019; Bian et al. 2014), \
         paper sim 61.8 kPa; ours: max of subgrade_stress (dynamic, compression positive)",
    ));
    r.push(Case::relative(
        "subgrade_acceleration_peak",
        rec.get("subgrade_acc")?.peak_abs_after(t0),
        SUBGRADE_ACC.0,
        SUBGRADE_ACC.1,
        "m/s2",
        "paper Fig. 23 and 3.2.3: field 2 to 6 m/s2 (Cui et al. 2014; Chebli et al. 2008), paper \
         sim 6 m/s2; ours: peak |a| of subgrade_acc (5000 Hz)",
    ));
    let (mean, how) = surface_mean(run);
    r.push(Case::relative(
        "subgrade_stress_mean_x1_7.4",
        mean,
        SURFACE_MEAN.0,
        SURFACE_MEAN.1,
        "Pa",
        &format!(
            "paper Fig. 24: mean 61.5 kPa of the max dynamic surface stress from x = 1 m to \
             7.4 m; {how}"
        ),
    ));
    let p15 = rec.get("ballast_acc_015")?.peak_abs_after(t0);
    let p30 = rec.get("ballast_acc_030")?.peak_abs_after(t0);
    r.push(Case::absolute(
        "ballast_acc_015_over_030",
        if p15 > p30 { 1.0 } else { 0.0 },
        1.0,
        0.0,
        "1",
        &format!(
            "paper Fig. 21: the 0.15 m ballast acceleration exceeds the 0.30 m one; ours: peaks \
             {p15:.3} and {p30:.3} m/s2 (300 Hz low-pass)"
        ),
    ));
    Ok(r)
}

/// Why a case could not be computed: the envelope and the surface line are inputs of their own
/// (contract items 4 and 6), and when one is missing its cases fail with the cause in their
/// source instead of hiding the table.
fn missing(e: &PostError) -> String {
    format!("NOT COMPUTED: {e}")
}

/// The largest positive and negative rail moments over the ballast bed, each with the text of
/// its source (where it is, and the whole rail's maximum).
fn moment_maxima(run: &Run) -> ((f64, String), (f64, String)) {
    match moment_envelope(run) {
        Ok(env) => {
            // Fig. 17's maxima are "beneath the wheelsets" and "between the wheelsets" of the
            // modelled track: the bonds over the ballast bed (between its end walls). Beyond
            // the bed the rail rests on stand-in springs (docs/physics.md), and a wheel near
            // the rail's free end or a change of support there bends it in ways the paper's
            // figure does not describe; those maxima are given in the source.
            let [b0, b1] = run.meta.bed_x;
            let over_bed = |e: &&(f64, f64, f64)| e.0 >= b0 && e.0 <= b1;
            let most = |it: &mut dyn Iterator<Item = (f64, f64)>, sign: f64| {
                it.fold((f64::NAN, f64::NEG_INFINITY), |a, b| {
                    if sign * b.1 > a.1 {
                        (b.0, sign * b.1)
                    } else {
                        a
                    }
                })
            };
            let (xp, mp) = most(&mut env.iter().filter(over_bed).map(|e| (e.0, e.1)), 1.0);
            let (xn, mn) = most(&mut env.iter().filter(over_bed).map(|e| (e.0, e.2)), -1.0);
            let (xpa, mpa) = most(&mut env.iter().map(|e| (e.0, e.1)), 1.0);
            let (xna, mna) = most(&mut env.iter().map(|e| (e.0, e.2)), -1.0);
            (
                (
                    mp,
                    format!(
                        "ours: max of the raw rail_m.<k> histories after the load start over the \
                         ballast bed, at paper x = {:.2} m (whole rail, springs beyond the bed \
                         included: {:.0} N m at paper x = {:.2} m)",
                        run.paper_x(xp),
                        mpa,
                        run.paper_x(xpa)
                    ),
                ),
                (
                    mn,
                    format!(
                        "ours: magnitude of the min of rail_m.<k> over the ballast bed, at paper \
                         x = {:.2} m (whole rail: {:.0} N m at paper x = {:.2} m)",
                        run.paper_x(xn),
                        mna,
                        run.paper_x(xna)
                    ),
                ),
            )
        }
        Err(e) => ((f64::NAN, missing(&e)), (f64::NAN, missing(&e))),
    }
}

/// The mean of the surface line's maximum stress over the paper's window (Fig. 24), with the
/// text of its source.
fn surface_mean(run: &Run) -> (f64, String) {
    let (a, b) = mean_window(&run.meta);
    match surface_max_stress(run) {
        Ok(line) => {
            let inside: Vec<f64> = line
                .iter()
                .filter(|(x, _)| {
                    let px = run.paper_x(*x);
                    px >= a - 1e-9 && px <= b + 1e-9
                })
                .map(|p| p.1)
                .collect();
            let mean = if inside.is_empty() {
                f64::NAN
            } else {
                inside.iter().sum::<f64>() / inside.len() as f64
            };
            (
                mean,
                format!(
                    "ours: {} surface-line points from {a:.2} m to {b:.2} m measured from the \
                     bed's left end wall",
                    inside.len()
                ),
            )
        }
        Err(e) => (f64::NAN, missing(&e)),
    }
}
