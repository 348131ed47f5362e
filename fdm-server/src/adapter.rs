//! The FDM side of a coupled run: [`FdmCoupled`] wraps an `fdm::model::Model` as the
//! coupling participant's [`FdmSide`] (the paper's FLAC subgrade, section 2.3, Fig. 8), with
//! its outputs and checkpoints; [`FdmScenario`] is what `fdm-server serve` reads of a coupled
//! scenario file: the run name, `[coupling]` and `[fdm]` (the FDM scenario format of
//! `docs/scenarios.md`), nothing of the other side.
//!
//! The loop is the paper's: the FDM sends x_n, v_n of the interface grid points, receives the
//! contact forces of the DEM, which `coupling::mapping` turns into nodal forces per metre
//! (lever rule, / slice thickness), and applies them on its external-force path.

use coupling::run::{
    bad, fetch, keep, CoupledFile, CouplingSection, Outputs, Row, ScenarioError, SideOutputs, Store,
};
use coupling::{FdmSide, SideError};
use proto::InterfaceDescription;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An FDM error as a scenario error with its key under `fdm.` (`fdm.lines[0].to: ...`).
pub fn fdm_error(e: fdm::FdmError) -> ScenarioError {
    ScenarioError::Side(match &e {
        fdm::FdmError::Scenario { path, msg } => format!("fdm.{path}: {msg}"),
        e => format!("fdm part: {e}"),
    })
}

/// What the FDM side reads of a coupled scenario file: the run name, `[coupling]` and
/// `[fdm]`; other top-level tables (`[dem]`, `[wheel]`) are the other side's and not read.
#[derive(Debug, Clone)]
pub struct FdmScenario {
    pub name: String,
    pub coupling: CouplingSection,
    /// The FDM scenario; its step and duration are `[coupling]`'s (set by [`FdmCoupled::new`]).
    pub fdm: fdm::scenario::Scenario,
}

impl FdmScenario {
    /// The FDM half of a parsed coupled file. `fdm.solver.dt` and `fdm.solver.duration` are
    /// refused: a coupled run states them once, in `[coupling]`.
    pub fn from_file(file: &CoupledFile) -> Result<FdmScenario, ScenarioError> {
        let t = file.half("fdm")?;
        coupling::run::refuse_key(
            &t,
            "fdm",
            "solver.dt",
            "coupling.dt (the FDM steps at coupling.dem_substeps x coupling.dt)",
        )?;
        coupling::run::refuse_key(&t, "fdm", "solver.duration", "coupling.duration")?;
        let mut fdm: fdm::scenario::Scenario = coupling::run::deserialize_half(t, "fdm")?;
        // [coupling]'s values, so that the struct reads as the run; FdmCoupled::new sets them
        // again (a caller may change the section after parsing)
        fdm.solver.dt = Some(file.coupling.exchange_dt());
        fdm.solver.duration = file.coupling.duration;
        Ok(FdmScenario {
            name: file.name.clone(),
            coupling: file.coupling.clone(),
            fdm,
        })
    }

    /// Reads a coupled scenario file's FDM half.
    pub fn read(path: &Path) -> Result<FdmScenario, ScenarioError> {
        Self::from_file(&CoupledFile::read(path)?)
    }

    /// Parses a coupled scenario text's FDM half.
    pub fn from_toml(text: &str) -> Result<FdmScenario, ScenarioError> {
        Self::from_file(&CoupledFile::from_toml(text)?)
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
    /// The step and duration are `c`'s (the exchange step, `coupling.duration`).
    pub fn new(
        c: &CouplingSection,
        fdm_scenario: &fdm::scenario::Scenario,
        out: Option<&Path>,
        log: &mut dyn FnMut(&str),
    ) -> Result<FdmCoupled, ScenarioError> {
        let mut f = fdm_scenario.clone();
        let dt = c.exchange_dt();
        f.solver.dt = Some(dt);
        f.solver.duration = c.duration;
        let checked = f.check().map_err(fdm_error)?;
        let prep = fdm::run::prepare(&checked, log).map_err(fdm_error)?;
        let model = prep.model;
        let (model_steps, model_time) = (model.steps, model.time);
        let group = model.group(&c.interface_group).map_err(fdm_error)?;
        let [x0, x1] = c.x_range;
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
                    c.x_range,
                    gps.len(),
                    c.interface_group
                ),
            ));
        }
        let probes = prep.probes;
        let lines = prep.lines;
        let ch = fdm_channels_for(&probes, &lines);
        let outputs = Outputs::new(out, "fdm", &ch, c.snapshot_every > 0)?;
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
            history_every: c.history_every,
            snapshot_every: c.snapshot_every,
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

    /// Coupled time (s): 0 at the start of the coupled stage.
    pub fn coupled_time(&self) -> f64 {
        self.model.time - self.base_time
    }

    /// Flushes and closes the outputs (HDF5 + CSV).
    pub fn finish(&mut self) -> Result<(), record::RecordError> {
        if let Some(o) = self.out.as_mut() {
            o.finish()?;
        }
        Ok(())
    }
}

impl SideOutputs for FdmCoupled {
    const BASE: &'static str = "fdm";

    fn history_parts(&mut self) -> (&mut Option<Outputs>, &mut Vec<Row>, u64) {
        (&mut self.out, &mut self.rows, self.history_every)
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
