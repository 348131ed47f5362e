//! Loads: moving wheel loads on the rail (paper section 2.4).
//!
//! Each wheel carries a force time series; wheels keep fixed spacings and move with the
//! train speed. At every step a wheel at position x between rail disks k and k+1 (ordered
//! by x) puts (1 - w) F on disk k and w F on disk k+1, w = (x - x_k) / (x_{k+1} - x_k),
//! "distributed linearly between the adjacent two rail disk particles" (paper 2.4).

use crate::world::DemWorld;
use crate::DemError;

/// One wheel: its distance behind the leading wheel and its force history.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wheel {
    /// Distance behind the first wheel (m), >= 0 (paper: 0, 2.8, 9.0, 11.8 m).
    pub offset: f64,
    /// Sample times (s), increasing.
    pub times: Vec<f64>,
    /// Downward wheel-rail force at each sample (N); linear in between, held outside.
    pub forces: Vec<f64>,
}

impl Wheel {
    /// Force at time t (linear interpolation, end values held).
    pub fn force(&self, t: f64) -> f64 {
        let ts = &self.times;
        if ts.is_empty() {
            return 0.0;
        }
        if t <= ts[0] {
            return self.forces[0];
        }
        if t >= ts[ts.len() - 1] {
            return self.forces[ts.len() - 1];
        }
        let k = ts.partition_point(|&x| x <= t) - 1;
        let w = (t - ts[k]) / (ts[k + 1] - ts[k]);
        self.forces[k] * (1.0 - w) + self.forces[k + 1] * w
    }
}

/// A set of wheels moving along a rail.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MovingLoad {
    /// Rail disks ordered by x.
    pub rail: Vec<u32>,
    /// Position of the first wheel at t = 0 (m).
    pub x0: f64,
    /// Speed (m/s), positive along +x.
    pub speed: f64,
    /// Wheels.
    pub wheels: Vec<Wheel>,
}

impl MovingLoad {
    /// Checks the series and the rail.
    pub fn validate(&self, world: &DemWorld, path: &str) -> Result<(), DemError> {
        if self.rail.len() < 2 {
            return Err(DemError::Build(format!(
                "{path}.rail needs at least two disks"
            )));
        }
        for &d in &self.rail {
            if d as usize >= world.disks.len() {
                return Err(DemError::Build(format!(
                    "{path}.rail: disk {d} does not exist"
                )));
            }
        }
        for (k, w) in self.wheels.iter().enumerate() {
            if w.times.len() != w.forces.len() || w.times.is_empty() {
                return Err(DemError::Build(format!(
                    "{path}.wheels[{k}]: times and forces need the same, non-zero length ({} vs {})",
                    w.times.len(),
                    w.forces.len()
                )));
            }
            if w.times.windows(2).any(|p| p[1] <= p[0]) {
                return Err(DemError::Build(format!(
                    "{path}.wheels[{k}].times must increase"
                )));
            }
            if !(w.offset.is_finite() && w.offset >= 0.0) {
                return Err(DemError::Value {
                    path: format!("{path}.wheels[{k}].offset"),
                    value: w.offset,
                    allowed: ">= 0".into(),
                });
            }
        }
        Ok(())
    }

    /// Adds the wheel forces at time t to `loads` (per body).
    pub fn apply(&self, world: &DemWorld, t: f64, loads: &mut [[f64; 2]]) {
        let pos = &world.disks.pos;
        for w in &self.wheels {
            let x = self.x0 + self.speed * t - w.offset;
            let f = w.force(t);
            let k = self.rail.partition_point(|&d| pos[d as usize][0] <= x);
            if k == 0 || k >= self.rail.len() {
                continue; // off the rail
            }
            let (a, b) = (self.rail[k - 1] as usize, self.rail[k] as usize);
            let (xa, xb) = (pos[a][0], pos[b][0]);
            let s = ((x - xa) / (xb - xa)).clamp(0.0, 1.0);
            let ba = world.disks.body[a] as usize;
            let bb = world.disks.body[b] as usize;
            loads[ba][1] -= f * (1.0 - s);
            loads[bb][1] -= f * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn interpolates_and_holds() {
        let w = Wheel {
            offset: 0.0,
            times: vec![0.0, 1.0],
            forces: vec![10.0, 20.0],
        };
        assert_eq!(w.force(-1.0), 10.0);
        assert_eq!(w.force(0.5), 15.0);
        assert_eq!(w.force(2.0), 20.0);
    }
}
