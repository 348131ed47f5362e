//! Calibration of the DEM contact parameters against direct shear peaks (paper section 3.1:
//! friction and stiffness chosen so that the simulated peaks match the tests).
//!
//! Unknowns x = (mu, log10 kn) (ks scales with kn, keeping the scenario's ks/kn). Objective
//! f(x) = mean over the target stresses of ((tau_peak(x) - tau_target) / tau_target)^2.
//! Optimiser: Nelder and Mead (1965) downhill simplex with the standard coefficients
//! (reflection 1, expansion 2, contraction 1/2, shrink 1/2), hand-written here (a few dozen
//! lines; derivative-free, as the DEM peak is not differentiable in the parameters). Bounds
//! by a penalty: mu in [0.05, 3], kn in [1e6, 1e11] N/m.

use crate::bed::{Bed, DemSpec};
use crate::error::BallastError;
use crate::shear::{shear_test, ShearScenario, ShearToml};
use serde::Deserialize;
use std::path::{Path, PathBuf};

fn d_evals() -> usize {
    30
}
fn d_tol() -> f64 {
    1e-5
}

/// `[calibration]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CalibrationToml {
    /// Normal stresses (kPa) and target peak shear stresses (kPa).
    pub normal_stresses_kpa: Vec<f64>,
    pub target_peaks_kpa: Vec<f64>,
    /// Start: friction and kn (N/m).
    pub start_friction: f64,
    pub start_kn: f64,
    /// Initial simplex steps: friction, and log10 kn.
    #[serde(default = "d_step_mu")]
    pub step_friction: f64,
    #[serde(default = "d_step_k")]
    pub step_log10_kn: f64,
    #[serde(default = "d_evals")]
    pub max_evaluations: usize,
    /// Stop when the simplex's objective spread is below this.
    #[serde(default = "d_tol")]
    pub tolerance: f64,
}
fn d_step_mu() -> f64 {
    -0.15
}
fn d_step_k() -> f64 {
    0.3
}

impl CalibrationToml {
    pub fn validate(&self) -> Result<(), BallastError> {
        let n = self.normal_stresses_kpa.len();
        if n == 0 || self.target_peaks_kpa.len() != n {
            return Err(BallastError::invalid(
                "calibration.target_peaks_kpa",
                format!("{} values", self.target_peaks_kpa.len()),
                &format!("needs one per normal stress ({n}), at least one"),
            ));
        }
        for (i, v) in self
            .normal_stresses_kpa
            .iter()
            .chain(&self.target_peaks_kpa)
            .enumerate()
        {
            if !(v.is_finite() && *v > 0.0) {
                return Err(BallastError::invalid(
                    &format!("calibration stresses[{i}]"),
                    v,
                    "must be > 0",
                ));
            }
        }
        if !(self.start_friction > 0.05 && self.start_friction < 3.0) {
            return Err(BallastError::invalid(
                "calibration.start_friction",
                self.start_friction,
                "must be in (0.05, 3)",
            ));
        }
        if !(self.start_kn > 1e6 && self.start_kn < 1e11) {
            return Err(BallastError::invalid(
                "calibration.start_kn",
                self.start_kn,
                "must be in (1e6, 1e11) N/m",
            ));
        }
        if self.max_evaluations < 3 || self.max_evaluations > 1000 {
            return Err(BallastError::invalid(
                "calibration.max_evaluations",
                self.max_evaluations,
                "must be in [3, 1000]",
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct CalFile {
    shear_file: PathBuf,
    calibration: CalibrationToml,
}

pub struct CalibrationScenario {
    pub cal: CalibrationToml,
    pub shear: ShearToml,
    pub pack_path: PathBuf,
}

impl CalibrationScenario {
    pub fn from_file(path: &Path) -> Result<CalibrationScenario, BallastError> {
        let text = std::fs::read_to_string(path).map_err(|e| BallastError::io(path, e))?;
        let f: CalFile = toml::from_str(&text).map_err(|e| BallastError::Scenario {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        f.calibration.validate()?;
        let sp = path.parent().unwrap_or(Path::new(".")).join(&f.shear_file);
        let (s, pack_path) = ShearScenario::from_file(&sp)?;
        Ok(CalibrationScenario {
            cal: f.calibration,
            shear: s.shear,
            pack_path,
        })
    }
}

/// One evaluation of the model.
#[derive(Debug, Clone)]
pub struct Trial {
    pub friction: f64,
    pub kn: f64,
    pub peaks: Vec<f64>,
    pub objective: f64,
}

pub struct Calibration {
    pub trials: Vec<Trial>,
    /// (friction, kn).
    pub best: [f64; 2],
    pub best_objective: f64,
    pub best_peaks: Vec<f64>,
}

/// Peak shear stresses (Pa) of the bed at `sigmas` (Pa) with friction `mu` and stiffness `kn`.
pub fn peaks(
    bed: &Bed,
    sh: &ShearToml,
    sigmas: &[f64],
    mu: f64,
    kn: f64,
) -> Result<Vec<f64>, BallastError> {
    let spec = DemSpec {
        friction: mu,
        ks: bed.dem.ks * kn / bed.dem.kn,
        kn,
        ..bed.dem.clone()
    };
    sigmas
        .iter()
        .map(|&s| shear_test(bed, &spec, sh, s, None).map(|c| c.peak().0))
        .collect()
}

/// Nelder-Mead minimisation of `f` from `x0` with initial steps `step`.
pub fn nelder_mead<const N: usize, E>(
    mut f: impl FnMut(&[f64; N]) -> Result<f64, E>,
    x0: [f64; N],
    step: [f64; N],
    max_evals: usize,
    tol: f64,
) -> Result<([f64; N], f64), E> {
    let mut simplex: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    simplex.push((x0, f(&x0)?));
    for i in 0..N {
        let mut x = x0;
        x[i] += step[i];
        simplex.push((x, f(&x)?));
    }
    let mut evals = N + 1;
    let comb = |a: &[f64; N], b: &[f64; N], t: f64| {
        let mut o = [0.0; N];
        for k in 0..N {
            o[k] = a[k] + t * (b[k] - a[k]);
        }
        o
    };
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if simplex[N].1 - simplex[0].1 <= tol {
            break;
        }
        let mut c = [0.0; N];
        for p in &simplex[..N] {
            for (ck, pk) in c.iter_mut().zip(&p.0) {
                *ck += pk / N as f64;
            }
        }
        let worst = simplex[N];
        let xr = comb(&c, &worst.0, -1.0);
        let fr = f(&xr)?;
        evals += 1;
        if fr < simplex[0].1 {
            let xe = comb(&c, &worst.0, -2.0);
            let fe = f(&xe)?;
            evals += 1;
            simplex[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[N - 1].1 {
            simplex[N] = (xr, fr);
        } else {
            let (xc, fc) = if fr < worst.1 {
                let x = comb(&c, &xr, 0.5);
                (x, f(&x)?)
            } else {
                let x = comb(&c, &worst.0, 0.5);
                (x, f(&x)?)
            };
            evals += 1;
            if fc < worst.1.min(fr) {
                simplex[N] = (xc, fc);
            } else {
                let best = simplex[0].0;
                for p in simplex.iter_mut().skip(1) {
                    p.0 = comb(&best, &p.0, 0.5);
                    p.1 = f(&p.0)?;
                    evals += 1;
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok(simplex[0])
}

/// Runs the calibration on a packed bed. Trials are evaluated in sequence (each shear test is
/// parallel inside).
pub fn calibrate(
    bed: &Bed,
    cal: &CalibrationToml,
    sh: &ShearToml,
    progress: bool,
) -> Result<Calibration, BallastError> {
    let sig: Vec<f64> = cal.normal_stresses_kpa.iter().map(|s| s * 1e3).collect();
    calibrate_with(|mu, kn| peaks(bed, sh, &sig, mu, kn), cal, progress)
}

/// The calibration loop with any model: `model(mu, kn)` returns the peaks (Pa) at the
/// calibration's normal stresses.
pub fn calibrate_with(
    mut model: impl FnMut(f64, f64) -> Result<Vec<f64>, BallastError>,
    cal: &CalibrationToml,
    progress: bool,
) -> Result<Calibration, BallastError> {
    let tgt: Vec<f64> = cal.target_peaks_kpa.iter().map(|s| s * 1e3).collect();
    let mut trials: Vec<Trial> = Vec::new();
    let bar = if progress {
        Some(record::progress::bar(
            cal.max_evaluations as u64 + 2,
            "calibrate",
        ))
    } else {
        None
    };
    let (x, fx) = nelder_mead(
        |x: &[f64; 2]| -> Result<f64, BallastError> {
            let (mu, kn) = (x[0], 10f64.powf(x[1]));
            if !(0.05..=3.0).contains(&mu) || !(1e6..=1e11).contains(&kn) {
                return Ok(1e6);
            }
            let p = model(mu, kn)?;
            let obj = p
                .iter()
                .zip(&tgt)
                .map(|(a, t)| ((a - t) / t).powi(2))
                .sum::<f64>()
                / p.len() as f64;
            trials.push(Trial {
                friction: mu,
                kn,
                peaks: p,
                objective: obj,
            });
            if let Some(b) = &bar {
                b.inc(1);
            }
            Ok(obj)
        },
        [cal.start_friction, cal.start_kn.log10()],
        [cal.step_friction, cal.step_log10_kn],
        cal.max_evaluations,
        cal.tolerance,
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let best_peaks = trials
        .iter()
        .min_by(|a, b| a.objective.total_cmp(&b.objective))
        .map(|t| t.peaks.clone())
        .unwrap_or_default();
    Ok(Calibration {
        trials,
        best: [x[0], 10f64.powf(x[1])],
        best_objective: fx,
        best_peaks,
    })
}

/// trials.csv and calibration.png (target and achieved peaks against normal stress).
pub fn write_outputs(
    dir: &Path,
    cal: &CalibrationToml,
    r: &Calibration,
) -> Result<(), BallastError> {
    use std::io::Write;
    std::fs::create_dir_all(dir).map_err(|e| BallastError::io(dir, e))?;
    let p = dir.join("trials.csv");
    let mut f = std::fs::File::create(&p).map_err(|e| BallastError::io(&p, e))?;
    let mut head = "trial,friction,kn_N_m,objective".to_string();
    for s in &cal.normal_stresses_kpa {
        head += &format!(",peak_at_{s}kPa_Pa");
    }
    let io = |e| BallastError::io(&p, e);
    writeln!(f, "{head}").map_err(io)?;
    for (i, t) in r.trials.iter().enumerate() {
        let mut row = format!("{i},{},{},{}", t.friction, t.kn, t.objective);
        for v in &t.peaks {
            row += &format!(",{v}");
        }
        writeln!(f, "{row}").map_err(io)?;
    }
    use record::plot::{write_png, Panel, Series};
    let panel = Panel::new(
        "Calibration: peak shear stress",
        "normal stress (kPa)",
        "peak shear stress (kPa)",
    )
    .with(Series::new(
        "target",
        cal.normal_stresses_kpa.clone(),
        cal.target_peaks_kpa.clone(),
    ))
    .with(Series::new(
        &format!("achieved (mu {:.3}, kn {:.2e})", r.best[0], r.best[1]),
        cal.normal_stresses_kpa.clone(),
        r.best_peaks.iter().map(|x| x / 1e3).collect(),
    ));
    let conv = Panel::new("Trials", "trial", "objective (log10)").with(Series::new(
        "objective",
        (0..r.trials.len()).map(|i| i as f64).collect(),
        r.trials
            .iter()
            .map(|t| t.objective.max(1e-12).log10())
            .collect(),
    ));
    write_png(&dir.join("calibration.png"), &[panel, conv], 800, 800)?;
    Ok(())
}
