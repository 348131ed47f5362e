//! The TOML scenario: `[run]`, `[vehicle]`, `[track]`, `[irregularity]`, `[[defects]]`,
//! `[[sleepers]]`, `[[sensors]]`. Every section is optional and defaults to the paper's case.
//! Unknown keys are errors; every value is range-checked and errors name the key.

use crate::defect::Defect;
use crate::error::{check_range, Result, VtdmError};
use crate::integrate::{zhai_stable_step, Integrator};
use crate::irregularity::{IrregularityParams, ProfileSource, RailProfile};
use crate::model::{Model, SleeperOverride};
use crate::params::{TrackParams, VehicleParams};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunParams {
    /// Vehicle speed, km/h (paper: 80).
    pub speed_km_h: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Time step, s; 0 picks the explicit stability limit of the model, capped at 4e-5 s
    /// (45 steps per period of the 556 Hz wave; peak force within 0.1 % of dt = 1e-5 s).
    pub dt: f64,
    pub integrator: Integrator,
    /// Output interval, s (rounded to a whole number of steps).
    pub output_interval: f64,
    /// Rail beyond the outermost wheels at the start and at the end of the run, m, used when
    /// `track.sleeper_count` is 0 to size the model.
    pub margin: f64,
    /// Position of the rear wheel (wheel 4) at t = 0, m; default `margin`.
    pub start: Option<f64>,
}

impl Default for RunParams {
    fn default() -> Self {
        RunParams {
            speed_km_h: 80.0,
            duration: 1.0,
            dt: 0.0,
            integrator: Integrator::Zhai,
            output_interval: 1e-4,
            margin: 6.0,
            start: None,
        }
    }
}

/// A named output position along the rail, m (model coordinates).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    pub name: String,
    pub position: f64,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub run: RunParams,
    pub vehicle: VehicleParams,
    pub track: TrackParams,
    pub irregularity: IrregularityParams,
    pub defects: Vec<Defect>,
    pub sleepers: Vec<SleeperOverride>,
    pub sensors: Vec<Sensor>,
}

/// What the time loop needs besides the model.
#[derive(Debug, Clone)]
pub struct Plan {
    pub dt: f64,
    pub steps: usize,
    pub every: usize,
    pub integrator: Integrator,
    pub sensors: Vec<Sensor>,
}

impl Scenario {
    /// Reads and validates a scenario file; relative CSV paths are taken from the file's folder.
    pub fn from_file(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| VtdmError::File {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let mut sc: Scenario = toml::from_str(&text).map_err(|e| VtdmError::File {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        if let ProfileSource::Csv { path: p, .. } = &mut sc.irregularity.profile {
            let pp = Path::new(p.as_str());
            if pp.is_relative() {
                if let Some(dir) = path.parent() {
                    *p = dir.join(pp).display().to_string();
                }
            }
        }
        Ok(sc)
    }

    /// Adds a local defect (the diagnosis tool's entry point; zero size means absent).
    pub fn with_defect(mut self, d: Defect) -> Scenario {
        self.defects.push(d);
        self
    }

    /// Speed in m/s.
    pub fn speed(&self) -> f64 {
        self.run.speed_km_h / 3.6
    }

    /// Builds the model and the run plan, checking every value.
    pub fn build(&self) -> Result<(Model, Plan)> {
        let r = &self.run;
        check_range("run.speed_km_h", r.speed_km_h, 0.0, 500.0)?;
        check_range("run.duration", r.duration, 0.0, 100.0)?;
        check_range("run.dt", r.dt, 0.0, 1e-3)?;
        check_range("run.output_interval", r.output_interval, 1e-6, 10.0)?;
        check_range("run.margin", r.margin, 1.0, 1000.0)?;
        self.vehicle.validate("vehicle")?;
        self.track.validate("track")?;
        let v = self.speed();
        let offs = self.vehicle.wheel_offsets();
        let span = offs[0] - offs[3];
        let start = r.start.unwrap_or(r.margin);
        check_range("run.start", start, 0.0, 1e5)?;
        let mut track = self.track.clone();
        if track.sleeper_count == 0 {
            let need = start + span + v * r.duration + r.margin;
            track.sleeper_count = ((need / track.sleeper_spacing).ceil() as usize).max(10);
        }
        let length = track.sleeper_count as f64 * track.sleeper_spacing;
        let end_front = start + span + v * r.duration;
        if start < 1.0 || end_front > length - 1.0 {
            return Err(VtdmError::invalid(
                "run.duration",
                r.duration,
                &format!(
                    "the wheels must stay at least 1 m inside the rail model [0, {length:.2}] m: \
                     rear wheel starts at {start:.2} m, front wheel ends at {end_front:.2} m; \
                     lengthen track.sleeper_count or shorten the run"
                ),
            ));
        }
        let car_start = start - offs[3];
        let profile = RailProfile::build(&self.irregularity, length, 0.0, "irregularity")?;
        let model = Model::new(
            self.vehicle.clone(),
            track,
            &self.sleepers,
            self.defects.clone(),
            profile,
            v,
            car_start,
        )?;
        for (i, s) in self.sensors.iter().enumerate() {
            check_range(&format!("sensors[{i}].position"), s.position, 0.0, length)?;
            if s.name.is_empty() || s.name.contains(['/', ',']) {
                return Err(VtdmError::invalid(
                    &format!("sensors[{i}].name"),
                    &s.name,
                    "must be non-empty without '/' or ','",
                ));
            }
        }
        let limit = zhai_stable_step(&model);
        let dt = if r.dt > 0.0 { r.dt } else { limit.min(4e-5) };
        if r.integrator == Integrator::Zhai && dt > limit {
            return Err(VtdmError::invalid(
                "run.dt",
                dt,
                &format!("must be <= {limit:.3e} s (explicit stability limit of this model)"),
            ));
        }
        // an automatic step divides the output interval exactly
        let (dt, every) = if r.dt > 0.0 {
            (dt, ((r.output_interval / dt).round() as usize).max(1))
        } else {
            let every = ((r.output_interval / dt).ceil() as usize).max(1);
            (r.output_interval / every as f64, every)
        };
        let steps = (r.duration / dt).round() as usize;
        let mut sensors = self.sensors.clone();
        if sensors.is_empty() {
            sensors.push(Sensor {
                name: "mid".into(),
                position: model.sleepers.x[model.n_sleepers() / 2],
            });
        }
        Ok((
            model,
            Plan {
                dt,
                steps,
                every,
                integrator: r.integrator,
                sensors,
            },
        ))
    }
}
