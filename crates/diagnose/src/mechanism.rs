//! The catalogue of physics a baseline model can leave out. Each mechanism is a parametric
//! model in the forward model whose zero value means absent (a factor of 1 for the factors,
//! a frequency of 0 for a sensor resonance, a model length of 0 for the rail-end constraint).
//! `first_contact_m` (wheel flat) and `phase_m` (corrugation) are nuisance parameters: they
//! are fitted but not part of the identification.

use crate::{DiagError, Result};
use serde_json::{json, Value};
use std::collections::BTreeMap;

pub const NAMES: [&str; 9] = [
    "hanging_sleeper",
    "support_stiffness",
    "wheel_flat",
    "corrugation",
    "dipped_joint",
    "pad_stiffness",
    "ballast_damping",
    "sensor_resonance",
    "rail_end_constraint",
];

#[derive(Debug, Clone, PartialEq)]
pub enum Mechanism {
    None,
    HangingSleeper {
        sleeper: usize,
        gap_m: f64,
    },
    SupportStiffness {
        x_m: f64,
        length_m: f64,
        factor: f64,
    },
    WheelFlat {
        wheel: usize,
        length_m: f64,
        first_contact_m: f64,
    },
    Corrugation {
        wavelength_m: f64,
        amplitude_m: f64,
        phase_m: f64,
    },
    DippedJoint {
        x_m: f64,
        depth_m: f64,
        length_m: f64,
    },
    PadStiffness {
        factor: f64,
    },
    BallastDamping {
        factor: f64,
    },
    SensorResonance {
        sensor: String,
        freq_hz: f64,
        damping_ratio: f64,
    },
    RailEndConstraint {
        model_length_m: f64,
    },
}

impl Mechanism {
    pub fn name(&self) -> &'static str {
        match self {
            Mechanism::None => "none",
            Mechanism::HangingSleeper { .. } => "hanging_sleeper",
            Mechanism::SupportStiffness { .. } => "support_stiffness",
            Mechanism::WheelFlat { .. } => "wheel_flat",
            Mechanism::Corrugation { .. } => "corrugation",
            Mechanism::DippedJoint { .. } => "dipped_joint",
            Mechanism::PadStiffness { .. } => "pad_stiffness",
            Mechanism::BallastDamping { .. } => "ballast_damping",
            Mechanism::SensorResonance { .. } => "sensor_resonance",
            Mechanism::RailEndConstraint { .. } => "rail_end_constraint",
        }
    }

    /// Number of fitted parameters (index and nuisance parameters included), for the criterion.
    pub fn n_params(&self) -> usize {
        match self {
            Mechanism::None => 0,
            Mechanism::PadStiffness { .. }
            | Mechanism::BallastDamping { .. }
            | Mechanism::RailEndConstraint { .. } => 1,
            Mechanism::HangingSleeper { .. } => 2,
            _ => 3,
        }
    }

    /// All parameters, as written to JSON.
    pub fn params(&self) -> BTreeMap<String, Value> {
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: Value| {
            m.insert(k.to_string(), v);
        };
        match self {
            Mechanism::None => {}
            Mechanism::HangingSleeper { sleeper, gap_m } => {
                put("sleeper", json!(sleeper));
                put("gap_m", json!(gap_m));
            }
            Mechanism::SupportStiffness {
                x_m,
                length_m,
                factor,
            } => {
                put("x_m", json!(x_m));
                put("length_m", json!(length_m));
                put("factor", json!(factor));
            }
            Mechanism::WheelFlat {
                wheel,
                length_m,
                first_contact_m,
            } => {
                put("wheel", json!(wheel));
                put("length_m", json!(length_m));
                put("first_contact_m", json!(first_contact_m));
            }
            Mechanism::Corrugation {
                wavelength_m,
                amplitude_m,
                phase_m,
            } => {
                put("wavelength_m", json!(wavelength_m));
                put("amplitude_m", json!(amplitude_m));
                put("phase_m", json!(phase_m));
            }
            Mechanism::DippedJoint {
                x_m,
                depth_m,
                length_m,
            } => {
                put("x_m", json!(x_m));
                put("depth_m", json!(depth_m));
                put("length_m", json!(length_m));
            }
            Mechanism::PadStiffness { factor } | Mechanism::BallastDamping { factor } => {
                put("factor", json!(factor));
            }
            Mechanism::SensorResonance {
                sensor,
                freq_hz,
                damping_ratio,
            } => {
                put("sensor", json!(sensor));
                put("freq_hz", json!(freq_hz));
                put("damping_ratio", json!(damping_ratio));
            }
            Mechanism::RailEndConstraint { model_length_m } => {
                put("model_length_m", json!(model_length_m));
            }
        }
        m
    }

    /// The continuous parameters that identification scores (nuisance parameters excluded).
    pub fn continuous(&self) -> Vec<(&'static str, f64)> {
        match *self {
            Mechanism::None => vec![],
            Mechanism::HangingSleeper { gap_m, .. } => vec![("gap_m", gap_m)],
            Mechanism::SupportStiffness {
                x_m,
                length_m,
                factor,
            } => {
                vec![("x_m", x_m), ("length_m", length_m), ("factor", factor)]
            }
            Mechanism::WheelFlat { length_m, .. } => vec![("length_m", length_m)],
            Mechanism::Corrugation {
                wavelength_m,
                amplitude_m,
                ..
            } => {
                vec![("wavelength_m", wavelength_m), ("amplitude_m", amplitude_m)]
            }
            Mechanism::DippedJoint {
                x_m,
                depth_m,
                length_m,
            } => {
                vec![("x_m", x_m), ("depth_m", depth_m), ("length_m", length_m)]
            }
            Mechanism::PadStiffness { factor } | Mechanism::BallastDamping { factor } => {
                vec![("factor", factor)]
            }
            Mechanism::SensorResonance {
                freq_hz,
                damping_ratio,
                ..
            } => {
                vec![("freq_hz", freq_hz), ("damping_ratio", damping_ratio)]
            }
            Mechanism::RailEndConstraint { model_length_m } => {
                vec![("model_length_m", model_length_m)]
            }
        }
    }

    /// The index parameters, which must match exactly.
    pub fn index(&self) -> Option<String> {
        match self {
            Mechanism::HangingSleeper { sleeper, .. } => Some(sleeper.to_string()),
            Mechanism::WheelFlat { wheel, .. } => Some(wheel.to_string()),
            Mechanism::SensorResonance { sensor, .. } => Some(sensor.clone()),
            _ => None,
        }
    }

    /// Builds a mechanism from `--mechanism NAME --param KEY=VALUE ...`. Missing nuisance
    /// parameters take the values given in `defaults` (key, value).
    pub fn from_params(name: &str, kv: &BTreeMap<String, String>) -> Result<Mechanism> {
        let allowed: &[&str] = match name {
            "none" => &[],
            "hanging_sleeper" => &["sleeper", "gap_m"],
            "support_stiffness" => &["x_m", "length_m", "factor"],
            "wheel_flat" => &["wheel", "length_m", "first_contact_m"],
            "corrugation" => &["wavelength_m", "amplitude_m", "phase_m"],
            "dipped_joint" => &["x_m", "depth_m", "length_m"],
            "pad_stiffness" | "ballast_damping" => &["factor"],
            "sensor_resonance" => &["sensor", "freq_hz", "damping_ratio"],
            "rail_end_constraint" => &["model_length_m"],
            _ => {
                return Err(DiagError::invalid(
                    "--mechanism",
                    name,
                    &format!("one of none, {}", NAMES.join(", ")),
                ))
            }
        };
        for k in kv.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(DiagError::invalid(
                    &format!("--param {k}"),
                    &kv[k],
                    &format!("{name} takes {}", allowed.join(", ")),
                ));
            }
        }
        let num = |k: &str, lo: f64, hi: f64, def: Option<f64>| -> Result<f64> {
            let v = match kv.get(k) {
                Some(s) => s
                    .parse::<f64>()
                    .map_err(|_| DiagError::invalid(&format!("--param {k}"), s, "a number"))?,
                None => def.ok_or_else(|| {
                    DiagError::invalid(
                        &format!("--param {k}"),
                        "missing",
                        &format!("{name} needs {k}"),
                    )
                })?,
            };
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(DiagError::invalid(
                    &format!("--param {k}"),
                    v,
                    &format!("{lo} to {hi}"),
                ));
            }
            Ok(v)
        };
        Ok(match name {
            "none" => Mechanism::None,
            "hanging_sleeper" => Mechanism::HangingSleeper {
                sleeper: num("sleeper", 0.0, 5000.0, None)?.round() as usize,
                gap_m: num("gap_m", 0.0, 0.01, None)?,
            },
            "support_stiffness" => Mechanism::SupportStiffness {
                x_m: num("x_m", 0.0, 1e4, None)?,
                length_m: num("length_m", 0.0, 100.0, None)?,
                factor: num("factor", 0.02, 50.0, None)?,
            },
            "wheel_flat" => Mechanism::WheelFlat {
                wheel: num("wheel", 1.0, 4.0, None)?.round() as usize,
                length_m: num("length_m", 0.0, 0.2, None)?,
                first_contact_m: num("first_contact_m", -1.0, 1e4, Some(-1.0))?,
            },
            "corrugation" => Mechanism::Corrugation {
                wavelength_m: num("wavelength_m", 0.01, 2.0, None)?,
                amplitude_m: num("amplitude_m", 0.0, 0.005, None)?,
                phase_m: num("phase_m", -1.0, 2.0, Some(-1.0))?,
            },
            "dipped_joint" => Mechanism::DippedJoint {
                x_m: num("x_m", 0.0, 1e4, None)?,
                depth_m: num("depth_m", 0.0, 0.05, None)?,
                length_m: num("length_m", 0.01, 20.0, None)?,
            },
            "pad_stiffness" => Mechanism::PadStiffness {
                factor: num("factor", 0.02, 50.0, None)?,
            },
            "ballast_damping" => Mechanism::BallastDamping {
                factor: num("factor", 0.0, 50.0, None)?,
            },
            "sensor_resonance" => Mechanism::SensorResonance {
                sensor: kv.get("sensor").cloned().ok_or_else(|| {
                    DiagError::invalid("--param sensor", "missing", "a sensor name")
                })?,
                freq_hz: num("freq_hz", 0.0, 50000.0, None)?,
                damping_ratio: num("damping_ratio", 0.001, 2.0, None)?,
            },
            "rail_end_constraint" => Mechanism::RailEndConstraint {
                model_length_m: num("model_length_m", 0.0, 100.0, None)?,
            },
            _ => unreachable!(),
        })
    }
}
