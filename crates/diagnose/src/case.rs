//! `make-case`: the proof data. The forward model is run finer than the diagnosis runs it
//! (`forward::CASE`), with the mechanism present, at a train speed a few percent off the
//! scenario's; each sensor's chain is applied, then a gain error (up to 5 %), a time offset
//! and white noise, and the result is written as a recording with its `truth.json`.

use crate::forward::{chain, sample_uniform, simulate, CASE};
use crate::mechanism::Mechanism;
use crate::sensors::{default_sensors, Column, Recording};
use crate::{DiagError, Result, Rng};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use vtdm::Scenario;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Truth {
    pub mechanism: String,
    pub params: BTreeMap<String, serde_json::Value>,
    pub noise: f64,
    pub seed: u64,
    pub speed_km_h: f64,
    pub time_offset_s: f64,
    pub gains: BTreeMap<String, f64>,
}

/// Wheel positions at t = 0 for a scenario (rear wheel at `run.start`, default `run.margin`).
pub fn wheel_start(sc: &Scenario) -> [f64; 4] {
    let offs = sc.vehicle.wheel_offsets();
    let start = sc.run.start.unwrap_or(sc.run.margin);
    let car = start - offs[3];
    [car + offs[0], car + offs[1], car + offs[2], car + offs[3]]
}

/// Fills in the nuisance parameters a user did not give (flat phase, corrugation phase).
pub fn resolve_nuisance(sc: &Scenario, mech: Mechanism, rng: &mut Rng) -> Mechanism {
    match mech {
        Mechanism::WheelFlat {
            wheel,
            length_m,
            first_contact_m,
        } if first_contact_m < 0.0 => {
            let x0 = wheel_start(sc)[wheel - 1];
            let circ = 2.0 * std::f64::consts::PI * sc.vehicle.wheel_radius;
            Mechanism::WheelFlat {
                wheel,
                length_m,
                first_contact_m: x0 + 3.5 + rng.range(0.0, circ),
            }
        }
        Mechanism::Corrugation {
            wavelength_m,
            amplitude_m,
            phase_m,
        } if phase_m < 0.0 => Mechanism::Corrugation {
            wavelength_m,
            amplitude_m,
            phase_m: rng.range(0.0, wavelength_m),
        },
        m => m,
    }
}

/// Makes a case in `out` and returns its truth.
pub fn make_case(
    sc: &Scenario,
    mech: Mechanism,
    noise: f64,
    seed: u64,
    out: &Path,
) -> Result<Truth> {
    if !(0.0..=1.0).contains(&noise) {
        return Err(DiagError::invalid(
            "--noise",
            noise,
            "0 to 1 (relative to each channel's RMS)",
        ));
    }
    let mut rng = Rng::new(seed);
    let speed_factor = 1.0 + rng.range(-0.03, 0.03);
    let offset = rng.range(0.06, 0.14);
    let sensors = default_sensors();
    let gains: Vec<f64> = sensors
        .iter()
        .map(|_| 1.0 + rng.range(-0.05, 0.05))
        .collect();
    let mech = resolve_nuisance(sc, mech, &mut rng);
    if let Mechanism::SensorResonance { sensor, .. } = &mech {
        if !sensors.iter().any(|s| &s.name == sensor) {
            return Err(DiagError::invalid(
                "--param sensor",
                sensor,
                &format!(
                    "one of {}",
                    sensors
                        .iter()
                        .map(|s| s.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
    }
    let v = sc.speed() * speed_factor;
    let sim = simulate(sc, v, &mech, &sensors, &CASE)?;
    let rate = 1.0 / sim.dt;
    let t_end = offset + sc.run.duration - 0.01;
    let mut columns = Vec::new();
    for (c, s) in sensors.iter().enumerate() {
        let res = match &mech {
            Mechanism::SensorResonance {
                sensor,
                freq_hz,
                damping_ratio,
            } if *sensor == s.name => Some((*freq_hz, *damping_ratio)),
            _ => None,
        };
        let dense = chain(&sim.raw[c], s, rate, res)?;
        let n = (t_end * s.sampling_rate_hz).floor() as usize + 1;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / s.sampling_rate_hz).collect();
        let clean = sample_uniform(&dense, sim.dt, t.iter().map(|&tt| tt - offset));
        let sd = noise * record::signal::rms(&clean);
        let y: Vec<f64> = clean
            .iter()
            .map(|v| gains[c] * v + sd * rng.normal())
            .collect();
        columns.push(Column { t, y });
    }
    let rec = Recording {
        sensors: sensors.clone(),
        columns,
    };
    rec.write(out)?;
    let truth = Truth {
        mechanism: mech.name().into(),
        params: mech.params(),
        noise,
        seed,
        speed_km_h: v * 3.6,
        time_offset_s: offset,
        gains: sensors
            .iter()
            .zip(&gains)
            .map(|(s, g)| (s.name.clone(), *g))
            .collect(),
    };
    let p = out.join("truth.json");
    std::fs::write(&p, serde_json::to_string_pretty(&truth).unwrap()).map_err(|e| {
        DiagError::File {
            path: p.display().to_string(),
            reason: e.to_string(),
        }
    })?;
    Ok(truth)
}
