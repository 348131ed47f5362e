//! Filling an outline with disks of one radius, and the quality of the fill.
//!
//! The paper (section 2.1.1, Fig. 2) fills each stone with a hexagonal arrangement of equal
//! disks, "one particle surrounded by other six particles", radius 4 mm after calibration.
//! Here a fill is a hexagonal lattice of pitch `pitch` (centre to centre; 2r = touching as in
//! Fig. 2) centred on the outline's centroid, clipped by keeping the lattice disks whose centre
//! lies at depth >= `inset` inside the outline, plus optional edge disks whose centres follow the
//! outline at a fixed depth, so that the union of disks follows the outline more closely.
//!
//! Fill quality compares the union of the disks with the outline:
//! - the union's area is computed **exactly** (Green's theorem over the uncovered arcs of
//!   every circle, [`union_area`]), not by rasterisation;
//! - the union's outer perimeter (void boundaries inside the stone excluded) is the length of
//!   the counter-clockwise marching-squares contours of the field max_i (r_i - |x - c_i|)
//!   sampled at r/10, which is the exact signed distance outside the union;
//! - the symmetric difference (outline XOR union) is counted on the same grid.

use crate::contour::{contours, Field};
use crate::geom::{self, P2};
use std::f64::consts::{PI, TAU};

/// A disk in its body's frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Disk {
    pub centre: P2,
    pub radius: f64,
}

/// Edge disks: centres at `depth` inside the outline along its inward normals, every
/// `spacing` of arclength (adjusted to divide the perimeter evenly). A centre whose depth
/// ends up below 0.9 `depth` (in a concave corner) is dropped, so edge disks never stick out
/// of the outline by more than 0.1 `depth`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeDisks {
    pub depth: f64,
    pub spacing: f64,
}

/// How to fill an outline with disks of one radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillSpec {
    /// Disk radius (m); the paper's ballast uses 4 mm (Table 1).
    pub radius: f64,
    /// Hexagonal lattice pitch (m), centre to centre. 2r gives touching disks (Fig. 2);
    /// sqrt(3) r is the largest pitch at which the lattice covers the plane without gaps.
    pub pitch: f64,
    /// A lattice disk is kept when its centre is at least this deep inside the outline (m);
    /// 0 keeps every centre inside, r keeps only disks wholly inside.
    pub inset: f64,
    pub edge: Option<EdgeDisks>,
}

impl FillSpec {
    /// The paper's cluster fill (Fig. 2): touching disks (pitch 2r) on a hexagonal lattice,
    /// every disk whose centre is inside the outline. Disks do not overlap, so the fill can be
    /// bonded as a breakable cluster without initial contact forces. Its union covers on
    /// average pi / (2 sqrt 3) = 0.9069 of the outline area (the hexagonal packing fraction),
    /// because the gaps between touching disks are holes in the union.
    pub fn cluster(radius: f64) -> FillSpec {
        FillSpec {
            radius,
            pitch: 2.0 * radius,
            inset: 0.0,
            edge: None,
        }
    }

    /// A gap-free fill for rigid clumps: lattice pitch sqrt(3) r (every point of the plane is
    /// within r of a lattice point), lattice disks wholly inside (inset r), and edge disks
    /// tangent to the outline from inside (depth r) every r/2 of arclength. The union then
    /// lies inside the outline (up to 0.1 r where edge disks are kept down to depth 0.9 r) and
    /// misses only the corners (it is close to the morphological opening of the outline by a
    /// disk of radius r) and shallow scallops between edge disks
    /// (depth r (1 - cos(asin(1/4))) = 0.032 r).
    pub fn clump(radius: f64) -> FillSpec {
        FillSpec {
            radius,
            pitch: 3f64.sqrt() * radius,
            inset: radius,
            edge: Some(EdgeDisks {
                depth: radius,
                spacing: 0.5 * radius,
            }),
        }
    }

    pub fn validate(&self, key: &str) -> Result<(), crate::BallastError> {
        let bad = |k: &str, v: f64, allowed: &str| {
            Err(crate::BallastError::invalid(
                &format!("{key}.{k}"),
                v,
                allowed,
            ))
        };
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            return bad("radius", self.radius, "must be > 0 and finite (m)");
        }
        if !(self.pitch >= 0.5 * self.radius && self.pitch.is_finite()) {
            return bad("pitch", self.pitch, "must be >= radius / 2 and finite (m)");
        }
        if !self.inset.is_finite() || self.inset.abs() > 2.0 * self.radius {
            return bad("inset", self.inset, "must be within +-2 radius (m)");
        }
        if let Some(e) = self.edge {
            if !(e.depth >= 0.0 && e.depth <= 2.0 * self.radius) {
                return bad("edge.depth", e.depth, "must be in [0, 2 radius] (m)");
            }
            if !(e.spacing >= 0.05 * self.radius && e.spacing.is_finite()) {
                return bad("edge.spacing", e.spacing, "must be >= 0.05 radius (m)");
            }
        }
        Ok(())
    }
}

/// Centres of a lattice (hexagonal: rows `pitch sqrt(3)/2` apart, odd rows shifted by half a
/// pitch) covering the box [lo, hi], with a lattice point at `origin`.
pub fn hex_lattice(lo: P2, hi: P2, origin: P2, pitch: f64) -> Vec<P2> {
    let dy = pitch * 3f64.sqrt() / 2.0;
    let j0 = ((lo[1] - origin[1]) / dy).floor() as i64 - 1;
    let j1 = ((hi[1] - origin[1]) / dy).ceil() as i64 + 1;
    let mut out = Vec::new();
    for j in j0..=j1 {
        let shift = if j.rem_euclid(2) == 1 {
            0.5 * pitch
        } else {
            0.0
        };
        let y = origin[1] + j as f64 * dy;
        let i0 = ((lo[0] - origin[0] - shift) / pitch).floor() as i64 - 1;
        let i1 = ((hi[0] - origin[0] - shift) / pitch).ceil() as i64 + 1;
        for i in i0..=i1 {
            out.push([origin[0] + shift + i as f64 * pitch, y]);
        }
    }
    out
}

fn bbox(p: &[P2]) -> (P2, P2) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for q in p {
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    (lo, hi)
}

/// Fills the counter-clockwise outline `p` (in the body's frame, lattice centred on `origin`,
/// normally the centroid) with disks by `spec`. Deterministic; edge disks come first, then
/// lattice disks row by row.
pub fn fill_outline(p: &[P2], origin: P2, spec: &FillSpec) -> Vec<Disk> {
    let r = spec.radius;
    let mut disks = Vec::new();
    if let Some(e) = spec.edge {
        let per = geom::perimeter(p);
        let n_edge = ((per / e.spacing).round() as usize).max(3);
        let step = per / n_edge as f64;
        let n = p.len();
        let mut k = 0usize; // edge-disk positions tried, s = k step
        let mut s_acc = 0.0;
        for i in 0..n {
            let a = p[i];
            let b = p[(i + 1) % n];
            let l = geom::dist(a, b);
            if l <= 0.0 {
                continue;
            }
            let t = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
            let nin = [-t[1], t[0]];
            while k < n_edge && (k as f64) * step < s_acc + l {
                let u = k as f64 * step - s_acc;
                let c = [
                    a[0] + u * t[0] + e.depth * nin[0],
                    a[1] + u * t[1] + e.depth * nin[1],
                ];
                if geom::depth(p, c) >= 0.9 * e.depth {
                    disks.push(Disk {
                        centre: c,
                        radius: r,
                    });
                }
                k += 1;
            }
            s_acc += l;
        }
    }
    let (lo, hi) = bbox(p);
    for c in hex_lattice(lo, hi, origin, spec.pitch) {
        if c[0] < lo[0] - r || c[0] > hi[0] + r || c[1] < lo[1] - r || c[1] > hi[1] + r {
            continue;
        }
        if geom::depth(p, c) >= spec.inset {
            disks.push(Disk {
                centre: c,
                radius: r,
            });
        }
    }
    disks
}

/// Covered angular intervals of circle i by the other disks; `None` if i is wholly covered.
fn covered_intervals(disks: &[Disk], i: usize) -> Option<Vec<(f64, f64)>> {
    let Disk {
        centre: ci,
        radius: ri,
    } = disks[i];
    let mut iv = Vec::new();
    for (j, dj) in disks.iter().enumerate() {
        if j == i {
            continue;
        }
        let rj = dj.radius;
        let dx = dj.centre[0] - ci[0];
        let dy = dj.centre[1] - ci[1];
        let d = (dx * dx + dy * dy).sqrt();
        if d >= ri + rj {
            continue;
        }
        if d <= rj - ri {
            // inside j (identical disks: the lower index owns the boundary)
            if d == 0.0 && rj == ri && j > i {
                continue;
            }
            return None;
        }
        if d <= ri - rj {
            continue; // j inside i
        }
        let phi = dy.atan2(dx);
        let alpha = ((ri * ri + d * d - rj * rj) / (2.0 * ri * d))
            .clamp(-1.0, 1.0)
            .acos();
        let a = (phi - alpha).rem_euclid(TAU);
        let b = a + 2.0 * alpha;
        if b > TAU {
            iv.push((a, TAU));
            iv.push((0.0, b - TAU));
        } else {
            iv.push((a, b));
        }
    }
    iv.sort_by(|x, y| x.0.total_cmp(&y.0));
    Some(iv)
}

/// Uncovered arcs (start, end angles) of circle i.
fn free_arcs(disks: &[Disk], i: usize) -> Vec<(f64, f64)> {
    let Some(iv) = covered_intervals(disks, i) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut cur = 0.0;
    for (a, b) in iv {
        if a > cur {
            out.push((cur, a));
        }
        cur = f64::max(cur, b);
    }
    if cur < TAU {
        out.push((cur, TAU));
    }
    out
}

/// Exact area and total boundary length (outer boundary plus void boundaries) of the union of
/// disks, by Green's theorem over the uncovered arcs: each arc [a, b] of circle (c, r)
/// contributes 1/2 [r^2 (b - a) + r c_x (sin b - sin a) - r c_y (cos b - cos a)].
/// Arcs around voids run clockwise as seen from the void, so voids are subtracted.
pub fn union_area(disks: &[Disk]) -> (f64, f64) {
    let mut area = 0.0;
    let mut len = 0.0;
    for (i, d) in disks.iter().enumerate() {
        let (r, [cx, cy]) = (d.radius, d.centre);
        for (a, b) in free_arcs(disks, i) {
            area += 0.5
                * (r * r * (b - a) + r * cx * (b.sin() - a.sin()) - r * cy * (b.cos() - a.cos()));
            len += r * (b - a);
        }
    }
    (area, len)
}

/// Fill quality of `disks` against the outline `p`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillQuality {
    pub n_disks: usize,
    pub outline_area: f64,
    /// Exact area of the union of disks.
    pub union_area: f64,
    /// |A_union - A_outline| / A_outline.
    pub area_error: f64,
    /// Signed (A_union - A_outline) / A_outline.
    pub area_bias: f64,
    /// Area of (outline XOR union) / A_outline, counted on a grid of pitch r/10.
    pub sym_diff: f64,
    pub outline_perimeter: f64,
    /// Outer perimeter of the union (void boundaries excluded).
    pub union_perimeter: f64,
    /// |P_union - P_outline| / P_outline.
    pub perimeter_error: f64,
    /// Sum of disk areas (counts overlaps twice): what a DEM that gives every disk its own mass
    /// would weigh.
    pub disk_area_sum: f64,
}

pub fn quality(p: &[P2], disks: &[Disk]) -> FillQuality {
    let outline_area = geom::signed_area(p).abs();
    let outline_perimeter = geom::perimeter(p);
    let (ua, _) = union_area(disks);
    let rmin = disks.iter().map(|d| d.radius).fold(f64::INFINITY, f64::min);
    let (mut lo, mut hi) = bbox(p);
    for d in disks {
        for k in 0..2 {
            lo[k] = lo[k].min(d.centre[k] - d.radius);
            hi[k] = hi[k].max(d.centre[k] + d.radius);
        }
    }
    let (union_perimeter, sym) = if disks.is_empty() {
        (0.0, outline_area)
    } else {
        let h = rmin / 10.0;
        let x0 = lo[0] - 2.0 * h;
        let y0 = lo[1] - 2.0 * h;
        let nx = ((hi[0] - x0) / h).ceil() as usize + 3;
        let ny = ((hi[1] - y0) / h).ceil() as usize + 3;
        let mut v = vec![0.0; nx * ny];
        let mut sym_count = 0usize;
        for j in 0..ny {
            let y = y0 + j as f64 * h;
            // disks that reach this row
            let row: Vec<&Disk> = disks
                .iter()
                .filter(|d| (d.centre[1] - y).abs() < d.radius + 2.0 * h)
                .collect();
            for i in 0..nx {
                let x = x0 + i as f64 * h;
                let f = row
                    .iter()
                    .map(|d| {
                        d.radius - ((x - d.centre[0]).powi(2) + (y - d.centre[1]).powi(2)).sqrt()
                    })
                    .fold(-2.0 * h, f64::max);
                v[j * nx + i] = f;
                if (f > 0.0) != geom::contains(p, [x, y]) {
                    sym_count += 1;
                }
            }
        }
        let field = Field {
            nx,
            ny,
            x0,
            y0,
            h,
            v,
        };
        let per: f64 = contours(&field)
            .iter()
            .filter(|c| geom::signed_area(c) > 0.0)
            .map(|c| geom::perimeter(c))
            .sum();
        (per, sym_count as f64 * h * h)
    };
    FillQuality {
        n_disks: disks.len(),
        outline_area,
        union_area: ua,
        area_error: (ua - outline_area).abs() / outline_area,
        area_bias: (ua - outline_area) / outline_area,
        sym_diff: sym / outline_area,
        outline_perimeter,
        union_perimeter,
        perimeter_error: (union_perimeter - outline_perimeter).abs() / outline_perimeter,
        disk_area_sum: disks.iter().map(|d| PI * d.radius * d.radius).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn lens_area_closed_form() {
        // two unit disks at distance d: union = 2 pi - lens, lens = 2 acos(d/2) - d/2 sqrt(4 - d^2)
        for &d in &[0.3, 1.0, 1.7, 1.999] {
            let disks = [
                Disk {
                    centre: [0.0, 0.0],
                    radius: 1.0,
                },
                Disk {
                    centre: [d, 0.0],
                    radius: 1.0,
                },
            ];
            let lens = 2.0 * (d / 2.0f64).acos() - 0.5 * d * (4.0 - d * d).sqrt();
            let (a, _) = union_area(&disks);
            assert_relative_eq!(a, 2.0 * PI - lens, epsilon = 1e-12);
        }
    }

    #[test]
    fn nested_identical_and_separate_disks() {
        let disks = [
            Disk {
                centre: [0.0, 0.0],
                radius: 2.0,
            },
            Disk {
                centre: [0.5, 0.0],
                radius: 1.0,
            },
            Disk {
                centre: [0.0, 0.0],
                radius: 2.0,
            },
            Disk {
                centre: [10.0, 3.0],
                radius: 1.0,
            },
        ];
        let (a, l) = union_area(&disks);
        assert_relative_eq!(a, 5.0 * PI, epsilon = 1e-12);
        assert_relative_eq!(l, 6.0 * PI, epsilon = 1e-12);
    }

    #[test]
    fn void_in_a_ring_is_subtracted() {
        // 12 disks of radius 1 on a ring of radius 3 overlap their neighbours and enclose a void
        let n = 12;
        let disks: Vec<Disk> = (0..n)
            .map(|k| {
                let t = k as f64 / n as f64 * TAU;
                Disk {
                    centre: [3.0 * t.cos(), 3.0 * t.sin()],
                    radius: 1.0,
                }
            })
            .collect();
        let (a, _) = union_area(&disks);
        // independent estimate: count points of a fine grid inside any disk
        let h = 0.005;
        let m = (8.4 / h) as i64;
        let mut cnt = 0u64;
        for j in 0..m {
            for i in 0..m {
                let (x, y) = (-4.2 + (i as f64 + 0.5) * h, -4.2 + (j as f64 + 0.5) * h);
                if disks
                    .iter()
                    .any(|d| (x - d.centre[0]).powi(2) + (y - d.centre[1]).powi(2) < 1.0)
                {
                    cnt += 1;
                }
            }
        }
        assert_relative_eq!(a, cnt as f64 * h * h, max_relative = 2e-3);
        // outer perimeter: 12 times the free arc of disk 0 that faces outward (contains angle 0)
        let arcs = free_arcs(&disks, 0);
        let outer: f64 = arcs
            .iter()
            .filter(|(s, e)| *s == 0.0 || *e == TAU)
            .map(|(s, e)| e - s)
            .sum();
        let circle: Vec<P2> = (0..400)
            .map(|k| {
                let t = k as f64 / 400.0 * TAU;
                [4.0 * t.cos(), 4.0 * t.sin()]
            })
            .collect();
        let q = quality(&circle, &disks);
        assert_relative_eq!(q.union_perimeter, 12.0 * outer, max_relative = 0.01);
    }

    #[test]
    fn square_of_touching_hex_disks_packing_fraction() {
        let r = 1.0;
        let s = 200.0;
        let sq = vec![[0.0, 0.0], [s, 0.0], [s, s], [0.0, s]];
        let disks = fill_outline(&sq, [0.37, 0.61], &FillSpec::cluster(r));
        let (a, _) = union_area(&disks);
        // hexagonal packing fraction pi / (2 sqrt 3), boundary terms O(r / s)
        assert_relative_eq!(a / (s * s), PI / (2.0 * 3f64.sqrt()), epsilon = 0.01);
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The exact union area is bounded by the largest disk and the sum of disks, and does
        /// not depend on the order of the disks.
        #[test]
        fn union_area_bounds_and_order(c in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0, 0.2f64..1.5), 1..12)) {
            let d: Vec<Disk> = c.iter().map(|&(x, y, r)| Disk { centre: [x, y], radius: r }).collect();
            let (a, _) = union_area(&d);
            let sum: f64 = d.iter().map(|x| PI * x.radius * x.radius).sum();
            let big = d.iter().map(|x| PI * x.radius * x.radius).fold(0.0, f64::max);
            prop_assert!(a <= sum * (1.0 + 1e-9) && a >= big * (1.0 - 1e-9));
            let mut rev = d.clone();
            rev.reverse();
            let (b, _) = union_area(&rev);
            prop_assert!((a - b).abs() <= 1e-9 * a);
        }
    }
}
