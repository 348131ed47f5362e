//! Regenerates the shipped library sheets (scenarios/ballast/library), the grading figures
//! like the paper's Fig. 3, fill pictures like Fig. 2, the sleeper clump, and prints the tables
//! quoted in docs/physics.md, docs/verification.md and docs/benchmarks.md.
//! `cargo run --release -p ballast --example figures`
use ballast::fill::{quality, FillSpec};
use ballast::geom::P2;
use ballast::grading::{report, select, select_by, GradingScenario, SieveMeasure};
use ballast::library::library_round_trip;
use ballast::library::Stone;
use ballast::shapes::{generate, write_sheets, LibrarySpec};
use ballast::sleeper::{SleeperSpec, SleeperTemplate};
use record::plot::{write_png, Panel, Series};
use std::path::Path;

fn circle(c: P2, r: f64) -> (Vec<f64>, Vec<f64>) {
    let n = 24;
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64 * std::f64::consts::TAU;
            (c[0] + r * t.cos(), c[1] + r * t.sin())
        })
        .unzip()
}

fn closed(p: &[P2]) -> (Vec<f64>, Vec<f64>) {
    p.iter()
        .chain(p.first())
        .map(|q| (q[0] * 1e3, q[1] * 1e3))
        .unzip()
}

/// Two invisible one-point series that make the panel's x and y ranges equal, so that disks
/// look round in a near-square panel.
fn square(p: Panel, pts: &[P2]) -> Panel {
    let lo = pts
        .iter()
        .flat_map(|q| [q[0], q[1]])
        .fold(f64::INFINITY, f64::min)
        * 1e3;
    let hi = pts
        .iter()
        .flat_map(|q| [q[0], q[1]])
        .fold(f64::NEG_INFINITY, f64::max)
        * 1e3;
    let (c0, c1) = (
        0.5 * (pts.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min)
            + pts.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max))
            * 1e3,
        0.5 * (pts.iter().map(|q| q[1]).fold(f64::INFINITY, f64::min)
            + pts.iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max))
            * 1e3,
    );
    let h = 0.5 * (hi - lo);
    p.with(Series::new("", vec![c0 - h], vec![c1 - h]))
        .with(Series::new("", vec![c0 + h], vec![c1 + h]))
}

fn stone_panel(title: &str, s: &Stone) -> Panel {
    let (x, y) = closed(&s.outline);
    let mut p = Panel::new(title, "x (mm)", "y (mm)").with(Series::new("", x, y));
    p = square(p, &s.outline);
    for d in &s.disks {
        let (x, y) = circle([d.centre[0] * 1e3, d.centre[1] * 1e3], d.radius * 1e3);
        p = p.with(Series::new("", x, y));
    }
    p
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let figs = Path::new(env!("CARGO_MANIFEST_DIR")).join("figures");
    // shipped library sheets
    let spec = LibrarySpec::shipped();
    let lib_dir = root.join("scenarios/ballast/library");
    write_sheets(&generate(&spec), &spec, &lib_dir).unwrap();
    let tmp = std::env::temp_dir().join("ballast-figures");
    let lib = library_round_trip(&tmp).unwrap();
    let shapes = lib.shapes();
    // shape statistics table
    let st = lib.stats();
    let q = |f: &dyn Fn(&ballast::geom::ShapeStats) -> f64| {
        let mut v: Vec<f64> = st.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        format!("{m:.3} | {sd:.3} | {:.3} | {:.3}", v[0], v[v.len() - 1])
    };
    println!("| aspect ratio (ellipse) | {} |", q(&|s| s.aspect_ratio));
    println!("| Feret ratio | {} |", q(&|s| s.feret_ratio));
    println!("| convexity | {} |", q(&|s| s.convexity));
    println!("| circularity | {} |", q(&|s| s.circularity));
    println!("| roundness 4A/(pi Fmax^2) | {} |", q(&|s| s.roundness));
    println!("| sieve size (mm) | {} |", q(&|s| s.feret_min * 1e3));
    println!(
        "| vertices after simplification | {:.1} | raw {:.1} |",
        lib.outlines
            .iter()
            .map(|o| o.points.len() as f64)
            .sum::<f64>()
            / st.len() as f64,
        lib.outlines
            .iter()
            .map(|o| o.raw_vertices as f64)
            .sum::<f64>()
            / st.len() as f64
    );
    println!("image path area error {:.5}", lib.mean_area_error());
    // fill pictures (Fig. 2)
    let pick = [0usize, 3];
    let mut panels = Vec::new();
    for &i in &pick {
        let c = Stone::from_outline(&shapes[i], &FillSpec::cluster(0.004));
        let k = Stone::from_outline(&shapes[i], &FillSpec::clump(0.004));
        let qc = quality(&c.outline, &c.disks);
        let qk = quality(&k.outline, &k.disks);
        panels.push(stone_panel(
            &format!(
                "{}: cluster fill, {} disks, area error {:.3}",
                lib.outlines[i].source,
                c.disks.len(),
                qc.area_error
            ),
            &c,
        ));
        panels.push(stone_panel(
            &format!(
                "{}: clump fill, {} disks, area error {:.4}",
                lib.outlines[i].source,
                k.disks.len(),
                qk.area_error
            ),
            &k,
        ));
    }
    write_png(&figs.join("fill-r4mm.png"), &panels, 560, 2240).unwrap();
    // gradings (Fig. 3)
    for name in [
        "grading-china-heavy-haul",
        "grading-china-shear-box",
        "grading-en13450",
        "grading-arema-4a",
    ] {
        let path = root.join(format!("scenarios/ballast/{name}.toml"));
        let sc = GradingScenario::from_file(&path).unwrap();
        let g = sc.validate().unwrap();
        let t = std::time::Instant::now();
        let sel = select(&g, &shapes, sc.solid_area(), sc.selection.seed).unwrap();
        for m in [
            SieveMeasure::MinFeret,
            SieveMeasure::MaxFeret,
            SieveMeasure::EquivalentDiameter,
        ] {
            let s2 = select_by(&g, &shapes, sc.solid_area(), sc.selection.seed, m).unwrap();
            println!("{name}: sieve measure {m:?}: {} stones", s2.stones.len());
        }
        let t_sel = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let stones = sel.build(&shapes, &sc.fill_spec().unwrap());
        let t_build = t.elapsed().as_secs_f64();
        let nd: usize = stones.iter().map(|s| s.disks.len()).sum();
        let r = report(&g, &sel);
        println!("{}", r.table());
        println!(
            "{name}: selection {t_sel:.3} s, fill of {} stones ({nd} disks) {t_build:.3} s",
            stones.len()
        );
        r.plot(&figs.join(format!("{name}.png"))).unwrap();
        r.write_csv(&figs.join(format!("{name}.csv"))).unwrap();
    }
    // sleeper (Fig. 7)
    let s = SleeperTemplate::build(&SleeperSpec::type_iii()).unwrap();
    println!(
        "sleeper: {} disks at pitch {:.4} mm ({} at touching pitch), area {:.5} m^2, disk density {:.1}, fastener at {:?} density {:.1}",
        s.disks.len(),
        s.pitch * 1e3,
        s.disks_at_touching_pitch,
        s.area,
        s.disk_density,
        s.fastener.centre,
        s.fastener_density
    );
    let (x, y) = closed(&s.outline);
    let mut p = Panel::new(
        &format!(
            "Type III sleeper clump: {} disks of 5 mm, pitch {:.2} mm; fastener 20 mm",
            s.disks.len(),
            s.pitch * 1e3
        ),
        "x (mm)",
        "y (mm)",
    )
    .with(Series::new("", x, y));
    let mut bb = s.outline.clone();
    bb.push([0.0, 0.27]);
    p = square(p, &bb);
    let (x, y) = circle(
        [s.fastener.centre[0] * 1e3, s.fastener.centre[1] * 1e3],
        s.fastener.radius * 1e3,
    );
    p = p.with(Series::new("", x, y));
    for d in &s.disks {
        let (x, y) = circle([d.centre[0] * 1e3, d.centre[1] * 1e3], d.radius * 1e3);
        p = p.with(Series::new("", x, y));
    }
    write_png(&figs.join("sleeper-type-iii.png"), &[p], 1000, 1000).unwrap();
    std::fs::remove_dir_all(tmp).ok();
}
