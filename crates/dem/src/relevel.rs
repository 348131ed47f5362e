//! Re-levelling the fasteners: the rail fastened anew over sleepers that rest on their ballast,
//! as a track is laid and as its maintenance re-levels it after traffic has settled its
//! sleepers unevenly.
//!
//! A fastener is a contact bond between a fastener disk on the sleeper and a rail disk; its
//! normal force is kn (overlap - rest). Under traffic the ballast under some sleepers compacts
//! more than under others, and those sleepers hang from the rail: their fasteners pull. In a
//! re-levelling window each fastener's rest overlap relaxes, with time constant `tau`, towards
//! the value at which the bond carries `force` (the rail's weight per seat):
//!
//! rest <- rest + (overlap - force / kn - rest) min(1, dt / tau)
//!
//! (tau = 0: exactly, every step, so that the bond's elastic force is `force` throughout).
//!
//! A hanging sleeper is then no longer held by the rail and settles onto its ballast under its
//! own weight, the rest overlap following it; the rail stays where it is, resting on every
//! fastener with its weight. After the window the fasteners are elastic bonds again about
//! their new rest overlap: the rail is fastened anew over the settled sleepers. The windows
//! must lie where no wheel is on the rail.

use crate::world::DemWorld;

/// The re-levelling of a set of contact bonds.
#[derive(Debug, Clone, PartialEq)]
pub struct Relevel {
    /// The contact bonds (the fasteners' bond indices) and their normal stiffness (N/m).
    pub bonds: Vec<(usize, f64)>,
    /// Time windows [from, to] (s), increasing, not overlapping.
    pub windows: Vec<[f64; 2]>,
    /// Normal force each bond relaxes to (N, compression positive).
    pub force: f64,
    /// Relaxation time (s); 0: the rest overlap follows at once.
    pub tau: f64,
}

impl Relevel {
    /// True when `t` lies in a window.
    pub fn active(&self, t: f64) -> bool {
        self.windows.iter().any(|w| t >= w[0] && t < w[1])
    }

    /// One step of the relaxation at the world's time (nothing outside the windows).
    pub fn apply(&self, world: &mut DemWorld, dt: f64) {
        if !self.active(world.time) {
            return;
        }
        let a = if self.tau > dt { dt / self.tau } else { 1.0 };
        for &(b, kn) in &self.bonds {
            let overlap = crate::measure::bond_overlap(world, b);
            let s = &mut world.bonds.state[b];
            s.rest += (overlap - self.force / kn - s.rest) * a;
        }
    }
}
