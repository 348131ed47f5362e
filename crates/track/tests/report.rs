//! `track report`: the Markdown section from finished run folders. Each test builds tiny fake
//! run folders (a `track.json` as `track check` writes it and a `track-meta.json` with the
//! fields the report reads) in a fresh temporary directory.

use record::{Case, Report};
use std::path::{Path, PathBuf};
use track::report::{section, write, Options};

/// A run folder with two of the nine cases: the sagging moment (`m` N m) and the ballast
/// order (`order`), plus the metadata; `command` is recorded when given.
fn fake_run(dir: &Path, m: f64, order: f64, command: Option<&str>) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let mut r = Report::new("track");
    r.push(Case::relative(
        "rail_moment_max_positive",
        m,
        32_000.0,
        0.25,
        "N m",
        "test",
    ));
    r.push(Case::absolute(
        "ballast_acc_015_over_030",
        order,
        1.0,
        0.0,
        "1",
        "test",
    ));
    r.write_json(&dir.join("track.json")).unwrap();
    let mut meta = serde_json::json!({
        "name": "quick-track",
        "dt": 1.485e-5,
        "dem_dt": 2.97e-6,
        "duration": 0.5,
    });
    if let Some(c) = command {
        meta["command"] = serde_json::Value::String(c.into());
    }
    std::fs::write(dir.join("track-meta.json"), meta.to_string()).unwrap();
    dir.to_path_buf()
}

fn row<'a>(s: &'a str, case: &str) -> &'a str {
    s.lines()
        .find(|l| l.starts_with(&format!("| `{case}`")))
        .unwrap_or_else(|| panic!("no row for {case} in\n{s}"))
}

/// Two runs either side of the 40 kN m limit: the mean (40.2 kN m) fails although one run
/// passes alone; the table gives the paper's and the field's values, the tolerance with its
/// range, the runs' spread, the count passing alone and a link to Fig. 17 relative to the
/// document's folder; the runs' lines give the recorded command or say it is not recorded.
#[test]
fn the_table_has_the_papers_value_ours_the_tolerance_and_the_spread() {
    let tmp = tempfile::tempdir().unwrap();
    let a = fake_run(
        &tmp.path().join("out/a"),
        39_600.0,
        1.0,
        Some("scripts/run-track.sh scenarios/quick-track.toml out/a"),
    );
    let b = fake_run(&tmp.path().join("out/b"), 40_800.0, 0.0, None);
    let doc = tmp.path().join("docs/validation.md");
    let opt = Options {
        section: Some("quick-track".into()),
        out: Some(doc.clone()),
        invocation: "track report out/a out/b".into(),
    };
    let s = section(&[a.clone(), b.clone()], &opt).unwrap();
    let m = row(&s, "rail_moment_max_positive");
    assert!(
        m.contains("[Fig. 17](../out/a/fig17_rail_moment.png)"),
        "{m}"
    );
    assert!(m.contains("| about 32 kN m |"), "{m}");
    assert!(m.contains("Nielsen and Oscarsson"), "{m}");
    assert!(m.contains("| 40.2 kN m |"), "{m}");
    assert!(m.contains("32.0 kN m +- 25 % (24.0-40.0)"), "{m}");
    assert!(m.contains("| 39.6-40.8 |"), "{m}");
    assert!(m.contains("**fail** (1 of 2 runs pass alone)"), "{m}");
    let o = row(&s, "ballast_acc_015_over_030");
    assert!(
        o.contains("| 0.500 |") && o.contains("| 1 exactly |") && o.contains("| 0-1 |"),
        "{o}"
    );
    assert!(s.contains("ours (mean of 2 runs)"), "{s}");
    assert!(s.contains("0 of 2 cases pass on the mean."), "{s}");
    assert!(
        s.contains("made by `scripts/run-track.sh scenarios/quick-track.toml out/a`"),
        "{s}"
    );
    assert!(
        s.contains("its command is not recorded in the run folder"),
        "{s}"
    );
    assert!(
        s.contains("DEM step 2.970e-6 s, FDM step 1.485e-5 s (5 DEM steps per FDM step)"),
        "{s}"
    );
    assert!(s.contains("written by `track report out/a out/b`"), "{s}");

    // one run inside: passes, no spread
    let s1 = section(std::slice::from_ref(&a), &opt).unwrap();
    let m1 = row(&s1, "rail_moment_max_positive");
    assert!(
        m1.contains("| 39.6 kN m |") && m1.contains("| pass |"),
        "{m1}"
    );
    assert!(m1.contains("one run"), "{m1}");
    assert!(s1.contains("2 of 2 cases pass."), "{s1}");
}

/// `write` puts the section between its markers and leaves the rest of the document; a new
/// file gets the markers; a document without them is refused and left unchanged.
#[test]
fn the_section_replaces_its_marked_place_and_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let doc = tmp.path().join("validation.md");
    std::fs::write(
        &doc,
        "# Validation\n\nhand-written\n<!-- track report: begin quick-track -->\nold table\n\
         <!-- track report: end quick-track -->\n\nmore text\n",
    )
    .unwrap();
    write(&doc, "| new |\n", Some("quick-track")).unwrap();
    let t = std::fs::read_to_string(&doc).unwrap();
    assert_eq!(
        t,
        "# Validation\n\nhand-written\n<!-- track report: begin quick-track -->\n| new |\n\
         <!-- track report: end quick-track -->\n\nmore text\n"
    );
    let fresh = tmp.path().join("sub/new.md");
    write(&fresh, "| x |\n", None).unwrap();
    assert_eq!(
        std::fs::read_to_string(&fresh).unwrap(),
        "<!-- track report: begin -->\n| x |\n<!-- track report: end -->\n"
    );
    let plain = tmp.path().join("plain.md");
    std::fs::write(&plain, "# no markers\n").unwrap();
    let e = write(&plain, "| x |\n", Some("quick-track"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plain.md") && e.contains("<!-- track report: begin quick-track -->"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&plain).unwrap(), "# no markers\n");
}

/// A folder that is not a finished run is refused naming the file that is missing and what
/// makes it; metadata without the fields the report reads is refused naming the field.
#[test]
fn a_bad_run_folder_gives_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = section(std::slice::from_ref(&empty), &Options::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("empty/track-meta.json: missing") && e.contains("finished track run"),
        "{e}"
    );
    // metadata but no track.json: `track check` has not been run
    let run = fake_run(&tmp.path().join("unchecked"), 35e3, 1.0, None);
    std::fs::remove_file(run.join("track.json")).unwrap();
    let e = section(std::slice::from_ref(&run), &Options::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unchecked/track.json: missing") && e.contains("track check"),
        "{e}"
    );
    // metadata without dt
    let run = fake_run(&tmp.path().join("nodt"), 35e3, 1.0, None);
    std::fs::write(
        run.join("track-meta.json"),
        r#"{"name": "q", "duration": 0.5}"#,
    )
    .unwrap();
    let e = section(std::slice::from_ref(&run), &Options::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("track-meta.json: no number \"dt\""), "{e}");
    assert!(section(&[], &Options::default()).is_err());
}
