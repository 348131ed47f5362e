//! Prints the range of every channel of a history file, and optionally plots some of them:
//! `cargo run --release --example peek FILE.h5 [OUT.png CHANNEL...]`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("history file");
    let h = record::read_history(std::path::Path::new(path)).expect("readable history");
    println!(
        "{} samples, t = {} .. {}",
        h.time.len(),
        h.time[0],
        h.time[h.time.len() - 1]
    );
    for c in &h.channels {
        let (mn, mx) = c
            .values
            .iter()
            .fold((f64::MAX, f64::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
        println!(
            "{:<28} {:>12.4e} .. {:>12.4e} {} (first {:.4e})",
            c.name, mn, mx, c.unit, c.values[0]
        );
    }
    if let Some(png) = args.get(2) {
        let panels: Vec<record::plot::Panel> =
            args[3..]
                .iter()
                .map(|name| {
                    let c = h.channel(name).expect("channel exists");
                    record::plot::Panel::new(name, "t (s)", &c.unit).with(
                        record::plot::Series::new(name, h.time.clone(), c.values.clone()),
                    )
                })
                .collect();
        record::plot::write_png(
            std::path::Path::new(png),
            &panels,
            900,
            220 * panels.len() as u32,
        )
        .expect("png written");
    }
}
