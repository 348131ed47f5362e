//! PNG line plots for the paper-style figures (wheel forces, accelerations, stresses against
//! time or position). Panels stack vertically and share nothing but the image; each panel has
//! its own axes, labels and legend. Text uses the embedded DejaVu Sans, so plots have labels
//! on machines without system fonts.

use crate::RecordError;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The font is compiled in; failure would be a corrupted build, and text would then
        // simply be missing, which is why the error is not propagated.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

impl Series {
    pub fn new(name: &str, x: Vec<f64>, y: Vec<f64>) -> Series {
        Series {
            name: name.to_string(),
            x,
            y,
        }
    }
}

/// One set of axes with any number of lines.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Panel {
        Panel {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
        }
    }

    pub fn with(mut self, s: Series) -> Panel {
        self.series.push(s);
        self
    }

    fn range(&self) -> Option<((f64, f64), (f64, f64))> {
        let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
        let mut yr = xr;
        for s in &self.series {
            for (&x, &y) in s.x.iter().zip(&s.y) {
                if x.is_finite() && y.is_finite() {
                    xr = (xr.0.min(x), xr.1.max(x));
                    yr = (yr.0.min(y), yr.1.max(y));
                }
            }
        }
        if !xr.0.is_finite() {
            return None;
        }
        let pad = |r: (f64, f64)| {
            let span = (r.1 - r.0).abs();
            let d = if span > 0.0 {
                0.05 * span
            } else {
                0.5 * r.0.abs().max(1e-12)
            };
            (r.0 - d, r.1 + d)
        };
        Some((if xr.1 > xr.0 { xr } else { pad(xr) }, pad(yr)))
    }
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Writes `panels` stacked vertically into a PNG of `width` x `height` pixels.
pub fn write_png(
    path: &Path,
    panels: &[Panel],
    width: u32,
    height: u32,
) -> Result<(), RecordError> {
    if panels.is_empty() {
        return Err(RecordError::Invalid(format!(
            "plot {}: no panels to draw",
            path.display()
        )));
    }
    for p in panels {
        for s in &p.series {
            if s.x.len() != s.y.len() {
                return Err(RecordError::Length {
                    what: format!("plot series {:?} (x against y)", s.name),
                    expected: s.x.len(),
                    got: s.y.len(),
                });
            }
        }
    }
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
        }
    }
    register_font();
    let err =
        |e: &dyn std::fmt::Display| RecordError::Invalid(format!("plot {}: {e}", path.display()));
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let Some((xr, yr)) = panel.range() else {
            continue;
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        for (i, s) in panel.series.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            let pts =
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|(&x, &y)| (x, y));
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
        }
        if panel.series.iter().any(|s| !s.name.is_empty()) {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 13))
                .border_style(BLACK)
                .background_style(WHITE.mix(0.85))
                .draw()
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_with_two_panels() {
        let dir = std::env::temp_dir().join(format!("record-plot-{}", std::process::id()));
        let p = dir.join("fig.png");
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let a = Panel::new("wheel force", "time (s)", "P (kN)")
            .with(Series::new(
                "P1",
                t.clone(),
                t.iter().map(|x| 125.0 + x.sin()).collect(),
            ))
            .with(Series::new(
                "P2",
                t.clone(),
                t.iter().map(|x| 120.0 + x.cos()).collect(),
            ));
        let b = Panel::new("flat", "x", "y").with(Series::new("", vec![0.0, 1.0], vec![2.0, 2.0]));
        write_png(&p, &[a, b], 800, 600).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5_000);
        assert!(write_png(&p, &[], 10, 10).is_err());
        let bad = Panel::new("x", "x", "y").with(Series::new("s", vec![0.0], vec![]));
        assert!(write_png(&p, &[bad], 100, 100).is_err());
        std::fs::remove_dir_all(dir).ok();
    }
}
