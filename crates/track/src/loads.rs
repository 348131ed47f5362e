//! The wheel loads (paper section 2.4, Fig. 10): the wheel-rail forces P1..P4 of the
//! vehicle-track model (crate `vtdm`, run in-process) applied to the DEM rail as a
//! `[moving_load]`: wheels at fixed offsets behind the first one (0, 2.8, 9.0, 11.8 m for the
//! HXD1), moving at the train speed, each force split linearly between the two rail disks it
//! lies between (done by the DEM, `dem::loads`).
//!
//! Timing. DEM time t = 0 is the start of the coupled run; the bed settles until
//! `settle`; then the first wheel is at the rail's first disk and the vtdm forces from
//! `vtdm_start` on are applied: wheel j at DEM time t carries P_j(vtdm_start + t - settle)
//! times a smooth ramp s(d) = 3 d^2 - 2 d^3, d = (x_j(t) - x_rail0) / ramp clamped to [0, 1],
//! so that no wheel lands on the rail with a step load (a wheel still off the rail carries
//! nothing: `dem::loads` skips it).

use std::path::Path;

/// Errors of the load computation.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The vehicle-track model refused the scenario or failed.
    #[error("vehicle-track model ({path}): {source}")]
    Vtdm {
        path: String,
        #[source]
        source: vtdm::VtdmError,
    },
}

/// One wheel of the DEM moving load.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelLoad {
    /// Wheel number 1..4 (P1 leads).
    pub number: usize,
    /// Distance behind the first wheel (m).
    pub offset: f64,
    /// DEM times (s).
    pub times: Vec<f64>,
    /// Downward forces (N).
    pub forces: Vec<f64>,
}

/// The whole load.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingLoad {
    /// Speed (m/s).
    pub speed: f64,
    /// Position of the first wheel at DEM t = 0 (m).
    pub x0: f64,
    /// The used wheels, in order.
    pub wheels: Vec<WheelLoad>,
    /// Rail-seat support stiffness (N/m) of the vtdm track: pad, ballast and subgrade in series
    /// (mean over its sleepers).
    pub support_k: f64,
    /// Equivalent dashpot of that chain (N s/m).
    pub support_c: f64,
    /// Static wheel load of the vtdm vehicle (N).
    pub static_load: f64,
}

/// Raw wheel-rail forces of a vtdm run: times (s), P1..P4 (N), and the vehicle's wheel offsets
/// (m, positions relative to the car centre, leading wheel first).
pub struct VtdmForces {
    pub time: Vec<f64>,
    pub p: [Vec<f64>; 4],
    pub wheel_offsets: [f64; 4],
    pub support_k: f64,
    pub support_c: f64,
    pub static_load: f64,
}

/// Runs the vtdm scenario `path` at `speed_km_h` for `duration` s in-process.
pub fn run_vtdm(path: &Path, speed_km_h: f64, duration: f64) -> Result<VtdmForces, LoadError> {
    let err = |source| LoadError::Vtdm {
        path: path.display().to_string(),
        source,
    };
    let mut sc = vtdm::Scenario::from_file(path).map_err(err)?;
    sc.run.speed_km_h = speed_km_h;
    sc.run.duration = duration;
    // a longer run than the scenario's rail model allows: let the model size itself
    let (model, plan) = match sc.build() {
        Ok(m) => m,
        Err(_) if sc.track.sleeper_count != 0 => {
            sc.track.sleeper_count = 0;
            sc.build().map_err(err)?
        }
        Err(e) => return Err(err(e)),
    };
    let mut time = Vec::with_capacity(plan.steps / plan.every.max(1) + 2);
    let mut p: [Vec<f64>; 4] = Default::default();
    vtdm::run(
        &model,
        plan.integrator,
        plan.dt,
        plan.steps,
        plan.every,
        &mut |s| {
            time.push(s.time);
            for (j, pj) in p.iter_mut().enumerate() {
                pj.push(s.scratch.contact[j]);
            }
            Ok(())
        },
    )
    .map_err(err)?;
    // support per rail seat: pad, ballast, subgrade in series (Kelvin elements); the chain's
    // low-frequency dashpot c_eq = k_eq^2 sum c_i / k_i^2.
    let sl = &model.sleepers;
    let n = sl.len().max(1) as f64;
    let (mut ks, mut cs) = (0.0, 0.0);
    for i in 0..sl.len() {
        let k = 1.0 / (1.0 / sl.pad_k[i] + 1.0 / sl.ballast_k[i] + 1.0 / sl.subgrade_k[i]);
        let c = k
            * k
            * (sl.pad_c[i] / sl.pad_k[i].powi(2)
                + sl.ballast_c[i] / sl.ballast_k[i].powi(2)
                + sl.subgrade_c[i] / sl.subgrade_k[i].powi(2));
        ks += k;
        cs += c;
    }
    Ok(VtdmForces {
        time,
        p,
        wheel_offsets: model.vehicle.wheel_offsets(),
        support_k: ks / n,
        support_c: cs / n,
        static_load: model.vehicle.static_wheel_load(),
    })
}

/// Zero-phase 4th-order Butterworth low-pass of the forces at `cutoff_hz`
/// (`record::signal::LowPass`, forward and backward: no delay of the load).
pub fn low_pass(f: &mut VtdmForces, cutoff_hz: f64) -> Result<(), record::RecordError> {
    if f.time.len() < 2 {
        return Ok(());
    }
    let fs = 1.0 / (f.time[1] - f.time[0]);
    let lp = record::signal::LowPass::butterworth(4, cutoff_hz, fs)?;
    for p in f.p.iter_mut() {
        *p = lp.apply_zero_phase(p);
    }
    Ok(())
}

/// The smooth ramp 3 d^2 - 2 d^3 on [0, 1].
pub fn ramp(d: f64) -> f64 {
    let d = d.clamp(0.0, 1.0);
    d * d * (3.0 - 2.0 * d)
}

/// Builds the DEM moving load from vtdm forces.
///
/// `x_rail0`, `x_rail1`: x of the rail's first and last disk (the first wheel is at `x_rail0`
/// at `settle`); each force rises over `ramp_len` after `x_rail0` and falls to zero over the
/// last `ramp_len` before `x_rail1`, so that no wheel lands on the rail or leaves it with a
/// step load (a wheel running off the rail's end with its full force rang the whole rail: in
/// one paper-track run's raw history the largest rail acceleration, 1,278 m/s2, came 2.7 ms after P2 left
/// the rail's end; the filtered case value, 1,263 m/s2 at 1.078 s, came before any wheel left);
/// `duration`: DEM run duration (s).
#[allow(clippy::too_many_arguments)]
pub fn moving_load(
    f: &VtdmForces,
    wheels: &[usize],
    speed: f64,
    settle: f64,
    vtdm_start: f64,
    ramp_len: f64,
    x_rail0: f64,
    x_rail1: f64,
    duration: f64,
) -> MovingLoad {
    let x0 = x_rail0 - speed * settle;
    let lead = f.wheel_offsets[0];
    let first = wheels[0] - 1;
    let base = lead - f.wheel_offsets[first];
    let mut out = Vec::new();
    for &w in wheels {
        let j = w - 1;
        let offset = (lead - f.wheel_offsets[j]) - base;
        let mut times = vec![0.0];
        let mut forces = vec![0.0];
        for (k, &tv) in f.time.iter().enumerate() {
            let t = settle + tv - vtdm_start;
            if t <= 0.0 || t > duration + 1e-9 {
                continue;
            }
            if t <= *times.last().unwrap() {
                continue;
            }
            let x = x0 + speed * t - offset;
            // ramp(d >= 1) is exactly 1: the forces away from the rail's ends keep their bits
            let s = if ramp_len > 0.0 {
                ramp((x - x_rail0) / ramp_len) * ramp((x_rail1 - x) / ramp_len)
            } else if x >= x_rail0 && x <= x_rail1 {
                1.0
            } else {
                0.0
            };
            times.push(t);
            forces.push(f.p[j][k] * s);
        }
        out.push(WheelLoad {
            number: w,
            offset,
            times,
            forces,
        });
    }
    MovingLoad {
        speed,
        x0,
        wheels: out,
        support_k: f.support_k,
        support_c: f.support_c,
        static_load: f.static_load,
    }
}

/// Puts `stabilising` passes of the same train before `recorded` (`track.load.stabilising_passes`).
///
/// Every pass is a [`moving_load`] of its own, built with its first wheel entering the rail
/// `pass_time` after the previous pass's (pass p at `settle + p pass_time`, the recorded pass
/// last). They become one DEM load with pass 0's start: a wheel of pass p lies x0_0 - x0_p
/// (its pass's delay times the speed) further behind. The recorded pass's wheels come first, so that
/// the DEM's wheel channels 1..n stay the recorded wheels; the stabilising wheels follow.
pub fn with_stabilising_passes(recorded: MovingLoad, stabilising: Vec<MovingLoad>) -> MovingLoad {
    let Some(x0) = stabilising.first().map(|p| p.x0) else {
        return recorded;
    };
    let shift = |l: &MovingLoad, w: &WheelLoad| WheelLoad {
        offset: w.offset + (x0 - l.x0),
        ..w.clone()
    };
    let mut wheels: Vec<WheelLoad> = recorded
        .wheels
        .iter()
        .map(|w| shift(&recorded, w))
        .collect();
    for p in &stabilising {
        wheels.extend(p.wheels.iter().map(|w| shift(p, w)));
    }
    MovingLoad {
        x0,
        wheels,
        ..recorded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fake() -> VtdmForces {
        let time: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-3).collect();
        let p = [
            vec![125e3; 2001],
            vec![120e3; 2001],
            vec![110e3; 2001],
            vec![100e3; 2001],
        ];
        VtdmForces {
            time,
            p,
            wheel_offsets: [5.9, 3.1, -3.1, -5.9],
            support_k: 1e7,
            support_c: 1e4,
            static_load: 125e3,
        }
    }

    #[test]
    fn hxd1_offsets_and_ramp() {
        let f = fake();
        let m = moving_load(&f, &[1, 2, 3, 4], 20.0, 0.1, 0.5, 1.0, -12.6, 12.6, 1.0);
        let offs: Vec<f64> = m.wheels.iter().map(|w| w.offset).collect();
        for (a, b) in offs.iter().zip([0.0, 2.8, 9.0, 11.8]) {
            assert!((a - b).abs() < 1e-12, "{offs:?}");
        }
        assert!((m.x0 - (-12.6 - 2.0)).abs() < 1e-12);
        let w = &m.wheels[0];
        // zero before the wheel enters and at entry, full after the ramp
        assert_eq!(w.forces[0], 0.0);
        let at = |t: f64| {
            let k = w.times.iter().position(|&x| x >= t - 1e-12).unwrap();
            w.forces[k]
        };
        assert!(at(0.1).abs() < 1e-6);
        assert!((at(0.1 + 1.0 / 20.0 + 1e-3) - 125e3).abs() < 1e-6);
        assert!((at(0.1 + 0.5 / 20.0) - 62.5e3).abs() < 1.0);
        // the second wheel (2.8 m behind) has not entered at 0.1 + 1/20 s
        let w2 = &m.wheels[1];
        let k = w2.times.iter().position(|&x| x >= 0.15).unwrap();
        assert_eq!(w2.forces[k], 0.0);
    }

    /// One stabilising pass: the recorded pass is the single-pass load delayed by the pass
    /// time, on wheel channels 1..n, and the stabilising train runs ahead of it on the same
    /// rail with the single pass's own timing.
    #[test]
    fn a_stabilising_pass_runs_ahead_and_the_recorded_pass_is_the_delayed_single_pass() {
        let f = fake();
        let (v, settle, tp) = (20.0, 0.1, 0.8);
        let single = moving_load(&f, &[1, 2], v, settle, 0.5, 1.0, -6.0, 6.0, 0.9);
        let rec = moving_load(&f, &[1, 2], v, settle + tp, 0.5, 1.0, -6.0, 6.0, 0.9 + tp);
        let stab = moving_load(&f, &[1, 2], v, settle, 0.5, 1.0, -6.0, 6.0, 0.9 + tp);
        let both = with_stabilising_passes(rec, vec![stab]);
        assert_eq!(both.wheels.len(), 4);
        assert!((both.x0 - single.x0).abs() < 1e-12);
        for j in 0..2 {
            let (r, s, one) = (&both.wheels[j], &both.wheels[j + 2], &single.wheels[j]);
            // the recorded wheel is the stabilising one, tp later and v tp behind
            assert!(
                (r.offset - (one.offset + v * tp)).abs() < 1e-9,
                "{}",
                r.offset
            );
            assert!((s.offset - one.offset).abs() < 1e-12);
            let dem = |w: &WheelLoad| dem::loads::Wheel {
                offset: w.offset,
                times: w.times.clone(),
                forces: w.forces.clone(),
            };
            let (dr, ds, d1) = (dem(r), dem(s), dem(one));
            for k in 0..90 {
                let t = k as f64 * 0.01;
                assert!((dr.force(t + tp) - d1.force(t)).abs() < 1e-6, "t {t}");
                assert!((ds.force(t) - d1.force(t)).abs() < 1e-6, "t {t}");
            }
            // the stabilising wheel has left the rail (x > 6 m) and carries nothing later
            assert_eq!(ds.force(settle + tp + 0.05), 0.0);
        }
        // no stabilising pass: the recorded load as it is
        let again = moving_load(&f, &[1, 2], v, settle, 0.5, 1.0, -6.0, 6.0, 0.9);
        assert_eq!(with_stabilising_passes(again, vec![]), single);
    }

    /// Leaving the rail: the force falls with the same ramp over the last metre before the
    /// rail's last disk and is zero beyond it; away from both ends it is the vtdm force to
    /// the bit.
    #[test]
    fn wheels_leave_the_rail_without_a_step() {
        let f = fake();
        // rail from -12.6 to 12.6 m, 20 m/s, ramp 1 m: the first wheel reaches 12.6 at 1.36 s
        let m = moving_load(&f, &[1], 20.0, 0.1, 0.5, 1.0, -12.6, 12.6, 2.0);
        let w = &m.wheels[0];
        let at = |t: f64| {
            let k = w.times.iter().position(|&x| x >= t - 1e-12).unwrap();
            w.forces[k]
        };
        assert_eq!(at(0.7), 125e3);
        assert_eq!(at(0.1 + 24.2 / 20.0 - 1e-3), 125e3);
        assert!((at(0.1 + 24.7 / 20.0) - 62.5e3).abs() < 1.0);
        assert!(at(0.1 + 25.2 / 20.0).abs() < 1e-6);
        assert_eq!(at(0.1 + 26.0 / 20.0), 0.0);
    }

    #[test]
    fn a_later_bogie_alone_starts_at_offset_zero() {
        let m = moving_load(&fake(), &[3, 4], 20.0, 0.0, 0.0, 0.0, 0.0, 100.0, 1.0);
        assert_eq!(m.wheels[0].offset, 0.0);
        assert!((m.wheels[1].offset - 2.8).abs() < 1e-12);
        assert_eq!(m.wheels[0].forces[1], 110e3);
    }
}
