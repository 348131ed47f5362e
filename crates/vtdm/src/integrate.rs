//! Time integration.
//!
//! * Zhai's explicit two-step method (Zhai 1996, "Two simple fast integration methods for
//!   large-scale dynamic problems in engineering", IJNME 39, 4199-4214):
//!   X_{n+1} = X_n + V_n dt + (1/2 + psi) A_n dt^2 - psi A_{n-1} dt^2,
//!   V_{n+1} = V_n + (1 + phi) A_n dt - phi A_{n-1} dt, with psi = phi = 1/2 and
//!   psi = phi = 0 on the first step (self-starting).
//! * Newmark's average acceleration (trapezoidal) rule as the implicit cross-check:
//!   u_{n+1} = u_n + dt v_n + dt^2/4 (a_n + a_{n+1}), v_{n+1} = v_n + dt/2 (a_n + a_{n+1}); the
//!   linear part is factorised once, K_eff = K + 2C/dt + 4M/dt^2, and the nonlinear Hertz
//!   contact is iterated as a fixed point on the contact forces within each step until they
//!   change by less than 1e-9 of the static wheel load (contraction factor ~1e-3 at dt = 1e-5 s).

use crate::error::{Result, VtdmError};
use crate::model::{Model, Scratch, WHEEL0};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    Zhai,
    Newmark,
}

/// One output sample handed to the observer.
pub struct Sample<'a> {
    pub step: usize,
    pub time: f64,
    pub x: &'a [f64],
    pub v: &'a [f64],
    pub a: &'a [f64],
    /// Forces of the state (pad, ballast, subgrade, contact) as evaluated at this sample.
    pub scratch: &'a Scratch,
}

/// Largest step for which the explicit scheme stays stable with margin. Zhai's method with
/// psi = phi = 1/2 is stable for omega dt <= 2 when undamped (spectral radius of the SDOF
/// amplification matrix, `tests::zhai_stability_limit`). The highest frequency is the larger of
/// the top rail mode and the local oscillators (contact + pad on the rail's point mass
/// m l / N, each sleeper on pad + ballast, each ballast mass on its springs); 1.6 / omega_max
/// keeps margin for damping and the stiffening Hertz contact (runs at 1.6 stayed stable, see
/// `docs/benchmarks.md`).
pub fn zhai_stable_step(model: &Model) -> f64 {
    let wmax = model.omega2.last().copied().unwrap_or(0.0).sqrt();
    let w3 = 3.0 * model.vehicle.static_wheel_load();
    let kh = 1.5 * w3 / crate::contact::hertz_compression(w3, model.hertz_g);
    let s = &model.sleepers;
    let point_mass = model.track.rail_mass * model.length / model.n_modes as f64;
    let mut w2: f64 = 0.0;
    for i in 0..s.len() {
        w2 = w2
            .max((kh + s.pad_k[i]) / point_mass)
            .max((s.pad_k[i] + s.ballast_k[i]) / s.mass[i])
            .max((s.ballast_k[i] + s.subgrade_k[i] + 4.0 * model.shear_k) / s.ballast_mass[i]);
    }
    1.6 / wmax.max(w2.sqrt())
}

/// Runs the model from its static state for `steps` steps of `dt`, calling `observe` every
/// `every` steps (and at step 0). Returns the final time.
pub fn run(
    model: &Model,
    integrator: Integrator,
    dt: f64,
    steps: usize,
    every: usize,
    observe: &mut dyn FnMut(&Sample) -> Result<()>,
) -> Result<f64> {
    let limit = zhai_stable_step(model);
    if integrator == Integrator::Zhai && dt > limit {
        return Err(VtdmError::invalid(
            "run.dt",
            dt,
            &format!(
                "must be <= {limit:.3e} s (explicit stability limit for this model's highest mode)"
            ),
        ));
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(VtdmError::invalid("run.dt", dt, "must be > 0"));
    }
    let every = every.max(1);
    match integrator {
        Integrator::Zhai => run_zhai(model, dt, steps, every, observe),
        Integrator::Newmark => run_newmark(model, dt, steps, every, observe),
    }
}

fn check_finite(step: usize, t: f64, x: &[f64], model: &Model) -> Result<()> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        let n = model.n_modes;
        let ns = model.n_sleepers();
        let what = if i < n {
            format!("rail mode {}", i + 1)
        } else if i < n + ns {
            format!("sleeper {}", i - n)
        } else if i < n + 2 * ns {
            format!("ballast mass {}", i - n - ns)
        } else {
            format!("vehicle dof {}", i - n - 2 * ns)
        };
        return Err(VtdmError::NonFinite {
            step,
            time: t,
            what,
        });
    }
    Ok(())
}

fn run_zhai(
    model: &Model,
    dt: f64,
    steps: usize,
    every: usize,
    observe: &mut dyn FnMut(&Sample) -> Result<()>,
) -> Result<f64> {
    let nd = model.n_dofs();
    let mut x = model.static_state()?;
    let mut v = vec![0.0; nd];
    let mut a = vec![0.0; nd];
    let mut a_prev = vec![0.0; nd];
    let mut sc = model.scratch();
    model.accelerations(0.0, &x, &v, &mut a, &mut sc);
    observe(&Sample {
        step: 0,
        time: 0.0,
        x: &x,
        v: &v,
        a: &a,
        scratch: &sc,
    })?;
    let dt2 = dt * dt;
    for n in 0..steps {
        let (psi, phi) = if n == 0 { (0.0, 0.0) } else { (0.5, 0.5) };
        for i in 0..nd {
            x[i] += v[i] * dt + (0.5 + psi) * a[i] * dt2 - psi * a_prev[i] * dt2;
            v[i] += (1.0 + phi) * a[i] * dt - phi * a_prev[i] * dt;
        }
        std::mem::swap(&mut a, &mut a_prev);
        let t = (n + 1) as f64 * dt;
        model.accelerations(t, &x, &v, &mut a, &mut sc);
        if (n + 1) % every == 0 || n + 1 == steps {
            check_finite(n + 1, t, &x, model)?;
            observe(&Sample {
                step: n + 1,
                time: t,
                x: &x,
                v: &v,
                a: &a,
                scratch: &sc,
            })?;
        }
    }
    Ok(steps as f64 * dt)
}

fn run_newmark(
    model: &Model,
    dt: f64,
    steps: usize,
    every: usize,
    observe: &mut dyn FnMut(&Sample) -> Result<()>,
) -> Result<f64> {
    if model.sleepers.gap.iter().any(|&g| g > 0.0) {
        return Err(VtdmError::invalid(
            "run.integrator",
            "newmark",
            "does not handle hanging sleepers (unilateral supports); use zhai",
        ));
    }
    let nd = model.n_dofs();
    let n = model.n_modes;
    let vo = model.vehicle_offset();
    let (m, c, k) = model.assemble_linear();
    let fg = model.gravity_forces();
    let mut keff = nalgebra::DMatrix::<f64>::zeros(nd, nd);
    for i in 0..nd {
        for j in 0..nd {
            keff[(i, j)] = k[i * nd + j] + 2.0 / dt * c[i * nd + j];
        }
        keff[(i, i)] += 4.0 / (dt * dt) * m[i];
    }
    let lu = keff.lu();
    let mut x = model.static_state()?;
    let mut v = vec![0.0; nd];
    let mut a = vec![0.0; nd];
    let mut sc = model.scratch();
    model.accelerations(0.0, &x, &v, &mut a, &mut sc);
    observe(&Sample {
        step: 0,
        time: 0.0,
        x: &x,
        v: &v,
        a: &a,
        scratch: &sc,
    })?;
    let w = model.vehicle.static_wheel_load();
    let mut r = vec![0.0; nd];
    let mut tmp = vec![0.0; nd];
    let mut b = nalgebra::DVector::<f64>::zeros(nd);
    let mut xn = vec![0.0; nd];
    let mut a_eval = vec![0.0; nd];
    let (c0, c1, c2, c3) = (4.0 / (dt * dt), 4.0 / dt, 2.0 / dt, dt * dt / 2.0);
    for step in 0..steps {
        let t = (step + 1) as f64 * dt;
        for i in 0..nd {
            tmp[i] = c2 * x[i] + v[i];
        }
        for i in 0..nd {
            let row = &c[i * nd..(i + 1) * nd];
            r[i] = fg[i] + m[i] * (c0 * x[i] + c1 * v[i] + a[i]) + crate::model::dot(row, &tmp);
        }
        // predictor for the contact iteration
        for i in 0..nd {
            xn[i] = x[i] + dt * v[i] + c3 * a[i];
        }
        let mut p_old = [0.0; 4];
        let mut converged = false;
        for it in 0..50 {
            model.contact_forces(t, &xn, &mut sc);
            let dp = (0..4)
                .map(|j| (sc.contact[j] - p_old[j]).abs())
                .fold(0.0, f64::max);
            if it > 0 && dp <= 1e-9 * w {
                converged = true;
                break;
            }
            p_old = sc.contact;
            b.as_mut_slice().copy_from_slice(&r);
            for j in 0..4 {
                let p = sc.contact[j];
                if p != 0.0 {
                    let sines = &sc.wheel_sin[j * n..(j + 1) * n];
                    for kk in 0..n {
                        b[kk] += p * model.zscale * sines[kk];
                    }
                    b[vo + WHEEL0 + j] -= p;
                }
            }
            if !lu.solve_mut(&mut b) {
                return Err(VtdmError::Singular {
                    what: "Newmark effective stiffness".into(),
                });
            }
            xn.copy_from_slice(b.as_slice());
        }
        if !converged {
            return Err(VtdmError::NonFinite {
                step: step + 1,
                time: t,
                what: "Newmark contact iteration did not converge in 50 iterations (reduce run.dt)"
                    .into(),
            });
        }
        for i in 0..nd {
            let an = c0 * (xn[i] - x[i]) - c1 * v[i] - a[i];
            v[i] += 0.5 * dt * (a[i] + an);
            a[i] = an;
            x[i] = xn[i];
        }
        if (step + 1) % every == 0 || step + 1 == steps {
            check_finite(step + 1, t, &x, model)?;
            // forces of the state for the outputs (accelerations from the scheme are kept)
            model.accelerations(t, &x, &v, &mut a_eval, &mut sc);
            observe(&Sample {
                step: step + 1,
                time: t,
                x: &x,
                v: &v,
                a: &a,
                scratch: &sc,
            })?;
        }
    }
    Ok(steps as f64 * dt)
}

#[cfg(test)]
mod tests {
    /// Free SDOF oscillator with Zhai's scheme: bounded for omega dt = 1.9, growing for 2.1.
    #[test]
    fn zhai_stability_limit() {
        let run = |w: f64| {
            let (mut x, mut v, mut ap) = (1.0f64, 0.0f64, 0.0f64);
            let h = 1.0;
            let mut a = -w * w * x;
            for n in 0..20000 {
                let (psi, phi) = if n == 0 { (0.0, 0.0) } else { (0.5, 0.5) };
                x += v * h + (0.5 + psi) * a * h * h - psi * ap * h * h;
                v += (1.0 + phi) * a * h - phi * ap * h;
                ap = a;
                a = -w * w * x;
                if x.abs() > 1e6 {
                    return x.abs();
                }
            }
            x.abs()
        };
        assert!(run(1.9) < 10.0);
        assert!(run(2.1) > 1e6);
    }
}
