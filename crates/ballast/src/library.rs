//! The image path: PNG silhouettes with their scale -> thresholded field -> marching-squares
//! outlines (several stones per image, holes reported) -> Douglas-Peucker simplification ->
//! [`Stone`]s filled with disks. The shipped library and a user's own photographs go through
//! exactly this path ([`outlines_from_dir`]).

use crate::contour::{contours, Field};
use crate::error::BallastError;
use crate::fill::{fill_outline, Disk, FillSpec};
use crate::geom::{self, ShapeStats, P2};
use crate::image::{otsu, read_png, Grey};
use crate::shapes::{generate, write_sheets, LibrarySpec};
use crate::simplify::douglas_peucker_closed;
use std::path::Path;

/// Grey level separating stone from background.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// A fixed level in (0, 1).
    Fixed(f64),
    /// Otsu's level from the image's histogram (photographs with uneven exposure).
    Otsu,
}

/// Which side of the threshold is stone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Foreground {
    /// The background is the side the image border is on (mean border grey).
    Auto,
    Dark,
    Light,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageOptions {
    pub threshold: Threshold,
    pub foreground: Foreground,
    /// Douglas-Peucker tolerance in pixels. Chords cut convex arcs, so simplification shrinks
    /// the area by about (2/3) tol x perimeter; 0.5 px keeps that under 1 % for stones of more
    /// than about 100 px while dropping most of the marching-squares vertices.
    pub simplify_px: f64,
    /// Blobs smaller than this (pixels) are dust or noise and are skipped.
    pub min_area_px: f64,
}

impl Default for ImageOptions {
    fn default() -> Self {
        ImageOptions {
            threshold: Threshold::Otsu,
            foreground: Foreground::Auto,
            simplify_px: 0.5,
            min_area_px: 50.0,
        }
    }
}

/// One stone outline extracted from an image, in metres, counter-clockwise, centroid at the
/// origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// `file.png#k`, k counting the stones of the file in extraction order.
    pub source: String,
    pub points: Vec<P2>,
    /// Centroid in the image frame (m; x right, y up from the bottom-left pixel corner).
    pub position: P2,
    pub area: f64,
    /// Holes inside this stone (ignored by the fill, which fills them), and their total area.
    pub holes: usize,
    pub hole_area: f64,
    /// The stone reaches the image border, so its outline there is the border: probably cut.
    pub touches_border: bool,
    /// Vertices before simplification.
    pub raw_vertices: usize,
}

/// Extracts the stone outlines of one image (`scale` in m per pixel).
pub fn outlines_from_grey(
    img: &Grey,
    scale: f64,
    opts: &ImageOptions,
    source: &str,
) -> Result<Vec<Outline>, BallastError> {
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(BallastError::invalid(
            "scale",
            scale,
            "metres per pixel, must be > 0",
        ));
    }
    if img.width == 0 || img.height == 0 || img.v.len() != img.width * img.height {
        return Err(BallastError::invalid(
            &format!("image {source}"),
            format!("{} x {} with {} values", img.width, img.height, img.v.len()),
            "must be non-empty with width x height values",
        ));
    }
    if !(opts.simplify_px >= 0.0 && opts.min_area_px >= 0.0) {
        return Err(BallastError::invalid(
            "image options",
            format!(
                "simplify_px {} min_area_px {}",
                opts.simplify_px, opts.min_area_px
            ),
            "both must be >= 0 pixels",
        ));
    }
    let t = match opts.threshold {
        Threshold::Fixed(t) if t > 0.0 && t < 1.0 => t,
        Threshold::Fixed(t) => {
            return Err(BallastError::invalid("threshold", t, "must be in (0, 1)"))
        }
        Threshold::Otsu => otsu(img),
    };
    let (w, h) = (img.width, img.height);
    let dark = match opts.foreground {
        Foreground::Dark => true,
        Foreground::Light => false,
        Foreground::Auto => {
            let mut s = 0.0;
            let mut n = 0.0;
            for c in 0..w {
                s += img.at(c, 0) + img.at(c, h - 1);
                n += 2.0;
            }
            for r in 0..h {
                s += img.at(0, r) + img.at(w - 1, r);
                n += 2.0;
            }
            s / n > t
        }
    };
    // field positive inside the stone, padded by one background pixel so every contour closes;
    // grid y upward: grid row gy = height - row (row counted from the top), padding at 0.
    let (nx, ny) = (w + 2, h + 2);
    let bg = if dark { t - 1.0 } else { -t };
    let mut v = vec![bg; nx * ny];
    for row in 0..h {
        let gy = h - row;
        for col in 0..w {
            let lum = img.at(col, row);
            v[gy * nx + col + 1] = if dark { t - lum } else { lum - t };
        }
    }
    let field = Field {
        nx,
        ny,
        x0: -0.5 * scale,
        y0: -0.5 * scale,
        h: scale,
        v,
    };
    let loops = contours(&field);
    let min_area = opts.min_area_px * scale * scale;
    let (mut outers, mut holes): (Vec<Vec<P2>>, Vec<Vec<P2>>) =
        loops.into_iter().partition(|l| geom::signed_area(l) > 0.0);
    outers.retain(|l| geom::signed_area(l) >= min_area);
    holes.retain(|l| -geom::signed_area(l) >= 0.5 * min_area);
    let mut out = Vec::new();
    let (wx, hy) = (w as f64 * scale, h as f64 * scale);
    for (k, lp) in outers.iter().enumerate() {
        let (mut nh, mut ah) = (0, 0.0);
        for hl in &holes {
            if geom::contains(lp, hl[0]) {
                nh += 1;
                ah += -geom::signed_area(hl);
            }
        }
        let touches = lp.iter().any(|p| {
            p[0] < 0.6 * scale
                || p[1] < 0.6 * scale
                || p[0] > wx - 0.6 * scale
                || p[1] > hy - 0.6 * scale
        });
        let simp = douglas_peucker_closed(lp, opts.simplify_px * scale);
        let c = geom::centroid(&simp);
        let pts: Vec<P2> = simp.iter().map(|p| [p[0] - c[0], p[1] - c[1]]).collect();
        out.push(Outline {
            source: format!("{source}#{k}"),
            area: geom::signed_area(&pts),
            points: pts,
            position: c,
            holes: nh,
            hole_area: ah,
            touches_border: touches,
            raw_vertices: lp.len(),
        });
    }
    Ok(out)
}

pub fn outlines_from_png(
    path: &Path,
    scale: f64,
    opts: &ImageOptions,
) -> Result<Vec<Outline>, BallastError> {
    let img = read_png(path)?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    outlines_from_grey(&img, scale, opts, &name)
}

/// Every `*.png` of `dir` (sorted by file name, so the order is the same on every machine),
/// all at `scale` m per pixel. The entry point for a user's own photographs.
pub fn outlines_from_dir(
    dir: &Path,
    scale: f64,
    opts: &ImageOptions,
) -> Result<Vec<Outline>, BallastError> {
    let rd = std::fs::read_dir(dir).map_err(|e| BallastError::io(dir, e))?;
    let mut files: Vec<std::path::PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .map(|e| e.eq_ignore_ascii_case("png"))
                .unwrap_or(false)
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(BallastError::invalid(
            "silhouette directory",
            dir.display(),
            "must contain at least one .png file",
        ));
    }
    let mut out = Vec::new();
    for f in files {
        out.extend(outlines_from_png(&f, scale, opts)?);
    }
    Ok(out)
}

/// One stone of a user's silhouettes: outline, filled stone, shape statistics, fill quality.
#[derive(Debug, Clone, PartialEq)]
pub struct StoneReport {
    pub outline: Outline,
    pub stone: Stone,
    pub stats: geom::ShapeStats,
    pub fill: crate::fill::FillQuality,
}

/// The whole image path for a directory of PNG silhouettes at `scale` m per pixel: outlines,
/// stones filled by `spec`, their shape statistics and fill quality. What a command-line tool
/// calls for a user's own photographs (the shipped library goes through the same functions).
pub fn stones_from_dir(
    dir: &Path,
    scale: f64,
    opts: &ImageOptions,
    spec: &FillSpec,
) -> Result<Vec<StoneReport>, BallastError> {
    spec.validate("fill")?;
    let outs = outlines_from_dir(dir, scale, opts)?;
    use rayon::prelude::*;
    Ok(outs
        .into_par_iter()
        .map(|o| {
            let stone = Stone::from_outline(&o.points, spec);
            let fill = crate::fill::quality(&stone.outline, &stone.disks);
            StoneReport {
                stats: geom::shape_stats(&o.points),
                stone,
                fill,
                outline: o,
            }
        })
        .collect())
}

/// A plain-text table of [`stones_from_dir`]'s result, one row per stone and a mean row.
pub fn summary_table(rows: &[StoneReport]) -> String {
    let mut s = String::from(
        "stone                 sieve_mm  area_mm2  AR     convex  circ   disks  area_err  perim_err  holes  border\n",
    );
    for r in rows {
        s += &format!(
            "{:<21} {:8.2} {:9.1} {:6.3} {:6.3} {:6.3} {:6} {:9.4} {:10.4} {:6} {:6}\n",
            r.outline.source,
            r.stats.feret_min * 1e3,
            r.stats.area * 1e6,
            r.stats.aspect_ratio,
            r.stats.convexity,
            r.stats.circularity,
            r.fill.n_disks,
            r.fill.area_error,
            r.fill.perimeter_error,
            r.outline.holes,
            r.outline.touches_border
        );
    }
    let n = rows.len().max(1) as f64;
    let m = |f: &dyn Fn(&StoneReport) -> f64| rows.iter().map(f).sum::<f64>() / n;
    s += &format!(
        "mean ({:3} stones)      {:8.2} {:9.1} {:6.3} {:6.3} {:6.3} {:6.1} {:9.4} {:10.4}\n",
        rows.len(),
        m(&|r| r.stats.feret_min * 1e3),
        m(&|r| r.stats.area * 1e6),
        m(&|r| r.stats.aspect_ratio),
        m(&|r| r.stats.convexity),
        m(&|r| r.stats.circularity),
        m(&|r| r.fill.n_disks as f64),
        m(&|r| r.fill.area_error),
        m(&|r| r.fill.perimeter_error)
    );
    s
}

/// A stone ready for the DEM: outline and disks in its own frame (centroid at the origin).
/// A bonded cluster is its disks plus [`Stone::touching_pairs`] as bonds; a rigid clump is its
/// disks plus the outline's mass and moment of inertia. Serde-serialisable, so a selected bed
/// can be saved and reloaded without redoing the image path.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stone {
    /// Counter-clockwise, centroid at the origin (m).
    pub outline: Vec<P2>,
    /// Outline area (m^2).
    pub area: f64,
    pub disks: Vec<Disk>,
    /// 2D sieve size: minimum Feret width of the outline (m), see `grading`.
    pub sieve_size: f64,
}

impl Stone {
    /// Centres the outline on its centroid and fills it by `spec`.
    pub fn from_outline(outline: &[P2], spec: &FillSpec) -> Stone {
        let mut pts = geom::centred(outline);
        if geom::signed_area(&pts) < 0.0 {
            pts.reverse();
        }
        let mut disks = fill_outline(&pts, [0.0, 0.0], spec);
        if disks.is_empty() {
            // a stone narrower than the fill can represent still needs a body: one disk at
            // the centroid (the grading validation keeps stones at least one diameter wide)
            disks.push(Disk {
                centre: [0.0, 0.0],
                radius: spec.radius,
            });
        }
        Stone {
            area: geom::signed_area(&pts),
            sieve_size: geom::feret(&pts).0,
            outline: pts,
            disks,
        }
    }

    /// The same shape scaled by `k` and rotated by `angle` (rad), refilled by `spec`
    /// (the disk radius stays the DEM's, so a scaled stone has a different number of disks).
    pub fn transformed(outline: &[P2], k: f64, angle: f64, spec: &FillSpec) -> Stone {
        Stone::from_outline(&geom::rotated(&geom::scaled(outline, k), angle), spec)
    }

    /// Mass per unit out-of-plane thickness, rho A (kg/m): the outline's area, so that the
    /// stone weighs what the rock it represents weighs, whatever the fill.
    pub fn mass_per_thickness(&self, density: f64) -> f64 {
        density * self.area
    }

    /// Polar moment of inertia about the centroid per unit thickness, rho (Ixx + Iyy) of the
    /// outline (kg m).
    pub fn inertia_per_thickness(&self, density: f64) -> f64 {
        let (ixx, iyy, _) = geom::second_moments(&self.outline);
        density * (ixx + iyy)
    }

    /// The disks placed in the world: rotated by `angle` (rad) about the centroid, then moved
    /// to `position` (m). What a DEM builder calls at deposition.
    pub fn placed(&self, position: P2, angle: f64) -> Vec<Disk> {
        let (s, c) = angle.sin_cos();
        self.disks
            .iter()
            .map(|d| Disk {
                centre: [
                    position[0] + c * d.centre[0] - s * d.centre[1],
                    position[1] + s * d.centre[0] + c * d.centre[1],
                ],
                radius: d.radius,
            })
            .collect()
    }

    pub fn disk_centres(&self) -> Vec<P2> {
        self.disks.iter().map(|d| d.centre).collect()
    }

    pub fn disk_radii(&self) -> Vec<f64> {
        self.disks.iter().map(|d| d.radius).collect()
    }

    /// Pairs (i < j) of disks whose gap is at most `gap` (m): the bonds of a cluster.
    /// Touching lattice neighbours have gap 0 up to round-off, so a gap of 1e-3 r finds them.
    pub fn touching_pairs(&self, gap: f64) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for i in 0..self.disks.len() {
            for j in i + 1..self.disks.len() {
                let (a, b) = (self.disks[i], self.disks[j]);
                let d = geom::dist(a.centre, b.centre);
                if d - a.radius - b.radius <= gap {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out
    }
}

/// The shipped library after the image path, each outline matched to the polygon it was
/// drawn from.
pub struct LibraryRoundTrip {
    pub outlines: Vec<Outline>,
    /// For each outline, the generated polygon (m, centroid at the origin).
    pub generated: Vec<Vec<P2>>,
}

impl LibraryRoundTrip {
    /// Mean of |A_extracted - A_generated| / A_generated.
    pub fn mean_area_error(&self) -> f64 {
        self.outlines
            .iter()
            .zip(&self.generated)
            .map(|(o, g)| {
                let a = geom::signed_area(g);
                (o.area - a).abs() / a
            })
            .sum::<f64>()
            / self.outlines.len() as f64
    }

    pub fn shapes(&self) -> Vec<Vec<P2>> {
        self.outlines.iter().map(|o| o.points.clone()).collect()
    }

    pub fn stats(&self) -> Vec<ShapeStats> {
        self.outlines
            .iter()
            .map(|o| geom::shape_stats(&o.points))
            .collect()
    }
}

/// Generates the shipped library (`LibrarySpec::shipped`), writes its PNG sheets to `dir`,
/// reads them back through the image path and matches every outline to its generator polygon
/// by position. Errors if a stone is lost or found twice.
pub fn library_round_trip(dir: &Path) -> Result<LibraryRoundTrip, BallastError> {
    let spec = LibrarySpec::shipped();
    let gen = generate(&spec);
    let placed = write_sheets(&gen, &spec, dir)?;
    let outs = outlines_from_dir(dir, spec.pixel_size, &ImageOptions::default())?;
    if outs.len() != gen.len() {
        return Err(BallastError::invalid(
            "library round trip",
            format!("{} outlines read back", outs.len()),
            &format!("expected {} stones", gen.len()),
        ));
    }
    let mut generated = Vec::with_capacity(outs.len());
    let mut used = vec![false; gen.len()];
    for o in &outs {
        let file = o.source.split('#').next().unwrap_or("");
        let best = placed
            .iter()
            .enumerate()
            .filter(|(_, p)| {
                p.file
                    .file_name()
                    .map(|f| f.to_string_lossy() == file)
                    .unwrap_or(false)
            })
            .min_by(|a, b| {
                geom::dist(a.1.position, o.position)
                    .total_cmp(&geom::dist(b.1.position, o.position))
            })
            .map(|(i, _)| i);
        match best {
            Some(i) if !used[i] => {
                used[i] = true;
                generated.push(gen[i].clone());
            }
            _ => {
                return Err(BallastError::invalid(
                    "library round trip",
                    &o.source,
                    "matches no generated stone, or one already matched",
                ))
            }
        }
    }
    Ok(LibraryRoundTrip {
        outlines: outs,
        generated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A binary image with a filled disk and a square with a hole, dark on white.
    fn test_image() -> Grey {
        let (w, h) = (120, 80);
        let mut v = vec![1.0; w * h];
        for r in 0..h {
            for c in 0..w {
                let (x, y) = (c as f64 + 0.5, r as f64 + 0.5);
                let in_disk = (x - 30.0).powi(2) + (y - 40.0).powi(2) < 20.0f64.powi(2);
                let in_sq = (70.0..110.0).contains(&x) && (20.0..60.0).contains(&y);
                let in_hole = (85.0..95.0).contains(&x) && (35.0..45.0).contains(&y);
                if in_disk || (in_sq && !in_hole) {
                    v[r * w + c] = 0.0;
                }
            }
        }
        Grey {
            width: w,
            height: h,
            v,
        }
    }

    #[test]
    fn extracts_two_stones_with_areas_and_hole() {
        let s = 1e-3;
        let opts = ImageOptions {
            simplify_px: 0.1,
            ..Default::default()
        };
        let o = outlines_from_grey(&test_image(), s, &opts, "t").unwrap();
        assert_eq!(o.len(), 2);
        let (disk, sq) = if o[0].holes == 0 {
            (&o[0], &o[1])
        } else {
            (&o[1], &o[0])
        };
        // binary marching squares cuts pixel corners: area within 1 % of the true one
        assert_relative_eq!(
            disk.area,
            std::f64::consts::PI * 0.02f64.powi(2),
            max_relative = 0.01
        );
        assert_relative_eq!(sq.area, 0.04f64.powi(2), max_relative = 0.01);
        assert_eq!(sq.holes, 1);
        assert_relative_eq!(sq.hole_area, 1e-4, max_relative = 0.05);
        // square centroid at x = 90 px, y = 80 - 40 = 40 px
        assert_relative_eq!(sq.position[0], 0.090, epsilon = 2e-4);
        assert_relative_eq!(sq.position[1], 0.040, epsilon = 2e-4);
        assert!(sq.points.len() <= 12, "{}", sq.points.len());
        assert!(!disk.touches_border);
    }

    #[test]
    fn light_foreground_and_bad_scale() {
        let mut img = test_image();
        for x in img.v.iter_mut() {
            *x = 1.0 - *x;
        }
        let o = outlines_from_grey(&img, 1.0, &ImageOptions::default(), "t").unwrap();
        assert_eq!(o.len(), 2);
        let e = outlines_from_grey(&img, -1.0, &ImageOptions::default(), "t").unwrap_err();
        assert!(e.to_string().contains("scale"));
        let opts = ImageOptions {
            threshold: Threshold::Fixed(1.5),
            ..Default::default()
        };
        assert!(outlines_from_grey(&img, 1.0, &opts, "t").is_err());
    }

    #[test]
    fn stone_mass_inertia_and_bonds() {
        let sq = vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]];
        let s = Stone::from_outline(&sq, &FillSpec::cluster(0.004));
        assert_relative_eq!(s.mass_per_thickness(2600.0), 26.0, epsilon = 1e-9);
        // square: J = a^4 / 6
        assert_relative_eq!(s.inertia_per_thickness(1.0), 1e-4 / 6.0, epsilon = 1e-12);
        // interior lattice disks have six touching neighbours
        let pairs = s.touching_pairs(4e-6);
        assert!(
            pairs.len() > 2 * s.disks.len(),
            "{} {}",
            pairs.len(),
            s.disks.len()
        );
    }
}
