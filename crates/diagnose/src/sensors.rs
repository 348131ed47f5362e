//! Sensors and recordings: `sensors.toml` (one `[[sensors]]` entry per recording column) and
//! `recording.csv` (first column time in s, one column per sensor; an empty cell means that a
//! slower sensor has no sample on that row) or `recording.h5` (the same columns through
//! `record::history`). Errors name the file, line, column or key.

use crate::{DiagError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The measured quantity of a column (paper section 3.2.1 lists the field instruments).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    WheelForce,
    RailAcceleration,
    SleeperAcceleration,
    SleeperDisplacement,
    BallastAcceleration,
    RailMoment,
    SubgradeStress,
    SubgradeAcceleration,
}

impl Quantity {
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::WheelForce => "N",
            Quantity::RailAcceleration
            | Quantity::SleeperAcceleration
            | Quantity::BallastAcceleration
            | Quantity::SubgradeAcceleration => "m/s2",
            Quantity::SleeperDisplacement => "m",
            Quantity::RailMoment => "N m",
            Quantity::SubgradeStress => "Pa",
        }
    }
    pub fn is_acceleration(self) -> bool {
        matches!(
            self,
            Quantity::RailAcceleration
                | Quantity::SleeperAcceleration
                | Quantity::BallastAcceleration
                | Quantity::SubgradeAcceleration
        )
    }
    pub fn name(self) -> &'static str {
        match self {
            Quantity::WheelForce => "wheel_force",
            Quantity::RailAcceleration => "rail_acceleration",
            Quantity::SleeperAcceleration => "sleeper_acceleration",
            Quantity::SleeperDisplacement => "sleeper_displacement",
            Quantity::BallastAcceleration => "ballast_acceleration",
            Quantity::RailMoment => "rail_moment",
            Quantity::SubgradeStress => "subgrade_stress",
            Quantity::SubgradeAcceleration => "subgrade_acceleration",
        }
    }
}

/// One filter of a sensor's chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Filter {
    /// Causal digital Butterworth low-pass (`record::signal::LowPass`).
    ButterworthLowpass { order: usize, cutoff_hz: f64 },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Column name in the recording.
    pub name: String,
    pub quantity: Quantity,
    /// Position along the rail model, m (vtdm coordinates).
    pub position_m: f64,
    /// Depth below the sleeper base, m (ballast and subgrade sensors); metadata only in the
    /// vehicle-track model, which has one ballast mass per sleeper.
    #[serde(default)]
    pub depth_m: f64,
    pub unit: String,
    pub sampling_rate_hz: f64,
    #[serde(default)]
    pub filters: Vec<Filter>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsFile {
    pub sensors: Vec<SensorSpec>,
}

impl SensorsFile {
    pub fn validate(&self, path: &str) -> Result<()> {
        if self.sensors.is_empty() {
            return Err(DiagError::invalid(
                &format!("{path}: sensors"),
                "[]",
                "at least one [[sensors]] entry",
            ));
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let key = |k: &str| format!("{path}: sensors[{i}].{k}");
            if s.name.is_empty() || s.name.contains([',', '"']) {
                return Err(DiagError::invalid(
                    &key("name"),
                    &s.name,
                    "non-empty, without ',' or '\"'",
                ));
            }
            if self.sensors[..i].iter().any(|o| o.name == s.name) {
                return Err(DiagError::invalid(
                    &key("name"),
                    &s.name,
                    "names must be unique",
                ));
            }
            if !(s.position_m.is_finite() && (0.0..=10000.0).contains(&s.position_m)) {
                return Err(DiagError::invalid(
                    &key("position_m"),
                    s.position_m,
                    "0 to 10000 m",
                ));
            }
            if !(s.depth_m.is_finite() && (0.0..=20.0).contains(&s.depth_m)) {
                return Err(DiagError::invalid(&key("depth_m"), s.depth_m, "0 to 20 m"));
            }
            if !(s.sampling_rate_hz.is_finite() && (10.0..=100000.0).contains(&s.sampling_rate_hz))
            {
                return Err(DiagError::invalid(
                    &key("sampling_rate_hz"),
                    s.sampling_rate_hz,
                    "10 to 100000 Hz",
                ));
            }
            if s.unit != s.quantity.unit() {
                return Err(DiagError::invalid(
                    &key("unit"),
                    &s.unit,
                    &format!("{} is recorded in {}", s.quantity.name(), s.quantity.unit()),
                ));
            }
            for (j, f) in s.filters.iter().enumerate() {
                let Filter::ButterworthLowpass { order, cutoff_hz } = *f;
                if !(1..=12).contains(&order) {
                    return Err(DiagError::invalid(
                        &key(&format!("filters[{j}].order")),
                        order,
                        "1 to 12",
                    ));
                }
                if !(cutoff_hz > 0.0 && cutoff_hz < 0.5 * s.sampling_rate_hz) {
                    return Err(DiagError::invalid(
                        &key(&format!("filters[{j}].cutoff_hz")),
                        cutoff_hz,
                        &format!(
                            "between 0 and the Nyquist frequency {} Hz",
                            0.5 * s.sampling_rate_hz
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The highest frequency a sensor passes (its lowest low-pass cutoff, or Nyquist).
    pub fn passband(s: &SensorSpec) -> f64 {
        let mut f = 0.5 * s.sampling_rate_hz;
        for Filter::ButterworthLowpass { cutoff_hz, .. } in &s.filters {
            f = f.min(*cutoff_hz);
        }
        f
    }
}

/// One column of a recording: its own sample times (a slower sensor leaves cells empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub t: Vec<f64>,
    pub y: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct Recording {
    pub sensors: Vec<SensorSpec>,
    pub columns: Vec<Column>,
}

impl Recording {
    /// Reads `dir/sensors.toml` and `dir/recording.csv` (or `dir/recording.h5`).
    pub fn read(dir: &Path) -> Result<Recording> {
        let sp = dir.join("sensors.toml");
        let text = std::fs::read_to_string(&sp).map_err(|e| DiagError::File {
            path: sp.display().to_string(),
            reason: e.to_string(),
        })?;
        let sf: SensorsFile = toml::from_str(&text).map_err(|e| DiagError::File {
            path: sp.display().to_string(),
            reason: e.to_string(),
        })?;
        sf.validate(&sp.display().to_string())?;
        let csv = dir.join("recording.csv");
        let h5 = dir.join("recording.h5");
        let columns = if csv.exists() {
            read_csv(&csv, &sf.sensors)?
        } else if h5.exists() {
            read_h5(&h5, &sf.sensors)?
        } else {
            return Err(DiagError::File {
                path: csv.display().to_string(),
                reason: "neither recording.csv nor recording.h5 exists".into(),
            });
        };
        for (s, c) in sf.sensors.iter().zip(&columns) {
            if c.t.len() < 20 {
                return Err(DiagError::invalid(
                    &format!("column {}", s.name),
                    c.t.len(),
                    "at least 20 samples",
                ));
            }
        }
        Ok(Recording {
            sensors: sf.sensors,
            columns,
        })
    }

    /// Writes `dir/sensors.toml` and `dir/recording.csv`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| DiagError::File {
            path: dir.display().to_string(),
            reason: e.to_string(),
        })?;
        let sf = SensorsFile {
            sensors: self.sensors.clone(),
        };
        let text = toml::to_string_pretty(&sf).map_err(|e| DiagError::Other(e.to_string()))?;
        let p = dir.join("sensors.toml");
        std::fs::write(&p, text).map_err(|e| DiagError::File {
            path: p.display().to_string(),
            reason: e.to_string(),
        })?;
        // union of sample times (all rates are integer divisors of the fastest)
        let mut times: Vec<f64> = self
            .columns
            .iter()
            .flat_map(|c| c.t.iter().copied())
            .collect();
        times.sort_by(|a, b| a.total_cmp(b));
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let mut out = String::from("time");
        for s in &self.sensors {
            out.push(',');
            out.push_str(&s.name);
        }
        out.push('\n');
        let mut idx = vec![0usize; self.columns.len()];
        for &t in &times {
            out.push_str(&format!("{t:.7}"));
            for (c, col) in self.columns.iter().enumerate() {
                out.push(',');
                if idx[c] < col.t.len() && (col.t[idx[c]] - t).abs() < 1e-9 {
                    out.push_str(&format!("{:.6e}", col.y[idx[c]]));
                    idx[c] += 1;
                }
            }
            out.push('\n');
        }
        let p = dir.join("recording.csv");
        std::fs::write(&p, out).map_err(|e| DiagError::File {
            path: p.display().to_string(),
            reason: e.to_string(),
        })?;
        Ok(())
    }
}

fn read_csv(path: &Path, sensors: &[SensorSpec]) -> Result<Vec<Column>> {
    let ps = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| DiagError::File {
        path: ps.clone(),
        reason: e.to_string(),
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (hl, header) = lines.next().ok_or_else(|| DiagError::File {
        path: ps.clone(),
        reason: "empty file".into(),
    })?;
    let names: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let mut map = Vec::new();
    for s in sensors {
        let c = names
            .iter()
            .position(|n| *n == s.name)
            .ok_or_else(|| DiagError::Csv {
                path: ps.clone(),
                line: hl + 1,
                column: s.name.clone(),
                reason: "sensors.toml names this column but the header lacks it".into(),
            })?;
        if c == 0 {
            return Err(DiagError::Csv {
                path: ps.clone(),
                line: hl + 1,
                column: s.name.clone(),
                reason: "the first column must be time".into(),
            });
        }
        map.push(c);
    }
    let mut cols: Vec<Column> = sensors
        .iter()
        .map(|_| Column {
            t: vec![],
            y: vec![],
        })
        .collect();
    let mut last_t = f64::NEG_INFINITY;
    for (ln, line) in lines {
        let f: Vec<&str> = line.split(',').map(|s| s.trim()).collect();
        if f.len() != names.len() {
            return Err(DiagError::Csv {
                path: ps.clone(),
                line: ln + 1,
                column: "-".into(),
                reason: format!("{} fields, the header has {}", f.len(), names.len()),
            });
        }
        let t: f64 = f[0].parse().map_err(|_| DiagError::Csv {
            path: ps.clone(),
            line: ln + 1,
            column: names[0].to_string(),
            reason: format!("time {:?} is not a number", f[0]),
        })?;
        if !(t.is_finite() && t > last_t) {
            return Err(DiagError::Csv {
                path: ps.clone(),
                line: ln + 1,
                column: names[0].to_string(),
                reason: format!("time {t} must be finite and increase"),
            });
        }
        last_t = t;
        for (k, &c) in map.iter().enumerate() {
            if f[c].is_empty() {
                continue;
            }
            let v: f64 = f[c].parse().map_err(|_| DiagError::Csv {
                path: ps.clone(),
                line: ln + 1,
                column: names[c].to_string(),
                reason: format!("value {:?} is not a number", f[c]),
            })?;
            if !v.is_finite() {
                return Err(DiagError::Csv {
                    path: ps.clone(),
                    line: ln + 1,
                    column: names[c].to_string(),
                    reason: format!("value {v} is not finite"),
                });
            }
            cols[k].t.push(t);
            cols[k].y.push(v);
        }
    }
    Ok(cols)
}

fn read_h5(path: &Path, sensors: &[SensorSpec]) -> Result<Vec<Column>> {
    let h = record::read_history(path)?;
    let mut cols = Vec::new();
    for s in sensors {
        let ch = h.channel(&s.name).ok_or_else(|| DiagError::File {
            path: path.display().to_string(),
            reason: format!("no channel {:?} (named in sensors.toml)", s.name),
        })?;
        let (mut t, mut y) = (Vec::new(), Vec::new());
        for (ti, v) in h.time.iter().zip(&ch.values) {
            if v.is_finite() {
                t.push(*ti);
                y.push(*v);
            }
        }
        cols.push(Column { t, y });
    }
    Ok(cols)
}

/// The default instrumentation, after the paper's field test (section 3.2.1): wheel force from
/// rail shear gauges, rail, sleeper and ballast accelerometers sampled at 5000 Hz (sleeper
/// low-passed at 500 Hz, ballast at 300 Hz), sleeper displacement transducers at 1000 Hz, and
/// a rail bending-moment gauge. The positions centre on sleeper 40 of the paper scenario.
pub fn default_sensors() -> Vec<SensorSpec> {
    let lp = |order, cutoff_hz| vec![Filter::ButterworthLowpass { order, cutoff_hz }];
    let s = |name: &str, q: Quantity, x: f64, d: f64, fs: f64, f: Vec<Filter>| SensorSpec {
        name: name.into(),
        quantity: q,
        position_m: x,
        depth_m: d,
        unit: q.unit().into(),
        sampling_rate_hz: fs,
        filters: f,
    };
    vec![
        s(
            "wheel_force",
            Quantity::WheelForce,
            24.6,
            0.0,
            1000.0,
            lp(4, 300.0),
        ),
        s(
            "rail_acc",
            Quantity::RailAcceleration,
            24.6,
            0.0,
            5000.0,
            lp(4, 2000.0),
        ),
        s(
            "sleeper_acc",
            Quantity::SleeperAcceleration,
            24.3,
            0.0,
            5000.0,
            lp(4, 500.0),
        ),
        s(
            "ballast_acc",
            Quantity::BallastAcceleration,
            24.3,
            0.15,
            5000.0,
            lp(4, 300.0),
        ),
        s(
            "sleeper_disp_38",
            Quantity::SleeperDisplacement,
            23.1,
            0.0,
            1000.0,
            lp(4, 100.0),
        ),
        s(
            "sleeper_disp_40",
            Quantity::SleeperDisplacement,
            24.3,
            0.0,
            1000.0,
            lp(4, 100.0),
        ),
        s(
            "sleeper_disp_42",
            Quantity::SleeperDisplacement,
            25.5,
            0.0,
            1000.0,
            lp(4, 100.0),
        ),
        s(
            "rail_moment",
            Quantity::RailMoment,
            24.6,
            0.0,
            1000.0,
            lp(4, 300.0),
        ),
    ]
}
