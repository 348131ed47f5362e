//! Prints the range of every channel of a history file: `cargo run --example peek FILE.h5`.
fn main() {
    let path = std::env::args().nth(1).expect("history file");
    let h = record::read_history(std::path::Path::new(&path)).expect("readable history");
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
}
