//! `track report RUN... [--out FILE] [--section NAME]`: the validation cases of finished runs as
//! a Markdown section, so that docs/validation.md states what the software gives now and can be
//! regenerated from runs instead of being copied by hand.
//!
//! The section has the nine cases with the paper's simulation value and the field's (from the
//! paper, section 3.2), ours (the mean over the runs given, judged as `track ensemble` judges
//! it), the reference and tolerance, the spread over the runs (min-max), the verdict and a link
//! to the run's figure; then each run's scenario, step and the command that made it. The
//! values come from each run's `track.json` (written by `track check`), the scenario and step
//! from its `track-meta.json`.
//!
//! With `--out FILE` the section replaces the lines between `<!-- track report: begin NAME -->`
//! and `<!-- track report: end NAME -->` of FILE (the bare `begin`/`end` markers without
//! `--section`), leaving the rest of the file as it was; a new FILE is written with the
//! markers around the section. A FILE that exists without the markers is refused, so that a
//! hand-written document is never overwritten.

use crate::ensemble::{ensemble, EnsembleCase};
use crate::recordings::PostError;
use std::path::{Component, Path, PathBuf};

/// What the paper gives for one case: its own simulation, the field (or literature) value it
/// cites, and the figure it is drawn in (with the file `track figures` writes for it).
struct Paper {
    name: &'static str,
    paper: &'static str,
    field: &'static str,
    figure: u32,
    file: &'static str,
}

/// The nine cases of `check.rs`, in its order (the values of the paper's section 3.2).
const PAPER: &[Paper] = &[
    Paper {
        name: "rail_moment_max_positive",
        paper: "about 32 kN m",
        field: "close to Nielsen and Oscarsson (2004)",
        figure: 17,
        file: "fig17_rail_moment.png",
    },
    Paper {
        name: "rail_moment_max_negative",
        paper: "about 10 kN m",
        field: "close to Fallah Nafari et al. (2018)",
        figure: 17,
        file: "fig17_rail_moment.png",
    },
    Paper {
        name: "sleeper_displacement_max",
        paper: "about 1.2 mm",
        field: "about 1.2 mm",
        figure: 18,
        file: "fig18_sleeper_displacement.png",
    },
    Paper {
        name: "sleeper_acceleration_max",
        paper: "about 2.1 g",
        field: "about 2.1 g (20.6 m/s2)",
        figure: 20,
        file: "fig20_sleeper_acceleration.png",
    },
    Paper {
        name: "rail_acceleration_max",
        paper: "15 g (147 m/s2)",
        field: "10 g (98.1 m/s2)",
        figure: 19,
        file: "fig19_rail_acceleration.png",
    },
    Paper {
        name: "subgrade_stress_peak",
        paper: "61.8 kPa",
        field: "50 to 100 kPa",
        figure: 22,
        file: "fig22_subgrade_stress.png",
    },
    Paper {
        name: "subgrade_acceleration_peak",
        paper: "6 m/s2",
        field: "2 to 6 m/s2",
        figure: 23,
        file: "fig23_subgrade_acceleration.png",
    },
    Paper {
        name: "subgrade_stress_mean_x1_7.4",
        paper: "61.5 kPa",
        field: "-",
        figure: 24,
        file: "fig24_max_subgrade_stress.png",
    },
    Paper {
        name: "ballast_acc_015_over_030",
        paper: "0.15 m above 0.30 m (1)",
        field: "-",
        figure: 21,
        file: "fig21_ballast_acceleration.png",
    },
];

/// One run folder as the report names it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// The folder as given on the command line.
    pub dir: PathBuf,
    /// Scenario name (`track-meta.json` `name`).
    pub name: String,
    /// Coupled (FDM) step and DEM step (s).
    pub dt: f64,
    pub dem_dt: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// The command that made the run, when the run folder records it (`track-meta.json`
    /// `command`).
    pub command: Option<String>,
}

/// The options of one report.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The section's name (its markers carry it); `None`: the bare markers.
    pub section: Option<String>,
    /// The file the section goes to: figure links are made relative to its folder.
    pub out: Option<PathBuf>,
    /// The command line that made this report, stated under the table.
    pub invocation: String,
}

/// The section's two marker lines.
pub fn markers(section: Option<&str>) -> (String, String) {
    match section {
        Some(s) => (
            format!("<!-- track report: begin {s} -->"),
            format!("<!-- track report: end {s} -->"),
        ),
        None => (
            "<!-- track report: begin -->".into(),
            "<!-- track report: end -->".into(),
        ),
    }
}

/// Reads `track-meta.json` of a run: its name, steps, duration and, if recorded, command.
pub fn run_info(dir: &Path) -> Result<RunInfo, PostError> {
    let p = dir.join("track-meta.json");
    let text = std::fs::read_to_string(&p).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => PostError::MissingFile {
            path: p.display().to_string(),
            dir: dir.display().to_string(),
        },
        _ => PostError::Io {
            path: p.display().to_string(),
            source: e,
        },
    })?;
    // read as a plain JSON value: the report needs four fields and must not break when the
    // metadata gains others
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| PostError::Invalid(format!("{}: not valid JSON ({e})", p.display())))?;
    let num = |k: &str| -> Result<f64, PostError> {
        v.get(k).and_then(|x| x.as_f64()).ok_or_else(|| {
            PostError::Invalid(format!(
                "{}: no number {k:?} (written by `track build`)",
                p.display()
            ))
        })
    };
    let name = v
        .get("name")
        .and_then(|x| x.as_str())
        .ok_or_else(|| {
            PostError::Invalid(format!(
                "{}: no string \"name\" (written by `track build`)",
                p.display()
            ))
        })?
        .to_string();
    let dt = num("dt")?;
    let dem_dt = match v.get("dem_dt").and_then(|x| x.as_f64()) {
        Some(d) if d > 0.0 => d,
        _ => dt,
    };
    Ok(RunInfo {
        dir: dir.to_path_buf(),
        name,
        dt,
        dem_dt,
        duration: num("duration")?,
        command: v
            .get("command")
            .and_then(|x| x.as_str())
            .map(str::to_string),
    })
}

/// The Markdown section (without its markers) for the runs in `runs`.
pub fn section(runs: &[PathBuf], opt: &Options) -> Result<String, PostError> {
    if runs.is_empty() {
        return Err(PostError::Invalid(
            "track report: give at least one run folder".into(),
        ));
    }
    let infos = runs
        .iter()
        .map(|d| run_info(d))
        .collect::<Result<Vec<_>, _>>()?;
    let (_, cases) = ensemble(runs)?;
    Ok(render(&infos, &cases, opt))
}

/// The section from runs already read (`cases` as `track ensemble` gives them).
pub fn render(infos: &[RunInfo], cases: &[EnsembleCase], opt: &Options) -> String {
    let n = infos.len();
    let link_base = opt
        .out
        .as_ref()
        .and_then(|o| o.parent().map(Path::to_path_buf))
        .unwrap_or_default();
    let first = &infos[0].dir;
    let mut s = String::new();
    let ours = if n == 1 {
        "ours".to_string()
    } else {
        format!("ours (mean of {n} runs)")
    };
    s += &format!(
        "| case (figure) | paper's simulation | field or literature | {ours} | reference, tolerance | \
         spread over the runs (min-max) | result |\n"
    );
    s += "|---|---|---|---|---|---|---|\n";
    for c in cases {
        let p = PAPER.iter().find(|p| p.name == c.case.name);
        let (paper, field, fig) = match p {
            Some(p) => {
                let link = relative(&link_base, &first.join(p.file));
                (
                    p.paper,
                    p.field,
                    format!(" ([Fig. {}]({}))", p.figure, link.display()),
                )
            }
            None => ("-", "-", String::new()),
        };
        let verdict = if c.case.pass { "pass" } else { "**fail**" };
        let alone = if n > 1 {
            format!(" ({} of {n} runs pass alone)", c.passed)
        } else {
            String::new()
        };
        s += &format!(
            "| `{}`{fig} | {paper} | {field} | {} | {} | {} | {verdict}{alone} |\n",
            c.case.name,
            show(c.case.value, &c.case.unit),
            tolerance(&c.case),
            spread(c, n),
        );
    }
    let passed = cases.iter().filter(|c| c.case.pass).count();
    s += &format!(
        "\n{passed} of {} cases pass{}.\n\n",
        cases.len(),
        if n > 1 { " on the mean" } else { "" }
    );
    for i in infos {
        let step = if (i.dem_dt - i.dt).abs() <= 1e-12 * i.dt.abs() {
            format!("step {:.3e} s on both sides", i.dt)
        } else {
            format!(
                "DEM step {:.3e} s, FDM step {:.3e} s ({} DEM steps per FDM step)",
                i.dem_dt,
                i.dt,
                (i.dt / i.dem_dt).round()
            )
        };
        let cmd = match &i.command {
            Some(c) => format!("made by `{c}`"),
            None => "its command is not recorded in the run folder".to_string(),
        };
        s += &format!(
            "- `{}`: scenario `{}`, {step}, {:.3} s simulated; {cmd}.\n",
            i.dir.display(),
            i.name,
            i.duration
        );
    }
    if !opt.invocation.is_empty() {
        s += &format!("\nThis section was written by `{}`.\n", opt.invocation);
    }
    s
}

/// Puts `body` between the section's markers in `doc` (the text of an existing file).
pub fn splice(doc: &str, body: &str, section: Option<&str>) -> Result<String, PostError> {
    let (begin, end) = markers(section);
    let lines: Vec<&str> = doc.lines().collect();
    let find = |m: &str| lines.iter().position(|l| l.trim() == m);
    let (b, e) = match (find(&begin), find(&end)) {
        (Some(b), Some(e)) if b < e => (b, e),
        (Some(_), Some(_)) => {
            return Err(PostError::Invalid(format!(
                "the marker {end:?} comes before {begin:?}"
            )))
        }
        _ => {
            return Err(PostError::Invalid(format!(
                "no section to replace: the file needs the two lines {begin:?} and {end:?} \
                 around the place of the report"
            )))
        }
    };
    let mut out = String::new();
    for l in &lines[..=b] {
        out += l;
        out.push('\n');
    }
    out += body;
    if !body.ends_with('\n') {
        out.push('\n');
    }
    for l in &lines[e..] {
        out += l;
        out.push('\n');
    }
    Ok(out)
}

/// Writes the section to `file`: replaced between its markers when the file exists, a new
/// file with the markers otherwise.
pub fn write(file: &Path, body: &str, section: Option<&str>) -> Result<(), PostError> {
    let io = |source| PostError::Io {
        path: file.display().to_string(),
        source,
    };
    let text = if file.exists() {
        let doc = std::fs::read_to_string(file).map_err(io)?;
        splice(&doc, body, section)
            .map_err(|e| PostError::Invalid(format!("{}: {e}", file.display())))?
    } else {
        let (b, e) = markers(section);
        format!("{b}\n{body}{e}\n")
    };
    if let Some(d) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(io)?;
    }
    std::fs::write(file, text).map_err(io)
}

/// A value in the unit the paper prints (kN m, mm, kPa, m/s2).
fn show(v: f64, unit: &str) -> String {
    let (_, u) = scale(unit);
    if u.is_empty() || !v.is_finite() {
        number(v, unit)
    } else {
        format!("{} {u}", number(v, unit))
    }
}

/// The number of [`show`] without its unit.
fn number(v: f64, unit: &str) -> String {
    let (k, u) = scale(unit);
    if !v.is_finite() {
        return format!("{v}");
    }
    if u.is_empty() && v.fract() == 0.0 {
        // a 0/1 verdict (the ballast order) or a count
        return format!("{v:.0}");
    }
    sig3(v * k)
}

/// Factor and unit a SI value is printed in.
fn scale(unit: &str) -> (f64, &str) {
    match unit {
        "N m" => (1e-3, "kN m"),
        "m" => (1e3, "mm"),
        "Pa" => (1e-3, "kPa"),
        "1" | "" => (1.0, ""),
        u => (1.0, u),
    }
}

/// Three significant digits (the precision the paper's figures are read to).
fn sig3(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    let d = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.d$}")
}

/// "32.0 kN m +- 25 % (24.0-40.0)" for a relative case, "1 exactly" for one of tolerance 0
/// (the ballast order, whose reference of 1 reads alike either way).
fn tolerance(c: &record::Case) -> String {
    if c.tolerance == 0.0 {
        return format!("{} exactly", show(c.reference, &c.unit));
    }
    let relative = c.reference != 0.0
        && (!c.value.is_finite()
            || ((c.value - c.reference).abs() / c.reference.abs() - c.rel_error).abs()
                <= 1e-9 * c.rel_error.max(1.0));
    if relative {
        format!(
            "{} +- {:.0} % ({}-{})",
            show(c.reference, &c.unit),
            c.tolerance * 100.0,
            number(c.reference * (1.0 - c.tolerance), &c.unit),
            number(c.reference * (1.0 + c.tolerance), &c.unit)
        )
    } else {
        format!(
            "{} +- {}",
            show(c.reference, &c.unit),
            show(c.tolerance, &c.unit)
        )
    }
}

fn spread(c: &EnsembleCase, n: usize) -> String {
    if n == 1 {
        return "one run".into();
    }
    format!(
        "{}-{}",
        number(c.min, &c.case.unit),
        number(c.max, &c.case.unit)
    )
}

/// `target` relative to the folder `base` (both taken from the current folder when
/// relative), for a link that works from the document.
fn relative(base: &Path, target: &Path) -> PathBuf {
    let abs = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().unwrap_or_default().join(p)
        }
    };
    let norm = |p: PathBuf| {
        let mut out = Vec::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c.as_os_str().to_owned()),
            }
        }
        out
    };
    let b = norm(abs(base));
    let t = norm(abs(target));
    let common = b.iter().zip(&t).take_while(|(x, y)| x == y).count();
    let mut r = PathBuf::new();
    for _ in common..b.len() {
        r.push("..");
    }
    for c in &t[common..] {
        r.push(c);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_printed_in_the_papers_units_to_three_digits() {
        assert_eq!(show(43_210.0, "N m"), "43.2 kN m");
        assert_eq!(show(8.87e-4, "m"), "0.887 mm");
        assert_eq!(show(127.4, "m/s2"), "127 m/s2");
        assert_eq!(show(51_800.0, "Pa"), "51.8 kPa");
        assert_eq!(show(1.0, "1"), "1");
        assert_eq!(show(2.0 / 3.0, "1"), "0.667");
        assert_eq!(sig3(4.186), "4.19");
    }

    #[test]
    fn links_are_relative_to_the_documents_folder() {
        assert_eq!(
            relative(Path::new("docs"), Path::new("out/track/fig17.png")),
            PathBuf::from("../out/track/fig17.png")
        );
        assert_eq!(
            relative(Path::new("a/b"), Path::new("a/b/c/f.png")),
            PathBuf::from("c/f.png")
        );
    }

    #[test]
    fn splice_replaces_only_the_named_section() {
        let doc = "# T\n\ntext\n<!-- track report: begin q -->\nold\nold\n\
                   <!-- track report: end q -->\nafter\n";
        let s = splice(doc, "new\n", Some("q")).unwrap();
        assert_eq!(
            s,
            "# T\n\ntext\n<!-- track report: begin q -->\nnew\n<!-- track report: end q -->\nafter\n"
        );
        // the same body twice gives the same file: regenerating is idempotent
        assert_eq!(splice(&s, "new\n", Some("q")).unwrap(), s);
        let e = splice(doc, "new\n", Some("other")).unwrap_err().to_string();
        assert!(
            e.contains("<!-- track report: begin other -->") && e.contains("no section"),
            "{e}"
        );
        let e = splice(
            "<!-- track report: end -->\n<!-- track report: begin -->\n",
            "x",
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("comes before"), "{e}");
    }
}
