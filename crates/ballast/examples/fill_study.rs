//! Fill quality and shape statistics of the shipped library, for several fills and radii.
//! `cargo run --release -p ballast --example fill_study`
use ballast::fill::{quality, FillSpec};
use ballast::geom::shape_stats;
use ballast::library::{outlines_from_dir, ImageOptions, Stone};
use ballast::shapes::{generate, write_sheets, LibrarySpec};

fn main() {
    let spec = LibrarySpec::shipped();
    let dir = std::env::temp_dir().join("ballast-fill-study");
    let t = std::time::Instant::now();
    let gen = generate(&spec);
    write_sheets(&gen, &spec, &dir).unwrap();
    let outs = outlines_from_dir(&dir, spec.pixel_size, &ImageOptions::default()).unwrap();
    println!(
        "{} outlines in {:.2} s",
        outs.len(),
        t.elapsed().as_secs_f64()
    );
    let st: Vec<_> = outs.iter().map(|o| shape_stats(&o.points)).collect();
    let m = |f: &dyn Fn(&ballast::geom::ShapeStats) -> f64| {
        st.iter().map(f).sum::<f64>() / st.len() as f64
    };
    println!(
        "AR {:.3} feret ratio {:.3} convexity {:.3} circularity {:.3} roundness {:.3}",
        m(&|s| s.aspect_ratio),
        m(&|s| s.feret_ratio),
        m(&|s| s.convexity),
        m(&|s| s.circularity),
        m(&|s| s.roundness)
    );
    for r in [2e-3, 3e-3, 4e-3, 5e-3, 6e-3] {
        let mut coarse = FillSpec::clump(r);
        coarse.edge = Some(ballast::fill::EdgeDisks {
            depth: r,
            spacing: r,
        });
        for (name, f) in [
            ("cluster", FillSpec::cluster(r)),
            ("clump", FillSpec::clump(r)),
            ("clump-e1", coarse),
        ] {
            let t = std::time::Instant::now();
            let q: Vec<_> = outs
                .iter()
                .map(|o| {
                    let s = Stone::from_outline(&o.points, &f);
                    quality(&s.outline, &s.disks)
                })
                .collect();
            let n = q.len() as f64;
            println!(
                "r {:.0} mm {name:8} disks/stone {:6.1} area_err {:.4} bias {:+.4} symdiff {:.4} perim_err {:.4} ({:.2} s)",
                r * 1e3,
                q.iter().map(|x| x.n_disks as f64).sum::<f64>() / n,
                q.iter().map(|x| x.area_error).sum::<f64>() / n,
                q.iter().map(|x| x.area_bias).sum::<f64>() / n,
                q.iter().map(|x| x.sym_diff).sum::<f64>() / n,
                q.iter().map(|x| x.perimeter_error).sum::<f64>() / n,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
