//! The paper's figures of the coupled track (sections 3.2-3.3, Figs. 17-27) as PNGs in `OUT`.
//!
//! Line figures (`record::plot`): 16 wheel forces (for reference), 17 rail bending-moment
//! envelope along the rail, 18 sleeper displacement relative to the subgrade surface, 19-21
//! rail, sleeper and ballast accelerations, 22-23 subgrade surface stress and acceleration under
//! the middle sleeper, 24 maximum dynamic subgrade surface stress along the track. They come from
//! the recordings (`crate::recordings`), i.e. filtered and sampled like the field's.
//!
//! Field figures (plotters): 25 contact force chains over the FDM sigma_yy contour, 26
//! displacement vectors and 27 acceleration vectors of DEM bodies and FDM grid points, each at two
//! positions of the first wheelset: over the middle sleeper, and two sleeper spacings further on
//! (the snapshots nearest to the times the first wheel reaches them). They read the VTU
//! snapshots (`fdm.pvd`, `dem.pvd`, `dem_contacts.pvd`) with [`read_vtu`], a reader of exactly
//! what `record::vtk::write_vtu` writes. The stress contour and the displacements are the change
//! from the snapshot nearest to the load start (the train's effect, not gravity's).
//!
//! Along-track axes show the paper's x: metres from the bed's left end wall.

use crate::meta::TrackMeta;
use crate::recordings::{
    compute, mean_window, moment_envelope, require, surface_max_stress, PostError, Recordings, Run,
};
use plotters::prelude::*;
use record::plot::{write_png, Panel, Series};
use std::path::{Path, PathBuf};

/// The embedded font of `record::plot` (plotters' ab_glyph text needs a registered font; the
/// machine may have none).
static FONT: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../record/assets/DejaVuSans.ttf"
));

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // compiled in; a failure would leave the text out, never the figure
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One array of a VTU file.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    pub name: String,
    pub components: usize,
    pub values: Vec<f64>,
}

/// The contents of a VTU file written by `record::vtk::write_vtu`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Vtu {
    pub points: Vec<[f64; 2]>,
    pub connectivity: Vec<i64>,
    pub offsets: Vec<i64>,
    pub point_data: Vec<Array>,
    pub cell_data: Vec<Array>,
}

impl Vtu {
    fn find<'a>(
        list: &'a [Array],
        name: &str,
        what: &str,
        path: &Path,
    ) -> Result<&'a Array, PostError> {
        list.iter()
            .find(|a| a.name == name)
            .ok_or_else(|| PostError::MissingChannel {
                file: path.display().to_string(),
                channel: name.to_string(),
                why: format!("{what} data of the snapshot"),
            })
    }

    /// A point field as 2D vectors (the z component the writer pads is dropped).
    pub fn point_vectors(&self, name: &str, path: &Path) -> Result<Vec<[f64; 2]>, PostError> {
        let a = Vtu::find(&self.point_data, name, "point", path)?;
        if a.components < 2 {
            return Err(PostError::Invalid(format!(
                "{}: point field {name:?} has {} components, a vector is needed",
                path.display(),
                a.components
            )));
        }
        Ok(a.values
            .chunks_exact(a.components)
            .map(|c| [c[0], c[1]])
            .collect())
    }

    /// A scalar point field, if the snapshot has it.
    pub fn point_scalar(&self, name: &str) -> Option<Vec<f64>> {
        self.point_data.iter().find(|a| a.name == name).map(|a| {
            a.values
                .iter()
                .step_by(a.components.max(1))
                .copied()
                .collect()
        })
    }

    /// A scalar cell field.
    pub fn cell_scalar(&self, name: &str, path: &Path) -> Result<Vec<f64>, PostError> {
        let a = Vtu::find(&self.cell_data, name, "cell", path)?;
        Ok(a.values
            .iter()
            .step_by(a.components.max(1))
            .copied()
            .collect())
    }

    /// Point ids of cell `c`.
    pub fn cell(&self, c: usize) -> &[i64] {
        let a = if c == 0 {
            0
        } else {
            self.offsets[c - 1] as usize
        };
        &self.connectivity[a..self.offsets[c] as usize]
    }

    pub fn n_cells(&self) -> usize {
        self.offsets.len()
    }
}

fn attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("{key}=\"");
    let i = tag.find(&pat)? + pat.len();
    let j = tag[i..].find('"')? + i;
    Some(&tag[i..j])
}

/// Reads a VTU file in the layout `record::vtk::write_vtu` writes (raw appended data, UInt64
/// block headers, Float64 / Int64 / UInt8 arrays). Anything else is an error naming the file.
pub fn read_vtu(path: &Path) -> Result<Vtu, PostError> {
    let bytes = std::fs::read(path).map_err(|source| PostError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let bad = |why: &str| PostError::Invalid(format!("{}: {why}", path.display()));
    let key = b"<AppendedData";
    let start = bytes
        .windows(key.len())
        .position(|w| w == key)
        .ok_or_else(|| bad("no <AppendedData> block (not a raw appended VTU)"))?;
    let marker = bytes[start..]
        .iter()
        .position(|&b| b == b'_')
        .ok_or_else(|| bad("no '_' marker in <AppendedData>"))?
        + start
        + 1;
    let head = std::str::from_utf8(&bytes[..start]).map_err(|_| bad("header is not UTF-8"))?;
    if !head.contains("header_type=\"UInt64\"") {
        return Err(bad("only header_type=\"UInt64\" is read"));
    }
    let block = |off: usize| -> Result<&[u8], PostError> {
        let a = marker + off;
        let len = bytes
            .get(a..a + 8)
            .ok_or_else(|| bad("appended block outside the file"))?;
        let n = u64::from_le_bytes(len.try_into().expect("8 bytes")) as usize;
        bytes
            .get(a + 8..a + 8 + n)
            .ok_or_else(|| bad("appended block runs past the end of the file"))
    };
    let mut vtu = Vtu::default();
    let mut section = "";
    for (pos, _) in head.match_indices('<') {
        let end = head[pos..].find('>').map(|e| pos + e).unwrap_or(head.len());
        let tag = &head[pos + 1..end];
        for s in ["PointData", "CellData", "Points", "Cells"] {
            if tag == s || tag.starts_with(&format!("{s} ")) {
                section = s;
            }
            if tag == format!("/{s}") {
                section = "";
            }
        }
        if !tag.starts_with("DataArray") {
            continue;
        }
        let ty = attr(tag, "type").unwrap_or("");
        let name = attr(tag, "Name").unwrap_or("").to_string();
        let nc: usize = attr(tag, "NumberOfComponents")
            .unwrap_or("1")
            .parse()
            .map_err(|_| bad("NumberOfComponents is not a number"))?;
        let off: usize = attr(tag, "offset")
            .ok_or_else(|| bad("DataArray without offset"))?
            .parse()
            .map_err(|_| bad("offset is not a number"))?;
        let b = block(off)?;
        let values: Vec<f64> = match ty {
            "Float64" => b
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect(),
            "Int64" => b
                .chunks_exact(8)
                .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64)
                .collect(),
            "UInt8" => b.iter().map(|&v| v as f64).collect(),
            other => return Err(bad(&format!("DataArray type {other:?} is not read"))),
        };
        match section {
            "Points" => {
                vtu.points = values
                    .chunks_exact(nc.max(1))
                    .map(|c| [c[0], c[1]])
                    .collect()
            }
            "Cells" => match name.as_str() {
                "connectivity" => vtu.connectivity = values.iter().map(|&v| v as i64).collect(),
                "offsets" => vtu.offsets = values.iter().map(|&v| v as i64).collect(),
                _ => {}
            },
            "PointData" | "CellData" => {
                let a = Array {
                    name,
                    components: nc,
                    values,
                };
                if section == "PointData" {
                    vtu.point_data.push(a)
                } else {
                    vtu.cell_data.push(a)
                }
            }
            _ => {
                return Err(bad(
                    "DataArray outside PointData, CellData, Points or Cells",
                ))
            }
        }
    }
    if vtu.offsets.last().copied().unwrap_or(0) as usize != vtu.connectivity.len() {
        return Err(bad("cell offsets do not match the connectivity"));
    }
    if vtu
        .connectivity
        .iter()
        .any(|&i| i < 0 || i as usize >= vtu.points.len())
    {
        return Err(bad("a cell refers to a point that does not exist"));
    }
    Ok(vtu)
}

/// The (time, file) entries of a PVD collection, in file order.
pub fn read_pvd(path: &Path) -> Result<Vec<(f64, PathBuf)>, PostError> {
    let text = std::fs::read_to_string(path).map_err(|source| PostError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (pos, _) in text.match_indices("<DataSet") {
        let end = text[pos..].find('>').map(|e| pos + e).unwrap_or(text.len());
        let tag = &text[pos..end];
        let t: f64 = attr(tag, "timestep")
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| {
                PostError::Invalid(format!("{}: DataSet without a timestep", path.display()))
            })?;
        let f = attr(tag, "file").ok_or_else(|| {
            PostError::Invalid(format!("{}: DataSet without a file", path.display()))
        })?;
        out.push((t, dir.join(f)));
    }
    if out.is_empty() {
        return Err(PostError::Invalid(format!(
            "{}: the collection lists no snapshots",
            path.display()
        )));
    }
    Ok(out)
}

/// A snapshot series with its `--resume` continuations: `<base>.pvd`, then every
/// `<base>_resume<n>.pvd` in the order of n; a continuation replaces the entries of the earlier
/// series from its first time on (a resumed run rewrites what followed its checkpoint).
pub fn read_series(out: &Path, base: &str) -> Result<Vec<(f64, PathBuf)>, PostError> {
    let mut all = read_pvd(&require(out, &format!("{base}.pvd"))?)?;
    let mut more: Vec<(u64, PathBuf)> = std::fs::read_dir(out)
        .map_err(|source| PostError::Io {
            path: out.display().to_string(),
            source,
        })?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            let n = name
                .strip_prefix(&format!("{base}_resume"))?
                .strip_suffix(".pvd")?
                .parse()
                .ok()?;
            Some((n, e.path()))
        })
        .collect();
    more.sort();
    for (_, p) in more {
        let next = read_pvd(&p)?;
        let t0 = next[0].0;
        all.retain(|e| e.0 < t0 - 1e-12);
        all.extend(next);
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(all)
}

/// Index of the entry whose time is nearest to `t`.
pub fn nearest(series: &[(f64, PathBuf)], t: f64) -> usize {
    let mut best = 0;
    for (i, e) in series.iter().enumerate() {
        if (e.0 - t).abs() < (series[best].0 - t).abs() {
            best = i;
        }
    }
    best
}

fn png_err(path: &Path) -> impl Fn(record::RecordError) -> PostError + '_ {
    move |source| PostError::Record {
        path: path.display().to_string(),
        source,
    }
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PostError {
    PostError::Invalid(format!("plot {}: {e}", path.display()))
}

fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

/// Writes every figure of the run in `out` and returns their paths; also writes the
/// recordings they come from (`crate::recordings::write`: `recordings.h5`, `recordings.csv`,
/// `sensors.toml`, `recording.csv`), so `track figures OUT` leaves the whole field-like record.
pub fn figures(out: &Path) -> Result<Vec<PathBuf>, PostError> {
    let run = Run::load(out)?;
    let rec = compute(&run)?;
    // the recordings the figures are made from go beside them (HDF5, CSV, sensors.toml)
    crate::recordings::write(out, &run.meta, &rec)?;
    let mut failed = Vec::new();
    let mut files = line_figures(out, &run, &rec, &mut failed)?;
    match field_figures(out, &run.meta, &mut failed) {
        Ok(f) => files.extend(f),
        Err(e) => failed.push(format!("figures 25-27: {e}")),
    }
    if failed.is_empty() {
        Ok(files)
    } else {
        Err(PostError::Invalid(format!(
            "wrote {} figures in {}, but not: {}",
            files.len(),
            out.display(),
            failed.join("; ")
        )))
    }
}

/// Figures 16-24 (line plots) from the histories and recordings. Figures 17 and 24 need inputs
/// of their own (rail moments, surface line): when those are missing, the cause goes to
/// `failed` and the other figures are still written.
pub fn line_figures(
    out: &Path,
    run: &Run,
    rec: &Recordings,
    failed: &mut Vec<String>,
) -> Result<Vec<PathBuf>, PostError> {
    let mut files = Vec::new();
    let mut save = |name: &str, panels: Vec<Panel>, h: u32| -> Result<(), PostError> {
        let p = out.join(name);
        write_png(&p, &panels, 1200, h).map_err(png_err(&p))?;
        files.push(p);
        Ok(())
    };
    let series = |c: &str, label: &str, k: f64| -> Result<Series, PostError> {
        let col = rec.get(c)?;
        Ok(Series::new(label, col.t.clone(), scaled(&col.y, k)))
    };

    let mut p16 = Panel::new("Wheel-rail forces (1000 Hz)", "time (s)", "force (kN)");
    for j in 1..=run.meta.wheel_offsets.len() {
        p16 = p16.with(series(&format!("P{j}"), &format!("P{j}"), 1e-3)?);
    }
    save("fig16_wheel_forces.png", vec![p16], 500)?;

    match moment_envelope(run) {
        Ok(env) => save("fig17_rail_moment.png", vec![moment_panel(run, &env)], 500)?,
        Err(e) => failed.push(format!("fig17_rail_moment.png: {e}")),
    }

    save(
        "fig18_sleeper_displacement.png",
        vec![Panel::new(
            "Fig. 18: sleeper displacement relative to the subgrade surface (down positive, 1000 Hz)",
            "time (s)",
            "displacement (mm)",
        )
        .with(series("sleeper_disp", "middle sleeper", 1e3)?)],
        500,
    )?;
    save(
        "fig19_rail_acceleration.png",
        vec![Panel::new(
            "Fig. 19: rail acceleration over the middle sleeper (5000 Hz)",
            "time (s)",
            "acceleration (m/s2)",
        )
        .with(series("rail_acc", "rail", 1.0)?)],
        500,
    )?;
    save(
        "fig20_sleeper_acceleration.png",
        vec![Panel::new(
            "Fig. 20: sleeper acceleration, middle sleeper (low-pass 500 Hz, 5000 Hz)",
            "time (s)",
            "acceleration (m/s2)",
        )
        .with(series("sleeper_acc", "sleeper", 1.0)?)],
        500,
    )?;
    save(
        "fig21_ballast_acceleration.png",
        vec![
            Panel::new(
                "Fig. 21: ballast acceleration 0.15 m under the sleeper (low-pass 300 Hz)",
                "time (s)",
                "acceleration (m/s2)",
            )
            .with(series("ballast_acc_015", "0.15 m", 1.0)?),
            Panel::new(
                "ballast acceleration 0.30 m under the sleeper (low-pass 300 Hz)",
                "time (s)",
                "acceleration (m/s2)",
            )
            .with(series("ballast_acc_030", "0.30 m", 1.0)?),
        ],
        800,
    )?;
    save(
        "fig22_subgrade_stress.png",
        vec![Panel::new(
            "Fig. 22: dynamic subgrade surface stress under the middle sleeper (compression positive)",
            "time (s)",
            "stress (kPa)",
        )
        .with(series("subgrade_stress", "subgrade surface", 1e-3)?)],
        500,
    )?;
    save(
        "fig23_subgrade_acceleration.png",
        vec![Panel::new(
            "Fig. 23: subgrade surface acceleration under the middle sleeper (5000 Hz)",
            "time (s)",
            "acceleration (m/s2)",
        )
        .with(series("subgrade_acc", "subgrade surface", 1.0)?)],
        500,
    )?;

    match surface_max_stress(run) {
        Ok(line) => save(
            "fig24_max_subgrade_stress.png",
            vec![surface_panel(run, &line)],
            500,
        )?,
        Err(e) => failed.push(format!("fig24_max_subgrade_stress.png: {e}")),
    }
    Ok(files)
}

/// Fig. 17: the rail moment envelope (x, M+ max, M- max in N m) along the track, with the bed's
/// end walls between which the cases take it.
fn moment_panel(run: &Run, env: &[(f64, f64, f64)]) -> Panel {
    let x: Vec<f64> = env.iter().map(|e| run.paper_x(e.0)).collect();
    let p17 = Panel::new(
        "Fig. 17: rail bending moment envelope (sagging positive)",
        "x from the bed's left end wall (m)",
        "moment (kN m)",
    )
    .with(Series::new(
        "M+ max",
        x.clone(),
        env.iter().map(|e| e.1 * 1e-3).collect(),
    ))
    .with(Series::new(
        "M- max",
        x,
        env.iter().map(|e| e.2 * 1e-3).collect(),
    ));
    // the end walls: the cases take the envelope between them (over the bed)
    let lo = env.iter().map(|e| e.2).fold(0.0, f64::min) * 1e-3;
    let hi = env.iter().map(|e| e.1).fold(0.0, f64::max) * 1e-3;
    let mut p17 = p17;
    for (k, &xw) in run.meta.bed_x.iter().enumerate() {
        let xp = run.paper_x(xw);
        let label = if k == 0 {
            "bed end wall, left (cases: between the walls)"
        } else {
            "bed end wall, right"
        };
        p17 = p17.with(Series::new(label, vec![xp, xp], vec![lo, hi]));
    }
    p17
}

/// Fig. 24: the largest dynamic subgrade surface stress (x, Pa) along the track, with its mean
/// over the paper's window.
fn surface_panel(run: &Run, line: &[(f64, f64)]) -> Panel {
    let (a, b) = mean_window(&run.meta);
    let xs: Vec<f64> = line.iter().map(|p| run.paper_x(p.0)).collect();
    let inside: Vec<f64> = line
        .iter()
        .zip(&xs)
        .filter(|(_, x)| **x >= a - 1e-9 && **x <= b + 1e-9)
        .map(|(p, _)| p.1 * 1e-3)
        .collect();
    let mean = inside.iter().sum::<f64>() / inside.len().max(1) as f64;
    Panel::new(
    &format!(
        "Fig. 24: max dynamic subgrade surface stress along the track (mean {mean:.1} kPa for x = {a:.1} to {b:.1} m)"
    ),
    "x from the bed's left end wall (m)",
    "stress (kPa)",
)
.with(Series::new(
    "max over the run",
    xs,
    line.iter().map(|p| p.1 * 1e-3).collect(),
))
.with(Series::new("mean", vec![a, b], vec![mean, mean]))
}

/// A snapshot pair of both sides at one time.
struct Snapshot {
    time: f64,
    fdm: Vtu,
    fdm_path: PathBuf,
    dem: Vtu,
    dem_path: PathBuf,
}

fn load_snapshot(
    fdm: &[(f64, PathBuf)],
    dem: &[(f64, PathBuf)],
    t: f64,
) -> Result<Snapshot, PostError> {
    let f = &fdm[nearest(fdm, t)];
    let d = &dem[nearest(dem, t)];
    Ok(Snapshot {
        time: f.0,
        fdm: read_vtu(&f.1)?,
        fdm_path: f.1.clone(),
        dem: read_vtu(&d.1)?,
        dem_path: d.1.clone(),
    })
}

/// The two positions (model x) of the first wheelset in Figs. 25-27: over the middle sleeper,
/// and two sleeper spacings further in the direction of travel.
pub fn wheel_positions(meta: &TrackMeta) -> [f64; 2] {
    let mid = meta
        .sleeper_x
        .get(meta.middle_sleeper)
        .copied()
        .unwrap_or(0.0);
    let spacing = if meta.sleeper_x.len() > 1 {
        (meta.sleeper_x[meta.sleeper_x.len() - 1] - meta.sleeper_x[0])
            / (meta.sleeper_x.len() - 1) as f64
    } else {
        0.6
    };
    [mid, mid + 2.0 * spacing * meta.speed.signum()]
}

/// Colour of `t` in [0, 1] on a blue-cyan-yellow-red scale ("jet"-like, as the paper's contours).
fn colour(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = |c: f64| ((1.5 - (4.0 * t - c).abs()).clamp(0.0, 1.0) * 255.0) as u8;
    RGBColor(f(3.0), f(2.0), f(1.0))
}

/// Figures 25-27 from the VTU snapshots.
///
/// Each figure is made on its own: when one lacks an input (the contact series, the
/// acceleration fields), the cause goes to `failed` and the others are still written; only
/// missing FDM or DEM series are an error.
pub fn field_figures(
    out: &Path,
    meta: &TrackMeta,
    failed: &mut Vec<String>,
) -> Result<Vec<PathBuf>, PostError> {
    register_font();
    let fdm = read_series(out, "fdm")?;
    let dem = read_series(out, "dem")?;
    let base = load_snapshot(&fdm, &dem, meta.load_start_time)?;
    let xs = wheel_positions(meta);
    let mut snaps = Vec::new();
    for x in xs {
        let t = if meta.speed != 0.0 {
            (x - meta.first_wheel_x0) / meta.speed
        } else {
            meta.load_start_time
        };
        snaps.push(load_snapshot(&fdm, &dem, t)?);
    }
    // view: the bed with 0.5 m either side, from 3 m below the surface to above the rail
    let x0 = meta.bed_x[0] - 0.5;
    let x1 = meta.bed_x[1] + 0.5;
    let y0 = meta.surface_y - 3.0;
    let y_top = base
        .dem
        .points
        .iter()
        .filter(|p| p[0] >= x0 && p[0] <= x1)
        .fold(meta.sleeper_bottom_y + 0.5, |m, p| m.max(p[1] + 0.1));
    let view = View {
        x0,
        x1,
        y0,
        y1: y_top,
        bed_left: meta.bed_x[0],
    };
    let mut files = Vec::new();
    match fig25(out, meta, &base, &snaps, &view) {
        Ok(p) => files.push(p),
        Err(e) => failed.push(format!("fig25_force_chains.png: {e}")),
    }
    for (fig, name, field) in [
        (26, "fig26_displacement_vectors.png", "displacement"),
        (27, "fig27_acceleration_vectors.png", "acceleration"),
    ] {
        match vectors(out, meta, &base, &snaps, &view, fig, name, field) {
            Ok(p) => files.push(p),
            Err(e) => failed.push(format!("{name}: {e}")),
        }
    }
    Ok(files)
}

/// Fig. 25: dynamic syy (compression positive) and the contact force chains.
fn fig25(
    out: &Path,
    meta: &TrackMeta,
    base: &Snapshot,
    snaps: &[Snapshot],
    view: &View,
) -> Result<PathBuf, PostError> {
    let contacts = read_series(out, "dem_contacts")?;
    let mut chains = Vec::new();
    for s in snaps {
        let c = &contacts[nearest(&contacts, s.time)];
        chains.push((read_vtu(&c.1)?, c.1.clone()));
    }

    let p25 = out.join("fig25_force_chains.png");
    let base_syy = base.fdm.cell_scalar("syy", &base.fdm_path)?;
    let mut layers = Vec::new();
    let mut smax: f64 = 0.0;
    let mut fmax: f64 = 0.0;
    for (s, (c, cpath)) in snaps.iter().zip(&chains) {
        let syy = s.fdm.cell_scalar("syy", &s.fdm_path)?;
        if syy.len() != base_syy.len() || syy.len() != s.fdm.n_cells() {
            return Err(PostError::Invalid(format!(
                "{}: {} syy values for {} cells, the load-start snapshot {} has {}",
                s.fdm_path.display(),
                syy.len(),
                s.fdm.n_cells(),
                base.fdm_path.display(),
                base_syy.len()
            )));
        }
        let dyn_syy: Vec<f64> = syy.iter().zip(&base_syy).map(|(a, b)| -(a - b)).collect();
        for (z, v) in dyn_syy.iter().enumerate() {
            if view.contains_cell(&s.fdm, z) {
                smax = smax.max(v.abs());
            }
        }
        let force = c.cell_scalar("force", cpath)?;
        let kind = c.cell_scalar("kind", cpath)?;
        if force.len() != c.n_cells() || kind.len() != c.n_cells() {
            return Err(PostError::Invalid(format!(
                "{}: force and kind must have one value per line cell",
                cpath.display()
            )));
        }
        for (i, f) in force.iter().enumerate() {
            if kind[i] == 0.0 {
                fmax = fmax.max(*f);
            }
        }
        layers.push((dyn_syy, force, kind));
    }
    let (w, hp) = view.size(1600);
    let smax = if smax > 0.0 { smax } else { 1.0 };
    let fmax = if fmax > 0.0 { fmax } else { 1.0 };
    {
        let root = BitMapBackend::new(&p25, (w, 2 * hp + 60)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&p25, e))?;
        let (main, bar) = root.split_vertically(2 * hp);
        let areas = main.split_evenly((2, 1));
        for (k, ((s, (c, _)), (dyn_syy, force, kind))) in
            snaps.iter().zip(&chains).zip(&layers).enumerate()
        {
            let title = format!(
                "Fig. 25: contact forces (width ~ force, max {:.1} kN) over dynamic sigma_yy; first wheel at x = {:.2} m (t = {:.3} s)",
                fmax * 1e-3,
                meta.wheel_x(0, s.time) - meta.bed_x[0],
                s.time
            );
            let mut chart = view
                .chart(&areas[k], &title)
                .map_err(|e| draw_err(&p25, e))?;
            view.mark_wheels(&mut chart, meta, s.time)
                .map_err(|e| draw_err(&p25, e))?;
            chart
                .draw_series(
                    (0..s.fdm.n_cells())
                        .filter(|&z| view.contains_cell(&s.fdm, z))
                        .map(|z| {
                            let pts: Vec<(f64, f64)> = s
                                .fdm
                                .cell(z)
                                .iter()
                                .map(|&i| view.map(view.clamp(s.fdm.points[i as usize])))
                                .collect();
                            let t = 0.5 + 0.5 * dyn_syy[z] / smax;
                            Polygon::new(pts, colour(t).filled())
                        }),
                )
                .map_err(|e| draw_err(&p25, e))?;
            chart
                .draw_series(
                    (0..c.n_cells())
                        .filter(|&i| kind[i] == 0.0 && force[i] > 0.01 * fmax)
                        .map(|i| {
                            let ids = c.cell(i);
                            let a = view.map(c.points[ids[0] as usize]);
                            let b = view.map(c.points[ids[1] as usize]);
                            let wpx = 1 + (5.0 * force[i] / fmax).round() as u32;
                            PathElement::new(vec![a, b], BLACK.stroke_width(wpx))
                        }),
                )
                .map_err(|e| draw_err(&p25, e))?;
        }
        colour_bar(
            &bar,
            -smax * 1e-3,
            smax * 1e-3,
            "dynamic sigma_yy, compression positive (kPa)",
        )
        .map_err(|e| draw_err(&p25, e))?;
        root.present().map_err(|e| draw_err(&p25, e))?;
    }
    Ok(p25)
}

/// Figs. 26 (displacement since the load start) and 27 (acceleration): vectors of DEM bodies
/// and FDM grid points.
#[allow(clippy::too_many_arguments)]
fn vectors(
    out: &Path,
    meta: &TrackMeta,
    base: &Snapshot,
    snaps: &[Snapshot],
    view: &View,
    fig: u32,
    name: &str,
    field: &str,
) -> Result<PathBuf, PostError> {
    let (w, hp) = view.size(1600);
    {
        let p = out.join(name);
        let mut sets = Vec::new();
        for s in snaps {
            let (dem_v, fdm_v) = if field == "displacement" {
                if s.dem.points.len() != base.dem.points.len() {
                    return Err(PostError::Invalid(format!(
                        "{}: {} disks, the load-start snapshot {} has {}",
                        s.dem_path.display(),
                        s.dem.points.len(),
                        base.dem_path.display(),
                        base.dem.points.len()
                    )));
                }
                let d: Vec<[f64; 2]> = s
                    .dem
                    .points
                    .iter()
                    .zip(&base.dem.points)
                    .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
                    .collect();
                let u = s.fdm.point_vectors("displacement", &s.fdm_path)?;
                let u0 = base.fdm.point_vectors("displacement", &base.fdm_path)?;
                let f: Vec<[f64; 2]> = u
                    .iter()
                    .zip(&u0)
                    .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
                    .collect();
                (d, f)
            } else {
                (
                    s.dem.point_vectors("acceleration", &s.dem_path)?,
                    s.fdm.point_vectors("acceleration", &s.fdm_path)?,
                )
            };
            // the rail is left out: its accelerations are 10 to 100 times the ballast's and
            // would leave the ballast arrows invisible at a common scale
            let rail = |r: f64| r >= 0.5 * dem::rail::RAIL_RADIUS;
            let radius = s.dem.point_scalar("radius");
            let keep: Vec<[f64; 2]> = dem_v
                .iter()
                .enumerate()
                .map(|(i, v)| match &radius {
                    Some(r) if rail(r[i]) => [f64::NAN, f64::NAN],
                    _ => *v,
                })
                .collect();
            let dem_b = view.binned(&base.dem.points, &keep, 0.1);
            let fdm_b = view.binned(&s.fdm.points, &fdm_v, 0.2);
            sets.push((dem_b, fdm_b));
        }
        // arrow scale of each side: its 98th percentile of the binned magnitudes is drawn
        // 0.25 m long, longer arrows are capped at 0.5 m (a stone that leaves the bed, or one
        // bin of a loose stone, would otherwise shrink every other arrow to a dot)
        let reference = |k: usize| {
            let mut m: Vec<f64> = sets
                .iter()
                .flat_map(|s| if k == 0 { &s.0 } else { &s.1 })
                .map(|(_, v)| v[0].hypot(v[1]))
                .filter(|m| m.is_finite())
                .collect();
            m.sort_by(f64::total_cmp);
            let q = m
                .get(((m.len() as f64 * 0.98) as usize).min(m.len().saturating_sub(1)))
                .copied()
                .unwrap_or(0.0);
            (q.max(1e-30), m.last().copied().unwrap_or(0.0))
        };
        let ((dmax, dtop), (fmaxv, ftop)) = (reference(0), reference(1));
        let arrow = 0.25; // m of plot for each side's 98th percentile
        let unit = if field == "displacement" {
            ("mm", 1e3)
        } else {
            ("m/s2", 1.0)
        };
        let root = BitMapBackend::new(&p, (w, 2 * hp)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&p, e))?;
        let areas = root.split_evenly((2, 1));
        for (k, (s, (dem_b, fdm_b))) in snaps.iter().zip(&sets).enumerate() {
            let title = format!(
                "Fig. {fig}: {field} vectors{}, first wheel at x = {:.2} m (t = {:.3} s); arrows 0.25 m = 98th percentile, capped at 0.5 m: blue DEM bodies (no rail) {:.3} {u} (max {:.3}), red FDM grid {:.3} {u} (max {:.3})",
                if field == "displacement" { " since load start" } else { "" },
                meta.wheel_x(0, s.time) - meta.bed_x[0],
                s.time,
                dmax * unit.1,
                dtop * unit.1,
                fmaxv * unit.1,
                ftop * unit.1,
                u = unit.0
            );
            let mut chart = view.chart(&areas[k], &title).map_err(|e| draw_err(&p, e))?;
            view.mark_wheels(&mut chart, meta, s.time)
                .map_err(|e| draw_err(&p, e))?;
            for (set, scale, col) in [(fdm_b, arrow / fmaxv, RED), (dem_b, arrow / dmax, BLUE)] {
                chart
                    .draw_series(set.iter().map(|(c, v)| {
                        let a = view.map(*c);
                        let len = v[0].hypot(v[1]) * scale;
                        let k = if len > 2.0 * arrow {
                            2.0 * arrow / len
                        } else {
                            1.0
                        };
                        let b = (a.0 + v[0] * scale * k, a.1 + v[1] * scale * k);
                        // arrow head: two strokes at 25 degrees, a quarter of the length
                        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                        let (c25, s25) = (0.906_f64, 0.423_f64);
                        let h1 = (
                            b.0 - 0.25 * (c25 * dx - s25 * dy),
                            b.1 - 0.25 * (s25 * dx + c25 * dy),
                        );
                        let h2 = (
                            b.0 - 0.25 * (c25 * dx + s25 * dy),
                            b.1 - 0.25 * (-s25 * dx + c25 * dy),
                        );
                        PathElement::new(vec![a, b, h1, b, h2], col.stroke_width(1))
                    }))
                    .map_err(|e| draw_err(&p, e))?;
            }
        }
        root.present().map_err(|e| draw_err(&p, e))?;
        Ok(p.clone())
    }
}

/// The plotted window (model coordinates) and its mapping to the paper's x.
struct View {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    bed_left: f64,
}

type Chart<'a> = ChartContext<
    'a,
    BitMapBackend<'a>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

impl View {
    fn map(&self, p: [f64; 2]) -> (f64, f64) {
        (p[0] - self.bed_left, p[1])
    }

    fn inside(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x0 && p[0] <= self.x1 && p[1] >= self.y0 && p[1] <= self.y1
    }

    /// A cell is drawn when its centroid is inside the view (its corners are clamped to it).
    fn contains_cell(&self, v: &Vtu, z: usize) -> bool {
        let ids = v.cell(z);
        let n = ids.len().max(1) as f64;
        let c = ids.iter().fold([0.0, 0.0], |a, &i| {
            let p = v.points[i as usize];
            [a[0] + p[0] / n, a[1] + p[1] / n]
        });
        self.inside(c)
    }

    /// `p` moved into the view.
    fn clamp(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0].clamp(self.x0, self.x1), p[1].clamp(self.y0, self.y1)]
    }

    /// Image width and panel height in pixels for equal scales in x and y.
    fn size(&self, width: u32) -> (u32, u32) {
        let plot_w = width as f64 - 90.0;
        let h = plot_w * (self.y1 - self.y0) / (self.x1 - self.x0) + 80.0;
        (width, h.round().max(200.0) as u32)
    }

    fn chart<'a>(
        &self,
        area: &DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>,
        title: &str,
    ) -> Result<Chart<'a>, Box<dyn std::error::Error + 'a>> {
        let (a, b) = (self.x0 - self.bed_left, self.x1 - self.bed_left);
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 15))
            .margin(6)
            .x_label_area_size(34)
            .y_label_area_size(50)
            .build_cartesian_2d(a..b, self.y0..self.y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x from the bed's left end wall (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 12))
            .draw()?;
        Ok(chart)
    }

    /// The wheels inside the view at time `t`: a label P1.. and a tick above the rail.
    fn mark_wheels(
        &self,
        chart: &mut Chart<'_>,
        meta: &TrackMeta,
        t: f64,
    ) -> Result<(), Box<dyn std::error::Error>> {
        for j in 0..meta.wheel_offsets.len() {
            let x = meta.wheel_x(j, t);
            if x < self.x0 || x > self.x1 {
                continue;
            }
            let (px, _) = self.map([x, 0.0]);
            let top = self.y1 - 0.02 * (self.y1 - self.y0);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(px, top), (px, top - 0.15)],
                BLACK.stroke_width(3),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("P{}", j + 1),
                (px + 0.05, top),
                ("sans-serif", 16),
            )))?;
        }
        Ok(())
    }

    /// Mean vector per square cell of side `h` over the points inside the view (cell centre,
    /// mean vector), in a fixed order.
    fn binned(&self, pts: &[[f64; 2]], v: &[[f64; 2]], h: f64) -> Vec<([f64; 2], [f64; 2])> {
        let nx = ((self.x1 - self.x0) / h).ceil().max(1.0) as usize;
        let ny = ((self.y1 - self.y0) / h).ceil().max(1.0) as usize;
        let mut sum = vec![([0.0_f64; 2], 0usize); nx * ny];
        for (p, d) in pts.iter().zip(v) {
            if !(self.inside(*p) && d[0].is_finite() && d[1].is_finite()) {
                continue;
            }
            let i = (((p[0] - self.x0) / h) as usize).min(nx - 1);
            let j = (((p[1] - self.y0) / h) as usize).min(ny - 1);
            let c = &mut sum[j * nx + i];
            c.0[0] += d[0];
            c.0[1] += d[1];
            c.1 += 1;
        }
        sum.iter()
            .enumerate()
            .filter(|(_, c)| c.1 > 0)
            .map(|(k, c)| {
                let (i, j) = (k % nx, k / nx);
                (
                    [
                        self.x0 + (i as f64 + 0.5) * h,
                        self.y0 + (j as f64 + 0.5) * h,
                    ],
                    [c.0[0] / c.1 as f64, c.0[1] / c.1 as f64],
                )
            })
            .collect()
    }
}

fn colour_bar(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(60)
        .margin_right(60)
        .margin_top(4)
        .x_label_area_size(30)
        .build_cartesian_2d(lo..hi, 0.0..1.0)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_y_axis()
        .x_desc(label)
        .label_style(("sans-serif", 12))
        .draw()?;
    let n = 100;
    chart.draw_series((0..n).map(|i| {
        let a = lo + (hi - lo) * i as f64 / n as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
        Rectangle::new(
            [(a, 0.0), (b, 1.0)],
            colour((i as f64 + 0.5) / n as f64).filled(),
        )
    }))?;
    Ok(())
}
