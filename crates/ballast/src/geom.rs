//! Polygon geometry for outlines: area and centroid (shoelace), second moment, perimeter,
//! point-in-polygon, signed distance, convex hull, Feret (caliper) widths and the shape
//! descriptors reported for the library.
//!
//! Outlines are closed polygons without the repeated first vertex, counter-clockwise
//! (positive area) in a y-up frame.

pub type P2 = [f64; 2];

/// Signed area by the shoelace formula, A = 1/2 sum (x_i y_{i+1} - x_{i+1} y_i);
/// positive for counter-clockwise polygons.
pub fn signed_area(p: &[P2]) -> f64 {
    let n = p.len();
    let mut s = 0.0;
    for i in 0..n {
        let a = p[i];
        let b = p[(i + 1) % n];
        s += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * s
}

pub fn perimeter(p: &[P2]) -> f64 {
    let n = p.len();
    (0..n).map(|i| dist(p[i], p[(i + 1) % n])).sum()
}

pub fn dist(a: P2, b: P2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Area centroid, c = 1/(6A) sum (p_i + p_{i+1}) (x_i y_{i+1} - x_{i+1} y_i).
pub fn centroid(p: &[P2]) -> P2 {
    let n = p.len();
    let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let a = p[i];
        let b = p[(i + 1) % n];
        let c = a[0] * b[1] - b[0] * a[1];
        cx += (a[0] + b[0]) * c;
        cy += (a[1] + b[1]) * c;
        a2 += c;
    }
    [cx / (3.0 * a2), cy / (3.0 * a2)]
}

/// Second moments of area about the origin: (Ixx = int y^2, Iyy = int x^2, Ixy = int xy).
/// Standard polygon formulas (e.g. Steger 1996, "On the calculation of moments of polygons").
pub fn second_moments(p: &[P2]) -> (f64, f64, f64) {
    let n = p.len();
    let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let [x0, y0] = p[i];
        let [x1, y1] = p[(i + 1) % n];
        let c = x0 * y1 - x1 * y0;
        ixx += (y0 * y0 + y0 * y1 + y1 * y1) * c;
        iyy += (x0 * x0 + x0 * x1 + x1 * x1) * c;
        ixy += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * c;
    }
    (ixx / 12.0, iyy / 12.0, ixy / 24.0)
}

/// Translate so the centroid is at the origin.
pub fn centred(p: &[P2]) -> Vec<P2> {
    let c = centroid(p);
    p.iter().map(|q| [q[0] - c[0], q[1] - c[1]]).collect()
}

pub fn rotated(p: &[P2], angle: f64) -> Vec<P2> {
    let (s, c) = angle.sin_cos();
    p.iter()
        .map(|q| [c * q[0] - s * q[1], s * q[0] + c * q[1]])
        .collect()
}

pub fn scaled(p: &[P2], k: f64) -> Vec<P2> {
    p.iter().map(|q| [q[0] * k, q[1] * k]).collect()
}

/// Even-odd point-in-polygon (crossing number).
pub fn contains(p: &[P2], q: P2) -> bool {
    let n = p.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (p[i], p[j]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if q[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from q to segment ab.
pub fn seg_dist(q: P2, a: P2, b: P2) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(q, [a[0] + t * d[0], a[1] + t * d[1]])
}

/// Signed distance to the outline: positive inside (the "depth"), negative outside.
pub fn depth(p: &[P2], q: P2) -> f64 {
    let n = p.len();
    let d = (0..n)
        .map(|i| seg_dist(q, p[i], p[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min);
    if contains(p, q) {
        d
    } else {
        -d
    }
}

/// Convex hull (Andrew's monotone chain), counter-clockwise.
pub fn convex_hull(p: &[P2]) -> Vec<P2> {
    let mut pts: Vec<P2> = p.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: P2, a: P2, b: P2| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut h: Vec<P2> = Vec::with_capacity(2 * pts.len());
    for &q in &pts {
        while h.len() >= 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
            h.pop();
        }
        h.push(q);
    }
    let lower = h.len() + 1;
    for &q in pts.iter().rev().skip(1) {
        while h.len() >= lower && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
            h.pop();
        }
        h.push(q);
    }
    h.pop();
    h
}

/// Minimum and maximum Feret (caliper) widths. The minimum width of a polygon is attained
/// with one caliper flush with a hull edge (rotating calipers, Toussaint 1983), so it is the
/// minimum over hull edges of the largest distance of a hull vertex from that edge's line.
/// The maximum Feret width is the diameter (largest vertex-to-vertex distance of the hull).
pub fn feret(p: &[P2]) -> (f64, f64) {
    let h = convex_hull(p);
    let n = h.len();
    let mut fmin = f64::INFINITY;
    let mut fmax: f64 = 0.0;
    for i in 0..n {
        let a = h[i];
        let b = h[(i + 1) % n];
        let l = dist(a, b);
        if l > 0.0 {
            let w = h
                .iter()
                .map(|q| ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])).abs() / l)
                .fold(0.0, f64::max);
            fmin = fmin.min(w);
        }
        for q in &h[i + 1..] {
            fmax = fmax.max(dist(a, *q));
        }
    }
    (fmin, fmax)
}

/// Shape descriptors of one outline (all dimensionless except the sizes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeStats {
    pub area: f64,
    pub perimeter: f64,
    /// Minimum Feret width: the 2D sieve size used throughout this crate (see `grading`).
    pub feret_min: f64,
    pub feret_max: f64,
    /// Major over minor axis of the ellipse with the same second moments, sqrt(l1 / l2) >= 1.
    pub aspect_ratio: f64,
    /// Feret ratio, max over min caliper width.
    pub feret_ratio: f64,
    /// Convexity (solidity): area / convex hull area.
    pub convexity: f64,
    /// Circularity 4 pi A / P^2 (1 for a disk; falls with elongation and roughness).
    pub circularity: f64,
    /// Roundness 4 A / (pi F_max^2): area over the area of the circle whose diameter is the
    /// longest caliper width (1 for a disk). ImageJ's "Round" uses the fitted ellipse's major
    /// axis instead; Wadell's corner roundness is not computed.
    pub roundness: f64,
}

pub fn shape_stats(p: &[P2]) -> ShapeStats {
    let area = signed_area(p).abs();
    let perim = perimeter(p);
    let (fmin, fmax) = feret(p);
    let c = centred(p);
    let (ixx, iyy, ixy) = second_moments(&c);
    let (ixx, iyy, ixy) = (ixx.abs(), iyy.abs(), ixy * signed_area(p).signum());
    let tr = 0.5 * (ixx + iyy);
    let disc = (0.25 * (ixx - iyy).powi(2) + ixy * ixy).sqrt();
    let (l1, l2) = (tr + disc, (tr - disc).max(1e-300));
    let hull = convex_hull(p);
    ShapeStats {
        area,
        perimeter: perim,
        feret_min: fmin,
        feret_max: fmax,
        aspect_ratio: (l1 / l2).sqrt(),
        feret_ratio: fmax / fmin,
        convexity: area / signed_area(&hull).abs(),
        circularity: 4.0 * std::f64::consts::PI * area / (perim * perim),
        roundness: 4.0 * area / (std::f64::consts::PI * fmax * fmax),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn rect(w: f64, h: f64) -> Vec<P2> {
        vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]
    }

    #[test]
    fn rectangle_closed_forms() {
        let r = rect(4.0, 2.0);
        assert_relative_eq!(signed_area(&r), 8.0);
        assert_relative_eq!(perimeter(&r), 12.0);
        let c = centroid(&r);
        assert_relative_eq!(c[0], 2.0);
        assert_relative_eq!(c[1], 1.0);
        let (ixx, iyy, ixy) = second_moments(&centred(&r));
        // b h^3 / 12 about the centroid
        assert_relative_eq!(ixx, 4.0 * 8.0 / 12.0, epsilon = 1e-12);
        assert_relative_eq!(iyy, 2.0 * 64.0 / 12.0, epsilon = 1e-12);
        assert!(ixy.abs() < 1e-12);
        let (fmin, fmax) = feret(&r);
        assert_relative_eq!(fmin, 2.0, epsilon = 1e-12);
        assert_relative_eq!(fmax, 20f64.sqrt(), epsilon = 1e-12);
        let s = shape_stats(&r);
        assert_relative_eq!(s.aspect_ratio, 2.0, epsilon = 1e-12);
        assert_relative_eq!(s.convexity, 1.0, epsilon = 1e-12);
    }

    #[test]
    fn ellipse_aspect_ratio_and_feret() {
        let n = 2000;
        let e: Vec<P2> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                [3.0 * t.cos(), 1.0 * t.sin()]
            })
            .collect();
        let s = shape_stats(&e);
        assert_relative_eq!(s.aspect_ratio, 3.0, epsilon = 1e-3);
        assert_relative_eq!(s.feret_min, 2.0, epsilon = 1e-3);
        assert_relative_eq!(s.feret_max, 6.0, epsilon = 1e-3);
        assert_relative_eq!(s.area, 3.0 * std::f64::consts::PI, epsilon = 1e-3);
    }

    #[test]
    fn depth_sign() {
        let r = rect(2.0, 2.0);
        assert_relative_eq!(depth(&r, [1.0, 1.0]), 1.0);
        assert_relative_eq!(depth(&r, [3.0, 1.0]), -1.0);
        let l = vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        assert!(contains(&l, [0.5, 1.5]));
        assert!(!contains(&l, [1.5, 1.5]));
        assert_relative_eq!(signed_area(&convex_hull(&l)), 3.5);
    }
}
