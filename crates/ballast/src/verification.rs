//! The ballast verification suite (the cases of issue 6 that need no DEM). Every case compares
//! with something not written here: a closed form (shoelace area of the generator's polygon,
//! the hexagonal packing fraction), the target of a published grading, or the paper's Table 3.

use crate::error::BallastError;
use crate::fill::{quality, FillQuality, FillSpec};
use crate::geom::P2;
use crate::grading::{report, select_by, GradingReport, GradingScenario};
use crate::library::{library_round_trip, Stone};
use crate::sleeper::{SleeperSpec, SleeperTemplate};
use record::{Case, Report};
use std::f64::consts::PI;

pub const CHINA_BED: &str =
    include_str!("../../../scenarios/ballast/grading-china-heavy-haul.toml");
pub const CHINA_SHEAR_BOX: &str =
    include_str!("../../../scenarios/ballast/grading-china-shear-box.toml");
pub const EN13450: &str = include_str!("../../../scenarios/ballast/grading-en13450.toml");
pub const AREMA_4A: &str = include_str!("../../../scenarios/ballast/grading-arema-4a.toml");

/// Fill qualities of all library shapes by `spec`.
pub fn fill_qualities(shapes: &[Vec<P2>], spec: &FillSpec) -> Vec<FillQuality> {
    use rayon::prelude::*;
    shapes
        .par_iter()
        .map(|p| {
            let s = Stone::from_outline(p, spec);
            quality(&s.outline, &s.disks)
        })
        .collect()
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

/// Selects stones from `shapes` for the scenario text and reports target against achieved.
pub fn grading_run(text: &str, shapes: &[Vec<P2>]) -> Result<GradingReport, BallastError> {
    let sc: GradingScenario = toml::from_str(text).map_err(|e| BallastError::Scenario {
        path: "built-in scenario".into(),
        message: e.to_string(),
    })?;
    let g = sc.validate()?;
    let sel = select_by(
        &g,
        shapes,
        sc.solid_area(),
        sc.selection.seed,
        sc.selection.sieve_measure,
    )?;
    Ok(report(&g, &sel))
}

/// The suite "ballast".
pub fn suite() -> Report {
    let mut rep = Report::new("ballast");
    let dir = std::env::temp_dir().join(format!("ballast-verify-{}", std::process::id()));
    let lib = library_round_trip(&dir);
    std::fs::remove_dir_all(&dir).ok();
    let nan = f64::NAN;
    match lib {
        Ok(lib) => {
            rep.push(Case::absolute(
                "image_path_area_error",
                lib.mean_area_error(),
                0.0,
                0.01,
                "-",
                "mean |A_outline - A_polygon| / A_polygon: 120 generated polygons (shoelace area) rendered to PNG at 0.25 mm/px and read back by marching squares + Douglas-Peucker 0.5 px",
            ));
            let shapes = lib.shapes();
            let q = fill_qualities(&shapes, &FillSpec::clump(0.004));
            rep.push(Case::absolute(
                "fill_area_error_r4mm",
                mean(q.iter().map(|x| x.area_error)),
                0.0,
                0.05,
                "-",
                "issue 6: mean |A_union - A_outline| / A_outline over the shipped library, clump fill r = 4 mm, union area exact (Green's theorem over free arcs)",
            ));
            let qc = fill_qualities(&shapes, &FillSpec::cluster(0.004));
            rep.push(Case::relative(
                "cluster_union_fraction_r4mm",
                mean(qc.iter().map(|x| x.union_area / x.outline_area)),
                PI / (2.0 * 3f64.sqrt()),
                0.03,
                "-",
                "paper's touching hexagonal fill (Fig. 2), r = 4 mm: mean A_union / A_outline against the hexagonal packing fraction pi / (2 sqrt 3)",
            ));
            let st = lib.stats();
            rep.push(Case::relative(
                "library_mean_aspect_ratio",
                mean(st.iter().map(|s| s.aspect_ratio)),
                1.5,
                0.07,
                "-",
                "2D ballast aspect ratio mean 1.4-1.6 (docs/ballast-sources.md 2, unverified; Guo et al. 2019, Le Pen et al. 2013); D2 range chosen for it",
            ));
            rep.push(Case::relative(
                "library_mean_convexity",
                mean(st.iter().map(|s| s.convexity)),
                0.935,
                0.04,
                "-",
                "2D ballast convexity 0.90-0.97 (docs/ballast-sources.md 2, unverified); not tuned: follows from Packing2D's D3 = 0.10, decay -2",
            ));
            for (name, text, src) in [
                ("grading_max_deviation", CHINA_BED, "issue 6: Chinese TB/T 2140 first grade (existing lines), 8.4 m x 0.6 m bed at 1800 kg/m^3; max |passing - target| over sieves"),
                ("grading_max_deviation_shear_box", CHINA_SHEAR_BOX, "same grading, 0.4 m x 0.4 m shear sample at 1850 kg/m^3"),
                ("grading_max_deviation_en13450", EN13450, "EN 13450 31.5/63 cat. A (unverified table), 8.4 m x 0.6 m bed"),
                ("grading_max_deviation_arema_4a", AREMA_4A, "AREMA No. 4A (partly unverified table), 8.4 m x 0.6 m bed"),
            ] {
                let v = grading_run(text, &shapes).map(|r| r.max_deviation).unwrap_or(nan);
                rep.push(Case::absolute(name, v, 0.0, 0.05, "-", src));
            }
        }
        Err(e) => {
            for n in [
                "image_path_area_error",
                "fill_area_error_r4mm",
                "grading_max_deviation",
            ] {
                rep.push(Case::absolute(
                    n,
                    nan,
                    0.0,
                    0.05,
                    "-",
                    &format!("library failed: {e}"),
                ));
            }
        }
    }
    match SleeperTemplate::build(&SleeperSpec::type_iii()) {
        Ok(s) => {
            rep.push(Case::relative(
                "sleeper_disk_count",
                s.disks.len() as f64,
                548.0,
                0.0,
                "-",
                "paper 2.1.2: type III sleeper as 548 disks of 5 mm (trapezoid 320/180/230 mm, docs/ballast-sources.md 5, unverified)",
            ));
            rep.push(Case::relative(
                "sleeper_disk_density",
                s.disk_density,
                3129.0,
                0.002,
                "kg/m^3",
                "paper Table 3: 3129 kg/m^3 from 350 kg over 548 disks at 2.6 m thickness",
            ));
            rep.push(Case::relative(
                "fastener_disk_density",
                s.fastener_density,
                3184.0,
                0.002,
                "kg/m^3",
                "paper Table 3: 3184 kg/m^3 from 4 kg, r = 20 mm, at 1.0 m thickness",
            ));
        }
        Err(e) => rep.push(Case::relative(
            "sleeper_disk_count",
            nan,
            548.0,
            0.0,
            "-",
            &e.to_string(),
        )),
    }
    rep
}
