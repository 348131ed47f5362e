//! The interface mapping, in one place: DEM contact forces on the interface wall segments to
//! FDM nodal forces per metre out of plane.
//!
//! The paper (section 2.3, step 3) "converts the contact forces to the nodal forces" of the
//! FLAC boundary; PFC's wall-zone coupling does it by the lever rule. For a contact force `f`
//! at point `p` on the segment from `x_a` to `x_b`:
//!
//! ```text
//! s   = clamp( (p - x_a) . (x_b - x_a) / |x_b - x_a|^2, 0, 1 )
//! F_a += (1 - s) f / w,    F_b += s f / w
//! ```
//!
//! with `w` the DEM slice thickness (ARCHITECTURE.md: DEM bodies carry their thickness, paper
//! Table 1: 1.3 m; FDM forces are per metre). The split keeps the total force exactly and the
//! moment about any point exactly for contact points on the segment; for a contact point at a
//! distance `e` off the segment line only the tangential part `f_t` of the force changes its
//! moment, by `e f_t` (e is half the contact overlap, well below a millimetre here).

/// One contact between a DEM body and an interface wall segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentContact {
    /// Index of the segment in the interface description's segment list.
    pub segment: u32,
    /// Contact point (m).
    pub point: [f64; 2],
    /// Force the DEM body exerts on the wall (N, for the whole slice thickness).
    pub force: [f64; 2],
}

/// Why a set of contacts could not be mapped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MappingError {
    #[error("contact {contact} names segment {segment}, the interface has {n_segments} segments")]
    BadSegment {
        contact: usize,
        segment: u32,
        n_segments: usize,
    },
    #[error("segment {segment} has zero length (both end points at {at:?})")]
    ZeroLength { segment: u32, at: [f64; 2] },
    #[error("slice thickness {0} m must be finite and > 0")]
    BadThickness(f64),
}

/// Lever-rule weight `s` of the end point `b` for a contact at `p` on segment `a -> b`.
/// Returns `None` for a zero-length segment.
#[inline]
pub fn lever_weight(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> Option<f64> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    if l2 == 0.0 {
        return None;
    }
    let s = ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2;
    Some(s.clamp(0.0, 1.0))
}

/// Maps the contacts to nodal forces in N per metre out of plane, written to `out` (one entry
/// per coupling point; overwritten, not accumulated). `coords` are the point positions the
/// walls were placed at for this step. Contacts are summed in the order given, so the result
/// is deterministic for a deterministic contact list.
pub fn segment_forces_to_points(
    contacts: &[SegmentContact],
    coords: &[[f64; 2]],
    segments: &[[u32; 2]],
    slice_thickness: f64,
    out: &mut [[f64; 2]],
) -> Result<(), MappingError> {
    if !(slice_thickness.is_finite() && slice_thickness > 0.0) {
        return Err(MappingError::BadThickness(slice_thickness));
    }
    out.iter_mut().for_each(|f| *f = [0.0, 0.0]);
    for (i, c) in contacts.iter().enumerate() {
        let seg = segments
            .get(c.segment as usize)
            .ok_or(MappingError::BadSegment {
                contact: i,
                segment: c.segment,
                n_segments: segments.len(),
            })?;
        let (ia, ib) = (seg[0] as usize, seg[1] as usize);
        let (a, b) = (coords[ia], coords[ib]);
        let s = lever_weight(a, b, c.point).ok_or(MappingError::ZeroLength {
            segment: c.segment,
            at: a,
        })?;
        out[ia][0] += (1.0 - s) * c.force[0];
        out[ia][1] += (1.0 - s) * c.force[1];
        out[ib][0] += s * c.force[0];
        out[ib][1] += s * c.force[1];
    }
    let inv_w = 1.0 / slice_thickness;
    for f in out.iter_mut() {
        f[0] *= inv_w;
        f[1] *= inv_w;
    }
    Ok(())
}

/// Nodal forces (N/m) of a uniform pressure `p` (Pa, positive pushing into the FDM body) on
/// every segment: each segment of length L gets `-p L n` with `n` its left (outward) normal,
/// split half to each end (the lever rule at the segment's midpoint). The reference load of
/// the `python_pressure_client` case; the Python stand-in computes the same numbers in the
/// same order.
pub fn uniform_pressure_forces(
    coords: &[[f64; 2]],
    segments: &[[u32; 2]],
    p: f64,
    out: &mut [[f64; 2]],
) {
    out.iter_mut().for_each(|f| *f = [0.0, 0.0]);
    for s in segments {
        let (ia, ib) = (s[0] as usize, s[1] as usize);
        let dx = coords[ib][0] - coords[ia][0];
        let dy = coords[ib][1] - coords[ia][1];
        // -p * L * n, with L n = (-dy, dx): the force is (p dy, -p dx); half to each end
        let fx = 0.5 * (p * dy);
        let fy = 0.5 * (-p * dx);
        out[ia][0] += fx;
        out[ia][1] += fy;
        out[ib][0] += fx;
        out[ib][1] += fy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn cross(r: [f64; 2], f: [f64; 2]) -> f64 {
        r[0] * f[1] - r[1] * f[0]
    }

    #[test]
    fn lever_rule_by_hand() {
        // a contact a quarter along a 2 m segment: 3/4 to a, 1/4 to b, divided by w = 2
        let coords = [[0.0, 0.0], [2.0, 0.0]];
        let c = [SegmentContact {
            segment: 0,
            point: [0.5, 0.0],
            force: [4.0, -8.0],
        }];
        let mut out = [[9.0; 2]; 2];
        segment_forces_to_points(&c, &coords, &[[0, 1]], 2.0, &mut out).unwrap();
        assert_eq!(out, [[1.5, -3.0], [0.5, -1.0]]);
    }

    #[test]
    fn errors_are_reported() {
        let coords = [[0.0, 0.0], [0.0, 0.0]];
        let c = [SegmentContact {
            segment: 1,
            point: [0.0, 0.0],
            force: [1.0, 1.0],
        }];
        let mut out = [[0.0; 2]; 2];
        assert!(matches!(
            segment_forces_to_points(&c, &coords, &[[0, 1]], 1.0, &mut out),
            Err(MappingError::BadSegment { segment: 1, .. })
        ));
        let c0 = [SegmentContact { segment: 0, ..c[0] }];
        assert!(matches!(
            segment_forces_to_points(&c0, &coords, &[[0, 1]], 1.0, &mut out),
            Err(MappingError::ZeroLength { .. })
        ));
        assert!(segment_forces_to_points(&c0, &coords, &[[0, 1]], 0.0, &mut out).is_err());
    }

    fn xy() -> impl Strategy<Value = [f64; 2]> {
        [-10.0f64..10.0, -10.0f64..10.0]
    }

    proptest! {
        /// Total force and total moment (about the origin) are conserved by the split, for
        /// contact points on their segment; the thickness only scales.
        #[test]
        fn split_conserves_force_and_moment(
            pts in prop::collection::vec(xy(), 2..12),
            raw in prop::collection::vec((0usize..100, 0.0f64..=1.0, xy()), 0..30),
            w in 0.1f64..3.0,
        ) {
            let n = pts.len();
            let segments: Vec<[u32; 2]> = (0..n - 1).map(|i| [i as u32, i as u32 + 1]).collect();
            let contacts: Vec<SegmentContact> = raw.iter().filter_map(|&(k, s, f)| {
                let seg = k % segments.len();
                let (a, b) = (pts[seg], pts[seg + 1]);
                if (b[0] - a[0]).hypot(b[1] - a[1]) < 1e-3 { return None; }
                let p = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
                Some(SegmentContact { segment: seg as u32, point: p, force: f })
            }).collect();
            let mut out = vec![[0.0; 2]; n];
            segment_forces_to_points(&contacts, &pts, &segments, w, &mut out).unwrap();
            let (mut f_in, mut m_in) = ([0.0f64; 2], 0.0f64);
            let mut scale = 1.0f64;
            for c in &contacts {
                f_in[0] += c.force[0] / w;
                f_in[1] += c.force[1] / w;
                m_in += cross(c.point, c.force) / w;
                scale += (c.force[0].abs() + c.force[1].abs()) * 20.0 / w;
            }
            let (mut f_out, mut m_out) = ([0.0f64; 2], 0.0f64);
            for (p, f) in pts.iter().zip(&out) {
                f_out[0] += f[0];
                f_out[1] += f[1];
                m_out += cross(*p, *f);
            }
            prop_assert!((f_out[0] - f_in[0]).abs() <= 1e-12 * scale);
            prop_assert!((f_out[1] - f_in[1]).abs() <= 1e-12 * scale);
            prop_assert!((m_out - m_in).abs() <= 1e-11 * scale);
        }

        /// Off the segment line, the moment of a force normal to the segment is still kept.
        #[test]
        fn normal_force_off_line_keeps_moment(a in xy(), b in xy(), s in 0.0f64..=1.0, e in -0.01f64..0.01, fn_ in -1e6f64..1e6) {
            let d = [b[0] - a[0], b[1] - a[1]];
            let l = d[0].hypot(d[1]);
            prop_assume!(l > 1e-2);
            let nrm = [-d[1] / l, d[0] / l];
            let p = [a[0] + s * d[0] + e * nrm[0], a[1] + s * d[1] + e * nrm[1]];
            let f = [fn_ * nrm[0], fn_ * nrm[1]];
            let mut out = [[0.0; 2]; 2];
            segment_forces_to_points(&[SegmentContact { segment: 0, point: p, force: f }], &[a, b], &[[0, 1]], 1.0, &mut out).unwrap();
            let m_out = cross(a, out[0]) + cross(b, out[1]);
            prop_assert!((m_out - cross(p, f)).abs() <= 1e-9 * fn_.abs().max(1.0) * 20.0);
        }
    }

    #[test]
    fn uniform_pressure_total_is_p_times_length() {
        // flat surface of 4 segments, 0.5 m each: total -p * 2 m, interior points p h, ends p h / 2
        let coords: Vec<[f64; 2]> = (0..5).map(|i| [0.5 * i as f64, 0.0]).collect();
        let segs: Vec<[u32; 2]> = (0..4).map(|i| [i, i + 1]).collect();
        let mut out = vec![[0.0; 2]; 5];
        uniform_pressure_forces(&coords, &segs, 1000.0, &mut out);
        let total: f64 = out.iter().map(|f| f[1]).sum();
        assert_relative_eq!(total, -2000.0);
        assert_relative_eq!(out[0][1], -250.0);
        assert_relative_eq!(out[2][1], -500.0);
        assert!(out.iter().all(|f| f[0] == 0.0));
    }
}
