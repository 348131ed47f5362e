//! Contact and bond laws: pure kernels on one contact, no lists, no threads.
//!
//! Sign conventions (2D): for a pair (i, j) the unit normal n points from i to j, the tangent
//! is t = (-n_y, n_x). Scalar normal forces are compressive-positive and act on j along +n;
//! scalar shear forces act on j along +t. Disk i always receives the opposite force. Because
//! the history is a scalar along t, it turns with the contact plane automatically, which is
//! PFC's "rotation of the shear force into the new contact plane" in 2D.

use crate::world::{DiskContact, ParallelBondSpec, WallContact, NONE};

/// Kinematics of a rigid body as seen by a contact.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Kin {
    /// Centre of mass (m).
    pub x: [f64; 2],
    /// Velocity (m/s).
    pub v: [f64; 2],
    /// Angular velocity (rad/s).
    pub w: f64,
}

/// Marks a contact bond that broke in this step (bit set on `DiskContact::bond`).
pub const BROKEN_BIT: u32 = 1 << 31;

#[inline(always)]
pub(crate) fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline(always)]
fn point_velocity(k: &Kin, p: [f64; 2]) -> [f64; 2] {
    let a = [p[0] - k.x[0], p[1] - k.x[1]];
    [k.v[0] - k.w * a[1], k.v[1] + k.w * a[0]]
}

/// Dashpot coefficient: 2 zeta sqrt(m_eff k) (critical-damping ratio zeta), or
/// m_eff gamma when gamma > 0 (LAMMPS `gran/hooke/history`).
pub fn dashpot(m_eff: f64, k: f64, zeta: f64, gamma: f64) -> f64 {
    if gamma > 0.0 {
        m_eff * gamma
    } else {
        2.0 * zeta * (m_eff * k).sqrt()
    }
}

/// The linear contact model with the slip model (PFC, Itasca 2004), for two disks.
///
/// Normal: F_n = kn * overlap - c_n * v_n (full dashpot; the total may be tensile while
/// the disks overlap, so the restitution is exp(-pi zeta / sqrt(1 - zeta^2))).
/// Shear, incremental: F_s <- F_s - ks * v_t * dt; slip when |F_s| > mu * F_ref, where F_ref is
/// the elastic normal force (PFC) or |F_n| with `coulomb_on_total` (LAMMPS); the shear dashpot
/// -c_s v_t acts only while not sliding (PFC default). A contact bond (`bond_strength` =
/// Some((tensile N, shear N, rest overlap m))) takes tension and does not slip until either
/// strength is reached; then it breaks and the contact continues as an ordinary one. Its normal
/// force is kn (overlap - rest): zero at the rest overlap, 0 (touching) unless re-levelled.
/// `props` = (kn, ks, mu). Returns (force on j, torque on the body of i, of j).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn linear_slip_disks(
    c: &mut DiskContact,
    props: &[f64; 3],
    xi: [f64; 2],
    ri: f64,
    ki: &Kin,
    xj: [f64; 2],
    rj: f64,
    kj: &Kin,
    dt: f64,
    coulomb_on_total: bool,
    bond_strength: Option<(f64, f64, f64)>,
) -> [f64; 4] {
    let [kn, ks, mu] = *props;
    let d = [xj[0] - xi[0], xj[1] - xi[1]];
    let dist2 = d[0] * d[0] + d[1] * d[1];
    let rs = ri + rj;
    let mut bonded = bond_strength.is_some();
    if !bonded && dist2 >= rs * rs {
        c.fs = 0.0;
        return [0.0; 4];
    }
    let dist = dist2.sqrt();
    let inv = 1.0 / dist;
    let n = [d[0] * inv, d[1] * inv];
    let overlap = rs - dist;
    let s = ri - 0.5 * overlap;
    let cp = [xi[0] + n[0] * s, xi[1] + n[1] * s];
    let vi = point_velocity(ki, cp);
    let vj = point_velocity(kj, cp);
    let vr = [vj[0] - vi[0], vj[1] - vi[1]];
    let vn = vr[0] * n[0] + vr[1] * n[1];
    let t = [-n[1], n[0]];
    let vt = vr[0] * t[0] + vr[1] * t[1];
    // a contact bond carries no normal force at its rest overlap (0 unless re-levelled)
    let rest = bond_strength.map_or(0.0, |b| b.2);
    let mut fn_el = kn * (overlap - rest);
    let mut fs = c.fs - ks * vt * dt;
    let mut fsd = -c.cs * vt;
    if let Some((ns, ss, _)) = bond_strength {
        if -fn_el >= ns || fs.abs() >= ss {
            c.bond |= BROKEN_BIT;
            bonded = false;
            if overlap <= 0.0 {
                c.fs = 0.0;
                return [0.0; 4];
            }
            // broken: an ordinary contact from here, touching at zero overlap
            fn_el = kn * overlap;
        }
    }
    let fn_tot = fn_el - c.cn * vn;
    if !bonded {
        let fref = if coulomb_on_total {
            fn_tot.abs()
        } else {
            fn_el
        };
        let limit = mu * fref;
        if fs.abs() > limit {
            fs = limit.copysign(fs);
            fsd = 0.0;
        }
    }
    c.fs = fs;
    let ft = fs + fsd;
    let f = [fn_tot * n[0] + ft * t[0], fn_tot * n[1] + ft * t[1]];
    let ai = [cp[0] - ki.x[0], cp[1] - ki.x[1]];
    let aj = [cp[0] - kj.x[0], cp[1] - kj.x[1]];
    [f[0], f[1], -cross(ai, f), cross(aj, f)]
}

/// Closest point of segment (p0, p1) to x, and its parameter s in [0, 1].
#[inline(always)]
pub fn closest_on_segment(p0: [f64; 2], p1: [f64; 2], x: [f64; 2]) -> ([f64; 2], f64) {
    let e = [p1[0] - p0[0], p1[1] - p0[1]];
    let l2 = e[0] * e[0] + e[1] * e[1];
    let s = (((x[0] - p0[0]) * e[0] + (x[1] - p0[1]) * e[1]) / l2).clamp(0.0, 1.0);
    ([p0[0] + s * e[0], p0[1] + s * e[1]], s)
}

/// The linear contact with slip between a disk and a wall segment. The wall is the "i"
/// side: it has the velocity interpolated linearly between its end velocities at the
/// closest point, no spin, infinite mass. Writes the force on the disk, the torque on the
/// disk's body and the contact point on the segment.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn linear_slip_wall(
    c: &mut WallContact,
    ends: [[f64; 2]; 2],
    end_vel: [[f64; 2]; 2],
    x: [f64; 2],
    r: f64,
    k: &Kin,
    dt: f64,
    coulomb_on_total: bool,
) {
    let (q, s) = closest_on_segment(ends[0], ends[1], x);
    let d = [x[0] - q[0], x[1] - q[1]];
    let dist2 = d[0] * d[0] + d[1] * d[1];
    c.point = q;
    if dist2 >= r * r || dist2 == 0.0 {
        c.fs = 0.0;
        c.f = [0.0; 2];
        c.tq = 0.0;
        return;
    }
    let dist = dist2.sqrt();
    let n = [d[0] / dist, d[1] / dist];
    let overlap = r - dist;
    let vw = [
        end_vel[0][0] + s * (end_vel[1][0] - end_vel[0][0]),
        end_vel[0][1] + s * (end_vel[1][1] - end_vel[0][1]),
    ];
    let vd = point_velocity(k, q);
    let vr = [vd[0] - vw[0], vd[1] - vw[1]];
    let vn = vr[0] * n[0] + vr[1] * n[1];
    let t = [-n[1], n[0]];
    let vt = vr[0] * t[0] + vr[1] * t[1];
    let fn_el = c.kn * overlap;
    let fn_tot = fn_el - c.cn * vn;
    let mut fs = c.fs - c.ks * vt * dt;
    let mut fsd = -c.cs * vt;
    let fref = if coulomb_on_total {
        fn_tot.abs()
    } else {
        fn_el
    };
    let limit = c.mu * fref;
    if fs.abs() > limit {
        fs = limit.copysign(fs);
        fsd = 0.0;
    }
    c.fs = fs;
    let ft = fs + fsd;
    let f = [fn_tot * n[0] + ft * t[0], fn_tot * n[1] + ft * t[1]];
    c.f = f;
    c.tq = cross([q[0] - k.x[0], q[1] - k.x[1]], f);
}

/// Geometry of a parallel bond between disks of radii ra, rb and thickness t:
/// (R_bar, A = 2 R_bar t, I = (2/3) R_bar^3 t = t (2 R_bar)^3 / 12, paper Eq. (3)).
pub fn parallel_bond_section(spec: &ParallelBondSpec, ra: f64, rb: f64, t: f64) -> (f64, f64, f64) {
    let rbar = spec.radius_multiplier * ra.min(rb);
    (rbar, 2.0 * rbar * t, 2.0 / 3.0 * rbar.powi(3) * t)
}

/// Result of one parallel-bond update.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct BondUpdate {
    /// Force on b (N).
    pub f: [f64; 2],
    /// Torques on the bodies of a and b (N m).
    pub tq: [f64; 2],
    /// True if the bond broke in this step (its forces are then zero).
    pub broke: bool,
}

/// Parallel bond of Potyondy and Cundall (2004), 2D with thickness t, incremental:
/// dF_n = -kn_bar A dU_n, dF_s = -ks_bar A dU_s, dM = -kn_bar I dtheta, where dU are the
/// relative displacement increments of b with respect to a at the bond centre and dtheta
/// the relative rotation increment. The shear force is kept along t (turns with the bond).
/// Breaks when the largest tensile stress -F_n/A + |M| R_bar / I reaches the normal strength
/// or |F_s| / A reaches the shear strength.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn parallel_bond(
    spec: &ParallelBondSpec,
    fn_: &mut f64,
    fs: &mut f64,
    moment: &mut f64,
    xa: [f64; 2],
    ra: f64,
    ka: &Kin,
    xb: [f64; 2],
    rb: f64,
    kb: &Kin,
    t: f64,
    dt: f64,
) -> BondUpdate {
    let (rbar, area, inertia) = parallel_bond_section(spec, ra, rb, t);
    let d = [xb[0] - xa[0], xb[1] - xa[1]];
    let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let n = [d[0] / dist, d[1] / dist];
    let t_ = [-n[1], n[0]];
    // bond centre: where the contact point would be (midway through the overlap / gap)
    let s = ra + 0.5 * (dist - ra - rb);
    let cp = [xa[0] + n[0] * s, xa[1] + n[1] * s];
    let va = point_velocity(ka, cp);
    let vb = point_velocity(kb, cp);
    let vr = [vb[0] - va[0], vb[1] - va[1]];
    let vn = vr[0] * n[0] + vr[1] * n[1];
    let vt = vr[0] * t_[0] + vr[1] * t_[1];
    *fn_ -= spec.kn * area * vn * dt;
    *fs -= spec.ks * area * vt * dt;
    *moment -= spec.kn * inertia * (kb.w - ka.w) * dt;
    let sigma = -*fn_ / area + moment.abs() * rbar / inertia;
    let tau = fs.abs() / area;
    if sigma >= spec.normal_strength || tau >= spec.shear_strength {
        *fn_ = 0.0;
        *fs = 0.0;
        *moment = 0.0;
        return BondUpdate {
            f: [0.0; 2],
            tq: [0.0; 2],
            broke: true,
        };
    }
    let f = [*fn_ * n[0] + *fs * t_[0], *fn_ * n[1] + *fs * t_[1]];
    let aa = [cp[0] - ka.x[0], cp[1] - ka.x[1]];
    let ab = [cp[0] - kb.x[0], cp[1] - kb.x[1]];
    BondUpdate {
        f,
        tq: [-cross(aa, f) - *moment, cross(ab, f) + *moment],
        broke: false,
    }
}

/// True if a disk contact carries an intact contact bond.
pub fn is_bonded(c: &DiskContact) -> bool {
    c.bond != NONE && c.bond & BROKEN_BIT == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const PROPS: [f64; 3] = [1e6, 5e5, 0.5];

    fn contact() -> DiskContact {
        DiskContact {
            i: 0,
            j: 1,
            bond: NONE,
            prop: 0,
            cn: 0.0,
            cs: 0.0,
            fs: 0.0,
        }
    }

    #[test]
    fn normal_force_is_kn_overlap_and_opposite_torques_vanish() {
        let mut c = contact();
        let k0 = Kin {
            x: [0.0, 0.0],
            v: [0.0; 2],
            w: 0.0,
        };
        let k1 = Kin {
            x: [0.019, 0.0],
            v: [0.0; 2],
            w: 0.0,
        };
        let f = linear_slip_disks(
            &mut c, &PROPS, k0.x, 0.01, &k0, k1.x, 0.01, &k1, 1e-6, false, None,
        );
        assert_relative_eq!(f[0], 1e6 * 0.001, max_relative = 1e-12);
        assert_eq!(f[1], 0.0);
        assert_eq!([f[2], f[3]], [0.0, 0.0]);
    }

    /// A contact bond pulls and pushes about its rest overlap: kn (overlap - rest).
    #[test]
    fn a_contact_bond_carries_no_force_at_its_rest_overlap() {
        let kin = |x: f64| Kin {
            x: [x, 0.0],
            v: [0.0; 2],
            w: 0.0,
        };
        let (k0, k1) = (kin(0.0), kin(0.019));
        let f = |rest: f64| {
            let mut c = contact();
            let bond = Some((1e10, 1e10, rest));
            linear_slip_disks(
                &mut c, &PROPS, k0.x, 0.01, &k0, k1.x, 0.01, &k1, 1e-6, false, bond,
            )[0]
        };
        // overlap 1 mm: 1e3 N on j along +x at rest 0, none at rest 1 mm, tension at 2 mm
        assert_relative_eq!(f(0.0), 1e3, max_relative = 1e-12);
        assert!(f(0.001).abs() < 1e-9, "{}", f(0.001));
        assert_relative_eq!(f(0.002), -1e3, max_relative = 1e-9);
    }

    #[test]
    fn shear_force_capped_by_coulomb() {
        let mut c = contact();
        let k0 = Kin {
            x: [0.0, 0.0],
            v: [0.0; 2],
            w: 0.0,
        };
        let k1 = Kin {
            x: [0.019, 0.0],
            v: [0.0, 100.0],
            w: 0.0,
        };
        linear_slip_disks(
            &mut c, &PROPS, k0.x, 0.01, &k0, k1.x, 0.01, &k1, 1e-3, false, None,
        );
        assert_relative_eq!(c.fs.abs(), 0.5 * 1e3, max_relative = 1e-12);
        assert!(c.fs < 0.0, "shear force opposes sliding");
    }
}
