//! Marching squares (Lorensen and Cline 1987 in 2D) on a scalar field sampled at grid points,
//! positive inside. Each cell emits directed segments with the inside on their left, so the
//! linked loops come out counter-clockwise around solid regions (positive area) and clockwise
//! around holes (negative area): outer outlines and holes are told apart by the sign of the
//! area alone. Crossings are placed by linear interpolation of the field along the cell edge,
//! which gives sub-pixel outlines on greyscale (anti-aliased) images and mid-edge points on
//! binary ones. Saddle cells (two opposite corners inside) are resolved by the cell-centre mean.

use crate::geom::P2;
use std::collections::HashMap;

/// A scalar field on an nx x ny grid of points with spacing `h`, point (i, j) at
/// (x0 + i h, y0 + j h); `v[j * nx + i]`. Inside where v > 0.
pub struct Field {
    pub nx: usize,
    pub ny: usize,
    pub x0: f64,
    pub y0: f64,
    pub h: f64,
    pub v: Vec<f64>,
}

impl Field {
    fn at(&self, i: usize, j: usize) -> f64 {
        self.v[j * self.nx + i]
    }
}

/// Edge key: horizontal edge from point (i, j) to (i+1, j) is 2 (j nx + i), vertical edge from
/// (i, j) to (i, j+1) is 2 (j nx + i) + 1.
fn hkey(f: &Field, i: usize, j: usize) -> u64 {
    2 * (j * f.nx + i) as u64
}
fn vkey(f: &Field, i: usize, j: usize) -> u64 {
    2 * (j * f.nx + i) as u64 + 1
}

/// Crossing point on the edge with key `k`.
fn crossing(f: &Field, k: u64) -> P2 {
    let idx = (k / 2) as usize;
    let (i, j) = (idx % f.nx, idx / f.nx);
    let (a, b, dir) = if k % 2 == 0 {
        (f.at(i, j), f.at(i + 1, j), [1.0, 0.0])
    } else {
        (f.at(i, j), f.at(i, j + 1), [0.0, 1.0])
    };
    let t = if a != b {
        (a / (a - b)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    [
        f.x0 + (i as f64 + t * dir[0]) * f.h,
        f.y0 + (j as f64 + t * dir[1]) * f.h,
    ]
}

/// All closed contours of {v > 0}. The field must be <= 0 on its whole border (callers pad),
/// so every contour closes. Loops are returned in a deterministic order (by first edge key).
pub fn contours(f: &Field) -> Vec<Vec<P2>> {
    let mut next: HashMap<u64, u64> = HashMap::new();
    for j in 0..f.ny.saturating_sub(1) {
        for i in 0..f.nx.saturating_sub(1) {
            // corners counter-clockwise: c0 BL, c1 BR, c2 TR, c3 TL; edges e_k from c_k to c_k+1
            let c = [
                f.at(i, j),
                f.at(i + 1, j),
                f.at(i + 1, j + 1),
                f.at(i, j + 1),
            ];
            let ins = [c[0] > 0.0, c[1] > 0.0, c[2] > 0.0, c[3] > 0.0];
            let e = [
                hkey(f, i, j),
                vkey(f, i + 1, j),
                hkey(f, i, j + 1),
                vkey(f, i, j),
            ];
            // A: edge leaves the inside going counter-clockwise; B: enters it.
            let mut a_edges = [0usize; 2];
            let mut b_edges = [0usize; 2];
            let (mut na, mut nb) = (0, 0);
            for k in 0..4 {
                let (p, q) = (ins[k], ins[(k + 1) % 4]);
                if p && !q {
                    a_edges[na] = k;
                    na += 1;
                } else if !p && q {
                    b_edges[nb] = k;
                    nb += 1;
                }
            }
            match na {
                0 => {}
                1 => {
                    next.insert(e[a_edges[0]], e[b_edges[0]]);
                }
                _ => {
                    // saddle: A edges are e_k with c_k inside; inside corners are opposite.
                    let centre_in = c.iter().sum::<f64>() > 0.0;
                    for &ka in &a_edges[..2] {
                        // around the corner (centre outside): A edge e_k pairs with B edge e_{k-1};
                        // through the centre (centre inside): with B edge e_{k+1}.
                        let kb = if centre_in {
                            (ka + 1) % 4
                        } else {
                            (ka + 3) % 4
                        };
                        next.insert(e[ka], e[kb]);
                    }
                }
            }
        }
    }
    let mut starts: Vec<u64> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut loops = Vec::new();
    for s in starts {
        if !next.contains_key(&s) {
            continue;
        }
        let mut lp = Vec::new();
        let mut k = s;
        while let Some(n) = next.remove(&k) {
            lp.push(crossing(f, k));
            k = n;
        }
        if lp.len() >= 3 {
            loops.push(lp);
        }
    }
    loops
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{perimeter, signed_area};
    use approx::assert_relative_eq;

    fn disk_field(r: f64, h: f64, holes: bool) -> Field {
        let n = (2.6 * r / h) as usize;
        let x0 = -1.3 * r;
        let mut v = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                let x = x0 + i as f64 * h;
                let y = x0 + j as f64 * h;
                let d = (x * x + y * y).sqrt();
                v[j * n + i] = if holes {
                    (r - d).min(d - 0.5 * r)
                } else {
                    r - d
                };
            }
        }
        Field {
            nx: n,
            ny: n,
            x0,
            y0: x0,
            h,
            v,
        }
    }

    #[test]
    fn circle_area_and_perimeter_from_distance_field() {
        let f = disk_field(1.0, 0.01, false);
        let c = contours(&f);
        assert_eq!(c.len(), 1);
        assert_relative_eq!(signed_area(&c[0]), std::f64::consts::PI, epsilon = 1e-3);
        assert_relative_eq!(perimeter(&c[0]), std::f64::consts::TAU, epsilon = 1e-3);
    }

    #[test]
    fn annulus_gives_ccw_outer_and_cw_hole() {
        let f = disk_field(1.0, 0.01, true);
        let mut a: Vec<f64> = contours(&f).iter().map(|c| signed_area(c)).collect();
        a.sort_by(f64::total_cmp);
        assert_eq!(a.len(), 2);
        assert_relative_eq!(a[0], -0.25 * std::f64::consts::PI, epsilon = 1e-3);
        assert_relative_eq!(a[1], std::f64::consts::PI, epsilon = 1e-3);
    }

    #[test]
    fn saddle_cells_resolved_by_centre() {
        // two diagonal pixels: centre mean negative -> two separate squares
        let mut v = vec![-1.0; 16];
        v[5] = 1.0; // (1,1)
        v[10] = 1.0; // (2,2)
        let f = Field {
            nx: 4,
            ny: 4,
            x0: 0.0,
            y0: 0.0,
            h: 1.0,
            v: v.clone(),
        };
        assert_eq!(contours(&f).len(), 2);
        v[6] = -0.1; // still a saddle, centre mean now positive: one joined loop
        v[9] = -0.1;
        let f = Field {
            nx: 4,
            ny: 4,
            x0: 0.0,
            y0: 0.0,
            h: 1.0,
            v,
        };
        assert_eq!(contours(&f).len(), 1);
    }
}
