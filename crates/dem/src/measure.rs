//! Measurement circles (PFC's "measurement spheres" in 2D): porosity and average stress
//! in a circle of radius R.
//!
//! Porosity n = 1 - (area of the disks inside the circle) / (pi R^2), with each disk's
//! exact lens-shaped intersection with the circle. Stress (compression positive):
//! sigma_ab = (1 / (pi R^2 t)) sum_c F_a l_b over disk-disk contacts whose contact point lies
//! in the circle, F the force on j and l = x_j - x_i the branch vector (the Love-Weber
//! average of the contact dipoles).

use crate::world::DemWorld;

/// A measurement circle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Circle {
    /// Centre (m).
    pub centre: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Thickness used for the stress (m).
    pub thickness: f64,
}

/// Area of the intersection of two circles (radii r1, r2, centre distance d).
pub fn lens_area(r1: f64, r2: f64, d: f64) -> f64 {
    use std::f64::consts::PI;
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        let r = r1.min(r2);
        return PI * r * r;
    }
    let a1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1))
        .clamp(-1.0, 1.0)
        .acos();
    let a2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2))
        .clamp(-1.0, 1.0)
        .acos();
    r1 * r1 * (a1 - a1.sin() * a1.cos()) + r2 * r2 * (a2 - a2.sin() * a2.cos())
}

impl Circle {
    /// Porosity in the circle.
    pub fn porosity(&self, w: &DemWorld) -> f64 {
        let a: f64 = (0..w.disks.len())
            .map(|k| {
                let p = w.disks.pos[k];
                let d = ((p[0] - self.centre[0]).powi(2) + (p[1] - self.centre[1]).powi(2)).sqrt();
                lens_area(self.radius, w.disks.radius[k], d)
            })
            .sum();
        1.0 - a / (std::f64::consts::PI * self.radius * self.radius)
    }

    /// Average stress [sxx, syy, sxy] (Pa, compression positive).
    pub fn stress(&self, w: &DemWorld) -> [f64; 3] {
        let mut s = [0.0; 3];
        for (c, f) in w.contacts.disk.iter().zip(&w.contacts.force) {
            if f[0] == 0.0 && f[1] == 0.0 {
                continue;
            }
            let (pi, pj) = (w.disks.pos[c.i as usize], w.disks.pos[c.j as usize]);
            let ri = w.disks.radius[c.i as usize];
            let l = [pj[0] - pi[0], pj[1] - pi[1]];
            let dist = (l[0] * l[0] + l[1] * l[1]).sqrt();
            let cp = [pi[0] + l[0] / dist * ri, pi[1] + l[1] / dist * ri];
            if (cp[0] - self.centre[0]).powi(2) + (cp[1] - self.centre[1]).powi(2)
                > self.radius * self.radius
            {
                continue;
            }
            s[0] += f[0] * l[0];
            s[1] += f[1] * l[1];
            s[2] += 0.5 * (f[0] * l[1] + f[1] * l[0]);
        }
        let v = std::f64::consts::PI * self.radius * self.radius * self.thickness;
        [s[0] / v, s[1] / v, s[2] / v]
    }
}

/// Motion of body `b` for a sensor: [ux, uy, vx, vy, ax, ay] with u = x - `x0` (m), v the
/// velocity of the last step (m/s, the half-step value of the central differences) and
/// a = F / m, F the body's resultant force of the last step including gravity (m/s2): a body
/// at rest reads 0, one in free fall reads g.
pub fn body_motion(w: &DemWorld, b: usize, x0: [f64; 2]) -> [f64; 6] {
    let bo = &w.bodies;
    let (p, v, f, m) = (bo.pos[b], bo.vel[b], bo.force[b], bo.mass[b]);
    [p[0] - x0[0], p[1] - x0[1], v[0], v[1], f[0] / m, f[1] / m]
}

/// Bending moment of the parallel bond `k` of a beam of bonded disks (the rail), as the
/// beam's internal moment at the bond: M = -m_b s, with m_b the bond moment on its second disk
/// b (Potyondy and Cundall 2004: dm_b = -kn_bar I dtheta_rel, dtheta_rel = (omega_b -
/// omega_a) dt) and s = sign(x_b - x_a). Positive = sagging (bottom fibre in tension, the
/// moment under a wheel): a sagging beam has theta_b > theta_a along +x, so m_b < 0.
pub fn beam_moment(w: &DemWorld, k: usize) -> f64 {
    let [a, b] = w.bonds.pair[k];
    let s = if w.disks.pos[b as usize][0] >= w.disks.pos[a as usize][0] {
        1.0
    } else {
        -1.0
    };
    if w.bonds.state[k].broken {
        0.0
    } else {
        -s * w.bonds.state[k].moment
    }
}

/// Normal overlap (m) of the two disks of bond `k`: r_a + r_b - their distance (negative apart).
pub fn bond_overlap(w: &DemWorld, k: usize) -> f64 {
    let [a, b] = w.bonds.pair[k];
    let (pa, pb) = (w.disks.pos[a as usize], w.disks.pos[b as usize]);
    let dist = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
    w.disks.radius[a as usize] + w.disks.radius[b as usize] - dist
}

/// Elastic normal force (N, compression positive) of the contact bond `k` of normal stiffness
/// `kn`: kn (overlap - rest), as the contact law computes it (without the dashpot); 0 once
/// broken. For a fastener it is the rail-seat load: the rail's weight per seat at rest on a
/// seated sleeper, a tension about the sleeper's weight when the sleeper hangs from the rail.
pub fn contact_bond_force(w: &DemWorld, k: usize, kn: f64) -> f64 {
    if w.bonds.state[k].broken {
        0.0
    } else {
        kn * (bond_overlap(w, k) - w.bonds.state[k].rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    #[test]
    fn lens_limits() {
        assert_eq!(lens_area(1.0, 1.0, 2.5), 0.0);
        assert_relative_eq!(lens_area(1.0, 0.5, 0.1), std::f64::consts::PI * 0.25);
        // two unit circles at distance 1: 2 pi / 3 - sqrt(3) / 2
        assert_relative_eq!(
            lens_area(1.0, 1.0, 1.0),
            2.0 * std::f64::consts::PI / 3.0 - 3f64.sqrt() / 2.0,
            max_relative = 1e-12
        );
    }
}
