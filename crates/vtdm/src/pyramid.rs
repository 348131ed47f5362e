//! Zhai's pyramid model of the ballast under one half sleeper (Zhai, Wang and Lin 2004,
//! "Modelling and experiment of railway ballast vibrations", J. Sound Vib. 270, 673-683).
//!
//! The load spreads from the sleeper's bearing area `a x b` (a = effective support length
//! across the track, b = sleeper width along it) downwards at the angle alpha, so the section at
//! depth z is `(a + 2 z t)(b + 2 z t)`, t = tan(alpha). Neighbouring pyramids meet at depth
//! `h0 = (s - b) / (2 t)` (s = sleeper spacing); below h0 the body is a prism `s` long (along the
//! track) whose width keeps growing, `a + 2 z t`. The stiffness is the series of vertical
//! slices, 1/K = integral dz / (E A(z)); the mass is density times volume; the subgrade
//! spring is the K30 plate modulus times the base area.

use crate::params::TrackParams;

/// Ballast mass, ballast stiffness and subgrade stiffness of one half sleeper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PyramidValues {
    pub ballast_mass: f64,
    pub ballast_stiffness: f64,
    pub subgrade_stiffness: f64,
    /// Depth where neighbouring pyramids meet, m (may exceed the ballast depth: no overlap).
    pub overlap_depth: f64,
}

/// 1 / integral_{z0}^{z1} dz / ((a + 2zt)(b + 2zt)), times E: a frustum's axial stiffness.
fn frustum_stiffness(e: f64, a: f64, b: f64, t: f64, z0: f64, z1: f64) -> f64 {
    let (a0, b0, a1, b1) = (
        a + 2.0 * z0 * t,
        b + 2.0 * z0 * t,
        a + 2.0 * z1 * t,
        b + 2.0 * z1 * t,
    );
    if ((a - b) / a).abs() < 1e-9 {
        // square section: integral dz/(a+2zt)^2 = (1/a0 - 1/a1) / (2t)
        return e * 2.0 * t / (1.0 / a0 - 1.0 / a1);
    }
    // integral = ln[(a0 b1)/(a1 b0)] / (2 t (a - b))   (partial fractions)
    e * 2.0 * t * (a - b) / ((a0 * b1) / (a1 * b0)).ln()
}

/// The pyramid model values for the track's uniform parameters, Zhai et al. (2004) Eqs. (1)-(6).
pub fn pyramid(track: &TrackParams) -> PyramidValues {
    let p = &track.pyramid;
    let (a, b, s, h, e, rho) = (
        p.support_length,
        p.support_width,
        track.sleeper_spacing,
        p.thickness,
        p.youngs_modulus,
        p.density,
    );
    let t = p.spread_angle_deg.to_radians().tan();
    let h0 = (s - b) / (2.0 * t);
    // volume of the frustum from 0 to z: integral (a + 2zt)(b + 2zt) dz
    let frustum_volume = |z: f64| a * b * z + (a + b) * t * z * z + 4.0 / 3.0 * t * t * z.powi(3);
    if h <= h0 {
        let m = rho * frustum_volume(h);
        let k = frustum_stiffness(e, a, b, t, 0.0, h);
        let kf = p.subgrade_k30 * (a + 2.0 * h * t) * (b + 2.0 * h * t);
        PyramidValues {
            ballast_mass: m,
            ballast_stiffness: k,
            subgrade_stiffness: kf,
            overlap_depth: h0,
        }
    } else {
        // upper frustum to h0, then a prism of length s whose width grows as a + 2zt
        let m1 = rho * frustum_volume(h0);
        let m2 = rho * s * ((h - h0) * a + t * (h * h - h0 * h0));
        let k1 = frustum_stiffness(e, a, b, t, 0.0, h0);
        // integral_{h0}^{h} dz / (s (a + 2zt)) = ln[(a + 2ht)/(a + 2h0t)] / (2 t s)
        let k2 = e * 2.0 * t * s / ((a + 2.0 * h * t) / (a + 2.0 * h0 * t)).ln();
        let kf = p.subgrade_k30 * s * (a + 2.0 * h * t);
        PyramidValues {
            ballast_mass: m1 + m2,
            ballast_stiffness: k1 * k2 / (k1 + k2),
            subgrade_stiffness: kf,
            overlap_depth: h0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Midpoint-rule integration of the same geometry, written independently of the
    /// closed forms above (section width and length as functions of depth).
    fn numeric(track: &TrackParams) -> (f64, f64) {
        let p = &track.pyramid;
        let t = p.spread_angle_deg.to_radians().tan();
        let n = 200_000;
        let dz = p.thickness / n as f64;
        let (mut vol, mut flex) = (0.0, 0.0);
        for i in 0..n {
            let z = (i as f64 + 0.5) * dz;
            let width = (p.support_width + 2.0 * z * t).min(track.sleeper_spacing);
            let len = p.support_length + 2.0 * z * t;
            vol += width * len * dz;
            flex += dz / (p.youngs_modulus * width * len);
        }
        (p.density * vol, 1.0 / flex)
    }

    #[test]
    fn closed_forms_match_numeric_integration_with_and_without_overlap() {
        let mut track = TrackParams::default();
        for h in [0.15, 0.6] {
            track.pyramid.thickness = h;
            let v = pyramid(&track);
            let (m, k) = numeric(&track);
            assert_relative_eq!(v.ballast_mass, m, max_relative = 1e-6);
            assert_relative_eq!(v.ballast_stiffness, k, max_relative = 1e-6);
        }
    }
}
