//! Realistic stone outlines from Fourier shape descriptors (Mollon and Zhao 2012, Granular
//! Matter 14:621-638), rendered as anti-aliased PNG silhouettes so that the shipped library
//! goes through the same image path as photographs.
//!
//! The outline is a polar radius about the centroid,
//!   r(theta) = r0 [1 + sum_{n=2}^{N} D_n cos(n theta - phi_n)],
//! with random phases phi_n and the normalised amplitude spectrum of Mollon and Zhao's
//! Packing2D program: D_2 sets elongation, D_3..D_7 = D_3 (n/3)^decay1 the irregularity band,
//! D_n = D_8 (n/8)^decay2 for n >= 8 the roughness band (straight lines on a log-log spectrum).
//! Each D_n is multiplied by (1 + cov g_n), g_n standard normal, Packing2D's mode-by-mode
//! coefficient of variation (TypeCOVSpectrum = 0). D_1 = 0 keeps the centroid at the origin to
//! first order; the exact centroid is recomputed from the polygon.

use crate::error::BallastError;
use crate::geom::{self, P2};
use crate::image::{write_png, Grey};
use crate::rng::SplitMix64;
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

/// Descriptor spectrum of one family of stones. D_2 is drawn per stone from [d2_min, d2_max]
/// so the library spans a range of elongations, as real ballast does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spectrum {
    pub d2_min: f64,
    pub d2_max: f64,
    pub d3: f64,
    pub decay1: f64,
    pub d8: f64,
    pub decay2: f64,
    /// Highest mode (64 in the Python port of Mollon and Zhao by J. K. Pierce).
    pub n_max: usize,
    pub cov: f64,
}

impl Spectrum {
    /// Crushed-rock ballast. D3 = 0.10, decay1 = -2, D8 = 0.015, decay2 = -2 are the values
    /// shipped in the Packing2D main input file (retrieved, docs/ballast-sources.md 1.1). D2 in
    /// 0.08..0.32 is this crate's choice, set so that the library's mean 2D aspect ratio falls
    /// in the 1.4-1.6 reported for ballast (docs/ballast-sources.md 2, marked unverified there),
    /// and cov 0.2 is this crate's choice too (Packing2D's default not retrieved).
    pub fn ballast() -> Spectrum {
        Spectrum {
            d2_min: 0.08,
            d2_max: 0.32,
            d3: 0.10,
            decay1: -2.0,
            d8: 0.015,
            decay2: -2.0,
            n_max: 64,
            cov: 0.2,
        }
    }

    /// Mean amplitude of mode n >= 3.
    pub fn amplitude(&self, n: usize) -> f64 {
        let n = n as f64;
        if n < 8.0 {
            self.d3 * (n / 3.0).powf(self.decay1)
        } else {
            self.d8 * (n / 8.0).powf(self.decay2)
        }
    }
}

/// One random outline with r0 = 1 and `n_vertices` vertices, counter-clockwise. Draws are
/// repeated (new phases) until r(theta) >= 0.25 everywhere, so the polar curve is a simple
/// star-shaped polygon.
pub fn fourier_outline(sp: &Spectrum, rng: &mut SplitMix64, n_vertices: usize) -> Vec<P2> {
    loop {
        let d2 = rng.range(sp.d2_min, sp.d2_max);
        let mut modes = Vec::with_capacity(sp.n_max);
        for n in 2..=sp.n_max {
            let mean = if n == 2 { d2 } else { sp.amplitude(n) };
            let d = (mean * (1.0 + sp.cov * rng.normal())).max(0.0);
            modes.push((n as f64, d, rng.range(0.0, TAU)));
        }
        let pts: Vec<P2> = (0..n_vertices)
            .map(|k| {
                let t = k as f64 / n_vertices as f64 * TAU;
                let r = 1.0
                    + modes
                        .iter()
                        .map(|&(n, d, ph)| d * (n * t - ph).cos())
                        .sum::<f64>();
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let rmin = pts
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt())
            .fold(f64::INFINITY, f64::min);
        if rmin >= 0.25 {
            return pts;
        }
    }
}

/// What the shipped library is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LibrarySpec {
    pub count: usize,
    pub seed: u64,
    /// Image scale (m per pixel).
    pub pixel_size: f64,
    /// Stones' sieve sizes (minimum Feret width) are log-uniform in this range (m).
    pub sieve_min: f64,
    pub sieve_max: f64,
    pub spectrum: Spectrum,
    /// Width and height of a sheet (pixels); stones are laid out in rows.
    pub sheet_px: usize,
}

impl LibrarySpec {
    /// 120 stones, sieve sizes 22.4 to 63 mm (the span of the Chinese and EN 13450 gradings),
    /// 0.25 mm per pixel (a 40 mm stone is 160 px across, as a photograph at 100 dpi of a
    /// stone on a sheet would be), seed 2012 after Mollon and Zhao.
    pub fn shipped() -> LibrarySpec {
        LibrarySpec {
            count: 120,
            seed: 2012,
            pixel_size: 0.25e-3,
            sieve_min: 22.4e-3,
            sieve_max: 63e-3,
            spectrum: Spectrum::ballast(),
            sheet_px: 1600,
        }
    }
}

/// The library's outlines as generated (before rendering), scaled to their sieve sizes (m).
pub fn generate(spec: &LibrarySpec) -> Vec<Vec<P2>> {
    let mut rng = SplitMix64::new(spec.seed);
    (0..spec.count)
        .map(|_| {
            let p = fourier_outline(&spec.spectrum, &mut rng, 512);
            let u = rng.uniform();
            let d = spec.sieve_min * (spec.sieve_max / spec.sieve_min).powf(u);
            let k = d / geom::feret(&p).0;
            geom::centred(&geom::scaled(&p, k))
        })
        .collect()
}

/// Coverage of each pixel by the polygon (translated by `off`, in pixels), by 4 x 4
/// supersampling with scanline spans, added into `cov`.
fn rasterise(p: &[P2], off: P2, px: f64, img_w: usize, img_h: usize, cov: &mut [f64]) {
    const S: usize = 4;
    let q: Vec<P2> = p
        .iter()
        .map(|v| [v[0] / px + off[0], v[1] / px + off[1]])
        .collect();
    let ylo = q
        .iter()
        .map(|v| v[1])
        .fold(f64::INFINITY, f64::min)
        .floor()
        .max(0.0) as usize;
    let yhi = (q
        .iter()
        .map(|v| v[1])
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil() as usize)
        .min(img_h);
    let n = q.len();
    let mut xs = Vec::new();
    for yrow in ylo..yhi {
        for sy in 0..S {
            // image y up in this frame; row index from the top is flipped when stored
            let y = yrow as f64 + (sy as f64 + 0.5) / S as f64;
            xs.clear();
            for i in 0..n {
                let (a, b) = (q[i], q[(i + 1) % n]);
                if (a[1] > y) != (b[1] > y) {
                    xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            xs.sort_by(f64::total_cmp);
            let row_top = img_h - 1 - yrow;
            for span in xs.chunks_exact(2) {
                let k0 = ((span[0] * S as f64 - 0.5).ceil().max(0.0)) as usize;
                let k1 = (span[1] * S as f64 - 0.5).floor();
                if k1 < 0.0 {
                    continue;
                }
                let k1 = (k1 as usize).min(img_w * S - 1);
                for k in k0..=k1 {
                    cov[row_top * img_w + k / S] += 1.0 / (S * S) as f64;
                }
            }
        }
    }
}

/// Where a generated outline was drawn: sheet file and centroid in the image frame (m, x right,
/// y up from the bottom-left corner, as `library::Outline::position`).
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    pub file: PathBuf,
    pub position: P2,
}

/// Renders `outlines` (m, centroid at the origin) dark on white onto sheets of
/// `spec.sheet_px` square pixels, rows of stones separated by at least 6 px, and writes
/// `dir/sheet_NN.png`. Returns where each outline went.
pub fn write_sheets(
    outlines: &[Vec<P2>],
    spec: &LibrarySpec,
    dir: &Path,
) -> Result<Vec<Placement>, BallastError> {
    let px = spec.pixel_size;
    let w = spec.sheet_px;
    let gap = 6.0;
    let mut sheets: Vec<Vec<(usize, P2)>> = vec![Vec::new()];
    let (mut x, mut y, mut row_h) = (gap, gap, 0.0f64);
    for (i, p) in outlines.iter().enumerate() {
        let lo = [
            p.iter().map(|v| v[0]).fold(f64::INFINITY, f64::min) / px,
            p.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min) / px,
        ];
        let hi = [
            p.iter().map(|v| v[0]).fold(f64::NEG_INFINITY, f64::max) / px,
            p.iter().map(|v| v[1]).fold(f64::NEG_INFINITY, f64::max) / px,
        ];
        let (bw, bh) = (hi[0] - lo[0], hi[1] - lo[1]);
        if bw + 2.0 * gap > w as f64 || bh + 2.0 * gap > w as f64 {
            return Err(BallastError::invalid(
                "library sheet_px",
                w,
                "too small for the largest stone at this pixel size",
            ));
        }
        if x + bw + gap > w as f64 {
            x = gap;
            y += row_h + gap;
            row_h = 0.0;
        }
        if y + bh + gap > w as f64 {
            sheets.push(Vec::new());
            x = gap;
            y = gap;
            row_h = 0.0;
        }
        let off = [(x - lo[0]).round(), (y - lo[1]).round()];
        sheets.last_mut().expect("one sheet").push((i, off));
        x += bw + gap;
        row_h = row_h.max(bh);
    }
    let mut placed = vec![
        Placement {
            file: PathBuf::new(),
            position: [0.0, 0.0]
        };
        outlines.len()
    ];
    for (s, items) in sheets.iter().enumerate() {
        let mut cov = vec![0.0; w * w];
        for &(i, off) in items {
            rasterise(&outlines[i], off, px, w, w, &mut cov);
        }
        let img = Grey {
            width: w,
            height: w,
            v: cov.iter().map(|c| 1.0 - c.min(1.0)).collect(),
        };
        let path = dir.join(format!("sheet_{s:02}.png"));
        write_png(&path, &img)?;
        for &(i, off) in items {
            placed[i] = Placement {
                file: path.clone(),
                position: [off[0] * px, off[1] * px],
            };
        }
    }
    Ok(placed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectrum_bands() {
        let s = Spectrum::ballast();
        assert!((s.amplitude(3) - 0.10).abs() < 1e-15);
        assert!((s.amplitude(6) - 0.025).abs() < 1e-15);
        assert!((s.amplitude(16) - 0.015 / 4.0).abs() < 1e-15);
    }

    #[test]
    fn outlines_are_simple_and_deterministic() {
        let sp = LibrarySpec {
            count: 5,
            ..LibrarySpec::shipped()
        };
        let a = generate(&sp);
        let b = generate(&sp);
        assert_eq!(a, b);
        for p in &a {
            assert!(geom::signed_area(p) > 0.0);
            let d = geom::feret(p).0;
            assert!(d >= sp.sieve_min * 0.999 && d <= sp.sieve_max * 1.001);
        }
    }
}
