//! The type III concrete sleeper as the paper models it (section 2.1.2, Table 3, Fig. 7): its
//! cross-section in the longitudinal track plane filled with 548 disks of 5 mm as one rigid
//! clump of 350 kg, and the fastener as one disk of 20 mm and 4 kg laid on top.
//!
//! **Outline used.** The 2D model cuts the track along the rail, so the sleeper appears as its
//! cross-section under the rail seat: a trapezoid of bottom width 320 mm, top width 180 mm and
//! height 230 mm. These are the rail-seat values of docs/ballast-sources.md section 5, all marked
//! there as from memory (bottom about 320 mm, top about 170-190 mm: the middle, 180 mm, is
//! taken; height 230 mm at the rail seat). The drawing (TB/T 2190) was not retrieved.
//!
//! **Thickness.** The paper's densities fix the out-of-plane thicknesses it used:
//! 350 kg / (548 pi (5 mm)^2 x 3129 kg/m^3) = 2.60 m, the sleeper's length, and
//! 4 kg / (pi (20 mm)^2 x 3184 kg/m^3) = 1.00 m for the fastener. [`SleeperTemplate`] computes
//! the disk densities from the masses and these thicknesses, so they come out as Table 3's.

use crate::bed::{BedStone, PlacedSleeper};
use crate::error::BallastError;
use crate::fill::{hex_lattice, Disk};
use crate::geom::{self, P2};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SleeperSpec {
    pub bottom_width: f64,
    pub top_width: f64,
    pub height: f64,
    pub disk_radius: f64,
    /// Number of disks to aim at (the paper: 548).
    pub target_disks: usize,
    pub mass: f64,
    /// Out-of-plane thickness of the sleeper disks (m).
    pub thickness: f64,
    pub fastener_radius: f64,
    pub fastener_mass: f64,
    pub fastener_thickness: f64,
}

impl SleeperSpec {
    /// Type III sleeper with the paper's disks and masses (see module doc for the sources).
    pub fn type_iii() -> SleeperSpec {
        SleeperSpec {
            bottom_width: 0.320,
            top_width: 0.180,
            height: 0.230,
            disk_radius: 0.005,
            target_disks: 548,
            mass: 350.0,
            thickness: 2.6,
            fastener_radius: 0.020,
            fastener_mass: 4.0,
            fastener_thickness: 1.0,
        }
    }
}

/// The sleeper clump and its fastener, in the sleeper's frame: origin at the centre of the
/// bottom face, y up. Everything a clump builder needs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SleeperTemplate {
    /// Counter-clockwise trapezoid (m).
    pub outline: Vec<P2>,
    pub area: f64,
    pub centroid: P2,
    pub disks: Vec<Disk>,
    /// Hexagonal lattice pitch that gave `disks.len()` (m), bottom row at y = r.
    pub pitch: f64,
    /// Disk count with touching disks (pitch 2r), for comparison.
    pub disks_at_touching_pitch: usize,
    /// Density to give each sleeper disk so that the clump weighs `mass` (kg/m^3).
    pub disk_density: f64,
    pub mass: f64,
    pub thickness: f64,
    /// Fastener disk centred on the top face: (0, height + radius).
    pub fastener: Disk,
    pub fastener_density: f64,
    pub fastener_mass: f64,
}

/// Disks wholly inside the outline (centre depth >= r) on a hexagonal lattice of `pitch` with a
/// lattice point at (0, r).
fn lattice_fill(outline: &[P2], r: f64, pitch: f64) -> Vec<Disk> {
    let xl = outline.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let xh = outline
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let yh = outline
        .iter()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max);
    hex_lattice([xl, 0.0], [xh, yh], [0.0, r], pitch)
        .into_iter()
        .filter(|c| geom::depth(outline, *c) >= r * (1.0 - 1e-9))
        .map(|c| Disk {
            centre: c,
            radius: r,
        })
        .collect()
}

impl SleeperTemplate {
    /// Builds the sleeper: scans the lattice pitch from 2r (touching) to 3r in steps of r/2000
    /// and keeps the smallest pitch whose disk count is closest to `target_disks`.
    pub fn build(spec: &SleeperSpec) -> Result<SleeperTemplate, BallastError> {
        let pos = |k: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(BallastError::invalid(k, v, "must be > 0"))
            }
        };
        pos("sleeper.bottom_width", spec.bottom_width)?;
        pos("sleeper.top_width", spec.top_width)?;
        pos("sleeper.height", spec.height)?;
        pos("sleeper.disk_radius", spec.disk_radius)?;
        pos("sleeper.mass", spec.mass)?;
        pos("sleeper.thickness", spec.thickness)?;
        pos("sleeper.fastener_radius", spec.fastener_radius)?;
        pos("sleeper.fastener_mass", spec.fastener_mass)?;
        pos("sleeper.fastener_thickness", spec.fastener_thickness)?;
        let r = spec.disk_radius;
        if 4.0 * r > spec.top_width.min(spec.height) {
            return Err(BallastError::invalid(
                "sleeper.disk_radius",
                r,
                "must be below a quarter of the top width and the height",
            ));
        }
        let (b, t, h) = (spec.bottom_width / 2.0, spec.top_width / 2.0, spec.height);
        let outline = vec![[-b, 0.0], [b, 0.0], [t, h], [-t, h]];
        let touching = lattice_fill(&outline, r, 2.0 * r).len();
        let mut best: Option<(usize, f64, Vec<Disk>)> = None;
        for k in 0..=2000 {
            let pitch = 2.0 * r + k as f64 * r / 2000.0;
            let d = lattice_fill(&outline, r, pitch);
            let miss = d.len().abs_diff(spec.target_disks);
            if best.as_ref().is_none_or(|(m, _, _)| miss < *m) {
                best = Some((miss, pitch, d));
                if miss == 0 {
                    break;
                }
            }
        }
        let (_, pitch, disks) = best.expect("at least one pitch tried");
        let disk_vol = PI * r * r * spec.thickness;
        let rf = spec.fastener_radius;
        Ok(SleeperTemplate {
            area: geom::signed_area(&outline),
            centroid: geom::centroid(&outline),
            outline,
            disk_density: spec.mass / (disks.len() as f64 * disk_vol),
            disks,
            pitch,
            disks_at_touching_pitch: touching,
            mass: spec.mass,
            thickness: spec.thickness,
            fastener: Disk {
                centre: [0.0, h + rf],
                radius: rf,
            },
            fastener_density: spec.fastener_mass / (PI * rf * rf * spec.fastener_thickness),
            fastener_mass: spec.fastener_mass,
        })
    }
    /// The sleeper and its fastener laid with the template's origin (the centre of the bottom
    /// face) at (xc, base), as world-frame disks (x, y, r).
    pub fn placed_at(&self, xc: f64, base: f64) -> PlacedSleeper {
        PlacedSleeper {
            disks: self
                .disks
                .iter()
                .map(|d| [xc + d.centre[0], base + d.centre[1], d.radius])
                .collect(),
            fastener: [
                xc + self.fastener.centre[0],
                base + self.fastener.centre[1],
                self.fastener.radius,
            ],
        }
    }

    /// Seats the sleeper centred at `xc` on a bed: its bottom lies `clearance` above the highest
    /// top of the stone disks (x, y, r) that `under` says are in its footprint (above y = 0
    /// where none are). `ballast pack` and `track build` place their sleepers with this; each
    /// passes its own footprint test.
    pub fn seated_on(
        &self,
        stones: &[BedStone],
        xc: f64,
        under: impl Fn(&[f64; 3]) -> bool,
        clearance: f64,
    ) -> PlacedSleeper {
        let base = stones
            .iter()
            .flat_map(|s| s.disks.iter())
            .filter(|d| under(d))
            .map(|d| d[1] + d[2])
            .fold(0.0, f64::max)
            + clearance;
        self.placed_at(xc, base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_iii_gives_548_disks_and_table_3_densities() {
        let s = SleeperTemplate::build(&SleeperSpec::type_iii()).unwrap();
        assert_eq!(s.disks.len(), 548, "pitch {}", s.pitch);
        // Table 3: 3129 and 3184 kg/m^3
        assert!(
            (s.disk_density / 3129.0 - 1.0).abs() < 1e-3,
            "{}",
            s.disk_density
        );
        assert!(
            (s.fastener_density - 3184.0).abs() < 1.0,
            "{}",
            s.fastener_density
        );
        for d in &s.disks {
            assert!(geom::depth(&s.outline, d.centre) >= 0.005 * (1.0 - 1e-6));
        }
        assert!(s.pitch >= 0.010);
        assert!(s.disks_at_touching_pitch > 548);
    }

    #[test]
    fn bad_sleeper_dimensions() {
        let mut sp = SleeperSpec::type_iii();
        sp.height = -1.0;
        let e = SleeperTemplate::build(&sp).unwrap_err().to_string();
        assert!(e.contains("sleeper.height"), "{e}");
    }

    #[test]
    fn seated_on_the_highest_disk_in_the_footprint() {
        let s = SleeperTemplate::build(&SleeperSpec::type_iii()).unwrap();
        let stones = vec![
            BedStone {
                disks: vec![[0.0, 0.10, 0.01], [1.0, 0.50, 0.01]],
            },
            BedStone {
                disks: vec![[0.1, 0.20, 0.02]],
            },
        ];
        let p = s.seated_on(&stones, 0.05, |d| d[0] < 0.5, 1e-3);
        let bottom = p
            .disks
            .iter()
            .map(|d| d[1] - d[2])
            .fold(f64::INFINITY, f64::min);
        // the stone at x = 1 is outside the footprint; the top of the other is 0.22 m
        assert!((bottom - 0.221).abs() < 1e-9, "{bottom}");
        assert_eq!(p.disks.len(), s.disks.len());
        assert!((p.fastener[0] - 0.05).abs() < 1e-12);
    }
}
