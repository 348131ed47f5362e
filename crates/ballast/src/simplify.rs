//! Douglas-Peucker simplification (Douglas and Peucker 1973) of closed outlines: every removed
//! vertex lies within `tol` of the simplified polygon. The closed ring is split at vertex 0 and
//! the vertex farthest from it, and each chain is simplified on its own.

use crate::geom::{dist, seg_dist, P2};

fn dp(p: &[P2], tol: f64, keep: &mut [bool], lo: usize, hi: usize) {
    // iterative to keep deep recursion off the stack for large outlines
    let mut stack = vec![(lo, hi)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (mut imax, mut dmax) = (a, -1.0);
        for (i, q) in p.iter().enumerate().take(b).skip(a + 1) {
            let d = seg_dist(*q, p[a], p[b % p.len()]);
            if d > dmax {
                dmax = d;
                imax = i;
            }
        }
        if dmax > tol {
            keep[imax] = true;
            stack.push((a, imax));
            stack.push((imax, b));
        }
    }
}

/// Simplified copy of the closed polygon `p` with tolerance `tol` (same units as `p`).
pub fn douglas_peucker_closed(p: &[P2], tol: f64) -> Vec<P2> {
    let n = p.len();
    if n <= 4 || tol <= 0.0 {
        return p.to_vec();
    }
    let far = (1..n)
        .max_by(|&i, &j| dist(p[0], p[i]).total_cmp(&dist(p[0], p[j])))
        .unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    dp(p, tol, &mut keep, 0, far);
    // second chain far..n, closing on vertex 0 (index n taken modulo n)
    let mut ext: Vec<P2> = p.to_vec();
    ext.push(p[0]);
    let mut keep_ext = keep.clone();
    keep_ext.push(true);
    dp(&ext, tol, &mut keep_ext, far, n);
    let out: Vec<P2> = (0..n).filter(|&i| keep_ext[i]).map(|i| p[i]).collect();
    if out.len() < 3 {
        p.to_vec()
    } else {
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::signed_area;

    #[test]
    fn square_with_collinear_points_reduces_to_corners() {
        let mut p = Vec::new();
        for i in 0..10 {
            p.push([i as f64, 0.0]);
        }
        for i in 0..10 {
            p.push([10.0, i as f64]);
        }
        for i in 0..10 {
            p.push([10.0 - i as f64, 10.0]);
        }
        for i in 0..10 {
            p.push([0.0, 10.0 - i as f64]);
        }
        let s = douglas_peucker_closed(&p, 0.01);
        assert_eq!(s.len(), 4);
        assert!((signed_area(&s) - 100.0).abs() < 1e-12);
    }

    #[test]
    fn removed_vertices_within_tolerance() {
        let n = 500;
        let p: Vec<P2> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                let r = 1.0 + 0.1 * (7.0 * t).cos();
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let tol = 0.005;
        let s = douglas_peucker_closed(&p, tol);
        assert!(s.len() < n / 3);
        for q in &p {
            let d = (0..s.len())
                .map(|i| seg_dist(*q, s[i], s[(i + 1) % s.len()]))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol * 1.0001, "vertex {q:?} at {d}");
        }
    }
}
