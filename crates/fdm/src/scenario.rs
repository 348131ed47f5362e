//! The FDM scenario: TOML, SI units, one struct per section, unknown keys rejected, every value
//! checked before anything runs (ARCHITECTURE.md, "Fail at load time"). Errors name the key path, the
//! value and the allowed range.
//!
//! ```toml
//! name = "lamb"
//! [mesh]          # block geometry; layers fill it top-down
//! width = 24.0
//! zones_x = 120
//! zone_size_y = 0.2
//! [[materials]]
//! name = "soil"
//! density = 2000.0
//! young = 100e6
//! poisson = 0.25
//! [[layers]]
//! name = "soil"
//! thickness = 12.0
//! material = "soil"
//! ```
//! See `scenarios/fdm/*.toml` for complete files.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use crate::material::{Elastic, MohrCoulomb, PressurePower};
use crate::mesh::{Grid, LayerSpec};
use crate::model::{Material, Model, StrainMode, TimeFn};
use crate::FdmError;

fn err(path: impl Into<String>, msg: impl Into<String>) -> FdmError {
    FdmError::Scenario {
        path: path.into(),
        msg: msg.into(),
    }
}

/// The whole scenario.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name of the run (output file names). Default "fdm".
    #[serde(default = "default_name")]
    pub name: String,
    /// Block geometry.
    pub mesh: MeshSection,
    /// Materials, referred to by name from the layers.
    pub materials: Vec<MaterialSection>,
    /// Layers, top-down, filling the block.
    pub layers: Vec<LayerSection>,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSection,
    /// Gravity.
    #[serde(default)]
    pub gravity: GravitySection,
    /// Geostatic (static) stage before the dynamic one.
    #[serde(default)]
    pub geostatic: GeostaticSection,
    /// Rayleigh damping of the dynamic stage.
    #[serde(default)]
    pub damping: DampingSection,
    /// Boundary conditions.
    #[serde(default)]
    pub boundaries: BoundarySection,
    /// Loads of the dynamic stage.
    #[serde(default)]
    pub loads: Vec<LoadSection>,
    /// History probes.
    #[serde(default)]
    pub probes: Vec<ProbeSection>,
    /// History lines: syy of the zones along a line (`<name>.<k>.syy`).
    #[serde(default)]
    pub lines: Vec<LineSection>,
    /// Output files.
    #[serde(default)]
    pub output: OutputSection,
}

fn default_name() -> String {
    "fdm".into()
}

/// `[mesh]`: a rectangular block, bottom-left corner at `origin`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Block width, m (the paper: 26 m).
    pub width: f64,
    /// Bottom-left corner, m. Default [0, 0]: y runs from 0 at the base up to the block height.
    #[serde(default)]
    pub origin: [f64; 2],
    /// Zone columns (the paper: 260). Give this or `zone_size_x`.
    pub zones_x: Option<usize>,
    /// Zone width, m; must divide the width.
    pub zone_size_x: Option<f64>,
    /// Zone height, m, for layers that do not give `zones`; must divide their thickness
    /// (the paper's block: 0.05 m, 200 rows in 10 m).
    pub zone_size_y: Option<f64>,
}

/// `[[layers]]`, top-down.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSection {
    /// Layer name.
    pub name: String,
    /// Thickness, m.
    pub thickness: f64,
    /// Material name.
    pub material: String,
    /// Zone rows in the layer; default thickness / mesh.zone_size_y.
    pub zones: Option<usize>,
}

/// `[[materials]]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// Name used by the layers.
    pub name: String,
    /// Density, kg/m3.
    pub density: f64,
    /// Young's modulus, Pa (for a modulus law: the value used during the geostatic stage).
    pub young: f64,
    /// Poisson's ratio, -1 < nu < 0.5.
    pub poisson: f64,
    /// "elastic" (default: the paper's subgrade is linear elastic) or "mohr_coulomb".
    #[serde(default = "default_model")]
    pub model: String,
    /// Mohr-Coulomb cohesion, Pa.
    pub cohesion: Option<f64>,
    /// Mohr-Coulomb friction angle, degrees.
    pub friction: Option<f64>,
    /// Dilation angle, degrees. Default 0 (non-dilatant, the usual choice for soils at large strain).
    #[serde(default)]
    pub dilation: f64,
    /// Tensile strength, Pa. Default: the apex value c / tan(phi) (FLAC's default cut-off).
    pub tension: Option<f64>,
    /// Paper Eq. (8) for this material: E = E0 (p/p0)^n, set after the geostatic stage.
    pub modulus_law: Option<ModulusLawSection>,
}

fn default_model() -> String {
    "elastic".into()
}

impl MaterialSection {
    /// An elastic material with every other key at its default (for builders of scenario
    /// values, e.g. `track build`).
    pub fn elastic(name: &str, density: f64, young: f64, poisson: f64) -> MaterialSection {
        MaterialSection {
            name: name.into(),
            density,
            young,
            poisson,
            model: default_model(),
            cohesion: None,
            friction: None,
            dilation: 0.0,
            tension: None,
            modulus_law: None,
        }
    }
}

/// `modulus_law = { e_top = 60e6, n = 0.8 }`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModulusLawSection {
    /// E at the top of the layer, Pa (paper: 60 MPa).
    pub e_top: f64,
    /// Exponent. Default 0.8 (paper, clays 0.7-0.9).
    #[serde(default = "default_n")]
    pub n: f64,
    /// Reference pressure, Pa. Default 101,325 Pa (paper: atmospheric).
    #[serde(default = "default_p0")]
    pub p0: f64,
    /// Floor of the pressure in the law, Pa. Default 1 kPa, so an unconfined zone keeps a modulus.
    #[serde(default = "default_pmin")]
    pub p_min: f64,
}

fn default_n() -> f64 {
    0.8
}
fn default_p0() -> f64 {
    101_325.0
}
fn default_pmin() -> f64 {
    1e3
}

impl ModulusLawSection {
    /// The law E = e_top (p / p0)^n with the default pressure floor (for builders of scenario
    /// values, e.g. `track build`).
    pub fn new(e_top: f64, n: f64, p0: f64) -> ModulusLawSection {
        ModulusLawSection {
            e_top,
            n,
            p0,
            p_min: default_pmin(),
        }
    }
}

/// `[solver]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// "large" (default: the paper runs FLAC in large-strain mode) or "small".
    #[serde(default = "default_mode")]
    pub mode: String,
    /// Time step of the dynamic stage, s. Default: `safety` times the stable limit. A value above
    /// the limit is an error that prints the limit. (Paper: 5e-7 s, set by the DEM side.)
    pub dt: Option<f64>,
    /// Fraction of the stable limit used when `dt` is not given. Default 0.5 (FLAC's safety factor).
    #[serde(default = "default_safety")]
    pub safety: f64,
    /// Duration of the dynamic stage, s. Default 0 (geostatic stage only).
    #[serde(default)]
    pub duration: f64,
    /// Threads; 0 (default) lets rayon use every core. Results do not depend on it.
    #[serde(default)]
    pub threads: usize,
}

fn default_mode() -> String {
    "large".into()
}
fn default_safety() -> f64 {
    0.5
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            mode: default_mode(),
            dt: None,
            safety: default_safety(),
            duration: 0.0,
            threads: 0,
        }
    }
}

/// `[gravity]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GravitySection {
    /// Gravity vector, m/s2. Default [0, -9.81] (the value that gives the issue's 101,632 Pa).
    #[serde(default = "default_g")]
    pub g: [f64; 2],
}

fn default_g() -> [f64; 2] {
    [0.0, -9.81]
}

impl Default for GravitySection {
    fn default() -> Self {
        GravitySection { g: default_g() }
    }
}

/// `[geostatic]`: FLAC's static solve with local damping before the dynamic stage.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GeostaticSection {
    /// Run it. Default true when gravity is non-zero.
    pub enabled: Option<bool>,
    /// Local damping coefficient. Default 0.8 (FLAC's).
    #[serde(default = "default_local")]
    pub local_damping: f64,
    /// Unbalanced-force ratio to reach. Default 1e-5 (FLAC's default "solve" limit).
    #[serde(default = "default_ratio")]
    pub ratio: f64,
    /// Step cap. Default 200,000 (an error, not a silent stop, when reached).
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Surface pressures carried by the geostatic stage only, removed when it ends: the weight
    /// of what a coupled DEM side will rest there (a ballast bed), so that the subgrade starts
    /// in equilibrium with it instead of settling under it during the coupled run.
    #[serde(default)]
    pub surcharge: Vec<SurchargeSection>,
}

/// `[[geostatic.surcharge]]`: a uniform downward pressure on the top boundary over `range`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SurchargeSection {
    /// x range on the top boundary, m.
    pub range: [f64; 2],
    /// Pressure, Pa (downward positive).
    pub pressure: f64,
}

fn default_local() -> f64 {
    0.8
}
fn default_ratio() -> f64 {
    1e-5
}
fn default_max_steps() -> u64 {
    200_000
}

impl Default for GeostaticSection {
    fn default() -> Self {
        GeostaticSection {
            enabled: None,
            local_damping: default_local(),
            ratio: default_ratio(),
            max_steps: default_max_steps(),
            surcharge: Vec::new(),
        }
    }
}

/// `[damping]`: Rayleigh damping of the dynamic stage, paper Eq. (11)-(13).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DampingSection {
    /// Critical damping ratio at `frequency`. Default 0: no damping unless asked
    /// (the paper: 0.03).
    #[serde(default)]
    pub ratio: f64,
    /// Centre frequency, Hz (the paper: 11 Hz). Required when `ratio` > 0.
    pub frequency: Option<f64>,
}

/// `[boundaries]`: one kind per side: "free", "fixed", "roller" or "viscous".
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySection {
    /// Base. Default "viscous" (the paper's bottom).
    #[serde(default = "default_viscous")]
    pub bottom: String,
    /// Left side. Default "viscous" (the issue puts the viscous-spring boundary on the sides too).
    #[serde(default = "default_viscous")]
    pub left: String,
    /// Right side. Default "viscous".
    #[serde(default = "default_viscous")]
    pub right: String,
    /// Top. Default "free" (the surface the ballast rests on).
    #[serde(default = "default_free")]
    pub top: String,
    /// alpha_N of Eq. (9). Default 1.33 (Liu and Li 2005, recommended 2D value).
    #[serde(default = "default_an")]
    pub alpha_n: f64,
    /// alpha_T of Eq. (10). Default 0.67 (Liu and Li 2005).
    #[serde(default = "default_at")]
    pub alpha_t: f64,
    /// R of Eq. (9)-(10), the distance from the wave source to the boundary, m. Default: the block
    /// height for the base and half the width for the sides (a source at the top centre).
    pub source_distance: Option<f64>,
}

fn default_viscous() -> String {
    "viscous".into()
}
fn default_free() -> String {
    "free".into()
}
fn default_an() -> f64 {
    1.33
}
fn default_at() -> f64 {
    0.67
}

impl Default for BoundarySection {
    fn default() -> Self {
        BoundarySection {
            bottom: default_viscous(),
            left: default_viscous(),
            right: default_viscous(),
            top: default_free(),
            alpha_n: default_an(),
            alpha_t: default_at(),
            source_distance: None,
        }
    }
}

/// `[[loads]]`: "point" (a force at the grid point nearest `at`) or "traction" (a stress on part of
/// a boundary group, distributed by tributary length), scaled by a time function.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSection {
    /// "point" or "traction".
    pub kind: String,
    /// Point loads: position, m.
    pub at: Option<[f64; 2]>,
    /// Point loads: force, N per metre out of plane.
    pub force: Option<[f64; 2]>,
    /// Tractions: boundary group. Default "top".
    pub group: Option<String>,
    /// Tractions: range of x (top, bottom) or y (sides), m.
    pub range: Option<[f64; 2]>,
    /// Tractions: traction vector, Pa.
    pub traction: Option<[f64; 2]>,
    /// Time function. Default constant.
    #[serde(default)]
    pub time: TimeSection,
}

/// `time = { shape = "ricker", f0 = 25.0, t0 = 0.048 }`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// "constant" (default), "step", "ramp", "half_sine" or "ricker".
    #[serde(default = "default_shape")]
    pub shape: String,
    /// step: start time, s.
    pub start: Option<f64>,
    /// ramp, half_sine: duration, s.
    pub duration: Option<f64>,
    /// ricker: centre frequency, Hz.
    pub f0: Option<f64>,
    /// ricker: time of the peak, s. Default 1.2 / f0 (the wavelet starts near zero).
    pub t0: Option<f64>,
}

fn default_shape() -> String {
    "constant".into()
}

impl Default for TimeSection {
    fn default() -> Self {
        TimeSection {
            shape: default_shape(),
            start: None,
            duration: None,
            f0: None,
            t0: None,
        }
    }
}

/// `[[probes]]`: displacement, velocity, acceleration of the grid point nearest `at`, and the
/// stress of the zone that contains `at`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSection {
    /// Probe name (channel prefix).
    pub name: String,
    /// Position, m, inside the block.
    pub at: [f64; 2],
}

/// `[[lines]]`: `n` points x_k = from + k (to - from) / (n - 1), k = 0..n-1 (one point, `from`,
/// when n = 1); history channel `<name>.<kkk>.syy` (Pa, tension positive, k zero-padded to 3
/// digits) of the zone containing each point.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LineSection {
    /// Channel prefix.
    pub name: String,
    /// First point, m.
    pub from: [f64; 2],
    /// Last point, m.
    pub to: [f64; 2],
    /// Number of points, 1..=1000.
    pub n: usize,
}

/// A resolved line: its name and the zone of each point.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Name.
    pub name: String,
    /// Zone containing point k.
    pub zones: Vec<u32>,
}

impl LineSection {
    /// Point k of the line.
    pub fn point(&self, k: usize) -> [f64; 2] {
        if self.n <= 1 {
            return self.from;
        }
        let s = k as f64 / (self.n - 1) as f64;
        [
            self.from[0] + s * (self.to[0] - self.from[0]),
            self.from[1] + s * (self.to[1] - self.from[1]),
        ]
    }
}

/// `[output]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Output folder. Default "out/NAME".
    pub dir: Option<String>,
    /// Interval between history samples, s. Default: every step.
    pub history_interval: Option<f64>,
    /// Interval between snapshots, s. Default 0 (none).
    #[serde(default)]
    pub snapshot_interval: f64,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            dir: None,
            history_interval: None,
            snapshot_interval: 0.0,
        }
    }
}

/// Boundary kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundaryKind {
    /// No condition.
    Free,
    /// Both components fixed.
    Fixed,
    /// Normal component fixed.
    Roller,
    /// Liu and Li's viscous-spring boundary (fixed or roller during the geostatic stage).
    Viscous,
}

fn boundary_kind(path: &str, s: &str) -> Result<BoundaryKind, FdmError> {
    Ok(match s {
        "free" => BoundaryKind::Free,
        "fixed" => BoundaryKind::Fixed,
        "roller" => BoundaryKind::Roller,
        "viscous" => BoundaryKind::Viscous,
        _ => {
            return Err(err(
                path,
                format!("unknown boundary kind {s:?} (known: free, fixed, roller, viscous)"),
            ))
        }
    })
}

/// A probe resolved to a grid point and a zone.
#[derive(Clone, Debug)]
pub struct Probe {
    /// Name.
    pub name: String,
    /// Nearest grid point.
    pub gp: u32,
    /// Zone containing the position.
    pub zone: u32,
}

/// A validated scenario, ready to build.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The scenario as read.
    pub scenario: Scenario,
    /// Strain mode.
    pub mode: StrainMode,
    /// Boundary kinds: bottom, left, right, top.
    pub sides: [BoundaryKind; 4],
    /// Resolved materials.
    pub materials: Vec<Material>,
    /// Resolved layers.
    pub layers: Vec<LayerSpec>,
    /// Zone columns.
    pub nx: usize,
    /// Loads as (kind, time function) in the scenario order.
    pub loads: Vec<TimeFn>,
}

fn positive(path: &str, v: f64) -> Result<(), FdmError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(err(path, format!("must be a positive number, got {v}")));
    }
    Ok(())
}

fn non_negative(path: &str, v: f64) -> Result<(), FdmError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(err(path, format!("must be >= 0, got {v}")));
    }
    Ok(())
}

fn divides(path: &str, total: f64, size: f64) -> Result<usize, FdmError> {
    let n = total / size;
    let r = n.round();
    if r < 1.0 || (n - r).abs() > 1e-6 * r.max(1.0) {
        return Err(err(
            path,
            format!(
                "zone size {size} m does not divide {total} m into a whole number of zones ({n})"
            ),
        ));
    }
    Ok(r as usize)
}

impl Scenario {
    /// Parses TOML text (unknown keys are errors).
    pub fn from_toml(text: &str) -> Result<Scenario, FdmError> {
        toml::from_str(text).map_err(|e| FdmError::Parse(e.to_string()))
    }

    /// Reads and parses a file.
    pub fn read(path: &std::path::Path) -> Result<Scenario, FdmError> {
        let text = std::fs::read_to_string(path).map_err(|e| FdmError::Io {
            path: path.display().to_string(),
            err: e,
        })?;
        Scenario::from_toml(&text)
    }

    /// Checks every value; returns the resolved pieces (everything but the time step, which needs
    /// the built model: see [`Checked::build`]).
    pub fn check(self) -> Result<Checked, FdmError> {
        let m = &self.mesh;
        let nx = check_mesh(m)?;
        let materials = check_materials(&self.materials)?;
        let layers = check_layers(&self.layers, &self.materials, m)?;
        let height: f64 = layers.iter().map(|l| l.thickness).sum();
        let mode = check_solver(&self.solver)?;
        if !(self.gravity.g[0].is_finite() && self.gravity.g[1].is_finite()) {
            return Err(err("gravity.g", "must be finite"));
        }
        check_geostatic(&self.geostatic, m)?;
        check_damping(&self.damping)?;
        let sides = check_boundaries(&self.boundaries)?;
        let extent = Extent::of(m, height);
        let loads = check_loads(&self.loads, &extent)?;
        check_probes_and_lines(&self.probes, &self.lines, &extent)?;
        if let Some(h) = self.output.history_interval {
            positive("output.history_interval", h)?;
        }
        non_negative("output.snapshot_interval", self.output.snapshot_interval)?;
        Ok(Checked {
            scenario: self,
            mode,
            sides,
            materials,
            layers,
            nx,
            loads,
        })
    }
}

/// `[mesh]`: the width, the origin and the zone count across (from `zones_x` or
/// `zone_size_x`).
fn check_mesh(m: &MeshSection) -> Result<usize, FdmError> {
    positive("mesh.width", m.width)?;
    if !(m.origin[0].is_finite() && m.origin[1].is_finite()) {
        return Err(err("mesh.origin", "must be finite"));
    }
    let nx = match (m.zones_x, m.zone_size_x) {
        (Some(n), None) => {
            if n == 0 {
                return Err(err("mesh.zones_x", "must be at least 1"));
            }
            n
        }
        (None, Some(s)) => {
            positive("mesh.zone_size_x", s)?;
            divides("mesh.zone_size_x", m.width, s)?
        }
        (Some(_), Some(_)) => return Err(err("mesh", "give zones_x or zone_size_x, not both")),
        (None, None) => return Err(err("mesh", "missing zones_x (or zone_size_x)")),
    };
    if let Some(s) = m.zone_size_y {
        positive("mesh.zone_size_y", s)?;
    }
    Ok(nx)
}

/// `[[materials]]`: unique names, then each material's elastic constants, plastic model and
/// modulus law.
fn check_materials(sections: &[MaterialSection]) -> Result<Vec<Material>, FdmError> {
    if sections.is_empty() {
        return Err(err("materials", "at least one material is needed"));
    }
    let mut names = BTreeSet::new();
    let mut materials = Vec::new();
    for (i, ms) in sections.iter().enumerate() {
        let p = |k: &str| format!("materials[{i}].{k}");
        if !names.insert(ms.name.clone()) {
            return Err(err(
                p("name"),
                format!("duplicate material name {:?}", ms.name),
            ));
        }
        materials.push(check_material(i, ms)?);
    }
    Ok(materials)
}

/// One `[[materials]]` entry (`materials[i]`).
fn check_material(i: usize, ms: &MaterialSection) -> Result<Material, FdmError> {
    let p = |k: &str| format!("materials[{i}].{k}");
    positive(&p("density"), ms.density)?;
    positive(&p("young"), ms.young)?;
    if !(ms.poisson > -1.0 && ms.poisson < 0.5) {
        return Err(err(
            p("poisson"),
            format!("must satisfy -1 < nu < 0.5, got {}", ms.poisson),
        ));
    }
    let plastic = match ms.model.as_str() {
        "elastic" => {
            for (k, v) in [
                ("cohesion", ms.cohesion),
                ("friction", ms.friction),
                ("tension", ms.tension),
            ] {
                if v.is_some() {
                    return Err(err(p(k), "only for model = \"mohr_coulomb\""));
                }
            }
            None
        }
        "mohr_coulomb" => {
            let c = ms
                .cohesion
                .ok_or_else(|| err(p("cohesion"), "required for mohr_coulomb (Pa)"))?;
            non_negative(&p("cohesion"), c)?;
            let phi = ms
                .friction
                .ok_or_else(|| err(p("friction"), "required for mohr_coulomb (degrees)"))?;
            if !(0.0..90.0).contains(&phi) {
                return Err(err(
                    p("friction"),
                    format!("must be in [0, 90) degrees, got {phi}"),
                ));
            }
            if !(0.0..=phi).contains(&ms.dilation) {
                return Err(err(
                    p("dilation"),
                    format!(
                        "must be in [0, friction = {phi}] degrees, got {}",
                        ms.dilation
                    ),
                ));
            }
            let t = ms.tension.unwrap_or(f64::INFINITY);
            if t.is_nan() || t < 0.0 {
                return Err(err(p("tension"), format!("must be >= 0, got {t}")));
            }
            if c == 0.0 && phi == 0.0 {
                return Err(err(
                    p("cohesion"),
                    "cohesion and friction cannot both be zero",
                ));
            }
            Some(MohrCoulomb::new(c, phi, ms.dilation, t))
        }
        other => {
            return Err(err(
                p("model"),
                format!("unknown model {other:?} (known: elastic, mohr_coulomb)"),
            ))
        }
    };
    let modulus_law = match &ms.modulus_law {
        None => None,
        Some(l) => {
            positive(&p("modulus_law.e_top"), l.e_top)?;
            if !(l.n.is_finite() && (0.0..=2.0).contains(&l.n)) {
                return Err(err(
                    p("modulus_law.n"),
                    format!("must be in [0, 2], got {}", l.n),
                ));
            }
            positive(&p("modulus_law.p0"), l.p0)?;
            positive(&p("modulus_law.p_min"), l.p_min)?;
            Some(PressurePower {
                e_top: l.e_top,
                n: l.n,
                p0: l.p0,
                p_min: l.p_min,
            })
        }
    };
    Ok(Material {
        name: ms.name.clone(),
        density: ms.density,
        elastic: Elastic::from_young(ms.young, ms.poisson),
        poisson: ms.poisson,
        plastic,
        modulus_law,
    })
}

/// `[[layers]]`: thickness, material and zone rows of each layer, top down.
fn check_layers(
    sections: &[LayerSection],
    materials: &[MaterialSection],
    m: &MeshSection,
) -> Result<Vec<LayerSpec>, FdmError> {
    if sections.is_empty() {
        return Err(err("layers", "at least one layer is needed"));
    }
    let mut layers = Vec::new();
    for (i, l) in sections.iter().enumerate() {
        let p = |k: &str| format!("layers[{i}].{k}");
        positive(&p("thickness"), l.thickness)?;
        let mi = materials
            .iter()
            .position(|m| m.name == l.material)
            .ok_or_else(|| err(p("material"), format!("no material named {:?}", l.material)))?;
        let rows = match (l.zones, m.zone_size_y) {
            (Some(0), _) => return Err(err(p("zones"), "must be at least 1")),
            (Some(n), _) => n,
            (None, Some(s)) => divides(&p("thickness"), l.thickness, s)?,
            (None, None) => {
                return Err(err(
                    p("zones"),
                    "missing: give layers[].zones or mesh.zone_size_y",
                ))
            }
        };
        layers.push(LayerSpec {
            name: l.name.clone(),
            thickness: l.thickness,
            rows,
            material: mi,
        });
    }
    Ok(layers)
}

/// `[solver]`: the strain mode, the step and its safety factor, the duration.
fn check_solver(s: &SolverSection) -> Result<StrainMode, FdmError> {
    let mode = match s.mode.as_str() {
        "large" => StrainMode::Large,
        "small" => StrainMode::Small,
        o => {
            return Err(err(
                "solver.mode",
                format!("unknown mode {o:?} (known: large, small)"),
            ))
        }
    };
    if let Some(dt) = s.dt {
        positive("solver.dt", dt)?;
    }
    if !(s.safety > 0.0 && s.safety <= 1.0) {
        return Err(err(
            "solver.safety",
            format!("must be in (0, 1], got {}", s.safety),
        ));
    }
    non_negative("solver.duration", s.duration)?;
    Ok(mode)
}

/// `[geostatic]`: the settling run and its surcharges over the top.
fn check_geostatic(gs: &GeostaticSection, m: &MeshSection) -> Result<(), FdmError> {
    if !(0.0..1.0).contains(&gs.local_damping) {
        return Err(err(
            "geostatic.local_damping",
            format!("must be in [0, 1), got {}", gs.local_damping),
        ));
    }
    positive("geostatic.ratio", gs.ratio)?;
    if gs.max_steps == 0 {
        return Err(err("geostatic.max_steps", "must be at least 1"));
    }
    for (i, sc) in gs.surcharge.iter().enumerate() {
        let p = |k: &str| format!("geostatic.surcharge[{i}].{k}");
        if !(sc.pressure.is_finite() && sc.pressure >= 0.0) {
            return Err(err(
                p("pressure"),
                format!(
                    "must be finite and >= 0 (Pa, downward), got {}",
                    sc.pressure
                ),
            ));
        }
        let [a, b] = sc.range;
        let (x0, x1) = (m.origin[0], m.origin[0] + m.width);
        if !(a.is_finite() && b.is_finite() && a < b && a < x1 && b > x0) {
            return Err(err(
                p("range"),
                format!("[{a}, {b}] must be increasing and overlap the top [{x0}, {x1}] (m)"),
            ));
        }
    }
    Ok(())
}

/// `[damping]`: the Rayleigh ratio and its frequency.
fn check_damping(d: &DampingSection) -> Result<(), FdmError> {
    if !(d.ratio.is_finite() && (0.0..1.0).contains(&d.ratio)) {
        return Err(err(
            "damping.ratio",
            format!("must be in [0, 1), got {}", d.ratio),
        ));
    }
    if d.ratio > 0.0 {
        let f = d
            .frequency
            .ok_or_else(|| err("damping.frequency", "required when damping.ratio > 0 (Hz)"))?;
        positive("damping.frequency", f)?;
    }
    Ok(())
}

/// `[boundaries]`: the kind of each side and the viscous boundary's coefficients.
fn check_boundaries(b: &BoundarySection) -> Result<[BoundaryKind; 4], FdmError> {
    let sides = [
        boundary_kind("boundaries.bottom", &b.bottom)?,
        boundary_kind("boundaries.left", &b.left)?,
        boundary_kind("boundaries.right", &b.right)?,
        boundary_kind("boundaries.top", &b.top)?,
    ];
    positive("boundaries.alpha_n", b.alpha_n)?;
    positive("boundaries.alpha_t", b.alpha_t)?;
    if let Some(r) = b.source_distance {
        positive("boundaries.source_distance", r)?;
    }
    Ok(sides)
}

/// `[[loads]]`: where each load acts and its time function.
fn check_loads(sections: &[LoadSection], extent: &Extent) -> Result<Vec<TimeFn>, FdmError> {
    let bounds = extent.bounds;
    let mut loads = Vec::new();
    for (i, l) in sections.iter().enumerate() {
        let p = |k: &str| format!("loads[{i}].{k}");
        match l.kind.as_str() {
            "point" => {
                let at =
                    l.at.ok_or_else(|| err(p("at"), "required for a point load ([x, y], m)"))?;
                if !extent.contains(at) {
                    return Err(err(
                        p("at"),
                        format!("{at:?} is outside the mesh {bounds:?}"),
                    ));
                }
                let f = l
                    .force
                    .ok_or_else(|| err(p("force"), "required for a point load ([fx, fy], N/m)"))?;
                if !(f[0].is_finite() && f[1].is_finite()) {
                    return Err(err(p("force"), "must be finite"));
                }
            }
            "traction" => {
                let g = l.group.clone().unwrap_or_else(|| "top".into());
                if !["top", "bottom", "left", "right"].contains(&g.as_str()) {
                    return Err(err(
                        p("group"),
                        format!("unknown boundary group {g:?} (known: top, bottom, left, right)"),
                    ));
                }
                let r = l
                    .range
                    .ok_or_else(|| err(p("range"), "required for a traction ([from, to], m)"))?;
                if r[0] >= r[1] || r[0].is_nan() || r[1].is_nan() {
                    return Err(err(p("range"), format!("must have from < to, got {r:?}")));
                }
                let t = l
                    .traction
                    .ok_or_else(|| err(p("traction"), "required for a traction ([tx, ty], Pa)"))?;
                if !(t[0].is_finite() && t[1].is_finite()) {
                    return Err(err(p("traction"), "must be finite"));
                }
            }
            o => {
                return Err(err(
                    p("kind"),
                    format!("unknown load kind {o:?} (known: point, traction)"),
                ))
            }
        }
        loads.push(time_fn(&p("time"), &l.time)?);
    }
    Ok(loads)
}

/// `[[probes]]` and `[[lines]]`: unique names (shared between the two) and points inside the
/// mesh.
fn check_probes_and_lines(
    probes: &[ProbeSection],
    lines: &[LineSection],
    extent: &Extent,
) -> Result<(), FdmError> {
    let bounds = extent.bounds;
    let mut pn = BTreeSet::new();
    for (i, pr) in probes.iter().enumerate() {
        if pr.name.is_empty() || pr.name.contains('/') || pr.name.contains('\n') {
            return Err(err(
                format!("probes[{i}].name"),
                "must be non-empty, without '/'",
            ));
        }
        if !pn.insert(pr.name.clone()) {
            return Err(err(
                format!("probes[{i}].name"),
                format!("duplicate probe name {:?}", pr.name),
            ));
        }
        if !extent.contains(pr.at) {
            return Err(err(
                format!("probes[{i}].at"),
                format!("{:?} is outside the mesh {bounds:?}", pr.at),
            ));
        }
    }
    // lines
    for (i, l) in lines.iter().enumerate() {
        if l.name.is_empty() || l.name.contains(['/', '\n', '.']) {
            return Err(err(
                format!("lines[{i}].name"),
                format!("{:?}: must be non-empty, without '/' or '.'", l.name),
            ));
        }
        if !pn.insert(l.name.clone()) {
            return Err(err(
                format!("lines[{i}].name"),
                format!("duplicate probe or line name {:?}", l.name),
            ));
        }
        if l.n == 0 || l.n > 1000 {
            return Err(err(
                format!("lines[{i}].n"),
                format!("{}: allowed 1..=1000", l.n),
            ));
        }
        for (key, p) in [("from", l.from), ("to", l.to)] {
            if !extent.contains(p) {
                return Err(err(
                    format!("lines[{i}].{key}"),
                    format!("{p:?} is outside the mesh {bounds:?}"),
                ));
            }
        }
    }
    Ok(())
}

/// The mesh's box [x0, y0, x1, y1] (m) and the tolerance of the inside test.
struct Extent {
    bounds: [f64; 4],
    eps: f64,
}

impl Extent {
    fn of(m: &MeshSection, height: f64) -> Extent {
        Extent {
            bounds: [
                m.origin[0],
                m.origin[1],
                m.origin[0] + m.width,
                m.origin[1] + height,
            ],
            eps: 1e-9 * (m.width + height),
        }
    }

    fn contains(&self, p: [f64; 2]) -> bool {
        let (b, eps) = (&self.bounds, self.eps);
        p[0] >= b[0] - eps && p[0] <= b[2] + eps && p[1] >= b[1] - eps && p[1] <= b[3] + eps
    }
}

fn time_fn(path: &str, t: &TimeSection) -> Result<TimeFn, FdmError> {
    let need = |k: &str, v: Option<f64>| -> Result<f64, FdmError> {
        let v = v.ok_or_else(|| {
            err(
                format!("{path}.{k}"),
                format!("required for shape {:?}", t.shape),
            )
        })?;
        if !v.is_finite() {
            return Err(err(format!("{path}.{k}"), "must be finite"));
        }
        Ok(v)
    };
    Ok(match t.shape.as_str() {
        "constant" => TimeFn::Constant,
        "step" => TimeFn::Step {
            start: need("start", t.start)?,
        },
        "ramp" => {
            let d = need("duration", t.duration)?;
            positive(&format!("{path}.duration"), d)?;
            TimeFn::Ramp { duration: d }
        }
        "half_sine" => {
            let d = need("duration", t.duration)?;
            positive(&format!("{path}.duration"), d)?;
            TimeFn::HalfSine { duration: d }
        }
        "ricker" => {
            let f0 = need("f0", t.f0)?;
            positive(&format!("{path}.f0"), f0)?;
            TimeFn::Ricker {
                f0,
                t0: t.t0.unwrap_or(1.2 / f0),
            }
        }
        o => {
            return Err(err(
                format!("{path}.shape"),
                format!("unknown shape {o:?} (known: constant, step, ramp, half_sine, ricker)"),
            ))
        }
    })
}

impl Checked {
    /// The grid of the scenario.
    pub fn grid(&self) -> Grid {
        Grid::layered(
            self.scenario.mesh.origin,
            self.scenario.mesh.width,
            self.nx,
            &self.layers,
        )
    }

    /// The model at rest (no boundary conditions yet: [`crate::run`] applies them per stage).
    pub fn model(&self) -> Model {
        let mut m = Model::new(self.grid(), self.materials.clone());
        m.mode = self.mode;
        m.gravity = self.scenario.gravity.g;
        m
    }

    /// Lines resolved on the grid (the zone of every point).
    pub fn lines(&self, grid: &Grid) -> Result<Vec<Line>, FdmError> {
        self.scenario
            .lines
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let zones = (0..l.n)
                    .map(|k| {
                        let p = l.point(k);
                        grid.zone_containing(p).map(|z| z.0).ok_or_else(|| {
                            err(
                                format!("lines[{i}]"),
                                format!("point {k} {p:?} is outside the mesh"),
                            )
                        })
                    })
                    .collect::<Result<Vec<u32>, FdmError>>()?;
                Ok(Line {
                    name: l.name.clone(),
                    zones,
                })
            })
            .collect()
    }

    /// Probes resolved on the grid.
    pub fn probes(&self, grid: &Grid) -> Result<Vec<Probe>, FdmError> {
        self.scenario
            .probes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let zone = grid.zone_containing(p.at).ok_or_else(|| {
                    err(
                        format!("probes[{i}].at"),
                        format!("{:?} is outside the mesh", p.at),
                    )
                })?;
                Ok(Probe {
                    name: p.name.clone(),
                    gp: grid.nearest_gp(p.at),
                    zone: zone.0,
                })
            })
            .collect()
    }
}

/// Mean pressure at the top of `layer` in the closed-form geostatic state of a laterally
/// constrained elastic stack: sigma_v = g sum(rho h) above, sigma_h = K0 sigma_v with
/// K0 = nu / (1 - nu), sigma_zz = nu (sigma_h + sigma_v), p = (sigma_v + sigma_h + sigma_zz) / 3,
/// with nu of the layer itself. E0 of Eq. (8) is chosen from it so that E = e_top there.
pub fn geostatic_p_top(layers: &[LayerSpec], mats: &[Material], layer: usize, g: f64) -> f64 {
    let sv: f64 = layers[..layer]
        .iter()
        .map(|l| mats[l.material].density * g * l.thickness)
        .sum();
    let nu = mats[layers[layer].material].poisson;
    let k0 = nu / (1.0 - nu);
    sv * (1.0 + k0) * (1.0 + nu) / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
        [mesh]
        width = 2.0
        zones_x = 4
        zone_size_y = 0.5
        [[materials]]
        name = "soil"
        density = 2000.0
        young = 100e6
        poisson = 0.25
        [[layers]]
        name = "soil"
        thickness = 2.0
        material = "soil"
    "#;

    fn check_err(extra: &str, needle: &str) {
        let text = format!("{BASE}\n{extra}");
        let e = Scenario::from_toml(&text)
            .and_then(|s| s.check())
            .err()
            .unwrap_or_else(|| panic!("no error for {extra}"));
        let msg = e.to_string();
        assert!(msg.contains(needle), "{msg:?} does not name {needle:?}");
    }

    #[test]
    fn base_is_valid() {
        let c = Scenario::from_toml(BASE).unwrap().check().unwrap();
        assert_eq!(c.nx, 4);
        assert_eq!(c.layers[0].rows, 4);
        assert_eq!(c.mode, StrainMode::Large);
    }

    #[test]
    fn bad_values_are_named() {
        check_err("[solver]\nbogus = 1", "bogus");
        check_err("[[probes]]\nname = \"p\"\nat = [5.0, 1.0]", "probes[0].at");
        check_err("[solver]\ndt = -1.0", "solver.dt");
        check_err("[boundaries]\nbottom = \"sticky\"", "boundaries.bottom");
        check_err("[damping]\nratio = 0.03", "damping.frequency");
        check_err("[[loads]]\nkind = \"point\"\nat = [1.0, 2.0]\nforce = [0.0, -1.0]\ntime = { shape = \"ricker\" }", "loads[0].time.f0");
    }

    #[test]
    fn poisson_and_modulus_are_checked() {
        let t = BASE.replace("poisson = 0.25", "poisson = 0.5");
        let e = Scenario::from_toml(&t)
            .unwrap()
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("materials[0].poisson"), "{e}");
        let t = BASE.replace("young = 100e6", "young = -5.0");
        let e = Scenario::from_toml(&t)
            .unwrap()
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("materials[0].young"), "{e}");
        let t = BASE.replace("zone_size_y = 0.5", "zone_size_y = 0.3");
        let e = Scenario::from_toml(&t)
            .unwrap()
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("layers[0].thickness"), "{e}");
    }
}
