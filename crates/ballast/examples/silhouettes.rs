//! A user's own photographs through the image path: every PNG of DIR at SCALE m per pixel,
//! filled with disks of RADIUS (default 0.004 m, clump fill), one row per stone.
//! `cargo run --release -p ballast --example silhouettes -- DIR SCALE [RADIUS] [cluster]`
use ballast::fill::FillSpec;
use ballast::library::{stones_from_dir, summary_table, ImageOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 3 {
        eprintln!("usage: silhouettes DIR SCALE_M_PER_PX [RADIUS_M] [cluster]");
        std::process::exit(2);
    }
    let parse = |s: &str, what: &str| -> f64 {
        s.parse().unwrap_or_else(|_| {
            eprintln!("{what} = {s:?}: not a number");
            std::process::exit(2)
        })
    };
    let scale = parse(&a[2], "SCALE");
    let r = a.get(3).map(|s| parse(s, "RADIUS")).unwrap_or(0.004);
    let spec = if a.get(4).map(|s| s == "cluster").unwrap_or(false) {
        FillSpec::cluster(r)
    } else {
        FillSpec::clump(r)
    };
    match stones_from_dir(
        std::path::Path::new(&a[1]),
        scale,
        &ImageOptions::default(),
        &spec,
    ) {
        Ok(rows) => print!("{}", summary_table(&rows)),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
