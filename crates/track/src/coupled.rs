//! Both halves of a coupled scenario in one process: [`CoupledScenario`] holds what
//! `fdm-server serve` reads (`[coupling]` + `[fdm]`) and what `dem-server connect` reads
//! (`[coupling]` + `[dem]` + `[wheel]`), parsed once and split by the servers' own adapters,
//! for the coupling verification cases (`track verify-coupling`), `track bench-coupled` and
//! the check of a compiled track scenario.

use coupling::run::{CoupledFile, CouplingSection, ScenarioError};
use dem_server::adapter::{DemCoupled, DemScenario, WheelPulse};
use fdm_server::adapter::{FdmCoupled, FdmScenario};
use std::path::Path;

/// A coupled scenario file, both sides.
#[derive(Debug, Clone)]
pub struct CoupledScenario {
    pub name: String,
    pub coupling: CouplingSection,
    pub fdm: fdm::scenario::Scenario,
    pub dem: dem::scenario::Scenario,
    pub wheel: Option<WheelPulse>,
}

impl CoupledScenario {
    /// Both halves of a parsed file, each as its server reads it.
    pub fn from_file(file: &CoupledFile) -> Result<CoupledScenario, ScenarioError> {
        let f = FdmScenario::from_file(file)?;
        let d = DemScenario::from_file(file)?;
        Ok(CoupledScenario {
            name: file.name.clone(),
            coupling: file.coupling.clone(),
            fdm: f.fdm,
            dem: d.dem,
            wheel: d.wheel,
        })
    }

    pub fn from_toml(text: &str) -> Result<CoupledScenario, ScenarioError> {
        Self::from_file(&CoupledFile::from_toml(text)?)
    }

    pub fn read(path: &Path) -> Result<CoupledScenario, ScenarioError> {
        Self::from_file(&CoupledFile::read(path)?)
    }

    /// The FDM side (geostatic stage done), outputs in `out` (None: none).
    pub fn fdm_side(
        &self,
        out: Option<&Path>,
        log: &mut dyn FnMut(&str),
    ) -> Result<FdmCoupled, ScenarioError> {
        FdmCoupled::new(&self.coupling, &self.fdm, out, log)
    }

    /// The DEM side, outputs in `out` (None: none).
    pub fn dem_side(&self, out: Option<&Path>) -> Result<DemCoupled, ScenarioError> {
        DemCoupled::new(&self.coupling, &self.dem, self.wheel.as_ref(), out)
    }

    /// The FDM's step (s): the exchange step.
    pub fn fdm_dt(&self) -> f64 {
        self.coupling.exchange_dt()
    }

    /// Exchange steps of the run.
    pub fn steps(&self) -> u64 {
        self.coupling.steps()
    }

    /// The end schedule of the FDM server.
    pub fn schedule(&self) -> coupling::Schedule {
        self.coupling.schedule()
    }
}
