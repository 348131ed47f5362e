//! Peak shear stresses of the shear sample against friction (calibration sensitivity).
//! `cargo run --release -p ballast --example cal_scan -- BED`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let bed = ballast::bed::Bed::read(std::path::Path::new(&a[1])).unwrap();
    let sh = ballast::verify_dem::calibration_shear();
    for mu in [0.3, 0.45, 0.55, 0.6, 0.65, 0.75, 0.9] {
        let p = ballast::calibrate::peaks(&bed, &sh, &[50e3, 150e3], mu, bed.dem.kn).unwrap();
        println!("mu {mu}: peaks {:.1} {:.1} kPa", p[0] / 1e3, p[1] / 1e3);
    }
}
