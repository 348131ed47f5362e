//! Constitutive models: isotropic linear elasticity and Mohr-Coulomb elasto-plasticity with a
//! tension cut-off (FLAC's formulation, Itasca FLAC 7 "Constitutive Models", section 1.2.3),
//! plus the foundation's pressure-dependent modulus of paper Eq. (8).
//!
//! Stresses are `[sxx, syy, sxy, szz]`, tension positive (continuum convention, ARCHITECTURE.md).
//! Strain increments are `[dexx, deyy, dexy]` with `dexy` the tensor (not engineering) shear
//! component; plane strain, so `dezz = 0`.

/// Stress of one constant-strain triangle: `[sxx, syy, sxy, szz]`, Pa.
pub type Stress = [f64; 4];

/// Elastic constants of a zone.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Elastic {
    /// Bulk modulus K, Pa.
    pub k: f64,
    /// Shear modulus G, Pa.
    pub g: f64,
}

impl Elastic {
    /// From Young's modulus and Poisson's ratio: K = E / (3 (1 - 2 nu)), G = E / (2 (1 + nu)).
    pub fn from_young(e: f64, nu: f64) -> Elastic {
        Elastic {
            k: e / (3.0 * (1.0 - 2.0 * nu)),
            g: e / (2.0 * (1.0 + nu)),
        }
    }

    /// Young's modulus E = 9 K G / (3 K + G).
    pub fn young(&self) -> f64 {
        9.0 * self.k * self.g / (3.0 * self.k + self.g)
    }

    /// Constrained (P-wave) modulus K + 4G/3.
    pub fn p_modulus(&self) -> f64 {
        self.k + 4.0 / 3.0 * self.g
    }

    /// The plane-strain Hooke coefficients, computed once per zone and step by the kernels.
    #[inline(always)]
    pub fn hooke(&self) -> Hooke {
        Hooke {
            a1: self.k + 4.0 / 3.0 * self.g,
            a2: self.k - 2.0 / 3.0 * self.g,
            g2: 2.0 * self.g,
        }
    }

    /// Elastic stress increment for a plane-strain strain increment (Hooke's law):
    /// dsxx = a1 dexx + a2 deyy, dsyy = a2 dexx + a1 deyy, dszz = a2 (dexx + deyy),
    /// dsxy = 2 G dexy, with a1 = K + 4G/3, a2 = K - 2G/3.
    #[inline(always)]
    pub fn increment(&self, de: [f64; 3]) -> Stress {
        let a1 = self.k + 4.0 / 3.0 * self.g;
        let a2 = self.k - 2.0 / 3.0 * self.g;
        [
            a1 * de[0] + a2 * de[1],
            a2 * de[0] + a1 * de[1],
            2.0 * self.g * de[2],
            a2 * (de[0] + de[1]),
        ]
    }
}

/// Plane-strain Hooke coefficients a1 = K + 4G/3, a2 = K - 2G/3 and 2G (see [`Elastic::increment`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hooke {
    /// K + 4G/3.
    pub a1: f64,
    /// K - 2G/3.
    pub a2: f64,
    /// 2G.
    pub g2: f64,
}

impl Hooke {
    /// The same increment as [`Elastic::increment`], bit for bit.
    #[inline(always)]
    pub fn increment(&self, de: [f64; 3]) -> Stress {
        [
            self.a1 * de[0] + self.a2 * de[1],
            self.a2 * de[0] + self.a1 * de[1],
            self.g2 * de[2],
            self.a2 * (de[0] + de[1]),
        ]
    }
}

/// Mohr-Coulomb strength parameters, stored in the derived form the return mapping uses.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MohrCoulomb {
    /// Cohesion c, Pa.
    pub cohesion: f64,
    /// N_phi = (1 + sin phi) / (1 - sin phi).
    pub n_phi: f64,
    /// N_psi = (1 + sin psi) / (1 - sin psi) (dilation angle psi).
    pub n_psi: f64,
    /// Tensile strength sigma_t, Pa (positive), at most c / tan(phi).
    pub tension: f64,
}

impl MohrCoulomb {
    /// From cohesion, friction and dilation angles in degrees and a tensile strength;
    /// the tensile strength is capped at the apex value c / tan(phi) as FLAC does.
    pub fn new(cohesion: f64, friction_deg: f64, dilation_deg: f64, tension: f64) -> MohrCoulomb {
        let sp = friction_deg.to_radians().sin();
        let sd = dilation_deg.to_radians().sin();
        let apex = if friction_deg > 0.0 {
            cohesion / friction_deg.to_radians().tan()
        } else {
            f64::INFINITY
        };
        MohrCoulomb {
            cohesion,
            n_phi: (1.0 + sp) / (1.0 - sp),
            n_psi: (1.0 + sd) / (1.0 - sd),
            tension: tension.min(apex),
        }
    }

    /// Plastic correction of an elastic trial stress (FLAC's Mohr-Coulomb, plane strain,
    /// principal-stress space). Principal stresses s1 <= s2 <= s3 (s1 the most compressive);
    /// shear yield f_s = s1 - s3 N_phi + 2 c sqrt(N_phi) < 0, tension yield f_t = sigma_t - s3 < 0,
    /// with the domain split by h = s3 - sigma_t + alpha_p (s1 - N_phi sigma_t + 2 c sqrt(N_phi)),
    /// alpha_p = sqrt(1 + N_phi^2) + N_phi. Shear flow rule with N_psi (non-associated),
    /// tension flow associated. Returns true when the stress was corrected.
    pub fn correct(&self, el: &Elastic, s: &mut Stress) -> bool {
        // in-plane principal stresses
        let c = 0.5 * (s[0] + s[1]);
        let r = (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt();
        let (sa, sb) = (c - r, c + r); // sa <= sb
                                       // direction of sa: angle theta with cos 2theta = (sxx - syy)/2 / -r ...
                                       // keep (cos 2t, sin 2t) of the *major* in-plane direction to map back.
        let (c2, s2) = if r > 0.0 {
            ((s[0] - s[1]) * 0.5 / r, s[2] / r)
        } else {
            (1.0, 0.0)
        };
        let szz = s[3];
        // sort the three principal values, remembering where szz went
        let mut p = [sa, sb, szz];
        let mut idx = [0usize, 1, 2];
        for i in 0..3 {
            for j in 0..2 - i {
                if p[idx[j]] > p[idx[j + 1]] {
                    idx.swap(j, j + 1);
                }
            }
        }
        let (s1, s2v, s3) = (p[idx[0]], p[idx[1]], p[idx[2]]);
        let sq = self.n_phi.sqrt();
        let fs = s1 - s3 * self.n_phi + 2.0 * self.cohesion * sq;
        let ft = self.tension - s3;
        if fs >= 0.0 && ft >= 0.0 {
            return false;
        }
        let a1 = el.k + 4.0 / 3.0 * el.g;
        let a2 = el.k - 2.0 / 3.0 * el.g;
        let alpha_p = (1.0 + self.n_phi * self.n_phi).sqrt() + self.n_phi;
        let h = s3 - self.tension
            + alpha_p * (s1 - self.n_phi * self.tension + 2.0 * self.cohesion * sq);
        let (n1, n2, n3);
        if fs < 0.0 && h <= 0.0 {
            let lam = fs / ((a1 - a2 * self.n_psi) - (a2 - a1 * self.n_psi) * self.n_phi);
            n1 = s1 - lam * (a1 - a2 * self.n_psi);
            n2 = s2v - lam * a2 * (1.0 - self.n_psi);
            n3 = s3 - lam * (a2 - a1 * self.n_psi);
        } else {
            let lam = ft / a1;
            n1 = s1 + lam * a2;
            n2 = s2v + lam * a2;
            n3 = s3 + lam * a1;
        }
        let sorted = [n1, n2, n3];
        for k in 0..3 {
            p[idx[k]] = sorted[k];
        }
        // back to Cartesian: the in-plane pair keeps its principal directions
        let (na, nb) = (p[0], p[1]);
        let cc = 0.5 * (na + nb);
        let rr = 0.5 * (nb - na);
        // the major in-plane value sb had direction with (sxx - syy)/2 = -r c2 ... see above
        s[0] = cc + rr * c2;
        s[1] = cc - rr * c2;
        s[2] = rr * s2;
        s[3] = p[2];
        // note: with sa = c - r, sb = c + r and sxx = c + r c2, this reconstruction is exact when
        // no correction is applied (rr = r).
        true
    }
}

/// The foundation's modulus law, paper Eq. (8): E = E0 (p / p0)^n, p the in-situ mean pressure
/// (compression positive), p0 the atmospheric pressure, E0 fitted so that E equals `e_top` at the
/// top of the layer.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PressurePower {
    /// Target modulus at the top of the layer, Pa (paper: 60 MPa).
    pub e_top: f64,
    /// Exponent n (paper: 0.8, clays 0.7 to 0.9 after Biarez and Hicher 1994).
    pub n: f64,
    /// Reference pressure p0, Pa (paper: atmospheric, 101,325 Pa).
    pub p0: f64,
    /// Lower bound of the pressure used in the law, Pa, so a zone with no confinement keeps a
    /// positive modulus (default 1 kPa).
    pub p_min: f64,
}

impl PressurePower {
    /// E0 from the mean pressure at the layer top: E0 = e_top / (p_top / p0)^n.
    pub fn e0(&self, p_top: f64) -> f64 {
        self.e_top / (p_top.max(self.p_min) / self.p0).powf(self.n)
    }

    /// E = E0 (p / p0)^n.
    pub fn modulus(&self, e0: f64, p: f64) -> f64 {
        e0 * (p.max(self.p_min) / self.p0).powf(self.n)
    }
}

/// Mean pressure of a plane-strain stress, compression positive: p = -(sxx + syy + szz) / 3.
pub fn mean_pressure(s: &Stress) -> f64 {
    -(s[0] + s[1] + s[3]) / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn moduli_roundtrip() {
        let e = Elastic::from_young(100e6, 0.25);
        assert_relative_eq!(e.young(), 100e6, max_relative = 1e-12);
        assert_relative_eq!(e.p_modulus(), 120e6, max_relative = 1e-12);
    }

    #[test]
    fn mc_inside_is_untouched() {
        let el = Elastic::from_young(100e6, 0.3);
        let mc = MohrCoulomb::new(10e3, 30.0, 0.0, 1e9);
        let mut s = [-100e3, -80e3, 5e3, -60e3];
        let s0 = s;
        assert!(!mc.correct(&el, &mut s));
        assert_eq!(s, s0);
    }

    #[test]
    fn mc_shear_return_lands_on_the_surface() {
        let el = Elastic::from_young(100e6, 0.3);
        let mc = MohrCoulomb::new(10e3, 30.0, 0.0, 1e9);
        // strongly deviatoric, rotated
        let mut s = [-400e3, -50e3, 60e3, -120e3];
        assert!(mc.correct(&el, &mut s));
        let c = 0.5 * (s[0] + s[1]);
        let r = (0.25 * (s[0] - s[1]).powi(2) + s[2] * s[2]).sqrt();
        let mut p = [c - r, c + r, s[3]];
        p.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let fs = p[0] - p[2] * mc.n_phi + 2.0 * mc.cohesion * mc.n_phi.sqrt();
        assert!(fs.abs() < 1e-6 * 400e3, "fs = {fs}");
    }

    #[test]
    fn mc_tension_cutoff() {
        let el = Elastic::from_young(100e6, 0.3);
        let mc = MohrCoulomb::new(10e3, 30.0, 0.0, 2e3);
        let mut s = [20e3, 1e3, 0.0, 5e3];
        assert!(mc.correct(&el, &mut s));
        let m = s[0].max(s[1]).max(s[3]);
        assert!(m <= 2e3 + 1e-6, "{s:?}");
    }

    #[test]
    fn pressure_power_hits_target_at_top() {
        let law = PressurePower {
            e_top: 60e6,
            n: 0.8,
            p0: 101_325.0,
            p_min: 1e3,
        };
        let e0 = law.e0(70e3);
        assert_relative_eq!(law.modulus(e0, 70e3), 60e6, max_relative = 1e-12);
        assert!(law.modulus(e0, 140e3) > 60e6);
    }
}
