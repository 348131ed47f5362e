//! Runs the ballast suite and prints its table; `--out PATH` also writes the JSON.
//! `cargo run --release -p ballast --example verify -- --out target/verify/ballast.json`
fn main() {
    let t = std::time::Instant::now();
    let r = ballast::verification::suite();
    println!("{}", r.table());
    eprintln!("suite took {:.2} s", t.elapsed().as_secs_f64());
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--out") {
        if let Some(p) = args.get(i + 1) {
            r.write_json(std::path::Path::new(p)).expect("write report");
        }
    }
    std::process::exit(if r.all_pass() { 0 } else { 1 });
}
