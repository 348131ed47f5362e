//! Nonlinear Hertz wheel-rail contact (Zhai 2009, Eq. 2.67; paper section 2.4):
//! P = (dz / G)^(3/2) for dz > 0, P = 0 when the wheel lifts off (dz <= 0), with the contact
//! constant G = 4.57e-8 R^(-0.149) m/N^(2/3) for a worn-tread (conical) wheel of radius R (m).

/// Hertz constant G (m / N^(2/3)) for wheel radius `r` in metres.
pub fn hertz_constant(r: f64) -> f64 {
    4.57e-8 * r.powf(-0.149)
}

/// Contact force (N) for the compression `dz` (m, positive when wheel and rail overlap).
#[inline]
pub fn hertz_force(dz: f64, g: f64) -> f64 {
    if dz > 0.0 {
        let x = dz / g;
        x * x.sqrt()
    } else {
        0.0
    }
}

/// Compression (m) that carries the force `p` (N): dz = G P^(2/3).
pub fn hertz_compression(p: f64, g: f64) -> f64 {
    if p > 0.0 {
        g * p.powf(2.0 / 3.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn force_and_compression_are_inverse_and_lift_off_is_zero() {
        let g = hertz_constant(0.43);
        let dz = hertz_compression(125e3, g);
        assert_relative_eq!(hertz_force(dz, g), 125e3, max_relative = 1e-12);
        assert_eq!(hertz_force(-1e-6, g), 0.0);
        // the printed value, 5 significant digits
        assert_relative_eq!(dz, 1.2956e-4, max_relative = 5e-5);
    }
}
