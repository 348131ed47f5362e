//! Verification reports: one JSON file per suite, `target/verify/SUITE.json`, in the format of
//! ARCHITECTURE.md. Tests assert the same tolerances, so the JSON and CI agree on what passes.

use crate::RecordError;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One verification case: a value measured by our code against a reference nobody here wrote.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    pub name: String,
    pub value: f64,
    pub reference: f64,
    pub unit: String,
    /// |value - reference| / |reference| for relative cases; |value - reference| for absolute ones.
    pub rel_error: f64,
    pub tolerance: f64,
    pub pass: bool,
    pub source: String,
}

impl Case {
    /// A case judged by its relative error, rel_error = |value - reference| / |reference|.
    /// A zero reference cannot be judged relatively; use [`Case::absolute`] for it.
    pub fn relative(
        name: &str,
        value: f64,
        reference: f64,
        tolerance: f64,
        unit: &str,
        source: &str,
    ) -> Case {
        let rel_error = if reference != 0.0 {
            (value - reference).abs() / reference.abs()
        } else {
            (value - reference).abs()
        };
        Case::with_error(name, value, reference, rel_error, tolerance, unit, source)
    }

    /// A case judged by its absolute error (references of 0, or tolerances given in the
    /// quantity's own unit): rel_error holds |value - reference|.
    pub fn absolute(
        name: &str,
        value: f64,
        reference: f64,
        tolerance: f64,
        unit: &str,
        source: &str,
    ) -> Case {
        let err = (value - reference).abs();
        Case::with_error(name, value, reference, err, tolerance, unit, source)
    }

    fn with_error(
        name: &str,
        value: f64,
        reference: f64,
        rel_error: f64,
        tolerance: f64,
        unit: &str,
        source: &str,
    ) -> Case {
        // A NaN value or error never passes: `<=` with NaN is false.
        let pass = value.is_finite() && rel_error <= tolerance;
        Case {
            name: name.to_string(),
            value,
            reference,
            unit: unit.to_string(),
            rel_error,
            tolerance,
            pass,
            source: source.to_string(),
        }
    }
}

/// A suite of cases, written as one JSON file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub suite: String,
    pub cases: Vec<Case>,
}

impl Report {
    pub fn new(suite: &str) -> Report {
        Report {
            suite: suite.to_string(),
            cases: Vec::new(),
        }
    }

    pub fn push(&mut self, case: Case) {
        self.cases.push(case);
    }

    pub fn all_pass(&self) -> bool {
        self.cases.iter().all(|c| c.pass)
    }

    pub fn failures(&self) -> Vec<&Case> {
        self.cases.iter().filter(|c| !c.pass).collect()
    }

    /// The case of that name, if the suite has it.
    pub fn case(&self, name: &str) -> Option<&Case> {
        self.cases.iter().find(|c| c.name == name)
    }

    /// A fixed-width table for terminals and logs.
    pub fn table(&self) -> String {
        let w = self
            .cases
            .iter()
            .map(|c| c.name.len())
            .max()
            .unwrap_or(4)
            .max(4);
        let mut s = String::new();
        let _ = writeln!(
            s,
            "suite {}: {} of {} cases pass",
            self.suite,
            self.cases.iter().filter(|c| c.pass).count(),
            self.cases.len()
        );
        let _ = writeln!(
            s,
            "{:<w$}  {:>14}  {:>14}  {:>10}  {:>10}  {:<6} unit",
            "case", "value", "reference", "error", "tolerance", "result"
        );
        for c in &self.cases {
            let _ = writeln!(
                s,
                "{:<w$}  {:>14.6e}  {:>14.6e}  {:>10.3e}  {:>10.3e}  {:<6} {}",
                c.name,
                c.value,
                c.reference,
                c.rel_error,
                c.tolerance,
                if c.pass { "pass" } else { "FAIL" },
                c.unit
            );
        }
        s
    }

    /// Writes the report as pretty JSON, creating the parent directories.
    /// Non-finite numbers are not valid JSON, so they are written as null.
    pub fn write_json(&self, path: &Path) -> Result<(), RecordError> {
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
            }
        }
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| RecordError::Invalid(format!("cannot serialise report: {e}")))?;
        std::fs::write(path, text + "\n").map_err(|e| RecordError::io(path, e))
    }

    /// Reads a report written by [`Report::write_json`].
    pub fn read_json(path: &Path) -> Result<Report, RecordError> {
        let text = std::fs::read_to_string(path).map_err(|e| RecordError::io(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| RecordError::Invalid(format!("{}: not a report: {e}", path.display())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_and_absolute_errors() {
        let c = Case::relative("a", 101.0, 100.0, 0.02, "Pa", "x");
        assert!((c.rel_error - 0.01).abs() < 1e-12 && c.pass);
        let c = Case::relative("a", 103.0, -100.0, 0.02, "Pa", "x");
        assert!(!c.pass);
        let c = Case::absolute("b", 0.04, 0.0, 0.05, "-", "x");
        assert!(c.pass && (c.rel_error - 0.04).abs() < 1e-15);
        let c = Case::absolute("b", f64::NAN, 0.0, 0.05, "-", "x");
        assert!(!c.pass);
    }

    #[test]
    fn json_round_trip_and_table() {
        let mut r = Report::new("demo");
        r.push(Case::relative("ok", 1.0, 1.0, 0.0, "m", "closed form"));
        r.push(Case::relative("bad", 2.0, 1.0, 0.1, "m", "closed form"));
        assert!(!r.all_pass());
        assert_eq!(r.failures().len(), 1);
        assert!(r.table().contains("FAIL"));
        let dir = std::env::temp_dir().join(format!("record-verify-{}", std::process::id()));
        let p = dir.join("sub/demo.json");
        r.write_json(&p).unwrap();
        let back = Report::read_json(&p).unwrap();
        assert_eq!(back, r);
        let raw: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(raw["suite"], "demo");
        assert_eq!(raw["cases"][0]["rel_error"], 0.0);
        std::fs::remove_dir_all(dir).ok();
    }
}
