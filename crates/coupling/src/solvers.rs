//! The real solvers behind the coupling traits (feature `solvers`): [`FdmCoupled`] wraps an
//! `fdm::model::Model` as the [`FdmSide`] (the paper's FLAC subgrade), [`DemCoupled`] a
//! `dem::DemWorld` as the [`DemSide`] (the paper's PFC track), and [`CoupledScenario`] is the
//! one TOML file both servers read: an `[fdm]` part (the FDM scenario format of
//! `docs/scenarios.md`), a `[dem]` part (the DEM scenario format) and a `[coupling]`
//! part (interface, interface contact law, slice thickness, schedule, outputs).
//!
//! The loop is the paper's (section 2.3, Fig. 8): the FDM sends x_n, v_n of the interface grid
//! points; the DEM places one external wall per segment there (interface kn = ks = 1e8 N/m),
//! steps, and returns the wall contacts; [`crate::mapping`] turns them into nodal forces per
//! metre (lever rule, / slice thickness) which the FDM applies on its external-force path.
//!
//! Checkpoints are kept in memory ([`Store`]) and, when the side has a checkpoint folder,
//! written there as `<tag>.fdm` / `<tag>.dem` (bincode of the whole model: every field, so a
//! restart continues bit-identically; `fdm-server serve --restart N`, `dem-server connect
//! --restart N`).

use crate::mapping::SegmentContact;
use crate::{DemSide, FdmSide, SideError};
use dem::{BodyId, DemPipeline, DemWorld, StepParams, WallId, WallMotion};
use proto::InterfaceDescription;
use record::{HistoryWriter, PvdSeries};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A scenario error naming the key, the value and the allowed range.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("reading {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}")]
    Parse(String),
    #[error("{key}: {msg}")]
    Value { key: String, msg: String },
    // no `#[from]` (which makes the inner error the source): the message already holds the
    // inner one, and `{:#}` in the binaries would print it twice
    #[error("{}", fdm_text(.0))]
    Fdm(fdm::FdmError),
    #[error("{}", dem_text(.0))]
    Dem(dem::DemError),
    #[error("output: {0}")]
    Record(record::RecordError),
}

impl From<fdm::FdmError> for ScenarioError {
    fn from(e: fdm::FdmError) -> Self {
        ScenarioError::Fdm(e)
    }
}

impl From<dem::DemError> for ScenarioError {
    fn from(e: dem::DemError) -> Self {
        ScenarioError::Dem(e)
    }
}

impl From<record::RecordError> for ScenarioError {
    fn from(e: record::RecordError) -> Self {
        ScenarioError::Record(e)
    }
}

/// True when `msg` starts with a key path (`fasteners[3].rail_disk = ...`, `run.dt ...`).
fn starts_with_key(msg: &str) -> bool {
    let head: String = msg
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || "_[].".contains(*c))
        .collect();
    !head.is_empty()
        && head.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && (head.contains('.') || head.contains('['))
        && msg[head.len()..].starts_with([' ', ':'])
}

/// A DEM error with its key under `dem.` (`dem.fasteners[3].rail_disk = 400: ...`).
fn dem_text(e: &dem::DemError) -> String {
    match e {
        dem::DemError::Value {
            path,
            value,
            allowed,
        } => format!("dem.{path} = {value}: allowed {allowed}"),
        dem::DemError::Scenario(m) if starts_with_key(m) => format!("dem.{m}"),
        e => format!("dem part: {e}"),
    }
}

/// An FDM error with its key under `fdm.` (`fdm.lines[0].to: ...`).
fn fdm_text(e: &fdm::FdmError) -> String {
    match e {
        fdm::FdmError::Scenario { path, msg } => format!("fdm.{path}: {msg}"),
        e => format!("fdm part: {e}"),
    }
}

fn bad(key: &str, msg: String) -> ScenarioError {
    ScenarioError::Value {
        key: key.into(),
        msg,
    }
}

/// `[coupling]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// Coupled duration (s); steps = round(duration / dt), dt from `fdm.solver.dt` and
    /// `dem.run.dt` (which must be equal: checked at the handshake).
    pub duration: f64,
    /// DEM slice thickness (m): DEM forces (N) / thickness = FDM forces (N/m).
    pub slice_thickness: f64,
    /// FDM grid-point group carrying the interface.
    #[serde(default = "d_top")]
    pub interface_group: String,
    /// x range (m) of the interface points (the surface under the ballast).
    pub x_range: [f64; 2],
    /// Interface wall normal stiffness (N/m); the 1e8.
    #[serde(default = "d_k")]
    pub kn: f64,
    /// Interface wall shear stiffness (N/m); the 1e8.
    #[serde(default = "d_k")]
    pub ks: f64,
    /// Interface friction coefficient.
    pub friction: f64,
    /// Interface contact damping ratios (normal, shear), 0..1.
    #[serde(default)]
    pub damping: [f64; 2],
    /// Receive timeout (s).
    #[serde(default = "d_timeout")]
    pub timeout: f64,
    /// Connect / accept timeout (s).
    #[serde(default = "d_timeout")]
    pub connect_timeout: f64,
    /// Coordinated checkpoint every this many steps (0: none).
    #[serde(default)]
    pub checkpoint_every: u64,
    /// Output folder (both sides write there).
    #[serde(default = "d_out")]
    pub output_dir: String,
    /// Steps between history rows.
    #[serde(default = "d_hist")]
    pub history_every: u64,
    /// Steps between ParaView snapshots (0: none).
    #[serde(default)]
    pub snapshot_every: u64,
    /// DEM clump whose displacement is recorded as `sleeper_uy`.
    #[serde(default)]
    pub sleeper: Option<String>,
    /// DEM steps per exchange, odd (multi-rate coupling, default 1: the paper's loop, one
    /// DEM step per FDM step). With k > 1 the FDM steps at `fdm.solver.dt` = k `dem.run.dt`;
    /// the DEM takes k steps centred on the FDM's time, moving the interface walls at the
    /// received velocities, and returns the mean of their wall forces. On the paper's track
    /// the FDM's stable step is 4.7 times the DEM's and its cost per step about the DEM's
    /// (docs/physics.md, "Multi-rate coupling").
    #[serde(default = "d_substeps")]
    pub dem_substeps: u64,
}

fn d_substeps() -> u64 {
    1
}

fn d_top() -> String {
    "top".into()
}
fn d_k() -> f64 {
    1e8
}
fn d_timeout() -> f64 {
    30.0
}
fn d_out() -> String {
    "out/coupled".into()
}
fn d_hist() -> u64 {
    100
}
fn d_name() -> String {
    "coupled".into()
}

/// `[wheel]`: a moving wheel-load pulse on a clump (the sleeper under a passing wheel):
/// F(t) = -amplitude exp(-(speed (t - peak_time) / spread)^2), vertical.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelPulse {
    /// Clump name.
    pub clump: String,
    /// Peak downward force (N, whole slice).
    pub amplitude: f64,
    /// Wheel speed (m/s).
    pub speed: f64,
    /// Distance over which the load spreads (m; about a sleeper spacing).
    pub spread: f64,
    /// Time the wheel is above the clump (s).
    pub peak_time: f64,
}

impl WheelPulse {
    /// Downward force at time t (N).
    pub fn force(&self, t: f64) -> f64 {
        let a = self.speed * (t - self.peak_time) / self.spread;
        self.amplitude * (-a * a).exp()
    }
}

/// The coupled scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoupledScenario {
    /// Run name.
    #[serde(default = "d_name")]
    pub name: String,
    pub coupling: CouplingSection,
    pub fdm: fdm::scenario::Scenario,
    pub dem: dem::scenario::Scenario,
    #[serde(default)]
    pub wheel: Option<WheelPulse>,
}

impl CoupledScenario {
    pub fn from_toml(text: &str) -> Result<CoupledScenario, ScenarioError> {
        let s: CoupledScenario =
            toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        s.check()?;
        Ok(s)
    }

    pub fn read(path: &Path) -> Result<CoupledScenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text)
    }

    fn check(&self) -> Result<(), ScenarioError> {
        let c = &self.coupling;
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(k, format!("must be a positive number, got {v}")))
            }
        };
        pos("coupling.duration", c.duration)?;
        pos("coupling.slice_thickness", c.slice_thickness)?;
        pos("coupling.kn", c.kn)?;
        pos("coupling.timeout", c.timeout)?;
        pos("coupling.connect_timeout", c.connect_timeout)?;
        if !(c.ks.is_finite() && c.ks >= 0.0) {
            return Err(bad("coupling.ks", format!("must be >= 0, got {}", c.ks)));
        }
        if !(c.friction.is_finite() && c.friction >= 0.0) {
            return Err(bad(
                "coupling.friction",
                format!("must be >= 0, got {}", c.friction),
            ));
        }
        for (i, d) in c.damping.iter().enumerate() {
            if !(0.0..=1.0).contains(d) {
                return Err(bad(
                    &format!("coupling.damping[{i}]"),
                    format!("must be in [0, 1], got {d}"),
                ));
            }
        }
        if !(c.x_range[0].is_finite() && c.x_range[1].is_finite() && c.x_range[0] < c.x_range[1]) {
            return Err(bad(
                "coupling.x_range",
                format!(
                    "must be [x_min, x_max] with x_min < x_max, got {:?}",
                    c.x_range
                ),
            ));
        }
        if c.history_every == 0 {
            return Err(bad("coupling.history_every", "must be >= 1, got 0".into()));
        }
        if self.fdm.solver.dt.is_none() {
            return Err(bad(
                "fdm.solver.dt",
                "required in a coupled scenario (the same dt as dem.run.dt)".into(),
            ));
        }
        if c.dem_substeps.is_multiple_of(2) {
            return Err(bad(
                "coupling.dem_substeps",
                format!(
                    "must be odd (the DEM's steps of an exchange are centred on the FDM's), got {}",
                    c.dem_substeps
                ),
            ));
        }
        if c.dem_substeps > 1 {
            // the handshake compares the FDM's dt with the DEM's exchange step bit for bit;
            // k x dem.run.dt must be that step to rounding
            let (fdt, ddt) = (self.fdm_dt(), self.dem.run.dt);
            let k = c.dem_substeps as f64;
            let off = (k * ddt - fdt).abs();
            if off.is_nan() || off > 1e-9 * fdt {
                return Err(bad(
                    "coupling.dem_substeps",
                    format!(
                        "{} DEM steps of dem.run.dt = {ddt:e} s make {:e} s, not fdm.solver.dt = {fdt:e} s",
                        c.dem_substeps,
                        k * ddt
                    ),
                ));
            }
        }
        if let Some(w) = &self.wheel {
            pos("wheel.spread", w.spread)?;
            if !(w.amplitude.is_finite() && w.speed.is_finite() && w.peak_time.is_finite()) {
                return Err(bad(
                    "wheel",
                    "amplitude, speed, peak_time must be finite".into(),
                ));
            }
        }
        Ok(())
    }

    /// The FDM step (s).
    pub fn fdm_dt(&self) -> f64 {
        self.fdm.solver.dt.unwrap_or(f64::NAN)
    }

    /// Steps of the coupled run (with the FDM's dt).
    pub fn steps(&self) -> u64 {
        (self.coupling.duration / self.fdm_dt()).round() as u64
    }

    /// The end schedule of the FDM server.
    pub fn schedule(&self) -> crate::Schedule {
        crate::Schedule::every(0, self.steps(), self.coupling.checkpoint_every)
    }

    /// TCP options from the scenario.
    pub fn tcp_options(&self) -> crate::TcpOptions {
        crate::TcpOptions {
            timeout: std::time::Duration::from_secs_f64(self.coupling.timeout),
            connect_timeout: std::time::Duration::from_secs_f64(self.coupling.connect_timeout),
            ..Default::default()
        }
    }
}

fn save<T: serde::Serialize>(dir: &Path, tag: &str, ext: &str, v: &T) -> Result<(), SideError> {
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let path = dir.join(format!("{tag}.{ext}"));
    let bytes = bincode::serde::encode_to_vec(v, bincode::config::standard())
        .map_err(|e| format!("encoding checkpoint {}: {e}", path.display()))?;
    // written whole, then renamed: a killed process never leaves a half checkpoint under its
    // final name (`--resume` takes the newest step both sides completed)
    let tmp = dir.join(format!("{tag}.{ext}.tmp"));
    std::fs::write(&tmp, bytes).map_err(|e| format!("writing {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("renaming to {}: {e}", path.display()))?;
    Ok(())
}

/// The newest complete coordinated checkpoint in `dir` (OUT/checkpoints): the largest step n
/// with both `step-<n>.fdm` and `step-<n>.dem` there. An error names the folder when none.
pub fn newest_checkpoint(dir: &Path) -> Result<u64, ScenarioError> {
    let none = |why: String| bad("--resume", format!("{why} in {}", dir.display()));
    let rd = std::fs::read_dir(dir).map_err(|e| none(format!("no checkpoint folder ({e})")))?;
    let mut fdm_steps = std::collections::BTreeSet::new();
    let mut dem_steps = std::collections::BTreeSet::new();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(rest) = name.strip_prefix("step-") else {
            continue;
        };
        let (num, ext) = match rest.split_once('.') {
            Some(x) => x,
            None => continue,
        };
        let Ok(n) = num.parse::<u64>() else { continue };
        match ext {
            "fdm" => {
                fdm_steps.insert(n);
            }
            "dem" => {
                dem_steps.insert(n);
            }
            _ => {}
        }
    }
    fdm_steps
        .intersection(&dem_steps)
        .max()
        .copied()
        .ok_or_else(|| {
            none("no complete checkpoint (both step-<n>.fdm and step-<n>.dem)".to_string())
        })
}

/// History rows carried over a resume: (times, rows).
pub type Carried = (Vec<f64>, Vec<Vec<f64>>);

/// Why a server could not start its side of the run.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error(transparent)]
    Scenario(ScenarioError),
    #[error(transparent)]
    Coupling(crate::CouplingError),
}

/// What both servers settle before building their side (`fdm-server serve`, `dem-server
/// connect`): the run token, the output folder, the checkpoint to start from (`--restart N`,
/// or the newest complete one for `--resume`), the TCP options and this run's history folder.
pub struct RunStart {
    pub token: String,
    pub out: PathBuf,
    pub restart: Option<u64>,
    pub resume: bool,
    pub opts: crate::TcpOptions,
    /// A restart writes its histories beside the first run's (OUT/restart-<step>); a resume
    /// goes on in OUT.
    pub hist_dir: PathBuf,
}

impl RunStart {
    pub fn new(
        sc: &CoupledScenario,
        out: Option<PathBuf>,
        token_flag: Option<String>,
        timeout: Option<f64>,
        restart: Option<u64>,
        resume: bool,
    ) -> Result<RunStart, StartError> {
        let token = crate::cli::run_token(token_flag).map_err(StartError::Coupling)?;
        let out = out.unwrap_or_else(|| PathBuf::from(&sc.coupling.output_dir));
        let restart = if resume {
            Some(newest_checkpoint(&out.join("checkpoints")).map_err(StartError::Scenario)?)
        } else {
            restart
        };
        let mut opts = sc.tcp_options();
        crate::cli::apply_timeout(&mut opts, timeout).map_err(StartError::Coupling)?;
        let hist_dir = match restart {
            Some(n) if !resume => out.join(format!("restart-{n:010}")),
            _ => out.clone(),
        };
        Ok(RunStart {
            token,
            out,
            restart,
            resume,
            opts,
            hist_dir,
        })
    }

    /// `--resume`: the rows of side `base`'s history before the checkpoint ([`take_history`]).
    pub fn carried_history(
        &self,
        base: &str,
        history_every: u64,
    ) -> Result<Option<Carried>, ScenarioError> {
        match self.restart {
            Some(n) if self.resume => take_history(&self.out, base, n, history_every),
            _ => Ok(None),
        }
    }
}

/// For `--resume` from step `n`: moves `out/<base>_history.h5` aside (to
/// `<base>_history.before-resume-<n>.h5`) and returns its rows of the steps before `n`
/// (row i is step i history_every), to be replayed into the new history with
/// [`FdmCoupled::replay`] / [`DemCoupled::replay`], so that the history in `out` runs from
/// step 0 as if the run had not stopped. None when there is no history file.
pub fn take_history(
    out: &Path,
    base: &str,
    n: u64,
    history_every: u64,
) -> Result<Option<Carried>, ScenarioError> {
    let path = out.join(format!("{base}_history.h5"));
    if !path.exists() {
        return Ok(None);
    }
    let h = record::read_history(&path)?;
    let keep = n.div_ceil(history_every.max(1)) as usize;
    let rows = h.time.len().min(keep);
    let cols: Vec<&[f64]> = h.channels.iter().map(|c| &c.values[..]).collect();
    let values: Vec<Vec<f64>> = (0..rows)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect();
    let aside = out.join(format!("{base}_history.before-resume-{n}.h5"));
    std::fs::rename(&path, &aside).map_err(|source| ScenarioError::Io {
        path: aside.display().to_string(),
        source,
    })?;
    Ok(Some((h.time[..rows].to_vec(), values)))
}

/// `--resume` of either side: the earlier rows into the new history file and into memory.
#[allow(clippy::too_many_arguments)]
fn replay_rows(
    out: &mut Option<Outputs>,
    mem: &mut Vec<Row>,
    history_every: u64,
    dir: &Path,
    base: &str,
    n: u64,
    time: &[f64],
    rows: &[Vec<f64>],
) -> Result<(), record::RecordError> {
    if let Some(o) = out.as_mut() {
        o.replay(dir, base, n, time, rows)?;
    }
    for (i, r) in rows.iter().enumerate() {
        mem.push((i as u64 * history_every, r.clone()));
    }
    Ok(())
}

impl Outputs {
    /// Appends earlier rows (a resumed run's history before the checkpoint) and names the
    /// snapshot series of the continuation `<base>_resume<n>` (the first series stays whole).
    fn replay(
        &mut self,
        dir: &Path,
        base: &str,
        n: u64,
        time: &[f64],
        rows: &[Vec<f64>],
    ) -> Result<(), record::RecordError> {
        if let Some(h) = self.hist.as_mut() {
            for (t, r) in time.iter().zip(rows) {
                h.append(*t, r)?;
            }
            h.flush()?;
        }
        if self.series.is_some() {
            self.series = Some(PvdSeries::new(dir, &format!("{base}_resume{n}"))?);
        }
        if self.contacts.is_some() {
            self.contacts = Some(PvdSeries::new(dir, &format!("{base}_contacts_resume{n}"))?);
        }
        Ok(())
    }
}

fn load<T: serde::de::DeserializeOwned>(dir: &Path, tag: &str, ext: &str) -> Result<T, SideError> {
    let path = dir.join(format!("{tag}.{ext}"));
    let bytes =
        std::fs::read(&path).map_err(|e| format!("reading checkpoint {}: {e}", path.display()))?;
    let (v, _) = bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
        .map_err(|e| format!("decoding checkpoint {}: {e}", path.display()))?;
    Ok(v)
}

/// In-memory checkpoints, shared between the sides built for a restart.
pub type Store<T> = Arc<Mutex<HashMap<String, T>>>;

/// Keeps a checkpoint in the store and, when the side has a folder, in `dir/<tag>.<ext>`.
fn keep<T: serde::Serialize>(
    store: &Store<T>,
    dir: Option<&Path>,
    tag: &str,
    ext: &str,
    state: T,
) -> Result<(), SideError> {
    if let Some(d) = dir {
        save(d, tag, ext, &state)?;
    }
    store
        .lock()
        .map_err(|_| "checkpoint store poisoned")?
        .insert(tag.into(), state);
    Ok(())
}

/// A checkpoint from the store, else from `dir/<tag>.<ext>` (a restarted process).
fn fetch<T: Clone + serde::de::DeserializeOwned>(
    store: &Store<T>,
    dir: Option<&Path>,
    tag: &str,
    ext: &str,
    side: &str,
) -> Result<T, SideError> {
    let mem = store
        .lock()
        .map_err(|_| "checkpoint store poisoned")?
        .get(tag)
        .cloned();
    match (mem, dir) {
        (Some(v), _) => Ok(v),
        (None, Some(d)) => load(d, tag, ext),
        (None, None) => Err(format!("no {side} checkpoint {tag:?}").into()),
    }
}

/// One history row kept in memory: (step, values).
pub type Row = (u64, Vec<f64>);

struct Outputs {
    hist: Option<HistoryWriter>,
    series: Option<PvdSeries>,
    /// DEM only: the contact and bond lines (`dem_contacts.pvd`).
    contacts: Option<PvdSeries>,
    hist_path: PathBuf,
}

impl Outputs {
    fn new(
        dir: Option<&Path>,
        base: &str,
        channels: &[(String, String)],
        snapshots: bool,
    ) -> Result<Option<Outputs>, ScenarioError> {
        let Some(dir) = dir else { return Ok(None) };
        std::fs::create_dir_all(dir).map_err(|source| ScenarioError::Io {
            path: dir.display().to_string(),
            source,
        })?;
        let ch: Vec<(&str, &str)> = channels
            .iter()
            .map(|(a, b)| (a.as_str(), b.as_str()))
            .collect();
        let hist_path = dir.join(format!("{base}_history.h5"));
        let hist = HistoryWriter::create(&hist_path, &ch)?;
        let series = if snapshots {
            Some(PvdSeries::new(dir, base)?)
        } else {
            None
        };
        let contacts = if snapshots && base == "dem" {
            Some(PvdSeries::new(dir, "dem_contacts")?)
        } else {
            None
        };
        Ok(Some(Outputs {
            hist: Some(hist),
            series,
            contacts,
            hist_path,
        }))
    }

    /// Closes the history and writes its CSV twin.
    fn finish(&mut self) -> Result<(), record::RecordError> {
        if let Some(h) = self.hist.take() {
            h.finish()?;
            let hist = record::read_history(&self.hist_path)?;
            hist.write_csv(&self.hist_path.with_extension("csv"))?;
        }
        Ok(())
    }
}

/// The FDM side: a prepared `fdm` model (geostatic stage done) and its interface points.
pub struct FdmCoupled {
    pub model: fdm::model::Model,
    pub dt: f64,
    /// Model steps (and time) of the geostatic stage: the coupled step is `model.steps - base`.
    base: u64,
    base_time: f64,
    /// Interface grid points, left to right.
    pub gps: Vec<u32>,
    probes: Vec<fdm::scenario::Probe>,
    lines: Vec<fdm::scenario::Line>,
    /// History channels (names, units), in the order of the rows.
    pub channels: Vec<(String, String)>,
    /// Last applied interface forces (N/m).
    forces: Vec<[f64; 2]>,
    pending: Option<fdm::FdmError>,
    history_every: u64,
    snapshot_every: u64,
    out: Option<Outputs>,
    /// History rows in memory (for comparisons).
    pub rows: Vec<Row>,
    /// Checkpoints.
    pub store: Store<(fdm::model::Model, Vec<[f64; 2]>)>,
    scratch: Vec<f64>,
    /// Called with the coupled step after every step (a progress bar).
    pub on_step: Option<Box<dyn FnMut(u64) + Send>>,
    /// Where checkpoints are written and read (None: memory only).
    pub checkpoint_dir: Option<PathBuf>,
}

/// History channels of the FDM side: the probes, then the interface resultant.
pub fn fdm_channels(probes: &[fdm::scenario::Probe]) -> Vec<(String, String)> {
    let mut ch: Vec<(String, String)> = fdm::run::probe_channels(probes)
        .into_iter()
        .map(|(a, b)| (a, b.to_string()))
        .collect();
    ch.push(("interface_fx".into(), "N/m".into()));
    ch.push(("interface_fy".into(), "N/m".into()));
    ch.push(("kinetic_energy".into(), "J/m".into()));
    ch
}

/// [`fdm_channels`], then the lines' `<name>.<kkk>.syy` (Pa).
pub fn fdm_channels_for(
    probes: &[fdm::scenario::Probe],
    lines: &[fdm::scenario::Line],
) -> Vec<(String, String)> {
    let mut ch = fdm_channels(probes);
    ch.extend(
        fdm::run::line_channels(lines)
            .into_iter()
            .map(|(a, b)| (a, b.to_string())),
    );
    ch
}

impl FdmCoupled {
    /// Builds the model through its geostatic stage; outputs in `out` (None: none).
    pub fn new(
        sc: &CoupledScenario,
        out: Option<&Path>,
        log: &mut dyn FnMut(&str),
    ) -> Result<FdmCoupled, ScenarioError> {
        let mut f = sc.fdm.clone();
        f.solver.duration = sc.coupling.duration;
        let checked = f.check()?;
        let prep = fdm::run::prepare(&checked, log)?;
        let model = prep.model;
        let (model_steps, model_time) = (model.steps, model.time);
        let dt = sc.fdm_dt();
        let group = model.group(&sc.coupling.interface_group)?;
        let [x0, x1] = sc.coupling.x_range;
        let mut gps: Vec<u32> = group
            .iter()
            .copied()
            .filter(|&n| {
                let x = model.x_current(n as usize)[0];
                x >= x0 - 1e-9 && x <= x1 + 1e-9
            })
            .collect();
        gps.sort_by(|a, b| {
            model.x_current(*a as usize)[0].total_cmp(&model.x_current(*b as usize)[0])
        });
        if gps.len() < 2 {
            return Err(bad(
                "coupling.x_range",
                format!(
                    "{:?} holds {} grid points of group {:?}; the interface needs at least 2",
                    sc.coupling.x_range,
                    gps.len(),
                    sc.coupling.interface_group
                ),
            ));
        }
        let probes = prep.probes;
        let lines = prep.lines;
        let ch = fdm_channels_for(&probes, &lines);
        let outputs = Outputs::new(out, "fdm", &ch, sc.coupling.snapshot_every > 0)?;
        let n = gps.len();
        let s = FdmCoupled {
            model,
            dt,
            base: model_steps,
            base_time: model_time,
            gps,
            probes,
            lines,
            channels: ch,
            forces: vec![[0.0; 2]; n],
            pending: None,
            history_every: sc.coupling.history_every,
            snapshot_every: sc.coupling.snapshot_every,
            out: outputs,
            rows: Vec::new(),
            store: Arc::default(),
            scratch: Vec::new(),
            on_step: None,
            checkpoint_dir: None,
        };
        Ok(s)
    }

    fn row(&mut self) -> Vec<f64> {
        fdm::run::probe_values(&self.model, &self.probes, &mut self.scratch);
        let mut v = self.scratch.clone();
        let (fx, fy) = self
            .forces
            .iter()
            .fold((0.0, 0.0), |(a, b), f| (a + f[0], b + f[1]));
        v.extend([fx, fy, self.model.kinetic_energy()]);
        fdm::run::line_values(&self.model, &self.lines, &mut v);
        v
    }

    /// Writes the outputs of the current step (call once before the run, after any restore).
    pub fn begin(&mut self) -> Result<(), record::RecordError> {
        self.output()
    }

    /// `--resume`: after [`FdmSide::restore`] of step `n` and before [`FdmCoupled::begin`],
    /// writes the earlier rows from [`take_history`] into the new history in `dir`.
    pub fn replay(
        &mut self,
        dir: &Path,
        n: u64,
        time: &[f64],
        rows: &[Vec<f64>],
    ) -> Result<(), record::RecordError> {
        replay_rows(
            &mut self.out,
            &mut self.rows,
            self.history_every,
            dir,
            "fdm",
            n,
            time,
            rows,
        )
    }

    /// Coupled time (s): 0 at the start of the coupled stage.
    pub fn coupled_time(&self) -> f64 {
        self.model.time - self.base_time
    }

    fn output(&mut self) -> Result<(), record::RecordError> {
        let k = self.model.steps - self.base;
        if k.is_multiple_of(self.history_every) {
            let row = self.row();
            let t = self.coupled_time();
            if let Some(h) = self.out.as_mut().and_then(|o| o.hist.as_mut()) {
                h.append(t, &row)?;
                // flushed at every row: a killed process leaves a file valid up to its
                // last completed output step (issue 4)
                h.flush()?;
            }
            self.rows.push((k, row));
        }
        if self.snapshot_every > 0 && k.is_multiple_of(self.snapshot_every) {
            let t = self.coupled_time();
            if let Some(s) = self.out.as_mut().and_then(|o| o.series.as_mut()) {
                s.add(t, &fdm::run::snapshot(&self.model))?;
            }
        }
        Ok(())
    }

    /// Flushes and closes the outputs (HDF5 + CSV).
    pub fn finish(&mut self) -> Result<(), record::RecordError> {
        if let Some(o) = self.out.as_mut() {
            o.finish()?;
        }
        Ok(())
    }
}

impl FdmSide for FdmCoupled {
    fn interface(&self) -> InterfaceDescription {
        let (coords, _) = self.model.gp_state(&self.gps);
        InterfaceDescription {
            ids: self.gps.clone(),
            coords,
            // left to right: the DEM domain (above) lies to the left of a -> b
            segments: (0..self.gps.len() as u32 - 1).map(|i| [i, i + 1]).collect(),
        }
    }
    fn step(&self) -> u64 {
        self.model.steps - self.base
    }
    fn time(&self) -> f64 {
        self.coupled_time()
    }
    fn state(&self) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        self.model.gp_state(&self.gps)
    }
    fn apply_forces(&mut self, forces: &[[f64; 2]]) {
        self.forces.copy_from_slice(forces);
        if let Err(e) = self.model.apply_nodal_forces(&self.gps, forces) {
            self.pending = Some(e);
        }
    }
    fn advance(&mut self) -> Result<(), SideError> {
        if let Some(e) = self.pending.take() {
            return Err(Box::new(e));
        }
        self.model.step(self.dt);
        self.output()?;
        if let Some(f) = self.on_step.as_mut() {
            f(self.model.steps - self.base);
        }
        Ok(())
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        let state = (self.model.clone(), self.forces.clone());
        keep(
            &self.store,
            self.checkpoint_dir.as_deref(),
            tag,
            "fdm",
            state,
        )
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        let (m, f) = fetch(
            &self.store,
            self.checkpoint_dir.as_deref(),
            tag,
            "fdm",
            "FDM",
        )?;
        if f.len() != self.gps.len() {
            return Err(format!(
                "FDM checkpoint {tag:?} has {} interface forces, the scenario {} points",
                f.len(),
                self.gps.len()
            )
            .into());
        }
        self.model = m;
        self.forces = f;
        Ok(())
    }
}

/// The DEM side: the scenario's world plus one external wall per interface segment.
pub struct DemCoupled {
    pub world: DemWorld,
    pub pipe: DemPipeline,
    pub params: StepParams,
    /// The exchange step (s): the FDM's, stated in the hello; `substeps` x `dem_dt`.
    pub dt: f64,
    /// The DEM's own step (s).
    pub dem_dt: f64,
    /// DEM steps per exchange (`coupling.dem_substeps`).
    pub substeps: u64,
    /// DEM steps done (`substeps` per exchange).
    pub steps: u64,
    /// The interface contacts of the last exchange, forces divided by the number of its DEM
    /// steps (their mean); unused with one substep.
    exchange_contacts: Vec<SegmentContact>,
    /// The interface walls' ends and end velocities as received for the current exchange
    /// (multi-rate: the walls are placed at x_n + (t - t_n) v in each DEM step).
    wall_base: Vec<[[f64; 2]; 2]>,
    wall_vel: Vec<[[f64; 2]; 2]>,
    /// First interface wall id; the walls are contiguous.
    first_wall: u32,
    n_walls: u32,
    segments: Vec<[u32; 2]>,
    kn: f64,
    ks: f64,
    friction: f64,
    damping: [f64; 2],
    wheel: Option<(BodyId, WheelPulse)>,
    /// Sleeper body and its initial height.
    sleeper: Option<(usize, f64)>,
    /// Sensor bodies and their positions at the start of the coupled run.
    sensors: Vec<(usize, [f64; 2])>,
    /// Rail bonds whose moments are recorded.
    moments: Vec<usize>,
    /// Fastener bonds whose rail-seat loads are recorded, with their kn (N/m).
    fasteners: Vec<(usize, f64)>,
    /// History channels (names, units), in the order of the rows.
    pub channels: Vec<(String, String)>,
    /// DEM steps between history rows and snapshots (the scenario's exchange steps times
    /// `substeps`: both sides write at the same times).
    history_every: u64,
    snapshot_every: u64,
    out: Option<Outputs>,
    /// History rows: (DEM step, values).
    pub rows: Vec<Row>,
    pub store: Store<DemState>,
    /// Where checkpoints are written and read (None: memory only).
    pub checkpoint_dir: Option<PathBuf>,
}

/// A DEM checkpoint: world, pipeline (neighbour lists: the restart must rebuild them at the
/// same steps), steps, first interface wall, number of interface walls.
pub type DemState = (DemWorld, DemPipeline, u64, u32, u32);

/// History channels of the DEM side: [`dem_channels`], then per sensor `<name>.ux`, `.uy`,
/// `.vx`, `.vy`, `.ax`, `.ay`, then per wheel of the moving load (j = 1..) `wheel.<j>.force`
/// (N, downward positive) and `wheel.<j>.x` (m).
/// then with `rail.record_moments` `rail_m.<k>` (N m, positive sagging) for the parallel bond
/// between rail disks k and k+1, k = 0..n-2, and `fastener.<k>.force` (N, compression
/// positive: the rail-seat load) for the fasteners in the scenario order.
pub fn dem_channels_for(
    sensors: &[dem::scenario::Sensor],
    wheels: usize,
    moments: usize,
    fasteners: usize,
) -> Vec<(String, String)> {
    let mut ch = dem_channels();
    for s in sensors {
        for (q, u) in [
            ("ux", "m"),
            ("uy", "m"),
            ("vx", "m/s"),
            ("vy", "m/s"),
            ("ax", "m/s2"),
            ("ay", "m/s2"),
        ] {
            ch.push((format!("{}.{q}", s.name), u.into()));
        }
    }
    for j in 1..=wheels {
        ch.push((format!("wheel.{j}.force"), "N".into()));
        ch.push((format!("wheel.{j}.x"), "m".into()));
    }
    for k in 0..moments {
        ch.push((format!("rail_m.{k}"), "N m".into()));
    }
    for k in 0..fasteners {
        ch.push((format!("fastener.{k}.force"), "N".into()));
    }
    ch
}

/// The fixed history channels of the DEM side (always first).
pub fn dem_channels() -> Vec<(String, String)> {
    [
        ("kinetic_energy", "J"),
        ("sleeper_uy", "m"),
        ("sleeper_vy", "m/s"),
        ("wheel_force", "N"),
        ("interface_fx", "N"),
        ("interface_fy", "N"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect()
}

impl DemCoupled {
    pub fn new(sc: &CoupledScenario, out: Option<&Path>) -> Result<DemCoupled, ScenarioError> {
        let mut d = sc.dem.clone();
        d.run.duration = sc.coupling.duration;
        let m = d.build()?;
        let find = |name: &str, key: &str| {
            m.clumps
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, b)| *b)
                .ok_or_else(|| {
                    bad(
                        key,
                        format!(
                            "no clump named {name:?} (clumps: {:?})",
                            m.clumps.iter().map(|c| &c.0).collect::<Vec<_>>()
                        ),
                    )
                })
        };
        let wheel = match &sc.wheel {
            Some(w) => Some((BodyId(find(&w.clump, "wheel.clump")? as u32), w.clone())),
            None => None,
        };
        let sleeper = match &sc.coupling.sleeper {
            Some(s) => {
                let b = find(s, "coupling.sleeper")?;
                Some((b, m.world.bodies.pos[b][1]))
            }
            None => None,
        };
        let mut pipe = DemPipeline::new();
        pipe.moving_loads = m.moving_loads;
        pipe.relevel = m.relevel;
        let c = &sc.coupling;
        let wheels = pipe.moving_loads.first().map_or(0, |l| l.wheels.len());
        let moments = if m.record_moments {
            m.rail_bonds.clone()
        } else {
            Vec::new()
        };
        // the rail-seat loads go with the rail moments (the track runs)
        let fasteners: Vec<(usize, f64)> = if m.record_moments {
            m.fasteners
                .iter()
                .zip(&m.fastener_kn)
                .map(|(f, &kn)| (f.2, kn))
                .collect()
        } else {
            Vec::new()
        };
        let channels = dem_channels_for(&m.sensors, wheels, moments.len(), fasteners.len());
        let sensors = m
            .sensors
            .iter()
            .map(|s| (s.body, m.world.bodies.pos[s.body]))
            .collect();
        let outputs = Outputs::new(out, "dem", &channels, c.snapshot_every > 0)?;
        let k = c.dem_substeps.max(1);
        let s = DemCoupled {
            world: m.world,
            pipe,
            params: m.params,
            // with substeps the scenario's check holds k x dem dt = fdm dt to rounding; the
            // hello must carry the FDM's value bit for bit
            dt: if k > 1 { sc.fdm_dt() } else { d.run.dt },
            dem_dt: d.run.dt,
            substeps: k,
            steps: 0,
            exchange_contacts: Vec::new(),
            wall_base: Vec::new(),
            wall_vel: Vec::new(),
            first_wall: 0,
            n_walls: 0,
            segments: Vec::new(),
            kn: c.kn,
            ks: c.ks,
            friction: c.friction,
            damping: c.damping,
            wheel,
            sleeper,
            sensors,
            moments,
            fasteners,
            channels,
            history_every: c.history_every * k,
            snapshot_every: c.snapshot_every * k,
            out: outputs,
            rows: Vec::new(),
            store: Arc::default(),
            checkpoint_dir: None,
        };
        Ok(s)
    }

    /// Writes the outputs of the current step (call once before the run, after any restore).
    pub fn begin(&mut self) -> Result<(), record::RecordError> {
        self.output()
    }

    /// `--resume`: as [`FdmCoupled::replay`].
    pub fn replay(
        &mut self,
        dir: &Path,
        n: u64,
        time: &[f64],
        rows: &[Vec<f64>],
    ) -> Result<(), record::RecordError> {
        replay_rows(
            &mut self.out,
            &mut self.rows,
            self.history_every,
            dir,
            "dem",
            n,
            time,
            rows,
        )
    }

    fn wheel_force(&self) -> f64 {
        self.wheel
            .as_ref()
            .map(|(_, w)| w.force(self.steps as f64 * self.dem_dt))
            .unwrap_or(0.0)
    }

    fn interface_resultant(&self) -> [f64; 2] {
        let mut f = [0.0; 2];
        for c in self.step_contacts() {
            f[0] += c.force[0];
            f[1] += c.force[1];
        }
        f
    }

    fn row(&self) -> Vec<f64> {
        let w = &self.world;
        let (uy, vy) = match self.sleeper {
            Some((b, y0)) => (w.bodies.pos[b][1] - y0, w.bodies.vel[b][1]),
            None => (0.0, 0.0),
        };
        let f = self.interface_resultant();
        let mut row = Vec::with_capacity(self.channels.len());
        row.extend([w.kinetic_energy(), uy, vy, self.wheel_force(), f[0], f[1]]);
        for &(b, x0) in &self.sensors {
            row.extend(dem::measure::body_motion(w, b, x0));
        }
        if let Some(ml) = self.pipe.moving_loads.first() {
            let t = w.time;
            for wh in &ml.wheels {
                row.push(wh.force(t));
                row.push(ml.x0 + ml.speed * t - wh.offset);
            }
        }
        for &k in &self.moments {
            row.push(dem::measure::beam_moment(w, k));
        }
        for &(b, kn) in &self.fasteners {
            row.push(dem::measure::contact_bond_force(w, b, kn));
        }
        row
    }

    fn output(&mut self) -> Result<(), record::RecordError> {
        let k = self.steps;
        if k.is_multiple_of(self.history_every) {
            let row = self.row();
            if let Some(h) = self.out.as_mut().and_then(|o| o.hist.as_mut()) {
                h.append(k as f64 * self.dem_dt, &row)?;
                // flushed at every row: a killed process leaves a file valid up to its
                // last completed output step (issue 4)
                h.flush()?;
            }
            self.rows.push((k, row));
        }
        if self.snapshot_every > 0 && k.is_multiple_of(self.snapshot_every) {
            if let Some(o) = self.out.as_mut() {
                if let Some(s) = o.series.as_mut() {
                    s.add(k as f64 * self.dem_dt, &disk_piece(&self.world))?;
                }
                if let Some(s) = o.contacts.as_mut() {
                    s.add(k as f64 * self.dem_dt, &contact_piece(&self.world))?;
                }
            }
        }
        Ok(())
    }

    pub fn finish(&mut self) -> Result<(), record::RecordError> {
        if let Some(o) = self.out.as_mut() {
            o.finish()?;
        }
        Ok(())
    }

    /// The interface forces of the last DEM step (on the walls, N): the disks' contacts with
    /// the interface walls, then the springs that stand on them (each foot at its point, -F_y
    /// times its share: the spring pushes the surface down as it holds the rail up).
    pub fn step_contacts(&self) -> impl Iterator<Item = SegmentContact> + '_ {
        let (lo, hi) = (self.first_wall, self.first_wall + self.n_walls);
        let w = &self.world;
        let contacts = w
            .contacts
            .wall
            .iter()
            .filter(move |c| c.wall >= lo && c.wall < hi && (c.f[0] != 0.0 || c.f[1] != 0.0))
            .map(move |c| SegmentContact {
                segment: c.wall - lo,
                point: c.point,
                force: [-c.f[0], -c.f[1]],
            });
        let feet = w
            .springs
            .feet
            .iter()
            .zip(&w.springs.force)
            .flat_map(move |(feet, &f)| {
                feet.iter()
                    .filter(move |ft| ft.wall >= lo && ft.wall < hi && f != 0.0)
                    .map(move |ft| SegmentContact {
                        segment: ft.wall - lo,
                        point: ft.point(&w.walls),
                        force: [0.0, -f * ft.weight],
                    })
            });
        contacts.chain(feet)
    }

    /// One DEM step: the wheel forces at its time, contacts, motion, outputs.
    fn dem_step(&mut self) -> Result<(), SideError> {
        if let Some((b, _)) = &self.wheel {
            let f = self.wheel_force();
            self.world.set_applied_force(*b, [0.0, -f]);
        }
        self.pipe.step(&self.params, &mut self.world)?;
        self.steps += 1;
        if self.steps.is_multiple_of(100) {
            dem::check_finite(&self.world)?;
        }
        self.output()?;
        Ok(())
    }

    /// Multi-rate: DEM steps the window of an exchange lags the FDM's step by,
    /// m = (k - 1) / 2 (k odd), so that the window n is centred on t_n.
    fn lag(&self) -> u64 {
        (self.substeps - 1) / 2
    }

    /// Places the interface walls for the DEM step starting `j` DEM steps after t_n
    /// (j may be negative): x_n + j dt_DEM v, on the line through the received x_n with the
    /// received velocity.
    fn place_interface_walls(&mut self, j: i64) {
        let s = j as f64 * self.dem_dt;
        for (k, (base, vel)) in self.wall_base.iter().zip(&self.wall_vel).enumerate() {
            let i = self.first_wall as usize + k;
            for e in 0..2 {
                self.world.walls.ends[i][e][0] = base[e][0] + s * vel[e][0];
                self.world.walls.ends[i][e][1] = base[e][1] + s * vel[e][1];
            }
        }
    }
}

/// Disks as vertices with radius and velocity (ParaView: Glyph by radius).
pub fn disk_piece(w: &DemWorld) -> record::Piece {
    let mut p = record::Piece::vertices(w.disks.pos.clone());
    let vel: Vec<[f64; 2]> = w
        .disks
        .body
        .iter()
        .map(|&b| w.bodies.vel[b as usize])
        .collect();
    let body: Vec<f64> = w.disks.body.iter().map(|&b| b as f64).collect();
    // a = F / m of the body, gravity included (as the sensors)
    let acc: Vec<[f64; 2]> = w
        .disks
        .body
        .iter()
        .map(|&b| {
            let (f, m) = (w.bodies.force[b as usize], w.bodies.mass[b as usize]);
            [f[0] / m, f[1] / m]
        })
        .collect();
    p.point_data = vec![
        record::Field::scalar("radius", w.disks.radius.clone()),
        record::Field::scalar("body_id", body),
        record::Field::vector2("velocity", &vel),
        record::Field::vector2("acceleration", &acc),
    ];
    p
}

/// Force chains: one Line cell from disk centre to disk centre for every disk-disk contact
/// with a non-zero force and every intact bond (contact bonds and parallel bonds), with cell
/// data `force` (N, magnitude of the normal force: the force on j along the centre line for
/// contacts and contact bonds, |F_n| of a parallel bond) and `kind` (0 contact, 1 bond).
/// Points are all disk centres (so the cells index them directly).
pub fn contact_piece(w: &DemWorld) -> record::Piece {
    let pos = &w.disks.pos;
    let mut cells = Vec::new();
    let mut force = Vec::new();
    let mut kind = Vec::new();
    let normal = |i: usize, j: usize, f: [f64; 2]| {
        let d = [pos[j][0] - pos[i][0], pos[j][1] - pos[i][1]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if l > 0.0 {
            ((f[0] * d[0] + f[1] * d[1]) / l).abs()
        } else {
            0.0
        }
    };
    let cs = &w.contacts;
    for (k, c) in cs.disk.iter().enumerate() {
        let f = cs.force.get(k).copied().unwrap_or([0.0; 4]);
        let bonded = dem::law::is_bonded(c);
        if !bonded && f[0] == 0.0 && f[1] == 0.0 {
            continue;
        }
        cells.extend([c.i, c.j]);
        force.push(normal(c.i as usize, c.j as usize, [f[0], f[1]]));
        kind.push(if bonded { 1.0 } else { 0.0 });
    }
    for (k, p) in w.bonds.pair.iter().enumerate() {
        if let dem::BondKind::Parallel(_) = w.bonds.kind[k] {
            let s = &w.bonds.state[k];
            if !s.broken {
                cells.extend([p[0], p[1]]);
                force.push(s.fn_.abs());
                kind.push(1.0);
            }
        }
    }
    record::Piece {
        points: pos.clone(),
        kind: record::CellKind::Line,
        cells,
        point_data: Vec::new(),
        cell_data: vec![
            record::Field::scalar("force", force),
            record::Field::scalar("kind", kind),
        ],
    }
}

impl DemSide for DemCoupled {
    fn step(&self) -> u64 {
        // exchange n's window ends at DEM step (n + 1) k - m
        (self.steps + self.lag()) / self.substeps
    }
    fn set_up_interface(&mut self, desc: &InterfaceDescription) -> Result<(), SideError> {
        if self.n_walls > 0 {
            // restored from a checkpoint: the walls are in the world already
            if self.n_walls as usize != desc.segments.len() {
                return Err(format!(
                    "the checkpoint has {} interface walls, the FDM sent {} segments",
                    self.n_walls,
                    desc.segments.len()
                )
                .into());
            }
            self.segments = desc.segments.clone();
            return Ok(());
        }
        self.first_wall = self.world.walls.len() as u32;
        for s in &desc.segments {
            let (a, b) = (desc.coords[s[0] as usize], desc.coords[s[1] as usize]);
            self.world.add_wall(
                a,
                b,
                self.kn,
                self.ks,
                self.friction,
                self.damping,
                WallMotion::External,
            )?;
        }
        self.n_walls = desc.segments.len() as u32;
        self.segments = desc.segments.clone();
        // springs with a footprint stand on the subgrade surface from here on
        self.world
            .stand_springs_on_walls(self.first_wall..self.first_wall + self.n_walls)
            .map_err(|e| format!("{e}"))?;
        Ok(())
    }
    fn set_interface(&mut self, coords: &[[f64; 2]], velocities: &[[f64; 2]]) {
        for (k, s) in self.segments.iter().enumerate() {
            let (a, b) = (s[0] as usize, s[1] as usize);
            self.world.set_wall(
                WallId(self.first_wall + k as u32),
                [coords[a], coords[b]],
                [velocities[a], velocities[b]],
            );
        }
        if self.substeps > 1 {
            self.wall_base.clear();
            self.wall_vel.clear();
            for s in &self.segments {
                let (a, b) = (s[0] as usize, s[1] as usize);
                self.wall_base.push([coords[a], coords[b]]);
                self.wall_vel.push([velocities[a], velocities[b]]);
            }
        }
    }
    fn advance(&mut self) -> Result<(), SideError> {
        if self.substeps == 1 {
            return self.dem_step();
        }
        // multi-rate: the DEM steps of a window centred on the FDM's t_n (t_n - m dt_DEM to
        // t_n + m dt_DEM, k = 2m + 1 steps; the first window starts at t = 0), the walls on
        // the line x_n + (t - t_n) v; the FDM gets the mean force, which is the force at
        // t_n to second order, as the leapfrog wants (a window starting at t_n would be
        // centred on t_n + dt_FDM / 2: measured energy drift 9 % with k = 10)
        let (k, m) = (self.substeps, self.lag());
        let n = self.step();
        let end = (n + 1) * k - m;
        let count = end - self.steps;
        let scale = 1.0 / count as f64;
        // the previous exchange's buffer, reused
        let mut acc = std::mem::take(&mut self.exchange_contacts);
        acc.clear();
        while self.steps < end {
            self.place_interface_walls(self.steps as i64 - (n * k) as i64);
            self.dem_step()?;
            acc.extend(self.step_contacts().map(|mut c| {
                c.force = [c.force[0] * scale, c.force[1] * scale];
                c
            }));
        }
        self.exchange_contacts = acc;
        Ok(())
    }
    fn interface_contacts(&self) -> Vec<SegmentContact> {
        if self.substeps == 1 {
            return self.step_contacts().collect();
        }
        self.exchange_contacts.clone()
    }
    fn checkpoint(&mut self, tag: &str) -> Result<(), SideError> {
        let state = (
            self.world.clone(),
            self.pipe.clone(),
            self.steps,
            self.first_wall,
            self.n_walls,
        );
        keep(
            &self.store,
            self.checkpoint_dir.as_deref(),
            tag,
            "dem",
            state,
        )
    }
    fn restore(&mut self, tag: &str) -> Result<(), SideError> {
        let (w, p, s, first, n): DemState = fetch(
            &self.store,
            self.checkpoint_dir.as_deref(),
            tag,
            "dem",
            "DEM",
        )?;
        if !(s + self.lag()).is_multiple_of(self.substeps) {
            return Err(format!(
                "DEM checkpoint {tag} is at DEM step {s}, not at the end of an exchange of \
                 coupling.dem_substeps = {} (was it written with another dem_substeps?)",
                self.substeps
            )
            .into());
        }
        self.world = w;
        // the moving load is the scenario's, not the checkpoint's: a resumed run follows its
        // scenario's load schedule (the same for an unchanged scenario; a rebuilt scenario
        // whose forces differ only after the checkpoint continues as if it had run so from
        // the start)
        let loads = std::mem::take(&mut self.pipe.moving_loads);
        let relevel = self.pipe.relevel.take();
        self.pipe = p;
        self.pipe.moving_loads = loads;
        self.pipe.relevel = relevel;
        self.steps = s;
        self.first_wall = first;
        self.n_walls = n;
        Ok(())
    }
}
