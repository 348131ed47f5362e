//! The ballast verification cases with the tolerances of `ballast::verification::suite`.

use ballast::fill::FillSpec;
use ballast::grading::GradingScenario;
use ballast::image::read_png;
use ballast::library::library_round_trip;
use ballast::shapes::{generate, write_sheets, LibrarySpec};
use ballast::verification::{self, fill_qualities, grading_run};
use std::path::Path;

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("ballast-test-{name}-{}", std::process::id()))
}

#[test]
fn suite_passes_and_names_the_issue_cases() {
    let r = verification::suite();
    assert!(r.all_pass(), "{}", r.table());
    for n in ["fill_area_error_r4mm", "grading_max_deviation"] {
        assert!(r.case(n).is_some(), "missing case {n}");
    }
}

#[test]
fn library_fill_and_grading_tolerances() {
    let dir = tmp("lib");
    let lib = library_round_trip(&dir).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(lib.outlines.len(), LibrarySpec::shipped().count);
    assert!(lib.mean_area_error() <= 0.01, "{}", lib.mean_area_error());
    assert!(lib
        .outlines
        .iter()
        .all(|o| o.holes == 0 && !o.touches_border));
    let shapes = lib.shapes();
    let q = fill_qualities(&shapes, &FillSpec::clump(0.004));
    let e = q.iter().map(|x| x.area_error).sum::<f64>() / q.len() as f64;
    assert!(e <= 0.05, "fill_area_error_r4mm {e}");
    // the touching fill (the paper's Fig. 2) fails this tolerance, as the packing fraction says
    let qc = fill_qualities(&shapes, &FillSpec::cluster(0.004));
    let ec = qc.iter().map(|x| x.area_error).sum::<f64>() / qc.len() as f64;
    assert!(ec > 0.05 && ec < 0.15, "{ec}");
    for text in [
        verification::CHINA_BED,
        verification::CHINA_SHEAR_BOX,
        verification::EN13450,
        verification::AREMA_4A,
    ] {
        let r = grading_run(text, &shapes).unwrap();
        assert!(r.max_deviation <= 0.05, "{}", r.table());
    }
}

#[test]
fn shipped_sheets_are_what_the_generator_makes() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ballast/library");
    let dir = tmp("sheets");
    let spec = LibrarySpec::shipped();
    let placed = write_sheets(&generate(&spec), &spec, &dir).unwrap();
    let mut files: Vec<_> = placed.iter().map(|p| p.file.clone()).collect();
    files.dedup();
    for f in files {
        let name = f.file_name().unwrap();
        let a = read_png(&f).unwrap();
        let b = read_png(&shipped.join(name)).unwrap();
        assert_eq!(a, b, "{name:?} differs from the shipped sheet");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn shipped_scenarios_parse() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ballast");
    for f in [
        "grading-china-heavy-haul.toml",
        "grading-china-shear-box.toml",
        "grading-en13450.toml",
        "grading-arema-4a.toml",
    ] {
        let s = GradingScenario::from_file(&root.join(f)).unwrap();
        s.fill_spec().unwrap();
    }
    let e = GradingScenario::from_file(&root.join("missing.toml")).unwrap_err();
    assert!(e.to_string().contains("missing.toml"));
}

#[test]
fn user_photographs_directory_path() {
    // a user's directory: one RGB-free greyscale silhouette written by the crate, plus junk
    let dir = tmp("photos");
    let spec = LibrarySpec {
        count: 3,
        ..LibrarySpec::shipped()
    };
    write_sheets(&generate(&spec), &spec, &dir).unwrap();
    std::fs::write(dir.join("notes.txt"), "not an image").unwrap();
    let o =
        ballast::library::outlines_from_dir(&dir, spec.pixel_size, &Default::default()).unwrap();
    assert_eq!(o.len(), 3);
    let empty = tmp("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = ballast::library::outlines_from_dir(&empty, 1e-3, &Default::default()).unwrap_err();
    assert!(e.to_string().contains(".png"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&empty).ok();
}

#[test]
fn bed_stones_same_on_one_thread_and_every_stone_has_disks() {
    let dir = tmp("threads");
    let lib = library_round_trip(&dir).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let shapes = lib.shapes();
    let sc: GradingScenario = toml::from_str(verification::AREMA_4A).unwrap();
    let g = sc.validate().unwrap();
    let sel = ballast::grading::select(&g, &shapes, sc.solid_area(), sc.selection.seed).unwrap();
    let spec = sc.fill_spec().unwrap();
    let many = sel.build(&shapes, &spec);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| sel.build(&shapes, &spec));
    assert_eq!(many, one);
    assert!(many.iter().all(|s| !s.disks.is_empty()));
    // disks of a clump stay inside the outline up to 0.1 r (edge rule) everywhere
    for s in many.iter().take(200) {
        for d in &s.disks {
            let depth = ballast::geom::depth(&s.outline, d.centre);
            assert!(
                depth >= 0.9 * d.radius - 1e-9 || s.disks.len() == 1,
                "{depth}"
            );
        }
    }
    // placing keeps distances
    let p = many[0].placed([1.0, 2.0], 0.7);
    let a = ballast::geom::dist(
        many[0].disks[0].centre,
        many[0].disks[1 % many[0].disks.len()].centre,
    );
    let b = ballast::geom::dist(p[0].centre, p[1 % p.len()].centre);
    assert!((a - b).abs() < 1e-12);
}

#[test]
fn noisy_photograph_still_gives_the_stones() {
    // three library stones on one sheet with Gaussian noise of 0.2 grey levels (so that single
    // pixels cross the threshold: specks outside, pinholes inside), as a poor photograph would
    // have: Otsu + the blob and hole filters + simplification recover them
    let dir = tmp("noisy");
    let spec = LibrarySpec {
        count: 3,
        sheet_px: 700,
        ..LibrarySpec::shipped()
    };
    let gen = generate(&spec);
    let placed = write_sheets(&gen, &spec, &dir).unwrap();
    let mut img = read_png(&placed[0].file).unwrap();
    let mut rng = ballast::rng::SplitMix64::new(5);
    for v in img.v.iter_mut() {
        *v = (*v + 0.2 * rng.normal()).clamp(0.0, 1.0);
    }
    let noisy = dir.join("noisy.png");
    ballast::image::write_png(&noisy, &img).unwrap();
    std::fs::remove_file(&placed[0].file).unwrap();
    let o =
        ballast::library::outlines_from_dir(&dir, spec.pixel_size, &Default::default()).unwrap();
    assert_eq!(o.len(), 3);
    let mut a: Vec<f64> = o.iter().map(|x| x.area).collect();
    let mut b: Vec<f64> = gen.iter().map(|g| ballast::geom::signed_area(g)).collect();
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    for (x, y) in a.iter().zip(&b) {
        assert!((x / y - 1.0).abs() < 0.02, "{x} {y}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
