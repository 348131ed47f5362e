//! What a coupled run needs around either solver, solver-free: the `[coupling]` section of a
//! coupled scenario file (the values both sides share, stated once: the step, the duration,
//! the slice thickness, the interface and its contact law, checkpoints, outputs), the file's
//! split into that section and the solver halves (each server deserialises only its own),
//! the checkpoint files and restart logic, and the history / snapshot outputs both adapters
//! write. The adapters themselves live beside their solvers (`fdm-server`, `dem-server`).
//!
//! Checkpoints are kept in memory ([`Store`]) and, when the side has a checkpoint folder,
//! written there as `<tag>.fdm` / `<tag>.dem` (bincode of the side's whole state, so a
//! restart continues bit-identically; `fdm-server serve --restart N`, `dem-server connect
//! --restart N`).

use record::{HistoryWriter, PvdSeries};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use crate::SideError;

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
    /// A solver's own error, already worded with its key under `fdm.` / `dem.` (the adapter
    /// formats it; no source, so `{:#}` in the binaries prints it once).
    #[error("{0}")]
    Side(String),
    #[error("output: {0}")]
    Record(record::RecordError),
}

impl From<record::RecordError> for ScenarioError {
    fn from(e: record::RecordError) -> Self {
        ScenarioError::Record(e)
    }
}

/// A [`ScenarioError::Value`] for `key`.
pub fn bad(key: &str, msg: String) -> ScenarioError {
    ScenarioError::Value {
        key: key.into(),
        msg,
    }
}

/// `[coupling]`: the values of a coupled run both sides share, stated once.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// The DEM's step (s). With `dem_substeps` = 1 (the paper's loop) it is also the
    /// exchange step, the FDM's step and the `dt` of both hellos; with k > 1 those are
    /// k `dt` ([`CouplingSection::exchange_dt`]).
    pub dt: f64,
    /// Coupled duration (s); steps = round(duration / exchange step).
    pub duration: f64,
    /// DEM slice thickness (m): DEM forces (N) / thickness = FDM forces (N/m); the hello's
    /// `slice_thickness` on both sides.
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
    /// Coordinated checkpoint every this many exchange steps (0: none).
    #[serde(default)]
    pub checkpoint_every: u64,
    /// Output folder (both sides write there).
    #[serde(default = "d_out")]
    pub output_dir: String,
    /// Exchange steps between history rows.
    #[serde(default = "d_hist")]
    pub history_every: u64,
    /// Exchange steps between ParaView snapshots (0: none).
    #[serde(default)]
    pub snapshot_every: u64,
    /// DEM clump whose displacement is recorded as `sleeper_uy`.
    #[serde(default)]
    pub sleeper: Option<String>,
    /// DEM steps per exchange, odd (multi-rate coupling, default 1: the paper's loop, one
    /// DEM step per FDM step). With k > 1 the FDM steps at k `dt`; the DEM takes k steps of
    /// `dt` centred on the FDM's time, moving the interface walls at the received
    /// velocities, and returns the mean of their wall forces. On the paper's track the
    /// FDM's stable step is 4.7 times the DEM's and its cost per step about the DEM's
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

impl CouplingSection {
    /// Checks every value (the key, the value and the allowed range in the error).
    pub fn check(&self) -> Result<(), ScenarioError> {
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(k, format!("must be a positive number, got {v}")))
            }
        };
        pos("coupling.dt", self.dt)?;
        pos("coupling.duration", self.duration)?;
        pos("coupling.slice_thickness", self.slice_thickness)?;
        pos("coupling.kn", self.kn)?;
        pos("coupling.timeout", self.timeout)?;
        pos("coupling.connect_timeout", self.connect_timeout)?;
        if !(self.ks.is_finite() && self.ks >= 0.0) {
            return Err(bad("coupling.ks", format!("must be >= 0, got {}", self.ks)));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(bad(
                "coupling.friction",
                format!("must be >= 0, got {}", self.friction),
            ));
        }
        for (i, d) in self.damping.iter().enumerate() {
            if !(0.0..=1.0).contains(d) {
                return Err(bad(
                    &format!("coupling.damping[{i}]"),
                    format!("must be in [0, 1], got {d}"),
                ));
            }
        }
        let [x0, x1] = self.x_range;
        if !(x0.is_finite() && x1.is_finite() && x0 < x1) {
            return Err(bad(
                "coupling.x_range",
                format!(
                    "must be [x_min, x_max] with x_min < x_max, got {:?}",
                    self.x_range
                ),
            ));
        }
        if self.history_every == 0 {
            return Err(bad("coupling.history_every", "must be >= 1, got 0".into()));
        }
        if self.dem_substeps.is_multiple_of(2) {
            return Err(bad(
                "coupling.dem_substeps",
                format!(
                    "must be odd (the DEM's steps of an exchange are centred on the FDM's), got {}",
                    self.dem_substeps
                ),
            ));
        }
        Ok(())
    }

    /// The DEM's step (s): `dt`.
    pub fn dem_dt(&self) -> f64 {
        self.dt
    }

    /// The exchange step (s): the FDM's step and the `dt` of both hellos, `dem_substeps`
    /// x `dt` (exactly `dt` with one substep). Both sides compute it by this one product,
    /// so the handshake's bit-for-bit comparison holds.
    pub fn exchange_dt(&self) -> f64 {
        self.dem_substeps.max(1) as f64 * self.dt
    }

    /// Exchange steps of the run.
    pub fn steps(&self) -> u64 {
        (self.duration / self.exchange_dt()).round() as u64
    }

    /// The end schedule of the FDM server.
    pub fn schedule(&self) -> crate::Schedule {
        crate::Schedule::every(0, self.steps(), self.checkpoint_every)
    }

    /// TCP options from the section.
    pub fn tcp_options(&self) -> crate::TcpOptions {
        crate::TcpOptions {
            timeout: std::time::Duration::from_secs_f64(self.timeout),
            connect_timeout: std::time::Duration::from_secs_f64(self.connect_timeout),
            ..Default::default()
        }
    }
}

/// A coupled scenario file, parsed once: the run name, the checked `[coupling]` section and
/// the other top-level tables, untyped, for the side that owns them ([`CoupledFile::half`]).
#[derive(Debug, Clone)]
pub struct CoupledFile {
    /// Run name (`name`, default "coupled").
    pub name: String,
    pub coupling: CouplingSection,
    /// Every other top-level table (`[fdm]`, `[dem]`, `[wheel]`, ...).
    pub rest: toml::Table,
}

impl CoupledFile {
    /// Parses the text and checks `[coupling]`.
    pub fn from_toml(text: &str) -> Result<CoupledFile, ScenarioError> {
        let mut rest: toml::Table =
            toml::from_str(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        let name = match rest.remove("name") {
            None => "coupled".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(v) => return Err(bad("name", format!("must be a string, got {v}"))),
        };
        let coupling: CouplingSection = match rest.remove("coupling") {
            Some(v) => v
                .try_into()
                .map_err(|e| ScenarioError::Parse(format!("[coupling]: {e}")))?,
            None => {
                return Err(bad(
                    "coupling",
                    "missing: a coupled scenario needs a [coupling] section".into(),
                ))
            }
        };
        coupling.check()?;
        Ok(CoupledFile {
            name,
            coupling,
            rest,
        })
    }

    /// Reads and parses a file.
    pub fn read(path: &Path) -> Result<CoupledFile, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text)
    }

    /// The top-level table `key` (`fdm`, `dem`), required.
    pub fn half(&self, key: &str) -> Result<toml::Table, ScenarioError> {
        match self.rest.get(key) {
            Some(toml::Value::Table(t)) => Ok(t.clone()),
            Some(v) => Err(bad(key, format!("must be a table, got {v}"))),
            None => Err(bad(
                key,
                format!("missing: this side needs a [{key}] section"),
            )),
        }
    }

    /// The top-level table `key` deserialised, None when absent.
    pub fn optional<T: serde::de::DeserializeOwned>(
        &self,
        key: &str,
    ) -> Result<Option<T>, ScenarioError> {
        match self.rest.get(key) {
            None => Ok(None),
            Some(v) => v
                .clone()
                .try_into()
                .map(Some)
                .map_err(|e| ScenarioError::Parse(format!("[{key}]: {e}"))),
        }
    }
}

/// Refuses a key of a solver half that a coupled scenario states in `[coupling]` instead:
/// `path` is the key under the half (`solver.dt`), `half` its name (`fdm`), `now` where the
/// value lives (`coupling.dt`).
pub fn refuse_key(
    table: &toml::Table,
    half: &str,
    path: &str,
    now: &str,
) -> Result<(), ScenarioError> {
    let mut t = table;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        match t.get(*p) {
            Some(toml::Value::Table(inner)) if i + 1 < parts.len() => t = inner,
            Some(_) if i + 1 == parts.len() => {
                return Err(bad(
                    &format!("{half}.{path}"),
                    format!("not read in a coupled scenario: the value is {now}"),
                ))
            }
            _ => return Ok(()),
        }
    }
    Ok(())
}

/// Sets `path` (dotted, under `table`) to `value`, making the tables on the way.
pub fn set_key(table: &mut toml::Table, path: &str, value: toml::Value) {
    let mut t = table;
    let parts: Vec<&str> = path.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        let e = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !e.is_table() {
            *e = toml::Value::Table(toml::Table::new());
        }
        t = e.as_table_mut().expect("made a table above");
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
}

/// Deserialises a solver half (`half` names it in the error).
pub fn deserialize_half<T: serde::de::DeserializeOwned>(
    table: toml::Table,
    half: &str,
) -> Result<T, ScenarioError> {
    toml::Value::Table(table)
        .try_into()
        .map_err(|e| ScenarioError::Parse(format!("[{half}]: {e}")))
}

/// Writes a checkpoint `dir/<tag>.<ext>` (bincode), atomically.
pub fn save<T: serde::Serialize>(dir: &Path, tag: &str, ext: &str, v: &T) -> Result<(), SideError> {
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
        c: &CouplingSection,
        out: Option<PathBuf>,
        token_flag: Option<String>,
        timeout: Option<f64>,
        restart: Option<u64>,
        resume: bool,
    ) -> Result<RunStart, StartError> {
        let token = crate::cli::run_token(token_flag).map_err(StartError::Coupling)?;
        let out = out.unwrap_or_else(|| PathBuf::from(&c.output_dir));
        let restart = if resume {
            Some(newest_checkpoint(&out.join("checkpoints")).map_err(StartError::Scenario)?)
        } else {
            restart
        };
        let mut opts = c.tcp_options();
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
/// the adapters' `replay`, so that the history in `out` runs from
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

/// What a side's adapter writes as it runs (history rows, snapshots), seen by the run: both
/// adapters take `begin` and `replay` from here, so that a resumed run starts the same way on
/// either side.
pub trait SideOutputs {
    /// Base name of the side's files (`fdm`, `dem`: `<base>_history.h5`, `<base>.pvd`).
    const BASE: &'static str;
    /// The side's outputs, the rows it keeps in memory, and the steps between rows.
    fn history_parts(&mut self) -> (&mut Option<Outputs>, &mut Vec<Row>, u64);
    /// Writes the outputs of the current step, where its step is an output step.
    fn output(&mut self) -> Result<(), record::RecordError>;
    /// Writes the outputs of the current step (call once before the run, after any restore).
    fn begin(&mut self) -> Result<(), record::RecordError> {
        self.output()
    }
    /// `--resume`: after the side's `restore` of step `n` and before [`SideOutputs::begin`],
    /// writes the earlier rows from [`take_history`] into the new history in `dir`.
    fn replay(
        &mut self,
        dir: &Path,
        n: u64,
        time: &[f64],
        rows: &[Vec<f64>],
    ) -> Result<(), record::RecordError> {
        let (out, mem, every) = self.history_parts();
        if let Some(o) = out.as_mut() {
            o.replay(dir, Self::BASE, n, time, rows)?;
        }
        for (i, r) in rows.iter().enumerate() {
            mem.push((i as u64 * every, r.clone()));
        }
        Ok(())
    }
}

impl Outputs {
    /// Appends earlier rows (a resumed run's history before the checkpoint) and names the
    /// snapshot series of the continuation `<base>_resume<n>` (the first series stays whole).
    pub fn replay(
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

/// Reads a checkpoint `dir/<tag>.<ext>` written by [`save`].
pub fn load<T: serde::de::DeserializeOwned>(
    dir: &Path,
    tag: &str,
    ext: &str,
) -> Result<T, SideError> {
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
pub fn keep<T: serde::Serialize>(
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
pub fn fetch<T: Clone + serde::de::DeserializeOwned>(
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

/// A side's outputs: its history (HDF5, with a CSV twin at the end) and ParaView series.
pub struct Outputs {
    pub hist: Option<HistoryWriter>,
    pub series: Option<PvdSeries>,
    /// DEM only: the contact and bond lines (`dem_contacts.pvd`).
    pub contacts: Option<PvdSeries>,
    hist_path: PathBuf,
}

impl Outputs {
    /// The outputs of side `base` (`fdm`, `dem`) in `dir` (None: none).
    pub fn new(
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
    pub fn finish(&mut self) -> Result<(), record::RecordError> {
        if let Some(h) = self.hist.take() {
            h.finish()?;
            let hist = record::read_history(&self.hist_path)?;
            hist.write_csv(&self.hist_path.with_extension("csv"))?;
        }
        Ok(())
    }
}
