//! Field-like recordings of a coupled track run (paper section 3.2.1).
//!
//! The field test on the Shuo-Huang line recorded wheel-rail forces P1..P4, rail, sleeper and
//! ballast accelerations (0.15 m and 0.30 m under the sleeper), the sleeper displacement relative
//! to the subgrade surface, and (from the cited literature) the subgrade surface stress and
//! acceleration; accelerations sampled at 5000 Hz, the other sensors at 1000 Hz, the sleeper
//! acceleration low-passed at 500 Hz and the ballast accelerations at 300 Hz. [`recordings`] turns
//! the histories of a run (`OUT/dem_history.h5`, `OUT/fdm_history.h5`, sampled every
//! `history_every` solver steps, typically 10-100 kHz) into that sensor set:
//!
//! 1. the raw channel (or the derived one: the relative displacement, the dynamic stress);
//! 2. a causal 4th-order Butterworth low-pass at the history rate (`record::signal::LowPass`):
//!    500 Hz for the sleeper, 300 Hz for the ballast (the paper's filters), and for every other
//!    sensor an anti-aliasing filter at 0.4 times its sampling rate (2000 Hz for the 5000 Hz
//!    accelerometers, 400 Hz for the 1000 Hz sensors), as a data acquisition front end has;
//! 3. linear interpolation at the field's sampling instants (`record::signal::interpolate`).
//!
//! Causal filters (not zero-phase) because that is what the sensor chain in `sensors.toml`
//! declares (`butterworth_lowpass` in `diagnose`), so a recording we write and one `diagnose`
//! would synthesise go through the same chain. Each filter starts at rest at the channel's first
//! value (y = x0 + H(x - x0)), so a channel that does not start at zero has no start-up transient.
//!
//! Derived channels (sign conventions, all relative to the state at `load_start_time` t0):
//! - sleeper displacement relative to the subgrade surface, downward positive (the ballast
//!   layer's compression, Fig. 18):
//!   d(t) = -[(uy_sleeper(t) - uy_subgrade(t)) - (uy_sleeper(t0) - uy_subgrade(t0))],
//!   subtracting the FDM probe row by row from the DEM sensor (both sides write their history at
//!   the same coupled steps, the contract's item 8);
//! - dynamic subgrade stress, compression positive (Fig. 22): s(t) = -(syy(t) - syy(t0)), the
//!   solver's syy being tension positive.
//!
//! Files: `OUT/recordings.h5` (a `record::history` file on the 5000 Hz time base; the 1000 Hz
//! channels hold NaN on the rows between their samples), `OUT/recordings.csv` (the same columns,
//! empty cells between the slow samples: the recording format of `diagnose`), `OUT/sensors.toml`
//! (the sensor set in the format of `diagnose::sensors::SensorsFile`) and `OUT/recording.csv`
//! (a copy of `recordings.csv` under the name `diagnose` looks for, so
//! `diagnose diagnose --recording OUT` reads the run).

use crate::meta::{MetaError, TrackMeta};
use record::signal::{interpolate, LowPass};
use record::{History, HistoryWriter, RecordError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The field's sampling rate of the accelerometers (section 3.2.1), Hz.
pub const RATE_ACC_HZ: f64 = 5000.0;
/// The field's sampling rate of the other sensors (section 3.2.1), Hz.
pub const RATE_SLOW_HZ: f64 = 1000.0;
/// The paper's low-pass of the sleeper acceleration (section 3.2.1), Hz.
pub const SLEEPER_CUTOFF_HZ: f64 = 500.0;
/// The paper's low-pass of the ballast accelerations (section 3.2.1), Hz.
pub const BALLAST_CUTOFF_HZ: f64 = 300.0;
/// Anti-aliasing cutoff as a fraction of the sampling rate (0.4 fs: 80 % of Nyquist).
pub const ANTI_ALIAS_FRACTION: f64 = 0.4;
/// Order of every low-pass.
pub const FILTER_ORDER: usize = 4;

/// Errors of the post-processing (recordings, figures, checks): each names the file and, where
/// one is involved, the channel.
#[derive(Debug, thiserror::Error)]
pub enum PostError {
    #[error("{path}: missing (is {dir} the output folder of a finished track run?)")]
    MissingFile { path: String, dir: String },
    #[error("{file}: no channel {channel:?} ({why})")]
    MissingChannel {
        file: String,
        channel: String,
        why: String,
    },
    #[error(transparent)]
    Meta(#[from] MetaError),
    #[error("{path}: {source}")]
    Record {
        path: String,
        #[source]
        source: RecordError,
    },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

fn rec_err(path: &Path) -> impl Fn(RecordError) -> PostError + '_ {
    move |source| PostError::Record {
        path: path.display().to_string(),
        source,
    }
}

/// The inputs of the post-processing: the meta file and both histories.
#[derive(Debug, Clone)]
pub struct Run {
    pub dir: PathBuf,
    pub meta: TrackMeta,
    pub dem: History,
    pub fdm: History,
    pub dem_path: PathBuf,
    pub fdm_path: PathBuf,
    /// Rows common to both histories (the shorter one's length).
    pub rows: usize,
}

/// `dir/name`, or an error naming it when it does not exist.
pub fn require(dir: &Path, name: &str) -> Result<PathBuf, PostError> {
    let p = dir.join(name);
    if p.exists() {
        Ok(p)
    } else {
        Err(PostError::MissingFile {
            path: p.display().to_string(),
            dir: dir.display().to_string(),
        })
    }
}

impl Run {
    /// Reads `out/track-meta.json`, `out/dem_history.h5` and `out/fdm_history.h5` and checks that
    /// their rows are at the same coupled times.
    pub fn load(out: &Path) -> Result<Run, PostError> {
        let meta = TrackMeta::read(&require(out, "track-meta.json")?)?;
        let dem_path = require(out, "dem_history.h5")?;
        let fdm_path = require(out, "fdm_history.h5")?;
        let dem = record::read_history(&dem_path).map_err(rec_err(&dem_path))?;
        let fdm = record::read_history(&fdm_path).map_err(rec_err(&fdm_path))?;
        Run::new(out, meta, dem, fdm)
    }

    /// Builds a run from histories in memory (tests), with the same checks as [`Run::load`].
    pub fn new(out: &Path, meta: TrackMeta, dem: History, fdm: History) -> Result<Run, PostError> {
        let dem_path = out.join("dem_history.h5");
        let fdm_path = out.join("fdm_history.h5");
        let rows = dem.time.len().min(fdm.time.len());
        if rows < 8 {
            return Err(PostError::Invalid(format!(
                "{} has {} rows and {} has {}: at least 8 common rows are needed",
                dem_path.display(),
                dem.time.len(),
                fdm_path.display(),
                fdm.time.len()
            )));
        }
        let step = (dem.time[rows - 1] - dem.time[0]) / (rows - 1) as f64;
        if !(step.is_finite() && step > 0.0) {
            return Err(PostError::Invalid(format!(
                "{}: the time column does not increase ({} to {} s)",
                dem_path.display(),
                dem.time[0],
                dem.time[rows - 1]
            )));
        }
        for i in 0..rows {
            if (dem.time[i] - fdm.time[i]).abs() > 0.01 * step {
                return Err(PostError::Invalid(format!(
                    "row {i}: {} is at t = {} s but {} at t = {} s; both sides must write \
                     their histories at the same coupled steps (coupling.history_every)",
                    dem_path.display(),
                    dem.time[i],
                    fdm_path.display(),
                    fdm.time[i]
                )));
            }
        }
        Ok(Run {
            dir: out.to_path_buf(),
            meta,
            dem,
            fdm,
            dem_path,
            fdm_path,
            rows,
        })
    }

    /// The run cut to its rows at t <= `t_end` (s): to compare the first part of one run with
    /// another run that went further, or on to the end (a partial run at the paper's step
    /// against a whole run at the auto step). An error names `t_end` when it leaves fewer than
    /// 8 rows or ends before the load start.
    pub fn until(mut self, t_end: f64) -> Result<Run, PostError> {
        let t = self.time();
        let (first, last) = (t[0], t[t.len() - 1]);
        let rows = t.iter().take_while(|&&x| x <= t_end + 1e-12).count();
        if !t_end.is_finite() || rows < 8 || t_end < self.meta.load_start_time {
            return Err(PostError::Invalid(format!(
                "--until {t_end} s: the run's rows go from {first} to {last} s and its load \
                 starts at {} s; the cut must keep at least 8 rows and end after the load start",
                self.meta.load_start_time
            )));
        }
        self.rows = rows;
        Ok(self)
    }

    /// Common time column (s).
    pub fn time(&self) -> &[f64] {
        &self.dem.time[..self.rows]
    }

    /// Sampling rate of the histories (Hz).
    pub fn history_rate(&self) -> f64 {
        let t = self.time();
        (t.len() - 1) as f64 / (t[t.len() - 1] - t[0])
    }

    /// A DEM channel, cut to the common rows.
    pub fn dem_channel(&self, name: &str, why: &str) -> Result<&[f64], PostError> {
        channel(&self.dem, &self.dem_path, name, why, self.rows)
    }

    /// An FDM channel, cut to the common rows.
    pub fn fdm_channel(&self, name: &str, why: &str) -> Result<&[f64], PostError> {
        channel(&self.fdm, &self.fdm_path, name, why, self.rows)
    }

    /// First row at or after the load start: peaks and envelopes are taken from here on.
    pub fn load_start_row(&self) -> usize {
        self.row_at(self.meta.load_start_time)
    }

    /// The first history row at or after time `t0` (the last row if none).
    pub fn row_at(&self, t0: f64) -> usize {
        self.time()
            .iter()
            .position(|&t| t >= t0 - 1e-12)
            .unwrap_or(self.rows - 1)
    }

    /// Paper's x (m from the bed's left end wall) of a model x.
    pub fn paper_x(&self, x: f64) -> f64 {
        x - self.meta.bed_x[0]
    }
}

fn channel<'a>(
    h: &'a History,
    path: &Path,
    name: &str,
    why: &str,
    rows: usize,
) -> Result<&'a [f64], PostError> {
    let c = h.channel(name).ok_or_else(|| PostError::MissingChannel {
        file: path.display().to_string(),
        channel: name.to_string(),
        why: why.to_string(),
    })?;
    if c.values.len() < rows {
        return Err(PostError::Invalid(format!(
            "{}: channel {name:?} has {} values, the time column {rows}",
            path.display(),
            c.values.len()
        )));
    }
    if let Some(i) = c.values[..rows].iter().position(|v| !v.is_finite()) {
        return Err(PostError::Invalid(format!(
            "{}: channel {name:?} is not finite ({}) at row {i}",
            path.display(),
            c.values[i]
        )));
    }
    Ok(&c.values[..rows])
}

/// Value of `(t, x)` at `t0` (linear interpolation; the end values outside the record).
fn value_at(t: &[f64], x: &[f64], t0: f64) -> f64 {
    interpolate(t, x, &[t0]).map(|v| v[0]).unwrap_or(x[0])
}

/// The field quantity of a recording column, spelled as `diagnose::sensors::Quantity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    WheelForce,
    RailAcceleration,
    SleeperAcceleration,
    SleeperDisplacement,
    BallastAcceleration,
    SubgradeStress,
    SubgradeAcceleration,
}

impl Quantity {
    /// The `quantity` key of `sensors.toml`.
    pub fn key(self) -> &'static str {
        match self {
            Quantity::WheelForce => "wheel_force",
            Quantity::RailAcceleration => "rail_acceleration",
            Quantity::SleeperAcceleration => "sleeper_acceleration",
            Quantity::SleeperDisplacement => "sleeper_displacement",
            Quantity::BallastAcceleration => "ballast_acceleration",
            Quantity::SubgradeStress => "subgrade_stress",
            Quantity::SubgradeAcceleration => "subgrade_acceleration",
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::WheelForce => "N",
            Quantity::SleeperDisplacement => "m",
            Quantity::SubgradeStress => "Pa",
            _ => "m/s2",
        }
    }
}

/// One recorded sensor: its samples at the field rate after its filter.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub quantity: Quantity,
    /// Where the sensor sits, m along the rail from its left end (the `diagnose` convention of
    /// positions along the rail model).
    pub position_m: f64,
    /// Depth below the sleeper base (m): ballast and subgrade sensors.
    pub depth_m: f64,
    pub rate_hz: f64,
    /// The low-pass actually applied (Hz), `None` when the history rate was too low for it
    /// (the history is then already band-limited by its own sampling).
    pub cutoff_hz: Option<f64>,
    /// What the column is made of, for the file attributes and the docs.
    pub source: String,
    pub t: Vec<f64>,
    pub y: Vec<f64>,
}

/// All recorded sensors of a run.
#[derive(Debug, Clone)]
pub struct Recordings {
    pub columns: Vec<Column>,
    /// Load start t0 (s): peaks are taken from here on.
    pub load_start_time: f64,
}

impl Recordings {
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// A column by name, or an error naming it.
    pub fn get(&self, name: &str) -> Result<&Column, PostError> {
        self.column(name).ok_or_else(|| {
            PostError::Invalid(format!("the recordings have no sensor {name:?} (internal)"))
        })
    }
}

impl Column {
    /// Samples at or after `t0`.
    pub fn after(&self, t0: f64) -> (&[f64], &[f64]) {
        let i = self
            .t
            .iter()
            .position(|&t| t >= t0 - 1e-12)
            .unwrap_or(self.t.len());
        (&self.t[i..], &self.y[i..])
    }

    /// Largest absolute value at or after `t0`.
    pub fn peak_abs_after(&self, t0: f64) -> f64 {
        record::signal::peak_abs(self.after(t0).1)
    }

    /// Largest value at or after `t0`.
    pub fn max_after(&self, t0: f64) -> f64 {
        self.after(t0)
            .1
            .iter()
            .fold(f64::NEG_INFINITY, |m, &v| m.max(v))
    }
}

/// Samples of one sensor chain: times (s), values, and the low-pass cutoff applied (Hz).
pub type Sampled = (Vec<f64>, Vec<f64>, Option<f64>);

/// The field's sensor chain for one channel: low-pass at the history rate (when the rate
/// allows it), then samples at `rate_hz` from the first history time on.
///
/// Returns the samples and the cutoff applied.
pub fn sensor_chain(
    t: &[f64],
    x: &[f64],
    cutoff_hz: f64,
    rate_hz: f64,
) -> Result<Sampled, PostError> {
    let n = t.len();
    if n < 2 || x.len() != n {
        return Err(PostError::Invalid(format!(
            "sensor chain: {} times against {} values",
            n,
            x.len()
        )));
    }
    let fs = (n - 1) as f64 / (t[n - 1] - t[0]);
    // A cutoff at or above 0.45 fs cannot be realised (bilinear transform near Nyquist).
    let (filtered, applied) = if cutoff_hz < 0.45 * fs {
        let lp = LowPass::butterworth(FILTER_ORDER, cutoff_hz, fs)
            .map_err(|e| PostError::Invalid(format!("sensor chain low-pass: {e}")))?;
        let x0 = x[0];
        let d: Vec<f64> = x.iter().map(|v| v - x0).collect();
        (
            lp.apply(&d).into_iter().map(|v| v + x0).collect(),
            Some(cutoff_hz),
        )
    } else {
        (x.to_vec(), None)
    };
    let m = ((t[n - 1] - t[0]) * rate_hz + 1e-9).floor() as usize + 1;
    let at: Vec<f64> = (0..m).map(|i| t[0] + i as f64 / rate_hz).collect();
    let y = interpolate(t, &filtered, &at)
        .map_err(|e| PostError::Invalid(format!("sensor chain resampling: {e}")))?;
    Ok((at, y, applied))
}

/// The dynamic subgrade stress of an FDM syy channel, compression positive, relative to t0.
pub fn dynamic_stress(t: &[f64], syy: &[f64], t0: f64) -> Vec<f64> {
    let s0 = value_at(t, syy, t0);
    syy.iter().map(|s| -(s - s0)).collect()
}

/// Sleeper displacement relative to the subgrade surface, downward positive, relative to t0
/// (row by row: DEM sensor uy minus FDM probe uy).
pub fn relative_displacement(
    t: &[f64],
    sleeper_uy: &[f64],
    surface_uy: &[f64],
    t0: f64,
) -> Vec<f64> {
    let rel: Vec<f64> = sleeper_uy
        .iter()
        .zip(surface_uy)
        .map(|(s, g)| s - g)
        .collect();
    let r0 = value_at(t, &rel, t0);
    rel.iter().map(|r| -(r - r0)).collect()
}

/// Computes the recordings of a run in memory.
pub fn compute(run: &Run) -> Result<Recordings, PostError> {
    let m = &run.meta;
    let s = &m.sensors;
    let t = run.time();
    let t0 = m.load_start_time;
    let aa_fast = ANTI_ALIAS_FRACTION * RATE_ACC_HZ;
    let aa_slow = ANTI_ALIAS_FRACTION * RATE_SLOW_HZ;
    let mid_x = m.sleeper_x.get(m.middle_sleeper).copied().ok_or_else(|| {
        PostError::Invalid(format!(
            "{}: middle_sleeper {} is outside sleeper_x (length {})",
            run.dir.join("track-meta.json").display(),
            m.middle_sleeper,
            m.sleeper_x.len()
        ))
    })?;
    let pos = (mid_x - m.rail_x0).max(0.0);
    let ballast_depth = m.sleeper_bottom_y - m.surface_y;
    let mut columns = Vec::new();
    let mut push = |name: &str,
                    q: Quantity,
                    depth: f64,
                    x: &[f64],
                    cutoff: f64,
                    rate: f64,
                    source: String|
     -> Result<(), PostError> {
        let (tt, y, applied) = sensor_chain(t, x, cutoff, rate)?;
        columns.push(Column {
            name: name.to_string(),
            quantity: q,
            position_m: pos,
            depth_m: depth,
            rate_hz: rate,
            cutoff_hz: applied,
            source,
            t: tt,
            y,
        });
        Ok(())
    };
    for j in 1..=m.wheel_offsets.len() {
        let ch = format!("wheel.{j}.force");
        let x = run.dem_channel(&ch, "wheel-rail force, contract item 5")?;
        push(
            &format!("P{j}"),
            Quantity::WheelForce,
            0.0,
            x,
            aa_slow,
            RATE_SLOW_HZ,
            format!("DEM {ch}"),
        )?;
    }
    let acc = |name: &str| format!("{name}.ay");
    let x = run.dem_channel(&acc(&s.rail), "rail acceleration sensor, contract item 3")?;
    push(
        "rail_acc",
        Quantity::RailAcceleration,
        0.0,
        x,
        aa_fast,
        RATE_ACC_HZ,
        format!("DEM {}", acc(&s.rail)),
    )?;
    let x = run.dem_channel(
        &acc(&s.sleeper),
        "sleeper acceleration sensor, contract item 3",
    )?;
    push(
        "sleeper_acc",
        Quantity::SleeperAcceleration,
        0.0,
        x,
        SLEEPER_CUTOFF_HZ,
        RATE_ACC_HZ,
        format!("DEM {}", acc(&s.sleeper)),
    )?;
    for (name, sensor, depth) in [
        ("ballast_acc_015", &s.ballast_015, 0.15),
        ("ballast_acc_030", &s.ballast_030, 0.30),
    ] {
        let x = run.dem_channel(&acc(sensor), "ballast acceleration sensor, contract item 3")?;
        push(
            name,
            Quantity::BallastAcceleration,
            depth,
            x,
            BALLAST_CUTOFF_HZ,
            RATE_ACC_HZ,
            format!("DEM {}", acc(sensor)),
        )?;
    }
    let suy = format!("{}.uy", s.sleeper);
    let guy = format!("{}.uy", s.subgrade_probe);
    let d = relative_displacement(
        t,
        run.dem_channel(&suy, "sleeper displacement sensor, contract item 3")?,
        run.fdm_channel(&guy, "subgrade surface probe")?,
        t0,
    );
    push(
        "sleeper_disp",
        Quantity::SleeperDisplacement,
        0.0,
        &d,
        aa_slow,
        RATE_SLOW_HZ,
        format!("-((DEM {suy} - FDM {guy}) - value at t0), downward positive"),
    )?;
    let syy = format!("{}.syy", s.subgrade_probe);
    let ds = dynamic_stress(t, run.fdm_channel(&syy, "subgrade surface probe")?, t0);
    push(
        "subgrade_stress",
        Quantity::SubgradeStress,
        ballast_depth,
        &ds,
        aa_slow,
        RATE_SLOW_HZ,
        format!("-(FDM {syy} - value at t0), compression positive"),
    )?;
    let gay = format!("{}.ay", s.subgrade_probe);
    let x = run.fdm_channel(&gay, "subgrade surface probe")?;
    push(
        "subgrade_acc",
        Quantity::SubgradeAcceleration,
        ballast_depth,
        x,
        aa_fast,
        RATE_ACC_HZ,
        format!("FDM {gay}"),
    )?;
    Ok(Recordings {
        columns,
        load_start_time: t0,
    })
}

/// Maximum dynamic subgrade surface stress along the track (Fig. 24): for every point of the
/// FDM surface line, the largest value at or after t0 of its dynamic stress (compression
/// positive, relative to t0) through the same chain as the `subgrade_stress` sensor (anti-alias
/// low-pass 400 Hz, 1000 Hz samples). Returns (model x, max) pairs.
pub fn surface_max_stress(run: &Run) -> Result<Vec<(f64, f64)>, PostError> {
    let m = &run.meta;
    let t = run.time();
    let t0 = m.load_start_time;
    let mut out = Vec::with_capacity(m.surface_line.n);
    for k in 0..m.surface_line.n {
        let ch = format!("{}.{k:03}.syy", m.sensors.surface_line);
        let syy = run.fdm_channel(&ch, "FDM surface line, contract item 6")?;
        let ds = dynamic_stress(t, syy, t0);
        let (tt, y, _) = sensor_chain(t, &ds, ANTI_ALIAS_FRACTION * RATE_SLOW_HZ, RATE_SLOW_HZ)?;
        let max = tt
            .iter()
            .zip(&y)
            .filter(|(ti, _)| **ti >= t0 - 1e-12)
            .fold(f64::NEG_INFINITY, |a, (_, v)| a.max(*v));
        out.push((m.surface_line_x(k), max));
    }
    Ok(out)
}

/// The window of Fig. 24's mean, in the paper's x (from the bed's left end wall): 1 m in from
/// both end walls (the paper's 8.4 m bed gives x = 1 m to 7.4 m).
pub fn mean_window(meta: &TrackMeta) -> (f64, f64) {
    (1.0, meta.bed_x[1] - meta.bed_x[0] - 1.0)
}

/// Envelope of the rail bending moment (Fig. 17): for every parallel bond k between rail disks
/// k and k+1, the largest and smallest `rail_m.<k>` at or after t0 (raw history: the paper's
/// Fig. 17 is a simulation output, not a field sensor). Returns (model x of the bond, max, min).
pub fn moment_envelope(run: &Run) -> Result<Vec<(f64, f64, f64)>, PostError> {
    let m = &run.meta;
    let i0 = run.load_start_row();
    let mut out = Vec::with_capacity(m.rail_n.saturating_sub(1));
    for k in 0..m.rail_n.saturating_sub(1) {
        let ch = format!("rail_m.{k}");
        let v = &run.dem_channel(&ch, "rail bending moment, contract item 4")?[i0..];
        let (mx, mn) = v
            .iter()
            .fold((f64::NEG_INFINITY, f64::INFINITY), |(a, b), &x| {
                (a.max(x), b.min(x))
            });
        out.push((0.5 * (m.rail_disk_x(k) + m.rail_disk_x(k + 1)), mx, mn));
    }
    Ok(out)
}

/// Writes the recordings of the run in `out` and returns the path of `out/recordings.h5`
/// (see the module doc for the four files written).
pub fn recordings(out: &Path) -> Result<PathBuf, PostError> {
    let run = Run::load(out)?;
    let rec = compute(&run)?;
    write(out, &run.meta, &rec)
}

/// Writes `recordings.h5`, `recordings.csv`, `recording.csv` and `sensors.toml` into `out`.
pub fn write(out: &Path, meta: &TrackMeta, rec: &Recordings) -> Result<PathBuf, PostError> {
    let h5 = out.join("recordings.h5");
    // the 5000 Hz time base; slower columns are every (5000/rate)-th row
    let fast = rec
        .columns
        .iter()
        .filter(|c| c.rate_hz == RATE_ACC_HZ)
        .map(|c| c.t.len())
        .max()
        .unwrap_or(0);
    let t0 = rec.columns.first().map(|c| c.t[0]).unwrap_or(0.0);
    let time: Vec<f64> = (0..fast).map(|i| t0 + i as f64 / RATE_ACC_HZ).collect();
    let grid: Vec<Vec<f64>> = rec
        .columns
        .iter()
        .map(|c| {
            let every = (RATE_ACC_HZ / c.rate_hz).round() as usize;
            let mut v = vec![f64::NAN; fast];
            for (i, y) in c.y.iter().enumerate() {
                if i * every < fast {
                    v[i * every] = *y;
                }
            }
            v
        })
        .collect();
    let names: Vec<(&str, &str)> = rec
        .columns
        .iter()
        .map(|c| (c.name.as_str(), c.quantity.unit()))
        .collect();
    let e = rec_err(&h5);
    let mut w = HistoryWriter::create(&h5, &names).map_err(&e)?;
    w.set_attr("scenario", &meta.name).map_err(&e)?;
    w.set_attr(
        "note",
        "field-like recordings (paper section 3.2.1): causal 4th-order Butterworth low-pass at \
         the history rate, then linear interpolation at 5000 Hz (accelerations) or 1000 Hz \
         (others); NaN rows are between the samples of the 1000 Hz channels",
    )
    .map_err(&e)?;
    w.set_attr("load_start_time", &format!("{}", rec.load_start_time))
        .map_err(&e)?;
    for c in &rec.columns {
        let filt = match c.cutoff_hz {
            Some(f) => format!("low-pass {f} Hz"),
            None => "no low-pass (history rate too low)".into(),
        };
        w.set_attr(
            &format!("{}.source", c.name),
            &format!("{}; {}; {} Hz", c.source, filt, c.rate_hz),
        )
        .map_err(&e)?;
    }
    let mut row = vec![0.0; grid.len()];
    for (i, &ti) in time.iter().enumerate() {
        for (r, g) in row.iter_mut().zip(&grid) {
            *r = g[i];
        }
        w.append(ti, &row).map_err(&e)?;
    }
    w.finish().map_err(&e)?;

    // CSV in the recording format of diagnose: time, one column per sensor, empty cells
    let mut csv = String::from("time");
    for c in &rec.columns {
        csv.push(',');
        csv.push_str(&c.name);
    }
    csv.push('\n');
    for (i, &ti) in time.iter().enumerate() {
        let _ = write!(csv, "{ti:.7}");
        for g in &grid {
            csv.push(',');
            if g[i].is_finite() {
                let _ = write!(csv, "{:.9e}", g[i]);
            }
        }
        csv.push('\n');
    }
    for name in ["recordings.csv", "recording.csv"] {
        let p = out.join(name);
        std::fs::write(&p, &csv).map_err(|source| PostError::Io {
            path: p.display().to_string(),
            source,
        })?;
    }
    let p = out.join("sensors.toml");
    std::fs::write(&p, sensors_toml(meta, rec)).map_err(|source| PostError::Io {
        path: p.display().to_string(),
        source,
    })?;
    Ok(h5.clone())
}

/// `sensors.toml` in the format of `diagnose::sensors::SensorsFile`.
pub fn sensors_toml(meta: &TrackMeta, rec: &Recordings) -> String {
    let mut s = format!(
        "# Sensors of the coupled track run {:?} (track recordings, paper section 3.2.1).\n\
         # position_m: m along the rail from its left end; depth_m: below the sleeper base.\n\
         # Filters: causal Butterworth low-pass applied at the history rate before sampling.\n",
        meta.name
    );
    for c in &rec.columns {
        let _ = write!(
            s,
            "\n[[sensors]]\nname = \"{}\"\nquantity = \"{}\"\nposition_m = {:?}\ndepth_m = {:?}\n\
             unit = \"{}\"\nsampling_rate_hz = {:?}\n",
            c.name,
            c.quantity.key(),
            c.position_m,
            c.depth_m,
            c.quantity.unit(),
            c.rate_hz
        );
        if let Some(f) = c.cutoff_hz {
            let _ = writeln!(
                s,
                "filters = [{{ kind = \"butterworth_lowpass\", order = {FILTER_ORDER}, cutoff_hz = {f:?} }}]"
            );
        }
    }
    s
}
