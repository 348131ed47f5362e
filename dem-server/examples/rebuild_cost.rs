//! The cost of the DEM's neighbour-list rebuild on a real coupled state (docs/benchmarks.md):
//! builds the DEM side of a compiled coupled scenario, restores one of its checkpoints and
//! takes STEPS steps with a rebuild forced in each, then prints the stage times and a hash of
//! the contact lists (so two builds of the rebuild can be compared for identical lists).
//!
//! `cargo run --release -p dem-server --example rebuild_cost --
//!  OUT/coupled.toml OUT/checkpoints N [STEPS]`

use coupling::DemSide;
use dem_server::adapter::{DemCoupled, DemScenario};
use std::hash::{Hash, Hasher};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        return Err("usage: rebuild_cost COUPLED.toml CHECKPOINT_DIR N [STEPS]".into());
    }
    let sc = DemScenario::read(std::path::Path::new(&a[1]))?;
    let steps: usize = a.get(4).map(|s| s.parse()).transpose()?.unwrap_or(20);
    let mut side = DemCoupled::new(&sc.coupling, &sc.dem, sc.wheel.as_ref(), None)?;
    side.checkpoint_dir = Some(PathBuf::from(&a[2]));
    side.restore(&coupling::checkpoint_tag(a[3].parse()?))?;
    let t0 = std::time::Instant::now();
    let mut hash = std::collections::hash_map::DefaultHasher::new();
    side.pipe.timers = Default::default();
    for _ in 0..steps {
        side.world.dirty = true;
        side.pipe.step(&side.params, &mut side.world)?;
        for c in &side.world.contacts.disk {
            (c.i, c.j, c.bond).hash(&mut hash);
        }
        for c in &side.world.contacts.wall {
            (
                c.disk,
                c.wall,
                c.fs.to_bits(),
                c.point[0].to_bits(),
                c.point[1].to_bits(),
            )
                .hash(&mut hash);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "{} disks, {} walls, {} disk pairs, {} wall contacts",
        side.world.disks.len(),
        side.world.walls.len(),
        side.world.contacts.disk.len(),
        side.world.contacts.wall.len()
    );
    println!(
        "{steps} steps with a rebuild each: {:.2} ms per step; contact-list hash {:016x}",
        1e3 * wall / steps as f64,
        hash.finish()
    );
    print!("{}", side.pipe.timers.report());
    Ok(())
}
