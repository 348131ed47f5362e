//! Scenario files (TOML) for standalone runs: schema, validation with key paths, and the
//! builder that turns a scenario into a [`DemWorld`], [`StepParams`] and moving loads.
//!
//! Every struct has `deny_unknown_fields`; every range error names its key path
//! (`materials[1].density`), the value and the allowed range. The structs serialise back to
//! TOML that parses to the same value (empty lists and unset options left out): `track build`
//! writes a coupled file's `[dem]` that way.

use crate::loads::{MovingLoad, Wheel};
use crate::measure::Circle;
use crate::pipeline::StepParams;
use crate::rail::rail;
use crate::rail::RAIL_RADIUS;
use crate::rng::splitmix;
use crate::sleeper::stacked_rows;
use crate::world::{
    in_range, non_negative, positive, BondKind, DemWorld, Material, Motion, PairProps, WallMotion,
    NONE,
};

use crate::DemError;
use serde::{Deserialize, Serialize};

fn d_damp() -> f64 {
    0.05
}
fn d_one() -> f64 {
    1.0
}
fn d_skin() -> f64 {
    1e-3
}
fn d_gravity() -> [f64; 2] {
    [0.0, -9.81]
}
fn d_alpha() -> f64 {
    0.5
}

/// `[run]`: time stepping and outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Time step (s); must not exceed the stable limit.
    pub dt: f64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Gravity (m/s2); default [0, -9.81].
    #[serde(default = "d_gravity")]
    pub gravity: [f64; 2],
    /// PFC local damping alpha (0 = off; 0.7 is PFC's default for quasi-static work).
    #[serde(default)]
    pub local_damping: f64,
    /// Verlet skin (m), default 1 mm (a fifth of the ballast disk diameter is plenty).
    #[serde(default = "d_skin")]
    pub skin: f64,
    /// Output folder (histories.h5, snapshots).
    pub output_dir: String,
    /// Steps between history rows (0 = no history).
    #[serde(default)]
    pub history_every: u64,
    /// Steps between snapshots (0 = none).
    #[serde(default)]
    pub snapshot_every: u64,
    /// Bodies whose centre falls below this y (m) are held there (they left the model through
    /// a gap; `StepParams::freeze_below`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub freeze_below: Option<f64>,
}

/// `[[materials]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// Name referred to by groups.
    pub name: String,
    /// kg/m3.
    pub density: f64,
    /// Contact normal stiffness (N/m).
    pub kn: f64,
    /// Contact shear stiffness (N/m).
    pub ks: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Normal damping ratio (paper 0.05).
    #[serde(default = "d_damp")]
    pub damping_normal: f64,
    /// Shear damping ratio (paper 0.05).
    #[serde(default = "d_damp")]
    pub damping_shear: f64,
}

/// `[[walls]]`: a segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSection {
    /// Name (history channel `wall_<name>_fx`, ...).
    pub name: String,
    /// First end point (m).
    pub from: [f64; 2],
    /// Second end point (m). Disks on the left of from -> to... either side touches.
    pub to: [f64; 2],
    /// N/m.
    pub kn: f64,
    /// N/m.
    pub ks: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Normal damping ratio.
    #[serde(default = "d_damp")]
    pub damping_normal: f64,
    /// Shear damping ratio.
    #[serde(default = "d_damp")]
    pub damping_shear: f64,
    /// "fixed", "velocity", "servo" or "external".
    #[serde(default = "d_fixed")]
    pub motion: String,
    /// Velocity for "velocity" (m/s).
    #[serde(default)]
    pub velocity: [f64; 2],
    /// Target compressive stress for "servo" (Pa).
    #[serde(default)]
    pub servo_stress: f64,
    /// Unit direction of servo motion into the material.
    #[serde(default)]
    pub servo_direction: [f64; 2],
    /// Out-of-plane thickness for the servo area (m).
    #[serde(default = "d_one")]
    pub thickness: f64,
    /// Servo relaxation factor (0, 1).
    #[serde(default = "d_alpha")]
    pub servo_alpha: f64,
    /// Servo speed limit (m/s).
    #[serde(default = "d_one")]
    pub servo_max_speed: f64,
}

fn d_fixed() -> String {
    "fixed".into()
}

/// `[[lattices]]`: a block of lone disks on a square lattice with seeded random radii.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSection {
    /// Material name.
    pub material: String,
    /// Group thickness (m).
    pub thickness: f64,
    /// Centre of the first disk (m).
    pub origin: [f64; 2],
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Lattice spacing (m), at least twice the largest radius.
    pub spacing: f64,
    /// Smallest radius (m).
    pub radius_min: f64,
    /// Largest radius (m).
    pub radius_max: f64,
    /// Seed of the radii.
    #[serde(default)]
    pub seed: u64,
}

/// `[[clumps]]`: a rigid clump, from listed disks or the type III sleeper preset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClumpSection {
    /// Name (history channels `<name>_vx`, ...).
    pub name: String,
    /// Material name.
    pub material: String,
    /// Group thickness (m).
    pub thickness: f64,
    /// Member disks [x, y, r] (m); or leave empty and give `preset`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub disks: Vec<[f64; 3]>,
    /// "sleeper": the 548-disk type III sleeper with its bottom centre at `position`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Preset position (m).
    #[serde(default)]
    pub position: [f64; 2],
    /// "free", "fixed" or "pinned".
    #[serde(default = "d_free")]
    pub motion: String,
}

fn d_free() -> String {
    "free".into()
}

/// `[[clusters]]`: a bonded ballast stone (contact bonds between touching disks).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClusterSection {
    /// Material name.
    pub material: String,
    /// Group thickness (m).
    pub thickness: f64,
    /// Disks [x, y, r] (m).
    pub disks: Vec<[f64; 3]>,
    /// Contact bond tensile strength (N) (paper 1e10).
    pub normal_strength: f64,
    /// Contact bond shear strength (N).
    pub shear_strength: f64,
}

/// `[rail]`: the paper's parallel-bonded rail (Table 3), `n` disks of 75 mm from `x0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RailSection {
    /// Number of disks (paper 169).
    pub n: usize,
    /// Centre of the first disk (m).
    pub x0: f64,
    /// Height of the disk centres (m).
    #[serde(default)]
    pub y: f64,
    /// Disk indices (0 = first) held in translation, free to rotate.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pinned: Vec<usize>,
    /// Coupled runs: history channels `rail_m.<k>` (N m, positive sagging) of the parallel
    /// bond between rail disks k and k+1.
    #[serde(default)]
    pub record_moments: bool,
}

/// `[[point_loads]]`: a constant force on a clump (by name) or a rail disk (by index).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointLoadSection {
    /// Clump name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clump: Option<String>,
    /// Rail disk index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rail_disk: Option<usize>,
    /// Force (N).
    pub force: [f64; 2],
}

/// `[[wheels]]` of `[moving_load]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelSection {
    /// Distance behind the first wheel (m).
    pub offset: f64,
    /// Times (s).
    pub times: Vec<f64>,
    /// Downward forces (N).
    pub forces: Vec<f64>,
}

/// `[moving_load]`: wheels along the rail (paper 2.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingLoadSection {
    /// First wheel position at t = 0 (m).
    pub x0: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// Wheels.
    pub wheels: Vec<WheelSection>,
}

/// `[[circles]]`: measurement circles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleSection {
    /// Name (channels `<name>_porosity`, `<name>_sxx`, ...).
    pub name: String,
    /// Centre (m).
    pub centre: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Thickness for the stress (m).
    #[serde(default = "d_one")]
    pub thickness: f64,
}

/// `[[fasteners]]`: one fastener disk on a sleeper clump under a rail disk (paper 2.1.2,
/// Table 3): centred at the rail disk's x, touching the clump's top (y = max over the clump's
/// disks of y + r, plus `radius`), part of the clump (its mass with its own density and
/// thickness), and contact-bonded to the rail disk with stiffnesses `kn`, `ks` (used as the
/// pair's own contact stiffnesses, not combined with the rail's) and strength `strength`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastenerSection {
    /// Sleeper clump name.
    pub clump: String,
    /// Index of the rail disk above it.
    pub rail_disk: usize,
    /// Radius (m), paper 0.02.
    #[serde(default = "d_f_radius")]
    pub radius: f64,
    /// Density (kg/m3), paper 3184 (about 4 kg).
    #[serde(default = "d_f_density")]
    pub density: f64,
    /// Normal stiffness of the fastener-rail contact (N/m), paper 1.2e8.
    #[serde(default = "d_f_k")]
    pub kn: f64,
    /// Shear stiffness (N/m), paper 1.2e8.
    #[serde(default = "d_f_k")]
    pub ks: f64,
    /// Bond strength, tensile and shear (N), paper 1e10.
    #[serde(default = "d_f_strength")]
    pub strength: f64,
    /// Out-of-plane thickness of the fastener disk (m).
    pub thickness: f64,
    /// Damping ratio of the fastener-rail contact (normal and shear), default 0.05 like the
    /// ballast contacts (the paper gives none for the fastener).
    #[serde(default = "d_damp")]
    pub damping: f64,
}

fn d_f_radius() -> f64 {
    0.02
}
fn d_f_density() -> f64 {
    3184.0
}
fn d_f_k() -> f64 {
    1.2e8
}
fn d_f_strength() -> f64 {
    1e10
}

/// `[[springs]]`: a vertical spring-dashpot from a rail disk to the fixed ground at the disk's
/// initial height, F_y = -k (y - y0) - c v_y (pulls and pushes): the rail's support beyond the
/// ballast bed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringSection {
    /// Rail disk index.
    pub rail_disk: usize,
    /// Stiffness (N/m).
    pub k: f64,
    /// Dashpot (N s/m).
    #[serde(default)]
    pub c: f64,
    /// Width (m) of the coupling interface the spring stands on, centred under the disk: in a
    /// coupled run its ground end moves with the subgrade surface there and the surface takes
    /// its force. 0 (default), and in a DEM run alone: the fixed ground.
    #[serde(default)]
    pub footprint: f64,
}

/// `[[sensors]]`: a body whose motion is recorded (coupled runs: channels `<name>.ux`, `.uy`,
/// `.vx`, `.vy`, `.ax`, `.ay`). Exactly one of `clump`, `rail_disk`, `point`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSection {
    /// Channel prefix.
    pub name: String,
    /// A clump by name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clump: Option<String>,
    /// A rail disk by index (0 = first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rail_disk: Option<usize>,
    /// The body of the disk whose centre is nearest this point (m) when the model is built.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f64; 2]>,
}

/// A resolved sensor: a name and a body.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sensor {
    /// Channel prefix.
    pub name: String,
    /// The body.
    pub body: usize,
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Time stepping and outputs.
    pub run: RunSection,
    /// Materials.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub materials: Vec<MaterialSection>,
    /// Walls.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallSection>,
    /// Disk lattices.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lattices: Vec<LatticeSection>,
    /// Clumps.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clumps: Vec<ClumpSection>,
    /// Clusters.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clusters: Vec<ClusterSection>,
    /// The rail.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rail: Option<RailSection>,
    /// Point loads.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub point_loads: Vec<PointLoadSection>,
    /// Moving wheel loads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moving_load: Option<MovingLoadSection>,
    /// Measurement circles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub circles: Vec<CircleSection>,
    /// Recorded bodies (coupled runs).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<SensorSection>,
    /// Fasteners between sleeper clumps and rail disks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fasteners: Vec<FastenerSection>,
    /// Spring-dashpot supports of rail disks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub springs: Vec<SpringSection>,
    /// Re-levelling windows of the fasteners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relevel: Option<RelevelSection>,
}

/// `[relevel]`: windows in which every fastener's rest overlap relaxes so that it carries
/// `force` ([`crate::relevel`]): hanging sleepers settle onto their ballast and the rail is
/// fastened anew over them. Put the windows where no wheel is on the rail.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelevelSection {
    /// Time windows [from, to] (s).
    pub windows: Vec<[f64; 2]>,
    /// Normal force each fastener relaxes to (N, compression positive): the rail's weight per
    /// seat.
    pub force: f64,
    /// Relaxation time (s); 0 (default): the fastener carries exactly `force` throughout the
    /// window, and a hanging sleeper falls onto its ballast freely.
    #[serde(default)]
    pub tau: f64,
}

/// What a scenario builds.
#[derive(Debug, Clone)]
pub struct Model {
    /// The world.
    pub world: DemWorld,
    /// Step parameters.
    pub params: StepParams,
    /// Moving loads.
    pub moving_loads: Vec<MovingLoad>,
    /// Named walls (name, index).
    pub walls: Vec<(String, usize)>,
    /// Named clumps (name, body).
    pub clumps: Vec<(String, usize)>,
    /// Rail disks in order.
    pub rail: Vec<u32>,
    /// Circles.
    pub circles: Vec<(String, Circle)>,
    /// Sensors, in the scenario order.
    pub sensors: Vec<Sensor>,
    /// Fasteners as (fastener disk, rail disk, bond index), in the scenario order.
    pub fasteners: Vec<(u32, u32, usize)>,
    /// The fasteners' normal stiffness (N/m), in the same order.
    pub fastener_kn: Vec<f64>,
    /// Parallel bond k between rail disks k and k+1 (bond indices).
    pub rail_bonds: Vec<usize>,
    /// `rail.record_moments`.
    pub record_moments: bool,
    /// `[relevel]` of the fasteners.
    pub relevel: Option<crate::relevel::Relevel>,
}

/// Parses TOML text; the error names the key and the line.
pub fn parse(text: &str) -> Result<Scenario, DemError> {
    toml::from_str(text).map_err(|e| DemError::Scenario(e.to_string()))
}

fn motion_of(path: &str, s: &str) -> Result<Motion, DemError> {
    match s {
        "free" => Ok(Motion::free()),
        "fixed" => Ok(Motion::fixed()),
        "pinned" => Ok(Motion::pinned()),
        _ => Err(DemError::Scenario(format!(
            "{path} = \"{s}\": allowed \"free\", \"fixed\", \"pinned\""
        ))),
    }
}

/// The index of the material `name` among `names`; the error names the key `path`.
fn material_index(names: &[String], path: &str, name: &str) -> Result<u16, DemError> {
    names
        .iter()
        .position(|n| n == name)
        .map(|p| p as u16)
        .ok_or_else(|| {
            DemError::Scenario(format!(
                "{path} = \"{name}\": no material of that name (known: {names:?})"
            ))
        })
}

impl Scenario {
    /// Validates and builds the model.
    pub fn build(&self) -> Result<Model, DemError> {
        self.build_with(true)
    }

    /// Validates and builds the model without reading `run.dt` and `run.duration`: for a
    /// caller that derives the step from the model, as `track build`'s stable-step estimate
    /// does (`stable_dt(&model.world, model.params.skin)`), before any step is known.
    /// `params.dt` is `run.dt` as given, unchecked; the model is the one [`Scenario::build`]
    /// makes.
    pub fn build_without_step(&self) -> Result<Model, DemError> {
        self.build_with(false)
    }

    /// [`Scenario::build`], with or without the checks of the step and the duration.
    fn build_with(&self, check_step: bool) -> Result<Model, DemError> {
        let r = &self.run;
        if check_step {
            positive("run.dt", r.dt)?;
            positive("run.duration", r.duration)?;
        }
        self.check_run()?;
        let mut w = DemWorld::new();
        let names = self.add_materials(&mut w)?;
        let fastener_mats = self.fastener_materials(&mut w)?;
        let walls = self.add_walls(&mut w)?;
        self.add_lattices(&mut w, &names)?;
        let (clumps, fastener_disk) = self.add_clumps(&mut w, &names, &fastener_mats)?;
        self.add_clusters(&mut w, &names)?;
        let (rail_ids, rail_bonds) = self.add_rail(&mut w)?;
        let fasteners = self.bond_fasteners(&mut w, &fastener_disk, &fastener_mats, &rail_ids)?;
        self.add_springs(&mut w, &rail_ids)?;
        self.apply_point_loads(&mut w, &clumps, &rail_ids)?;
        let moving = self.moving_loads(&w, &rail_ids)?;
        let circles = self.circles()?;
        if w.disks.is_empty() {
            return Err(DemError::Scenario("the scenario has no disks".into()));
        }
        let sensors = self.resolve_sensors(&w, &clumps, &rail_ids)?;
        non_negative("run.history_every", r.history_every as f64)?;
        let params = StepParams {
            dt: r.dt,
            gravity: r.gravity,
            local_damping: r.local_damping,
            skin: r.skin,
            freeze_below: r.freeze_below,
            ..StepParams::default()
        };
        if check_step {
            crate::check_dt(&w, r.dt, r.skin)?;
        }
        let relevel = self.relevel_of(&fasteners)?;
        Ok(Model {
            world: w,
            params,
            moving_loads: moving,
            walls,
            clumps,
            rail: rail_ids,
            circles,
            sensors,
            fastener_kn: self.fasteners.iter().map(|f| f.kn).collect(),
            fasteners,
            rail_bonds,
            record_moments: self.rail.as_ref().is_some_and(|r| r.record_moments),
            relevel,
        })
    }

    /// `[run]` but the step and the duration: the damping, the skin and gravity.
    fn check_run(&self) -> Result<(), DemError> {
        let r = &self.run;
        in_range("run.local_damping", r.local_damping, 0.0, 1.0)?;
        positive("run.skin", r.skin)?;
        if !(r.gravity[0].is_finite() && r.gravity[1].is_finite()) {
            return Err(DemError::Scenario("run.gravity must be finite".into()));
        }
        Ok(())
    }

    /// `[[materials]]`, validated and added in order; returns their names (material k is
    /// index k).
    fn add_materials(&self, w: &mut DemWorld) -> Result<Vec<String>, DemError> {
        let mut names = Vec::new();
        for (k, m) in self.materials.iter().enumerate() {
            let mat = Material {
                density: m.density,
                kn: m.kn,
                ks: m.ks,
                friction: m.friction,
                damping_normal: m.damping_normal,
                damping_shear: m.damping_shear,
                gamma_n: 0.0,
            };
            mat.validate(&format!("materials[{k}]"))?;
            w.add_material(mat)?;
            names.push(m.name.clone());
        }
        Ok(names)
    }

    /// `[[walls]]` with their motions; returns (name, wall index).
    fn add_walls(&self, w: &mut DemWorld) -> Result<Vec<(String, usize)>, DemError> {
        let mut walls = Vec::new();
        for (k, s) in self.walls.iter().enumerate() {
            let p = format!("walls[{k}]");
            let len = ((s.to[0] - s.from[0]).powi(2) + (s.to[1] - s.from[1]).powi(2)).sqrt();
            positive(&format!("{p}.thickness"), s.thickness)?;
            let motion = match s.motion.as_str() {
                "fixed" => WallMotion::Fixed,
                "velocity" => WallMotion::Velocity(s.velocity),
                "external" => WallMotion::External,
                "servo" => {
                    positive(&format!("{p}.servo_stress"), s.servo_stress)?;
                    in_range(&format!("{p}.servo_alpha"), s.servo_alpha, 1e-6, 1.0)?;
                    positive(&format!("{p}.servo_max_speed"), s.servo_max_speed)?;
                    let dn = (s.servo_direction[0].powi(2) + s.servo_direction[1].powi(2)).sqrt();
                    if (dn - 1.0).abs() > 1e-6 {
                        return Err(DemError::Value {
                            path: format!("{p}.servo_direction (length)"),
                            value: dn,
                            allowed: "a unit vector".into(),
                        });
                    }
                    WallMotion::Servo {
                        target: s.servo_stress,
                        direction: s.servo_direction,
                        area: len * s.thickness,
                        alpha: s.servo_alpha,
                        max_speed: s.servo_max_speed,
                    }
                }
                other => {
                    return Err(DemError::Scenario(format!(
                        "{p}.motion = \"{other}\": allowed \"fixed\", \"velocity\", \"servo\", \"external\""
                    )))
                }
            };
            let id = w
                .add_wall(
                    s.from,
                    s.to,
                    s.kn,
                    s.ks,
                    s.friction,
                    [s.damping_normal, s.damping_shear],
                    motion,
                )
                .map_err(|e| rename(e, "walls[", &format!("walls[{k}] ({})", s.name)))?;
            walls.push((s.name.clone(), id.0 as usize));
        }
        Ok(walls)
    }

    /// `[[lattices]]`: seeded grids of free disks.
    fn add_lattices(&self, w: &mut DemWorld, names: &[String]) -> Result<(), DemError> {
        for (k, l) in self.lattices.iter().enumerate() {
            let p = format!("lattices[{k}]");
            let m = material_index(names, &format!("{p}.material"), &l.material)?;
            positive(&format!("{p}.thickness"), l.thickness)?;
            positive(&format!("{p}.radius_min"), l.radius_min)?;
            in_range(
                &format!("{p}.radius_max"),
                l.radius_max,
                l.radius_min,
                0.5 * l.spacing,
            )?;
            if l.nx * l.ny > 5_000_000 {
                return Err(DemError::Scenario(format!(
                    "{p}: nx * ny = {} disks: allowed up to 5e6",
                    l.nx * l.ny
                )));
            }
            let mut seed = l.seed;
            for j in 0..l.ny {
                for i in 0..l.nx {
                    let rr = l.radius_min + (l.radius_max - l.radius_min) * splitmix(&mut seed);
                    w.add_disk(
                        [
                            l.origin[0] + i as f64 * l.spacing,
                            l.origin[1] + j as f64 * l.spacing,
                        ],
                        rr,
                        m,
                        l.thickness,
                        Motion::free(),
                    )?;
                }
            }
        }
        Ok(())
    }

    /// `[[clumps]]` (listed disks or the sleeper preset), each with the fastener disks that
    /// sit on it; returns (name, body) and, per fastener, its disk.
    #[allow(clippy::type_complexity)]
    fn add_clumps(
        &self,
        w: &mut DemWorld,
        names: &[String],
        fastener_mats: &[u16],
    ) -> Result<(Vec<(String, usize)>, Vec<u32>), DemError> {
        let mut clumps = Vec::new();
        let mut fastener_disk = vec![NONE; self.fasteners.len()];
        for (k, c) in self.clumps.iter().enumerate() {
            let p = format!("clumps[{k}]");
            let m = material_index(names, &format!("{p}.material"), &c.material)?;
            let disks: Vec<([f64; 2], f64)> = match c.preset.as_deref() {
                Some("sleeper") => stacked_rows(c.position[0], c.position[1]),
                Some(other) => {
                    return Err(DemError::Scenario(format!(
                        "{p}.preset = \"{other}\": allowed \"sleeper\""
                    )))
                }
                None => c.disks.iter().map(|d| ([d[0], d[1]], d[2])).collect(),
            };
            if disks.is_empty() {
                return Err(DemError::Scenario(format!("{p}: give `disks` or `preset`")));
            }
            for (i, d) in disks.iter().enumerate() {
                positive(&format!("{p}.disks[{i}] radius"), d.1)?;
            }
            positive(&format!("{p}.thickness"), c.thickness)?;
            let motion = motion_of(&format!("{p}.motion"), &c.motion)?;
            let mine: Vec<usize> = (0..self.fasteners.len())
                .filter(|&f| self.fasteners[f].clump == c.name)
                .collect();
            let b = if mine.is_empty() {
                w.add_clump(&disks, m, c.thickness, motion)?
            } else {
                // the fastener disks sit on the clump's top, at the rail disks' x
                let top = disks
                    .iter()
                    .map(|d| d.0[1] + d.1)
                    .fold(f64::NEG_INFINITY, f64::max);
                let mut parts: Vec<([f64; 2], f64, u16, f64)> =
                    disks.iter().map(|d| (d.0, d.1, m, c.thickness)).collect();
                let rs = self.rail.as_ref().expect("checked in fastener_materials");
                for &f in &mine {
                    let fs = &self.fasteners[f];
                    let x = rs.x0 + fs.rail_disk as f64 * 2.0 * RAIL_RADIUS;
                    parts.push((
                        [x, top + fs.radius],
                        fs.radius,
                        fastener_mats[f],
                        fs.thickness,
                    ));
                }
                let b = w.add_clump_parts(&parts, motion)?;
                let first = w.bodies.first_disk[b.0 as usize] as usize;
                for (j, &f) in mine.iter().enumerate() {
                    fastener_disk[f] = (first + disks.len() + j) as u32;
                }
                b
            };
            clumps.push((c.name.clone(), b.0 as usize));
        }
        Ok((clumps, fastener_disk))
    }

    /// `[[clusters]]`: bonded disk clusters.
    fn add_clusters(&self, w: &mut DemWorld, names: &[String]) -> Result<(), DemError> {
        for (k, c) in self.clusters.iter().enumerate() {
            let p = format!("clusters[{k}]");
            let m = material_index(names, &format!("{p}.material"), &c.material)?;
            positive(&format!("{p}.thickness"), c.thickness)?;
            positive(&format!("{p}.normal_strength"), c.normal_strength)?;
            positive(&format!("{p}.shear_strength"), c.shear_strength)?;
            for (i, d) in c.disks.iter().enumerate() {
                positive(&format!("{p}.disks[{i}] radius"), d[2])?;
            }
            if c.disks.is_empty() {
                return Err(DemError::Scenario(format!("{p}.disks is empty")));
            }
            let disks: Vec<_> = c.disks.iter().map(|d| ([d[0], d[1]], d[2])).collect();
            w.add_cluster(&disks, m, c.thickness, c.normal_strength, c.shear_strength)?;
        }
        Ok(())
    }

    /// `[rail]`: the bonded rail disks at height `y`, some pinned; returns the rail disks and
    /// the bonds between them.
    fn add_rail(&self, w: &mut DemWorld) -> Result<(Vec<u32>, Vec<usize>), DemError> {
        let mut rail_ids = Vec::new();
        let mut rail_bonds = Vec::new();
        if let Some(rs) = &self.rail {
            if rs.n < 2 || rs.n > 100_000 {
                return Err(DemError::Value {
                    path: "rail.n".into(),
                    value: rs.n as f64,
                    allowed: "[2, 100000]".into(),
                });
            }
            let nb0 = w.bonds.len();
            rail_ids = rail(w, rs.n, rs.x0)?;
            rail_bonds = (nb0..w.bonds.len()).collect();
            for &d in &rail_ids {
                let b = w.disks.body[d as usize] as usize;
                w.bodies.pos[b][1] = rs.y;
            }
            w.sync_disks();
            for &pi in &rs.pinned {
                if pi >= rs.n {
                    return Err(DemError::Value {
                        path: "rail.pinned".into(),
                        value: pi as f64,
                        allowed: format!("[0, {}]", rs.n - 1),
                    });
                }
                let b = w.disks.body[rail_ids[pi] as usize] as usize;
                w.bodies.motion[b] = Motion::pinned();
            }
        }
        Ok((rail_ids, rail_bonds))
    }

    /// `[[springs]]`: ground springs under rail disks.
    fn add_springs(&self, w: &mut DemWorld, rail_ids: &[u32]) -> Result<(), DemError> {
        for (k, sp) in self.springs.iter().enumerate() {
            let p = format!("springs[{k}]");
            let disk = *rail_ids.get(sp.rail_disk).ok_or_else(|| {
                DemError::Scenario(format!(
                    "{p}.rail_disk = {}: the rail has {} disks",
                    sp.rail_disk,
                    rail_ids.len()
                ))
            })?;
            positive(&format!("{p}.k"), sp.k)?;
            non_negative(&format!("{p}.c"), sp.c)?;
            let b = w.disks.body[disk as usize];
            let i = w.add_spring(crate::BodyId(b), sp.k, sp.c)?;
            w.set_spring_footprint(i, sp.footprint).map_err(|_| {
                DemError::Scenario(format!(
                    "{p}.footprint = {}: must be finite and >= 0 (m)",
                    sp.footprint
                ))
            })?;
        }
        Ok(())
    }

    /// `[[point_loads]]` on a clump or a rail disk.
    fn apply_point_loads(
        &self,
        w: &mut DemWorld,
        clumps: &[(String, usize)],
        rail_ids: &[u32],
    ) -> Result<(), DemError> {
        for (k, pl) in self.point_loads.iter().enumerate() {
            let p = format!("point_loads[{k}]");
            let b = match (&pl.clump, pl.rail_disk) {
                (Some(name), None) => clumps
                    .iter()
                    .find(|c| &c.0 == name)
                    .map(|c| c.1)
                    .ok_or_else(|| {
                        DemError::Scenario(format!("{p}.clump = \"{name}\": no clump of that name"))
                    })?,
                (None, Some(d)) => {
                    let disk = *rail_ids.get(d).ok_or_else(|| DemError::Value {
                        path: format!("{p}.rail_disk"),
                        value: d as f64,
                        allowed: format!("[0, {})", rail_ids.len()),
                    })?;
                    w.disks.body[disk as usize] as usize
                }
                _ => {
                    return Err(DemError::Scenario(format!(
                        "{p}: give exactly one of `clump`, `rail_disk`"
                    )))
                }
            };
            w.bodies.applied[b] = pl.force;
        }
        Ok(())
    }

    /// `[moving_load]`: wheels travelling along the rail.
    fn moving_loads(&self, w: &DemWorld, rail_ids: &[u32]) -> Result<Vec<MovingLoad>, DemError> {
        let mut moving = Vec::new();
        if let Some(ml) = &self.moving_load {
            if rail_ids.is_empty() {
                return Err(DemError::Scenario("moving_load needs a [rail]".into()));
            }
            let m = MovingLoad {
                rail: rail_ids.to_vec(),
                x0: ml.x0,
                speed: ml.speed,
                wheels: ml
                    .wheels
                    .iter()
                    .map(|wh| Wheel {
                        offset: wh.offset,
                        times: wh.times.clone(),
                        forces: wh.forces.clone(),
                    })
                    .collect(),
            };
            m.validate(w, "moving_load")?;
            moving.push(m);
        }
        Ok(moving)
    }

    /// `[[circles]]`: measurement circles by name.
    fn circles(&self) -> Result<Vec<(String, Circle)>, DemError> {
        let mut circles = Vec::new();
        for (k, c) in self.circles.iter().enumerate() {
            positive(&format!("circles[{k}].radius"), c.radius)?;
            positive(&format!("circles[{k}].thickness"), c.thickness)?;
            circles.push((
                c.name.clone(),
                Circle {
                    centre: c.centre,
                    radius: c.radius,
                    thickness: c.thickness,
                },
            ));
        }
        Ok(circles)
    }

    /// The checked `[relevel]` over the built fasteners.
    fn relevel_of(
        &self,
        fasteners: &[(u32, u32, usize)],
    ) -> Result<Option<crate::relevel::Relevel>, DemError> {
        let Some(r) = &self.relevel else {
            return Ok(None);
        };
        if fasteners.is_empty() {
            return Err(DemError::Scenario(
                "relevel: there are no [[fasteners]] to re-level".into(),
            ));
        }
        let mut last = f64::NEG_INFINITY;
        for (k, w) in r.windows.iter().enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1] && w[0] >= last) {
                return Err(DemError::Scenario(format!(
                    "relevel.windows[{k}] = {w:?}: give [from, to] with from < to, after the \
                     previous window"
                )));
            }
            last = w[1];
        }
        if !(r.force.is_finite() && r.force >= 0.0) {
            return Err(DemError::Value {
                path: "relevel.force".into(),
                value: r.force,
                allowed: ">= 0 N".into(),
            });
        }
        if !(r.tau.is_finite() && r.tau >= 0.0) {
            return Err(DemError::Value {
                path: "relevel.tau".into(),
                value: r.tau,
                allowed: ">= 0 s".into(),
            });
        }
        Ok(Some(crate::relevel::Relevel {
            bonds: fasteners
                .iter()
                .zip(&self.fasteners)
                .map(|(&(_, _, b), f)| (b, f.kn))
                .collect(),
            windows: r.windows.clone(),
            force: r.force,
            tau: r.tau,
        }))
    }

    /// Checks the fasteners and adds one material per fastener (its density; contact
    /// stiffnesses of its own for any other contact than the rail's).
    fn fastener_materials(&self, w: &mut DemWorld) -> Result<Vec<u16>, DemError> {
        let mut out = Vec::new();
        for (k, f) in self.fasteners.iter().enumerate() {
            let p = format!("fasteners[{k}]");
            let Some(rs) = &self.rail else {
                return Err(DemError::Scenario(format!("{p}: fasteners need a [rail]")));
            };
            if f.rail_disk >= rs.n {
                return Err(DemError::Scenario(format!(
                    "{p}.rail_disk = {}: the rail has {} disks (allowed 0..={})",
                    f.rail_disk,
                    rs.n,
                    rs.n.saturating_sub(1)
                )));
            }
            let sleeper = self.clumps.iter().find(|c| c.name == f.clump);
            if sleeper.is_none() {
                return Err(DemError::Scenario(format!(
                    "{p}.clump = \"{}\": no clump of that name (clumps: {:?})",
                    f.clump,
                    self.clumps.iter().map(|c| &c.name).collect::<Vec<_>>()
                )));
            }
            if let Some(o) = self.fasteners[..k]
                .iter()
                .position(|g| g.rail_disk == f.rail_disk)
            {
                return Err(DemError::Scenario(format!(
                    "{p}.rail_disk = {}: fasteners[{o}] holds that rail disk already",
                    f.rail_disk
                )));
            }
            positive(&format!("{p}.radius"), f.radius)?;
            positive(&format!("{p}.density"), f.density)?;
            positive(&format!("{p}.kn"), f.kn)?;
            non_negative(&format!("{p}.ks"), f.ks)?;
            positive(&format!("{p}.strength"), f.strength)?;
            positive(&format!("{p}.thickness"), f.thickness)?;
            in_range(&format!("{p}.damping"), f.damping, 0.0, 1.0)?;
            out.push(w.add_material(Material {
                density: f.density,
                kn: f.kn,
                ks: f.ks,
                friction: 0.0,
                damping_normal: f.damping,
                damping_shear: f.damping,
                gamma_n: 0.0,
            })?);
        }
        Ok(out)
    }

    /// Contact-bonds each fastener disk to its rail disk with the fastener's own stiffness.
    fn bond_fasteners(
        &self,
        w: &mut DemWorld,
        disk: &[u32],
        mats: &[u16],
        rail_ids: &[u32],
    ) -> Result<Vec<(u32, u32, usize)>, DemError> {
        let mut out = Vec::new();
        for (k, f) in self.fasteners.iter().enumerate() {
            let p = format!("fasteners[{k}]");
            let (fd, rd) = (disk[k], rail_ids[f.rail_disk]);
            let (a, b) = (w.disks.pos[fd as usize], w.disks.pos[rd as usize]);
            let gap = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
                - f.radius
                - w.disks.radius[rd as usize];
            if gap.abs() > 1e-6 {
                return Err(DemError::Scenario(format!(
                    "{p}: the gap between the fastener disk (top at y = {:.6} m) and rail disk {} \
                     (bottom at y = {:.6} m) is {gap:.3e} m; the rail must rest on the fasteners \
                     (rail.y = clump top + 2 radius + rail radius), allowed |gap| <= 1e-6 m",
                    a[1] + f.radius,
                    f.rail_disk,
                    b[1] - w.disks.radius[rd as usize],
                )));
            }
            let rail_mat = w.disks.material[rd as usize];
            w.pair_props.push(PairProps {
                a: mats[k],
                b: rail_mat,
                kn: f.kn,
                ks: f.ks,
                friction: 0.0,
                damping: [f.damping; 2],
            });
            let bond = w.add_bond(
                fd,
                rd,
                BondKind::Contact {
                    normal_strength: f.strength,
                    shear_strength: f.strength,
                },
            )?;
            out.push((fd, rd, bond));
        }
        Ok(out)
    }

    fn resolve_sensors(
        &self,
        w: &DemWorld,
        clumps: &[(String, usize)],
        rail_ids: &[u32],
    ) -> Result<Vec<Sensor>, DemError> {
        let mut out: Vec<Sensor> = Vec::new();
        for (k, s) in self.sensors.iter().enumerate() {
            let p = format!("sensors[{k}]");
            if s.name.is_empty() || s.name.contains(['.', '/', '"']) {
                return Err(DemError::Scenario(format!(
                    "{p}.name = {:?}: give a non-empty name without '.', '/' or '\"'",
                    s.name
                )));
            }
            if out.iter().any(|o| o.name == s.name) {
                return Err(DemError::Scenario(format!(
                    "{p}.name = {:?}: another sensor has that name",
                    s.name
                )));
            }
            let body = match (&s.clump, s.rail_disk, s.point) {
                (Some(name), None, None) => clumps
                    .iter()
                    .find(|c| &c.0 == name)
                    .map(|c| c.1)
                    .ok_or_else(|| {
                        DemError::Scenario(format!(
                            "{p}.clump = \"{name}\": no clump of that name (clumps: {:?})",
                            clumps.iter().map(|c| &c.0).collect::<Vec<_>>()
                        ))
                    })?,
                (None, Some(d), None) => {
                    let disk = *rail_ids.get(d).ok_or_else(|| {
                        DemError::Scenario(format!(
                            "{p}.rail_disk = {d}: the rail has {} disks",
                            rail_ids.len()
                        ))
                    })?;
                    w.disks.body[disk as usize] as usize
                }
                (None, None, Some(x)) => {
                    if !(x[0].is_finite() && x[1].is_finite()) {
                        return Err(DemError::Scenario(format!(
                            "{p}.point = {x:?}: must be finite"
                        )));
                    }
                    // nearest disk centre; the first of equals (deterministic)
                    let mut best = (f64::INFINITY, 0usize);
                    for (i, c) in w.disks.pos.iter().enumerate() {
                        let d2 = (c[0] - x[0]).powi(2) + (c[1] - x[1]).powi(2);
                        if d2 < best.0 {
                            best = (d2, i);
                        }
                    }
                    w.disks.body[best.1] as usize
                }
                _ => {
                    return Err(DemError::Scenario(format!(
                        "{p} ({}): give exactly one of `clump`, `rail_disk`, `point`",
                        s.name
                    )))
                }
            };
            out.push(Sensor {
                name: s.name.clone(),
                body,
            });
        }
        Ok(out)
    }
}

fn rename(e: DemError, from: &str, to: &str) -> DemError {
    match e {
        DemError::Value {
            path,
            value,
            allowed,
        } => {
            let path = match path.find(']') {
                Some(p) if path.starts_with(from) => format!("{to}{}", &path[p + 1..]),
                _ => path,
            };
            DemError::Value {
                path,
                value,
                allowed,
            }
        }
        e => e,
    }
}
