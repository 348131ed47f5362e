//! The automatic time step (`track.time.dt = "auto"`).
//!
//! Rule: dt = safety x min(dt_DEM, dt_FDM), rounded down to three significant digits, where
//! - dt_DEM is PFC's stable-step estimate of the built DEM world (`dem::stable_dt`: min over
//!   free bodies of sqrt(m / k_tran) and sqrt(I / k_rot), k summing the contacts, the rail's
//!   parallel bonds (k_bar A and k_bar I, Eq. 1-3) and, once they exist, fasteners and springs);
//!   for the paper's track the rail disks set it (about 3.7e-6 s: 11.25 kg on 2 x 1.4e11 N/m);
//! - dt_FDM is the explicit FDM limit of the built block (`fdm::model::Model::stable_dt`: the
//!   zone limit reduced for Rayleigh damping, Belytschko and Hughes 1983), the same estimate
//!   as fdm-server's first check (before the geostatic stage and the viscous boundary; on the
//!   paper's block 2.03e-5 s, against 1.75e-5 s after them: `safety` covers the difference);
//! - safety defaults to 0.8. Both sides then run the same dt (the paper's constraint, 2.3).
//!
//! `dem::stable_dt` (not the later `dem::critical_dt`, which is larger or equal) because
//! `dem::scenario::Scenario::build` enforces it. The FDM limit is taken before the geostatic
//! stage (`fdm::run::critical_dt` runs it: minutes for the paper's block), so the foundation's
//! modulus law (Eq. 8) is at its floor. It matters only for multi-rate coupling
//! (`track.time.dem_substeps`): with one DEM step per FDM step the DEM's limit, 5.5 times
//! smaller on the paper's track, sets dt.

/// Stable steps of the two sides (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub dem: f64,
    pub fdm: f64,
    /// Weight (N) of the DEM's free bodies with their centre in the probed x range: what rests
    /// on the FDM surface there (the bed's stones, sleepers and fasteners and the rail over it).
    pub weight: f64,
}

impl Limits {
    /// The smaller one.
    pub fn min(&self) -> f64 {
        self.dem.min(self.fdm)
    }
}

/// Builds both sides from their scenario values and returns their stable steps, and the
/// DEM's weight over `x_range` (the bed between its end walls). Neither estimate reads a
/// step: the DEM is built without its step checks
/// ([`dem::scenario::Scenario::build_without_step`]) and the FDM's `solver.dt` is optional.
pub fn limits(
    dem_sc: &dem::scenario::Scenario,
    fdm_sc: &fdm::scenario::Scenario,
    x_range: [f64; 2],
) -> Result<Limits, String> {
    let m = dem_sc
        .build_without_step()
        .map_err(|e| format!("dem part: {e}"))?;
    let dem = dem::stable_dt(&m.world, m.params.skin);
    let b = &m.world.bodies;
    let g = m.params.gravity[0].hypot(m.params.gravity[1]);
    let weight = (0..b.len())
        .filter(|&i| b.motion[i].fix == [false; 3])
        .filter(|&i| (x_range[0]..=x_range[1]).contains(&b.pos[i][0]))
        .map(|i| b.mass[i] * g)
        .sum();
    let damping = (fdm_sc.damping.ratio, fdm_sc.damping.frequency);
    let checked = fdm_sc
        .clone()
        .check()
        .map_err(|e| format!("fdm part: {e}"))?;
    let mut model = checked.model();
    // the Rayleigh damping as fdm-server's first check sets it (`fdm::run::prepare`): its
    // stiffness term over-damps the grid's highest mode and cuts the limit 6.6 times on the
    // paper's block (3 % at 11 Hz: 1.34e-4 -> 2.03e-5 s)
    if damping.0 > 0.0 {
        model.damping = fdm::Damping::rayleigh(damping.0, damping.1.unwrap_or(1.0));
    }
    let fdm = model.stable_dt();
    Ok(Limits { dem, fdm, weight })
}

/// safety x min, rounded down to three significant digits.
pub fn auto_dt(l: &Limits, safety: f64) -> f64 {
    round_down(safety * l.min())
}

/// Rounds down to three significant digits.
pub fn round_down(x: f64) -> f64 {
    if !(x > 0.0 && x.is_finite()) {
        return x;
    }
    let e = x.log10().floor() - 2.0;
    let p = 10f64.powf(e);
    (x / p).floor() * p
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn rounds_down() {
        assert!((round_down(3.7689e-6) - 3.76e-6).abs() < 1e-15);
        assert!(round_down(3.7689e-6) <= 3.7689e-6);
        let l = Limits {
            dem: 4e-6,
            fdm: 1e-4,
            weight: 0.0,
        };
        assert!((auto_dt(&l, 0.8) - 3.2e-6).abs() < 1e-15);
    }
}
