//! `diagnose verify`: cases made with every mechanism of the catalogue (three seeds and
//! parameter values each) and three with none, diagnosed blind. The reference of each case
//! is the truth the case was made with (a finer forward model, noise, gain and timing errors
//! that the diagnosis does not see).

use crate::analysis::diagnose;
use crate::case::make_case;
use crate::mechanism::Mechanism;
use crate::sensors::Recording;
use crate::Result;
use rayon::prelude::*;
use record::{Case, Report};
use std::path::Path;
use vtdm::Scenario;

pub struct VCase {
    pub name: String,
    pub mech: Mechanism,
    pub seed: u64,
}

fn c(name: &str, seed: u64, mech: Mechanism) -> VCase {
    VCase {
        name: name.into(),
        mech,
        seed,
    }
}

/// The full set (30 mechanism cases + 3 null cases).
pub fn all_cases() -> Vec<VCase> {
    use Mechanism::*;
    // one constructor per mechanism, so that each case is one line of its parameters
    let hanging = |sleeper, gap_m| HangingSleeper { sleeper, gap_m };
    let support = |x_m, length_m, factor| SupportStiffness {
        x_m,
        length_m,
        factor,
    };
    let flat = |wheel, length_m| WheelFlat {
        wheel,
        length_m,
        first_contact_m: -1.0,
    };
    let corrugation = |wavelength_m, amplitude_m| Corrugation {
        wavelength_m,
        amplitude_m,
        phase_m: -1.0,
    };
    let dip = |x_m, depth_m, length_m| DippedJoint {
        x_m,
        depth_m,
        length_m,
    };
    let ends = |model_length_m| RailEndConstraint { model_length_m };
    let sr = |s: &str, f: f64, z: f64| SensorResonance {
        sensor: s.into(),
        freq_hz: f,
        damping_ratio: z,
    };
    vec![
        c("hanging_sleeper_a", 11, hanging(40, 1.0e-3)),
        c("hanging_sleeper_b", 12, hanging(39, 0.6e-3)),
        c("hanging_sleeper_c", 13, hanging(42, 2.0e-3)),
        c("support_stiffness_a", 21, support(24.3, 3.0, 0.5)),
        c("support_stiffness_b", 22, support(23.6, 4.2, 0.35)),
        c("support_stiffness_c", 23, support(25.0, 3.6, 2.5)),
        c("wheel_flat_a", 31, flat(1, 0.06)),
        c("wheel_flat_b", 32, flat(3, 0.08)),
        c("wheel_flat_c", 33, flat(4, 0.05)),
        c("corrugation_a", 41, corrugation(0.05, 2.0e-5)),
        c("corrugation_b", 42, corrugation(0.08, 3.0e-5)),
        c("corrugation_c", 43, corrugation(0.12, 5.0e-5)),
        c("dipped_joint_a", 51, dip(24.0, 1.0e-3, 0.6)),
        c("dipped_joint_b", 52, dip(24.9, 2.0e-3, 1.0)),
        c("dipped_joint_c", 53, dip(23.4, 1.5e-3, 0.4)),
        c("pad_stiffness_a", 61, PadStiffness { factor: 0.5 }),
        c("pad_stiffness_b", 62, PadStiffness { factor: 1.8 }),
        c("pad_stiffness_c", 63, PadStiffness { factor: 3.0 }),
        c("ballast_damping_a", 71, BallastDamping { factor: 0.3 }),
        c("ballast_damping_b", 72, BallastDamping { factor: 3.0 }),
        c("ballast_damping_c", 73, BallastDamping { factor: 5.0 }),
        c("sensor_resonance_a", 81, sr("rail_acc", 1500.0, 0.05)),
        c("sensor_resonance_b", 82, sr("sleeper_acc", 350.0, 0.08)),
        c("sensor_resonance_c", 83, sr("ballast_acc", 200.0, 0.1)),
        c("rail_end_constraint_a", 91, ends(4.2)),
        c("rail_end_constraint_b", 92, ends(6.0)),
        c("rail_end_constraint_c", 93, ends(8.4)),
        c("none_a", 101, None),
        c("none_b", 102, None),
        c("none_c", 103, None),
    ]
}

/// One case per mechanism plus one null case (the test subset).
pub fn quick_cases() -> Vec<VCase> {
    all_cases()
        .into_iter()
        .filter(|c| c.name.ends_with("_a"))
        .collect()
}

pub struct Outcome {
    pub name: String,
    pub truth: Mechanism,
    pub verdict: String,
    pub identified: bool,
    pub param_error: f64,
    pub misfit_ratio: f64,
    pub seconds: f64,
}

/// Largest relative error of the continuous parameters (positions relative to the defect's
/// length); 1 when the mechanism or an index parameter is wrong.
pub fn param_error(
    truth: &Mechanism,
    verdict: &std::collections::BTreeMap<String, serde_json::Value>,
    name: &str,
) -> f64 {
    if name != truth.name() {
        return 1.0;
    }
    let tp = truth.params();
    if let Some(ix) = truth.index() {
        let key = match truth {
            Mechanism::HangingSleeper { .. } => "sleeper",
            Mechanism::WheelFlat { .. } => "wheel",
            _ => "sensor",
        };
        let got = verdict.get(key).map(|v| match v {
            serde_json::Value::String(s) => s.clone(),
            v => v.to_string(),
        });
        if got.as_deref() != Some(ix.as_str()) {
            return 1.0;
        }
    }
    let scale_len = tp.get("length_m").and_then(|v| v.as_f64()).unwrap_or(1.0);
    let mut e: f64 = 0.0;
    for (k, t) in truth.continuous() {
        let g = verdict.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        let rel = if k == "x_m" {
            (g - t).abs() / scale_len
        } else {
            (g - t).abs() / t.abs()
        };
        e = e.max(if rel.is_finite() { rel } else { 1.0 });
    }
    e
}

pub fn run_case(sc: &Scenario, c: &VCase, dir: &Path, noise: f64) -> Result<Outcome> {
    let cd = dir.join(&c.name);
    let truth = make_case(sc, c.mech.clone(), noise, c.seed, &cd)?;
    let rec = Recording::read(&cd)?;
    let t1 = std::time::Instant::now();
    let d = diagnose(sc, &rec)?;
    crate::report::write(&cd.join("diagnosis"), &rec, &d, &d.ranges)?;
    let kv: std::collections::BTreeMap<String, String> = truth
        .params
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                match v {
                    serde_json::Value::String(s) => s.clone(),
                    v => v.to_string(),
                },
            )
        })
        .collect();
    let tm = Mechanism::from_params(&truth.mechanism, &kv)?;
    Ok(Outcome {
        name: c.name.clone(),
        verdict: d.verdict.mechanism.clone(),
        identified: d.verdict.mechanism == tm.name(),
        param_error: param_error(&tm, &d.verdict.params, &d.verdict.mechanism),
        misfit_ratio: d.misfit_after / d.misfit_before,
        truth: tm,
        seconds: t1.elapsed().as_secs_f64(),
    })
}

/// Runs `cases` (in parallel) and builds the report.
pub fn verify(
    sc: &Scenario,
    cases: &[VCase],
    dir: &Path,
    noise: f64,
) -> Result<(Report, Vec<Outcome>)> {
    // progress: one line per finished case (the suite takes about half an hour)
    let done_n = std::sync::atomic::AtomicUsize::new(0);
    let outs: Vec<Result<Outcome>> = cases
        .par_iter()
        .map(|c| {
            let o = run_case(sc, c, dir, noise);
            let k = done_n.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            match &o {
                Ok(o) => eprintln!(
                    "diagnose verify: {k}/{} {}: verdict {}, misfit ratio {:.3}, parameter error {:.3} ({:.0} s)",
                    cases.len(),
                    o.name,
                    o.verdict,
                    o.misfit_ratio,
                    o.param_error,
                    o.seconds
                ),
                Err(e) => eprintln!("diagnose verify: {k}/{} {}: {e}", cases.len(), c.name),
            }
            o
        })
        .collect();
    let mut rep = Report::new("diagnose");
    let mut done = Vec::new();
    let src = "truth.json of a make-case recording (finer vtdm run, sensor chain, noise, gain and timing errors)";
    for o in outs {
        let o = o?;
        if matches!(o.truth, Mechanism::None) {
            rep.push(Case::absolute(
                &format!("{}_false_positive", o.name),
                if o.identified { 0.0 } else { 1.0 },
                0.0,
                0.0,
                "-",
                src,
            ));
        } else {
            rep.push(Case::absolute(
                &format!("{}_identified", o.name),
                if o.identified { 1.0 } else { 0.0 },
                1.0,
                0.0,
                "-",
                src,
            ));
            rep.push(Case::absolute(
                &format!("{}_param_error", o.name),
                o.param_error,
                0.0,
                0.25,
                "-",
                src,
            ));
            rep.push(Case::absolute(
                &format!("{}_misfit_ratio", o.name),
                o.misfit_ratio,
                0.0,
                0.5,
                "-",
                src,
            ));
        }
        done.push(o);
    }
    let mech: Vec<&Outcome> = done
        .iter()
        .filter(|o| !matches!(o.truth, Mechanism::None))
        .collect();
    let null: Vec<&Outcome> = done
        .iter()
        .filter(|o| matches!(o.truth, Mechanism::None))
        .collect();
    let nm = mech.len().max(1) as f64;
    let id_rate = mech.iter().filter(|o| o.identified).count() as f64 / nm;
    let mean_pe = mech.iter().map(|o| o.param_error).sum::<f64>() / nm;
    let fp = null.iter().filter(|o| !o.identified).count() as f64 / null.len().max(1) as f64;
    rep.push(Case::absolute(
        "summary_identification_rate",
        id_rate,
        1.0,
        1.0,
        "-",
        "fraction of mechanism cases identified (informational)",
    ));
    rep.push(Case::absolute(
        "summary_mean_param_error",
        mean_pe,
        0.0,
        1.0,
        "-",
        "mean of the param errors (informational)",
    ));
    rep.push(Case::absolute(
        "summary_false_positive_rate",
        fp,
        0.0,
        1.0,
        "-",
        "fraction of null cases with a mechanism verdict (informational)",
    ));
    Ok((rep, done))
}
