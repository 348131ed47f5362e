//! Ballast stones in the DEM: the contact parameters ([`DemSpec`], paper Table 1), a saved bed
//! ([`Bed`], serde JSON, so a later run starts from it without repacking) and the builder that
//! turns stones into rigid clumps or bonded clusters of a [`dem::DemWorld`].
//!
//! Mass. Stones are filled with the paper's touching hexagonal disks (`FillSpec::cluster`,
//! Fig. 2), which do not overlap; their area is only about 0.8-0.9 of the outline's (the
//! interstices, and fewer disks fit small stones). So that a stone weighs what its rock
//! weighs, the disks get the density rho_rock x (sum of outline areas) / (sum of disk areas)
//! of the bed (one value for all stones, so the total mass is exact and each stone's within
//! the spread of its fill fraction). Bulk density is then the rock's:
//! rho_b = sum m / (W H t) = rho_rock (sum A_outline) / (W H).

use crate::error::BallastError;
use crate::library::Stone;
use dem::{BodyId, BondKind, DemWorld, Material, Motion, StepParams};
use serde::{Deserialize, Serialize};

/// How a stone is represented in the DEM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    /// Rigid clump (unbreakable; cheaper: no contacts inside a stone).
    #[default]
    Clump,
    /// Bonded cluster of disks (the paper's "Cluster"), contact bonds between touching disks.
    Cluster,
}

fn d_density() -> f64 {
    2600.0
}
fn d_k() -> f64 {
    3e8
}
fn d_mu() -> f64 {
    0.7
}
fn d_damp() -> f64 {
    0.05
}
fn d_t() -> f64 {
    1.3
}
fn d_bond() -> f64 {
    1e5
}
fn d_dtf() -> f64 {
    0.8
}
fn d_r() -> f64 {
    0.004
}

/// `[dem]` of a scenario: the ballast contact model (paper Table 1 defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemSpec {
    /// Disk density (kg/m^3), Table 1: 2600.
    #[serde(default = "d_density")]
    pub density: f64,
    /// Contact normal stiffness (N/m), Table 1: 3e8.
    #[serde(default = "d_k")]
    pub kn: f64,
    /// Contact shear stiffness (N/m), Table 1: 3e8.
    #[serde(default = "d_k")]
    pub ks: f64,
    /// Friction coefficient, Table 1: 0.7.
    #[serde(default = "d_mu")]
    pub friction: f64,
    /// Critical damping ratio (normal and shear), paper 0.05.
    #[serde(default = "d_damp")]
    pub damping: f64,
    /// Out-of-plane thickness (m), Table 1: 1.3.
    #[serde(default = "d_t")]
    pub thickness: f64,
    /// Disk radius of the stone fill (m), paper 4 mm.
    #[serde(default = "d_r")]
    pub disk_radius: f64,
    #[serde(default)]
    pub body: BodyKind,
    /// Contact bond strength, normal and shear (N), clusters only.
    #[serde(default = "d_bond")]
    pub bond_strength: f64,
    /// Wall friction coefficient (box walls, plates); default 0 (smooth steel walls).
    #[serde(default)]
    pub wall_friction: f64,
    /// Time step as a fraction of the stable estimate (`dem::stable_dt`).
    #[serde(default = "d_dtf")]
    pub dt_factor: f64,
}

impl Default for DemSpec {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

impl DemSpec {
    pub fn validate(&self, key: &str) -> Result<(), BallastError> {
        let pos = |k: &str, v: f64, hi: f64| {
            if v.is_finite() && v > 0.0 && v <= hi {
                Ok(())
            } else {
                Err(BallastError::invalid(
                    &format!("{key}.{k}"),
                    v,
                    &format!("must be in (0, {hi}]"),
                ))
            }
        };
        pos("density", self.density, 2e4)?;
        pos("kn", self.kn, 1e13)?;
        pos("ks", self.ks, 1e13)?;
        pos("thickness", self.thickness, 100.0)?;
        pos("disk_radius", self.disk_radius, 0.1)?;
        pos("bond_strength", self.bond_strength, 1e12)?;
        pos("dt_factor", self.dt_factor, 1.0)?;
        if !(self.friction >= 0.0 && self.friction <= 10.0) {
            return Err(BallastError::invalid(
                &format!("{key}.friction"),
                self.friction,
                "must be in [0, 10]",
            ));
        }
        if !(self.wall_friction >= 0.0 && self.wall_friction <= 10.0) {
            return Err(BallastError::invalid(
                &format!("{key}.wall_friction"),
                self.wall_friction,
                "must be in [0, 10]",
            ));
        }
        if !(self.damping >= 0.0 && self.damping < 1.0) {
            return Err(BallastError::invalid(
                &format!("{key}.damping"),
                self.damping,
                "must be in [0, 1)",
            ));
        }
        Ok(())
    }

    /// The ballast material with disks of density `disk_density`.
    pub fn material(&self, disk_density: f64) -> Material {
        Material {
            density: disk_density,
            kn: self.kn,
            ks: self.ks,
            friction: self.friction,
            damping_normal: self.damping,
            damping_shear: self.damping,
            gamma_n: 0.0,
        }
    }

    /// Disk-wall contact: the wall is a rigid body, so the disk-wall stiffness is that of a
    /// PFC ball (2k, the contact of two balls being k) as PFC's default wall stiffness.
    pub fn wall_k(&self) -> (f64, f64) {
        (2.0 * self.kn, 2.0 * self.ks)
    }
}

/// One stone as saved: its disks in the world frame, (x, y, r).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BedStone {
    pub disks: Vec<[f64; 3]>,
}

impl BedStone {
    pub fn from_stone(s: &Stone, pos: [f64; 2]) -> BedStone {
        BedStone {
            disks: s
                .placed(pos, 0.0)
                .iter()
                .map(|d| [d.centre[0], d.centre[1], d.radius])
                .collect(),
        }
    }
    pub fn area(&self) -> f64 {
        self.disks
            .iter()
            .map(|d| std::f64::consts::PI * d[2] * d[2])
            .sum()
    }
    pub fn top(&self) -> f64 {
        self.disks
            .iter()
            .map(|d| d[1] + d[2])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A sleeper placed on the bed: the 548-disk clump (paper 2.1.2) and its fastener disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacedSleeper {
    /// Member disks in the world frame (x, y, r).
    pub disks: Vec<[f64; 3]>,
    /// Fastener disk (x, y, r).
    pub fastener: [f64; 3],
}

/// A packed bed: what `ballast pack` saves and `ballast shear --bed` reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bed {
    /// Box width (m); the floor is y = 0 from x = 0 to `width`.
    pub width: f64,
    /// Height of the compacting plate above the floor at the end (m).
    pub height: f64,
    /// Bulk density reached, sum m / (width height t) (kg/m^3).
    pub bulk_density: f64,
    /// Porosity 1 - (outline area) / (width height).
    pub porosity: f64,
    /// Sum of the stones' outline areas (m^2): the rock.
    pub outline_area: f64,
    /// Density given to the disks (kg/m^3) so that the stones' DEM mass is the rock's:
    /// rho_rock x (sum of outline areas) / (sum of disk areas).
    pub disk_density: f64,
    pub dem: DemSpec,
    pub stones: Vec<BedStone>,
    #[serde(default)]
    pub sleepers: Vec<PlacedSleeper>,
    /// End slopes of the bed (horizontal : vertical), `None` for vertical end walls. With
    /// slopes the bed is the trapezoid of bottom length `width`, crest length
    /// `width - 2 s height`; `bulk_density` and `porosity` are then over that trapezoid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_slope: Option<f64>,
    /// The stabilisation the sleepers got after packing, (force N, cycles) (`track::build::
    /// stabilise`), `None` when none: a cached bed is reused only with the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stabilised: Option<(f64, usize)>,
    /// The tamping the sleepers got in the stabilisation (its settings, as JSON), `None` for
    /// none: a cached bed is reused only with the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tamped: Option<String>,
    /// Each sleeper's seat stiffness in the stabilisation's last load cycle (N/m): the force
    /// over the sleeper's rise when it is unloaded. Empty when not stabilised.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seat_stiffness: Vec<f64>,
}

impl Bed {
    pub fn read(path: &std::path::Path) -> Result<Bed, BallastError> {
        let text = std::fs::read_to_string(path).map_err(|e| BallastError::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| BallastError::Scenario {
            path: path.to_path_buf(),
            message: format!("not a bed file: {e}"),
        })
    }
    pub fn write(&self, path: &std::path::Path) -> Result<(), BallastError> {
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p).map_err(|e| BallastError::io(p, e))?;
        }
        let text = serde_json::to_string(self).expect("serialisable");
        std::fs::write(path, text).map_err(|e| BallastError::io(path, e))
    }
}

/// Stones of a world: for each stone its bodies.
#[derive(Debug, Clone, Default)]
pub struct StoneBodies {
    pub bodies: Vec<Vec<BodyId>>,
}

/// Adds each stone to `w` (material 0 must be the ballast) as a clump or a cluster.
pub fn add_stones(
    w: &mut DemWorld,
    stones: &[BedStone],
    spec: &DemSpec,
    mat: u16,
) -> Result<StoneBodies, BallastError> {
    let mut out = StoneBodies::default();
    for s in stones {
        let disks: Vec<([f64; 2], f64)> = s.disks.iter().map(|d| ([d[0], d[1]], d[2])).collect();
        let ids = match spec.body {
            BodyKind::Clump => vec![w
                .add_clump(&disks, mat, spec.thickness, Motion::free())
                .map_err(dem_err)?],
            BodyKind::Cluster => {
                if disks.len() == 1 {
                    vec![w
                        .add_disk(disks[0].0, disks[0].1, mat, spec.thickness, Motion::free())
                        .map_err(dem_err)?]
                } else {
                    w.add_cluster(
                        &disks,
                        mat,
                        spec.thickness,
                        spec.bond_strength,
                        spec.bond_strength,
                    )
                    .map_err(dem_err)?
                }
            }
        };
        out.bodies.push(ids);
    }
    Ok(out)
}

/// Adds the sleepers (one clump each, density so the clump weighs 350 kg) and their fastener
/// disks, each bonded to the sleeper disk below it by a contact bond (paper Fig. 7).
pub fn add_sleepers(
    w: &mut DemWorld,
    sleepers: &[PlacedSleeper],
    spec: &DemSpec,
) -> Result<Vec<BodyId>, BallastError> {
    let tpl = crate::sleeper::SleeperTemplate::build(&crate::sleeper::SleeperSpec::type_iii())?;
    let m_sl = w
        .add_material(Material {
            density: tpl.disk_density,
            ..spec.material(spec.density)
        })
        .map_err(dem_err)?;
    let m_fa = w
        .add_material(Material {
            density: tpl.fastener_density,
            ..spec.material(spec.density)
        })
        .map_err(dem_err)?;
    let mut ids = Vec::new();
    for s in sleepers {
        let disks: Vec<([f64; 2], f64)> = s.disks.iter().map(|d| ([d[0], d[1]], d[2])).collect();
        let first = w.disks.len() as u32;
        let b = w
            .add_clump(&disks, m_sl, tpl.thickness, Motion::free())
            .map_err(dem_err)?;
        // the sleeper disk nearest below the fastener
        let f = s.fastener;
        let (k, _) = s
            .disks
            .iter()
            .enumerate()
            .map(|(k, d)| (k, (d[0] - f[0]).powi(2) + (d[1] - f[1]).powi(2)))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        let fb = w
            .add_disk(
                [f[0], f[1]],
                f[2],
                m_fa,
                crate::sleeper::SleeperSpec::type_iii().fastener_thickness,
                Motion::free(),
            )
            .map_err(dem_err)?;
        let fd = w.bodies.first_disk[fb.0 as usize];
        w.add_bond(
            first + k as u32,
            fd,
            BondKind::Contact {
                normal_strength: 1e9,
                shear_strength: 1e9,
            },
        )
        .map_err(dem_err)?;
        ids.push(b);
    }
    Ok(ids)
}

pub(crate) fn dem_err(e: dem::DemError) -> BallastError {
    BallastError::invalid("dem", e, "the DEM refused the model")
}

/// The stones of `w` (as built by [`add_stones`]) back in bed form.
pub fn stones_of(w: &DemWorld, sb: &StoneBodies) -> Vec<BedStone> {
    let mut w2 = w.clone();
    w2.sync_disks();
    sb.bodies
        .iter()
        .map(|ids| {
            let mut disks = Vec::new();
            for b in ids {
                let f = w2.bodies.first_disk[b.0 as usize] as usize;
                let n = w2.bodies.n_disks[b.0 as usize] as usize;
                for d in f..f + n {
                    disks.push([w2.disks.pos[d][0], w2.disks.pos[d][1], w2.disks.radius[d]]);
                }
            }
            BedStone { disks }
        })
        .collect()
}

/// A stable time step for `w`: `dt_factor` x the PFC estimate.
pub fn time_step(w: &DemWorld, spec: &DemSpec, params: &StepParams) -> f64 {
    spec.dt_factor * dem::stable_dt(w, params.skin)
}

/// Mean of the translational speed of the free bodies (m/s): a settling measure.
pub fn mean_speed(w: &DemWorld) -> f64 {
    let b = &w.bodies;
    let mut s = 0.0;
    let mut n = 0;
    for k in 0..b.len() {
        if b.motion[k].fix == [false; 3] {
            s += (b.vel[k][0].powi(2) + b.vel[k][1].powi(2)).sqrt();
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        s / n as f64
    }
}

impl Bed {
    /// Writes the bed's disks as a ParaView VTU (points with `radius`, `stone` (index, or -1
    /// for sleeper and fastener disks)), for pictures like the paper's Figs. 6-7.
    pub fn write_vtu(&self, path: &std::path::Path) -> Result<(), BallastError> {
        let mut pts = Vec::new();
        let mut rad = Vec::new();
        let mut id = Vec::new();
        for (k, s) in self.stones.iter().enumerate() {
            for d in &s.disks {
                pts.push([d[0], d[1]]);
                rad.push(d[2]);
                id.push(k as f64);
            }
        }
        for s in &self.sleepers {
            for d in s.disks.iter().chain(std::iter::once(&s.fastener)) {
                pts.push([d[0], d[1]]);
                rad.push(d[2]);
                id.push(-1.0);
            }
        }
        let n = pts.len() as u32;
        let piece = record::vtk::Piece {
            points: pts,
            kind: record::vtk::CellKind::Vertex,
            cells: (0..n).collect(),
            point_data: vec![
                record::vtk::Field::scalar("radius", rad),
                record::vtk::Field::scalar("stone", id),
            ],
            cell_data: Vec::new(),
        };
        record::vtk::write_vtu(path, &piece)?;
        Ok(())
    }
}
