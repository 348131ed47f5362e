//! Independent reference for the pad-only cases: a direct-stiffness solution of an
//! Euler-Bernoulli beam on discrete elastic supports (Przemieniecki 1968, beam element
//! stiffness 2-node Hermite cubic), written without any of the modal model's code. With loads
//! and supports at the nodes only, cubic elements are exact, so this is the "exact beam on
//! discrete elastic supports" of the issue. The beam is free at both ends and long enough
//! (`bays` bays each side) that its ends do not matter.

use nalgebra::{DMatrix, DVector};

/// Result of the static solve under one point load over the centre support.
#[derive(Debug, Clone, Copy)]
pub struct DsmResult {
    /// Support force of the loaded sleeper / load.
    pub centre_share: f64,
    /// Rail deflection under the load, m.
    pub deflection: f64,
    /// Rail bending moment under the load, N m (sagging positive).
    pub moment: f64,
    /// Support forces / load of the next three supports on one side.
    pub neighbour_shares: [f64; 3],
}

/// Beam of bending stiffness `ei` on springs `k` at spacing `s`, `2 bays + 1` supports,
/// load `p` over the centre support.
pub fn beam_on_springs(ei: f64, k: f64, s: f64, p: f64, bays: usize) -> DsmResult {
    let nn = 2 * bays + 1;
    let nd = 2 * nn;
    let mut kg = DMatrix::<f64>::zeros(nd, nd);
    let l = s;
    let ke = [
        [12.0, 6.0 * l, -12.0, 6.0 * l],
        [6.0 * l, 4.0 * l * l, -6.0 * l, 2.0 * l * l],
        [-12.0, -6.0 * l, 12.0, -6.0 * l],
        [6.0 * l, 2.0 * l * l, -6.0 * l, 4.0 * l * l],
    ];
    let f = ei / l.powi(3);
    for e in 0..nn - 1 {
        let dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3];
        for a in 0..4 {
            for b in 0..4 {
                kg[(dofs[a], dofs[b])] += f * ke[a][b];
            }
        }
    }
    for i in 0..nn {
        kg[(2 * i, 2 * i)] += k;
    }
    let c = bays;
    let mut rhs = DVector::<f64>::zeros(nd);
    rhs[2 * c] = p; // w downward positive
    let u = kg
        .lu()
        .solve(&rhs)
        .expect("beam on springs is positive definite");
    let w = |i: usize| u[2 * i];
    // curvature at the left end (x = 0) of the element to the right of the centre node,
    // Hermite shape functions: w'' = -6/L^2 w1 - 4/L th1 + 6/L^2 w2 - 2/L th2
    let (w1, t1, w2, t2) = (u[2 * c], u[2 * c + 1], u[2 * c + 2], u[2 * c + 3]);
    let curv = -6.0 / (l * l) * w1 - 4.0 / l * t1 + 6.0 / (l * l) * w2 - 2.0 / l * t2;
    // w downward: sagging under a downward load means w'' < 0, moment = -EI w''
    DsmResult {
        centre_share: k * w(c) / p,
        deflection: w(c),
        moment: -ei * curv,
        neighbour_shares: [k * w(c + 1) / p, k * w(c + 2) / p, k * w(c + 3) / p],
    }
}

/// General form: a free-free beam through the given supports `(x, k)` with point loads
/// `(x, P)` (downward positive); nodes at every support and load position, Hermite elements
/// between them (exact for nodal loads). Returns the deflection at each load.
pub fn beam_on_springs_general(ei: f64, supports: &[(f64, f64)], loads: &[(f64, f64)]) -> Vec<f64> {
    let mut xs: Vec<f64> = supports.iter().chain(loads).map(|p| p.0).collect();
    xs.sort_by(|a, b| a.total_cmp(b));
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let nn = xs.len();
    let nd = 2 * nn;
    let node = |x: f64| {
        xs.iter()
            .position(|&y| (y - x).abs() < 1e-9)
            .expect("every support and load is a node")
    };
    let mut kg = DMatrix::<f64>::zeros(nd, nd);
    for e in 0..nn - 1 {
        let l = xs[e + 1] - xs[e];
        let f = ei / l.powi(3);
        let ke = [
            [12.0, 6.0 * l, -12.0, 6.0 * l],
            [6.0 * l, 4.0 * l * l, -6.0 * l, 2.0 * l * l],
            [-12.0, -6.0 * l, 12.0, -6.0 * l],
            [6.0 * l, 2.0 * l * l, -6.0 * l, 4.0 * l * l],
        ];
        let dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3];
        for a in 0..4 {
            for b in 0..4 {
                kg[(dofs[a], dofs[b])] += f * ke[a][b];
            }
        }
    }
    for &(x, k) in supports {
        let i = node(x);
        kg[(2 * i, 2 * i)] += k;
    }
    let mut rhs = DVector::<f64>::zeros(nd);
    for &(x, p) in loads {
        rhs[2 * node(x)] += p;
    }
    let u = kg
        .lu()
        .solve(&rhs)
        .expect("supported beam is positive definite");
    loads.iter().map(|&(x, _)| u[2 * node(x)]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The printed values for EI = 2.14e11 x 3.217e-5, k = 1.2e8 N/m, s = 0.6 m, 100 kN.
    #[test]
    fn matches_printed_exact_values() {
        let r = beam_on_springs(2.14e11 * 3.217e-5, 1.2e8, 0.6, 1e5, 100);
        assert_relative_eq!(r.centre_share, 0.48773, max_relative = 2e-4);
        assert_relative_eq!(r.deflection, 4.0644e-4, max_relative = 2e-4);
        assert_relative_eq!(r.moment, 12566.0, max_relative = 2e-4);
    }

    #[test]
    fn general_form_matches_the_uniform_one() {
        let ei = 2.14e11 * 3.217e-5;
        let sup: Vec<(f64, f64)> = (0..201).map(|i| (i as f64 * 0.6, 1.2e8)).collect();
        let w = beam_on_springs_general(ei, &sup, &[(60.0, 1e5)]);
        let r = beam_on_springs(ei, 1.2e8, 0.6, 1e5, 100);
        assert_relative_eq!(w[0], r.deflection, max_relative = 1e-9);
    }

    /// Sanity: a very stiff beam spreads the load evenly; a soft one puts it on one spring.
    #[test]
    fn limits() {
        let soft = beam_on_springs(1.0, 1.2e8, 0.6, 1e5, 20);
        assert_relative_eq!(soft.centre_share, 1.0, max_relative = 1e-6);
    }
}
