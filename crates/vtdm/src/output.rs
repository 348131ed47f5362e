//! Output channels of a run: wheel-rail forces P1..P4 and wheel positions x1..x4 (the DEM side's
//! moving loads), and at each named sensor the rail, sleeper and ballast displacement (upward
//! positive, `uy`) and acceleration, the rail bending moment (sagging positive) and the pad,
//! ballast and subgrade forces (compression positive).

use crate::integrate::Sample;
use crate::model::Model;
use crate::scenario::Sensor;

/// Precomputed sensor tables so that a sample costs O(N + ns) per sensor.
#[derive(Debug, Clone)]
pub struct Probes {
    names: Vec<(String, String)>,
    sensors: Vec<Probe>,
    values: Vec<f64>,
}

#[derive(Debug, Clone)]
struct Probe {
    x: f64,
    sleeper: usize,
    /// Z_k(x)
    shape: Vec<f64>,
    /// EI zscale (k pi/l)^2 sin(k pi x / l): modal moment coefficients
    moment: Vec<f64>,
    /// (2/l) sin(k pi x/l) / (k pi/l)^2: truncated static moment kernel (times sin at the force)
    kernel: Vec<f64>,
    /// static-correction coefficient of each pad force
    pad_corr: Vec<f64>,
}

impl Probes {
    pub fn new(model: &Model, sensors: &[Sensor]) -> Probes {
        let mut names: Vec<(String, String)> = Vec::new();
        for j in 1..=4 {
            names.push((format!("P{j}"), "N".into()));
        }
        for j in 1..=4 {
            names.push((format!("x{j}"), "m".into()));
        }
        let n = model.n_modes;
        let l = model.length;
        let ei = model.track.rail_youngs_modulus * model.track.rail_inertia;
        let mut probes = Vec::new();
        for s in sensors {
            for (q, u) in [
                ("rail_uy", "m"),
                ("rail_ay", "m/s2"),
                ("rail_moment", "N m"),
                ("sleeper_uy", "m"),
                ("sleeper_ay", "m/s2"),
                ("ballast_uy", "m"),
                ("ballast_ay", "m/s2"),
                ("pad_force", "N"),
                ("ballast_force", "N"),
                ("subgrade_force", "N"),
            ] {
                names.push((format!("{}.{q}", s.name), u.into()));
            }
            let x = s.position;
            let mut sines = vec![0.0; n];
            model.mode_sines(x, &mut sines);
            let shape: Vec<f64> = sines.iter().map(|v| v * model.zscale).collect();
            let moment: Vec<f64> = (0..n)
                .map(|k| ei * model.zscale * model.wavenumber[k].powi(2) * sines[k])
                .collect();
            let kernel: Vec<f64> = (0..n)
                .map(|k| 2.0 / l * sines[k] / model.wavenumber[k].powi(2))
                .collect();
            let mut pad_corr = Vec::with_capacity(model.n_sleepers());
            let mut si = vec![0.0; n];
            for &xi in &model.sleepers.x {
                model.mode_sines(xi, &mut si);
                let exact = if x <= xi {
                    x * (l - xi) / l
                } else {
                    xi * (l - x) / l
                };
                pad_corr.push(exact - crate::model::dot(&kernel, &si));
            }
            probes.push(Probe {
                x,
                sleeper: model.sleepers.nearest(x),
                shape,
                moment,
                kernel,
                pad_corr,
            });
        }
        let len = names.len();
        Probes {
            names,
            sensors: probes,
            values: vec![0.0; len],
        }
    }

    /// (name, unit) of every channel, in row order.
    pub fn channels(&self) -> Vec<(&str, &str)> {
        self.names
            .iter()
            .map(|(a, b)| (a.as_str(), b.as_str()))
            .collect()
    }

    /// The row of channel values for a sample.
    pub fn row(&mut self, model: &Model, s: &Sample) -> &[f64] {
        let n = model.n_modes;
        let ns = model.n_sleepers();
        let sc = s.scratch;
        let l = model.length;
        let mut out = std::mem::take(&mut self.values);
        out.clear();
        out.extend_from_slice(&sc.contact);
        out.extend_from_slice(&sc.wheel_x);
        let q = &s.x[..n];
        let qa = &s.a[..n];
        for p in &self.sensors {
            let i = p.sleeper;
            let zr = crate::model::dot(&p.shape, q);
            let ar = crate::model::dot(&p.shape, qa);
            let mut m = crate::model::dot(&p.moment, q);
            for k in 0..ns {
                m -= sc.pad_force[k] * p.pad_corr[k];
            }
            for j in 0..4 {
                let f = sc.contact[j];
                if f != 0.0 {
                    let xj = sc.wheel_x[j];
                    let exact = if p.x <= xj {
                        p.x * (l - xj) / l
                    } else {
                        xj * (l - p.x) / l
                    };
                    let ws = &sc.wheel_sin[j * n..(j + 1) * n];
                    m += f * (exact - crate::model::dot(&p.kernel, ws));
                }
            }
            out.extend_from_slice(&[
                -zr,
                -ar,
                m,
                -s.x[n + i],
                -s.a[n + i],
                -s.x[n + ns + i],
                -s.a[n + ns + i],
                sc.pad_force[i],
                sc.ballast_force[i],
                sc.subgrade_force[i],
            ]);
        }
        self.values = out;
        &self.values
    }
}
