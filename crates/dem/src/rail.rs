//! The paper's rail as a DEM body chain (section 2.1.1, Table 3): its disk radius, its bending
//! stiffness, and the builder that lays the bonded disks. The scenario builder, the track
//! builder and the verification cases all take the rail's geometry from here, so the rail is
//! described in one place.

use crate::world::{BondKind, DemWorld, Material, Motion, ParallelBondSpec};
use crate::DemError;

/// Radius of the paper's rail disks (m, Table 3): disk k sits at x0 + 2 k r.
pub const RAIL_RADIUS: f64 = 0.075;

/// EI of the paper's rail: 214 GPa x 4489 cm4.
pub const RAIL_EI: f64 = 214e9 * 4489e-8;

/// The paper's rail (Table 3): disks of 75 mm at 490 kg/m3, t = 1.3 m, ball stiffness
/// 2.765e11 N/m (contact stiffness half of it), parallel bonds kn_bar 1.427e12,
/// ks_bar 5.5297e11 N/m3, lambda 0.497, strengths 1e10. Adds `n` touching disks along x from
/// `x0` at y = 0 and returns their disk indices.
pub fn rail(w: &mut DemWorld, n: usize, x0: f64) -> Result<Vec<u32>, DemError> {
    let mat = w.add_material(Material {
        density: 490.0,
        kn: 2.765e11 / 2.0,
        ks: 2.765e11 / 2.0,
        friction: 0.0,
        damping_normal: 0.0,
        damping_shear: 0.0,
        gamma_n: 0.0,
    })?;
    let r = RAIL_RADIUS;
    let mut ids = Vec::with_capacity(n);
    for k in 0..n {
        let b = w.add_disk([x0 + k as f64 * 2.0 * r, 0.0], r, mat, 1.3, Motion::free())?;
        ids.push(w.bodies.first_disk[b.0 as usize]);
    }
    let spec = ParallelBondSpec {
        kn: 1.427e12,
        ks: 5.5297e11,
        radius_multiplier: 0.497,
        normal_strength: 1e10,
        shear_strength: 1e10,
    };
    for k in 1..n {
        w.add_bond(ids[k - 1], ids[k], BondKind::Parallel(spec))?;
    }
    Ok(ids)
}
