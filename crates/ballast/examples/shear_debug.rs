//! Runs one shear test of a saved bed and prints disks outside the box at the end.
//! `cargo run --release -p ballast --example shear_debug -- BED SIGMA_KPA U_MM`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let bed = ballast::bed::Bed::read(std::path::Path::new(&a[1])).unwrap();
    let sh = ballast::shear::ShearToml {
        shear_displacement_m: a[3].parse::<f64>().unwrap() / 1e3,
        shear_speed_m_s: 0.02,
        ..Default::default()
    };
    let (c, mut w) = ballast::shear::shear_test_world(
        &bed,
        &bed.dem,
        &sh,
        a[2].parse::<f64>().unwrap() * 1e3,
        None,
    )
    .unwrap();
    w.sync_disks();
    println!("peak {:?} last sigma {}", c.peak(), c.sigma.last().unwrap());
    for (k, p) in w.disks.pos.iter().enumerate() {
        if p[0] < 0.0 || p[0] > bed.width + 0.03 || p[1] < 0.0 || p[1] > bed.height + 0.05 {
            println!("disk {k} body {} at {:?}", w.disks.body[k], p);
        }
    }
    for (k, e) in w.walls.ends.iter().enumerate() {
        println!("wall {k} {:?} force {:?}", e, w.walls.force[k]);
    }
}
