//! The sleeper clump of a DEM scenario's `preset = "sleeper"`: 548 disks of 5 mm, the disk
//! count and radius of the paper's type III sleeper (section 2.1.2).
//!
//! This is the stand-alone DEM's sleeper (the coupled quick scenario and the DEM verification
//! cases use it). The track builder lays its sleepers from the ballast crate's
//! `ballast::sleeper::SleeperTemplate`, which fills the rail-seat trapezoid on a hexagonal
//! lattice. The two give different disk positions with the same count, radius and mass, and
//! both stay: the runs made with each depend on its disks bit for bit.

/// Disk centres and radii of the preset sleeper with its bottom centre at (x, y): rows of
/// touching 5 mm disks 1.8 r apart (neighbouring rows overlap), 29 disks wide at the bottom and
/// one fewer every fourth row, until there are 548 (21 rows, the top one partial; 0.29 m
/// wide, 0.19 m high).
pub fn stacked_rows(x: f64, y: f64) -> Vec<([f64; 2], f64)> {
    let r = 0.005;
    let mut out = Vec::with_capacity(548);
    let mut row = 0usize;
    while out.len() < 548 {
        let n = 29usize.saturating_sub(row / 4).max(10);
        let y0 = y + r + row as f64 * 1.8 * r;
        let width = (n - 1) as f64 * 2.0 * r;
        for c in 0..n {
            if out.len() == 548 {
                break;
            }
            out.push(([x - 0.5 * width + c as f64 * 2.0 * r, y0], r));
        }
        row += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_has_548_disks_with_the_bottom_row_on_y() {
        let d = stacked_rows(1.0, 2.0);
        assert_eq!(d.len(), 548);
        let bottom = d.iter().map(|p| p.0[1] - p.1).fold(f64::INFINITY, f64::min);
        assert!((bottom - 2.0).abs() < 1e-12, "{bottom}");
        let mean_x = d.iter().map(|p| p.0[0]).sum::<f64>() / 548.0;
        assert!((mean_x - 1.0).abs() < 0.01, "{mean_x}");
    }
}
