//! The cases over several realisations of one track: their mean, spread and how many pass.
//!
//! A DEM bed is a granular packing, and a coupled run follows it chaotically: two runs whose
//! wheel forces differ by 0.016 % move single-sensor peaks by 5-15 % (docs/validation.md, "Realisations"). One run's peak under one sleeper is then a draw, and its pass or
//! fail with a 25-33 % tolerance partly luck. The ensemble reads the `track.json` of each run
//! (`track check` writes it) and judges each case's mean over the runs against the same
//! reference and tolerance, with the runs' spread and the count of runs that pass on their own
//! beside it. The realisations are the user's: other bed seeds, or sub-millimetre changes of
//! the wheels' entry ramp (`track.load.ramp`), which leave the forces on the rail unchanged.

use crate::recordings::PostError;
use record::{Case, Report};
use std::path::{Path, PathBuf};

/// One case over the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleCase {
    /// The case judged on the mean (value = mean), with the spread in its source.
    pub case: Case,
    /// The runs' values, in the order of the runs.
    pub values: Vec<f64>,
    /// Sample standard deviation (0 for one run).
    pub sd: f64,
    /// Smallest and largest value.
    pub min: f64,
    pub max: f64,
    /// How many runs pass the case on their own.
    pub passed: usize,
}

/// The cases of `runs` (their `track.json`), in the first run's case order.
pub fn ensemble(runs: &[PathBuf]) -> Result<(Report, Vec<EnsembleCase>), PostError> {
    if runs.is_empty() {
        return Err(PostError::Invalid(
            "track ensemble: give at least one run folder".into(),
        ));
    }
    let reports = runs
        .iter()
        .map(|d| read(d))
        .collect::<Result<Vec<_>, _>>()?;
    combine(runs, &reports)
}

fn read(dir: &Path) -> Result<Report, PostError> {
    let p = dir.join("track.json");
    if !p.exists() {
        return Err(PostError::MissingFile {
            path: p.display().to_string(),
            dir: format!(
                "{} (run `track check {}` first)",
                dir.display(),
                dir.display()
            ),
        });
    }
    Report::read_json(&p).map_err(|source| PostError::Record {
        path: p.display().to_string(),
        source,
    })
}

/// The ensemble of reports already read (`names` label them in the sources).
pub fn combine(
    names: &[PathBuf],
    reports: &[Report],
) -> Result<(Report, Vec<EnsembleCase>), PostError> {
    let first = &reports[0];
    let mut out = Report::new("track-ensemble");
    let mut cases = Vec::new();
    for c0 in &first.cases {
        let mut values = Vec::with_capacity(reports.len());
        let mut passed = 0;
        for (r, n) in reports.iter().zip(names) {
            let c = r.case(&c0.name).ok_or_else(|| {
                PostError::Invalid(format!(
                    "{}: no case {:?} (the runs must come from the same `track check`)",
                    n.join("track.json").display(),
                    c0.name
                ))
            })?;
            if c.reference != c0.reference || c.tolerance != c0.tolerance {
                return Err(PostError::Invalid(format!(
                    "{}: case {:?} has reference {} and tolerance {}, {} has {} and {}",
                    n.join("track.json").display(),
                    c0.name,
                    c.reference,
                    c.tolerance,
                    names[0].join("track.json").display(),
                    c0.reference,
                    c0.tolerance
                )));
            }
            values.push(c.value);
            passed += c.pass as usize;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let sd = if values.len() > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let source = format!(
            "mean of {} runs (sd {}, min {}, max {}; {} of {} pass on their own): {}",
            values.len(),
            g(sd),
            g(lo),
            g(hi),
            passed,
            values.len(),
            names
                .iter()
                .zip(&values)
                .map(|(d, v)| format!("{} {}", d.display(), g(*v)))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let judge = if is_relative(c0) {
            Case::relative
        } else {
            Case::absolute
        };
        let case = judge(
            &c0.name,
            mean,
            c0.reference,
            c0.tolerance,
            &c0.unit,
            &source,
        );
        out.push(case.clone());
        cases.push(EnsembleCase {
            case,
            values,
            sd,
            min: lo,
            max: hi,
            passed,
        });
    }
    Ok((out, cases))
}

/// Whether a case was judged relatively: its error is |value - reference| / |reference| (for a
/// reference of +-1 both readings agree; a NaN value is taken as relative).
fn is_relative(c: &Case) -> bool {
    if c.reference == 0.0 {
        return false;
    }
    if !c.value.is_finite() {
        return true;
    }
    let rel = (c.value - c.reference).abs() / c.reference.abs();
    (rel - c.rel_error).abs() <= 1e-9 * rel.max(1.0)
}

/// A short number: 4 significant digits.
fn g(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let d = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.3e}")
    }
}

/// A fixed-width table: case, mean, sd, min, max, reference, tolerance, the mean's verdict and
/// the runs that pass on their own.
pub fn table(cases: &[EnsembleCase]) -> String {
    let w = cases
        .iter()
        .map(|c| c.case.name.len())
        .max()
        .unwrap_or(4)
        .max(4);
    let mut s = format!(
        "{:w$}  {:>11} {:>10} {:>11} {:>11} {:>10} {:>6}  {:4}  runs passing\n",
        "case", "mean", "sd", "min", "max", "reference", "tol", "mean"
    );
    for c in cases {
        s += &format!(
            "{:w$}  {:>11} {:>10} {:>11} {:>11} {:>10} {:>6}  {:4}  {} of {}\n",
            c.case.name,
            g(c.case.value),
            g(c.sd),
            g(c.min),
            g(c.max),
            g(c.case.reference),
            g(c.case.tolerance),
            if c.case.pass { "pass" } else { "FAIL" },
            c.passed,
            c.values.len()
        );
    }
    let n = cases.iter().filter(|c| c.case.pass).count();
    s += &format!("{n} of {} cases pass on the mean\n", cases.len());
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(m: f64, order: f64) -> Report {
        let mut r = Report::new("track");
        r.push(Case::relative("m", m, 32_000.0, 0.25, "N m", "x"));
        r.push(Case::absolute("order", order, 1.0, 0.0, "", "y"));
        r
    }

    fn names(n: usize) -> Vec<PathBuf> {
        (0..n).map(|i| PathBuf::from(format!("run{i}"))).collect()
    }

    /// Two runs either side of the 40 kN m limit: the mean (40.2) fails although one run
    /// passes; sd is the sample standard deviation; the 0/1 case's mean is the share of runs
    /// with 1, passing only when all have it.
    #[test]
    fn the_mean_is_judged_and_the_spread_and_count_reported() {
        let (rep, cases) =
            combine(&names(2), &[report(39_600.0, 1.0), report(40_800.0, 0.0)]).unwrap();
        assert_eq!(rep.suite, "track-ensemble");
        let m = &cases[0];
        assert_eq!(m.case.value, 40_200.0);
        assert!(!m.case.pass);
        assert!((m.case.rel_error - 8_200.0 / 32_000.0).abs() < 1e-15);
        assert_eq!(m.passed, 1);
        assert!((m.sd - 600.0 * 2f64.sqrt()).abs() < 1e-9, "{}", m.sd);
        assert!(m.case.source.contains("1 of 2 pass") && m.case.source.contains("run1 40800"));
        let o = &cases[1];
        assert_eq!((o.case.value, o.case.pass, o.passed), (0.5, false, 1));
        assert_eq!(o.case.rel_error, 0.5);
        // three runs inside: the mean passes
        let (rep, _) = combine(
            &names(3),
            &[report(35e3, 1.0), report(36e3, 1.0), report(37e3, 1.0)],
        )
        .unwrap();
        assert!(rep.all_pass());
        assert!(table(&combine(&names(1), &[report(35e3, 1.0)]).unwrap().1)
            .contains("2 of 2 cases pass on the mean"));
    }

    #[test]
    fn runs_that_do_not_match_are_refused_naming_the_file() {
        let mut other = report(35e3, 1.0);
        other.cases[0].tolerance = 0.3;
        let e = combine(&names(2), &[report(35e3, 1.0), other])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run1/track.json: case \"m\" has reference 32000 and tolerance 0.3"),
            "{e}"
        );
        let mut short = report(35e3, 1.0);
        short.cases.pop();
        let e = combine(&names(2), &[report(35e3, 1.0), short])
            .unwrap_err()
            .to_string();
        assert!(e.contains("run1/track.json: no case \"order\""), "{e}");
        let e = ensemble(&[PathBuf::from("/nonexistent/run")])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/run/track.json: missing") && e.contains("track check"),
            "{e}"
        );
        assert!(ensemble(&[]).is_err());
    }
}
