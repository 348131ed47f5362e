//! A small Nelder-Mead simplex minimiser (Nelder and Mead 1965, with the standard coefficients
//! reflection 1, expansion 2, contraction 1/2, shrink 1/2, as in Lagarias et al. 1998) over a
//! box: points are clamped into the bounds. Written here instead of `argmin` to keep the
//! evaluation count explicit and the result deterministic; the objective is a forward run.

/// Minimises `f` from `x0` with initial steps `step`, inside `[lo, hi]`, using at most
/// `max_evals` evaluations. Returns (best point, best value, evaluations used).
pub fn minimise(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: &[f64],
    lo: &[f64],
    hi: &[f64],
    max_evals: usize,
    ftol: f64,
) -> (Vec<f64>, f64, usize) {
    let n = x0.len();
    let clamp = |x: &mut Vec<f64>| {
        for i in 0..n {
            x[i] = x[i].clamp(lo[i], hi[i]);
        }
    };
    let mut evals = 0;
    let mut eval = |x: &[f64], evals: &mut usize| {
        *evals += 1;
        let v = f(x);
        if v.is_finite() {
            v
        } else {
            f64::MAX
        }
    };
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    let mut p0 = x0.to_vec();
    clamp(&mut p0);
    let v0 = eval(&p0, &mut evals);
    simplex.push((p0.clone(), v0));
    for i in 0..n {
        let mut p = p0.clone();
        p[i] += step[i];
        if p[i] > hi[i] {
            p[i] = p0[i] - step[i];
        }
        clamp(&mut p);
        let v = eval(&p, &mut evals);
        simplex.push((p, v));
    }
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let best = simplex[0].1;
        let worst = simplex[n].1;
        if (worst - best).abs() <= ftol * (best.abs() + 1e-30) {
            break;
        }
        let mut c = vec![0.0; n];
        for s in &simplex[..n] {
            for i in 0..n {
                c[i] += s.0[i] / n as f64;
            }
        }
        let w = simplex[n].0.clone();
        let along = |t: f64| -> Vec<f64> {
            let mut p: Vec<f64> = (0..n).map(|i| c[i] + t * (w[i] - c[i])).collect();
            for i in 0..n {
                p[i] = p[i].clamp(lo[i], hi[i]);
            }
            p
        };
        let xr = along(-1.0);
        let fr = eval(&xr, &mut evals);
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = eval(&xe, &mut evals);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let (xc, fc) = if fr < worst {
                let x = along(-0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            } else {
                let x = along(0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            };
            if fc < fr.min(worst) {
                simplex[n] = (xc, fc);
            } else {
                let b = simplex[0].0.clone();
                for s in simplex.iter_mut().skip(1) {
                    let mut p: Vec<f64> = (0..n).map(|i| b[i] + 0.5 * (s.0[i] - b[i])).collect();
                    clamp(&mut p);
                    let v = eval(&p, &mut evals);
                    *s = (p, v);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, v) = simplex.swap_remove(0);
    (x, v, evals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_rosenbrock_minimum() {
        let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v, _) = minimise(
            &mut f,
            &[-1.2, 1.0],
            &[0.5, 0.5],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            2000,
            1e-14,
        );
        assert!(v < 1e-8, "{v}");
        assert!((x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 1e-3);
    }

    #[test]
    fn respects_bounds() {
        let mut f = |x: &[f64]| (x[0] - 3.0).powi(2);
        let (x, _, _) = minimise(&mut f, &[0.0], &[0.5], &[-1.0], &[1.0], 200, 1e-12);
        assert!((x[0] - 1.0).abs() < 1e-6);
    }
}
