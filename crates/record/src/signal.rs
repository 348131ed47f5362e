//! Signal tools shared by the outputs and the diagnosis: the filters field recordings go
//! through (the paper's sleeper accelerations are low-passed at 500 Hz, ballast at 300 Hz,
//! section 3.2.1), resampling to a sensor's rate, and peak and RMS measures.
//!
//! The low-pass is a Butterworth filter of order N made by the bilinear transform with
//! pre-warping, as a cascade of second-order sections (and one first-order section for odd N),
//! which is how measurement front ends and `scipy.signal.butter(N, fc, fs=fs, output="sos")`
//! realise it.

use crate::RecordError;

/// One section: y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    b: [f64; 3],
    a: [f64; 2],
}

/// A digital Butterworth low-pass filter.
#[derive(Debug, Clone, PartialEq)]
pub struct LowPass {
    sections: Vec<Section>,
    pub order: usize,
    pub cutoff_hz: f64,
    pub rate_hz: f64,
}

impl LowPass {
    /// Butterworth low-pass of `order` (1 to 12) with -3 dB at `cutoff_hz` for samples taken
    /// at `rate_hz`; the cutoff must lie below the Nyquist frequency.
    pub fn butterworth(order: usize, cutoff_hz: f64, rate_hz: f64) -> Result<LowPass, RecordError> {
        if !(1..=12).contains(&order) {
            return Err(RecordError::Invalid(format!(
                "low-pass order {order} is outside 1 to 12"
            )));
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(RecordError::Invalid(format!(
                "sampling rate {rate_hz} Hz must be positive"
            )));
        }
        if !(cutoff_hz > 0.0 && cutoff_hz < 0.5 * rate_hz) {
            return Err(RecordError::Invalid(format!(
                "low-pass cutoff {cutoff_hz} Hz must lie between 0 and the Nyquist frequency {} Hz",
                0.5 * rate_hz
            )));
        }
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let n = order;
        let mut sections = Vec::new();
        for i in 1..=n / 2 {
            // analog pole pair at angle theta from the negative real axis: s^2 + a s + 1
            let a = 2.0 * (std::f64::consts::PI * (2 * i - 1) as f64 / (2 * n) as f64).sin();
            let norm = 1.0 / (1.0 + a * k + k * k);
            let b0 = k * k * norm;
            sections.push(Section {
                b: [b0, 2.0 * b0, b0],
                a: [2.0 * (k * k - 1.0) * norm, (1.0 - a * k + k * k) * norm],
            });
        }
        if n % 2 == 1 {
            let norm = 1.0 / (1.0 + k);
            sections.push(Section {
                b: [k * norm, k * norm, 0.0],
                a: [(k - 1.0) * norm, 0.0],
            });
        }
        Ok(LowPass {
            sections,
            order,
            cutoff_hz,
            rate_hz,
        })
    }

    /// Causal filtering from rest (what an analogue or real-time front end does).
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        for s in &self.sections {
            let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
            for v in y.iter_mut() {
                let x0 = *v;
                let y0 = s.b[0] * x0 + s.b[1] * x1 + s.b[2] * x2 - s.a[0] * y1 - s.a[1] * y2;
                x2 = x1;
                x1 = x0;
                y2 = y1;
                y1 = y0;
                *v = y0;
            }
        }
        y
    }

    /// Zero-phase filtering (forward, then backward): the squared magnitude response and no
    /// delay, for post-processing where the sensor chain is not causal.
    pub fn apply_zero_phase(&self, x: &[f64]) -> Vec<f64> {
        let mut y = self.apply(x);
        y.reverse();
        let mut y = self.apply(&y);
        y.reverse();
        y
    }

    /// Magnitude of the frequency response at `f_hz`.
    pub fn gain(&self, f_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * f_hz / self.rate_hz;
        let (c1, s1, c2, s2) = (w.cos(), w.sin(), (2.0 * w).cos(), (2.0 * w).sin());
        self.sections
            .iter()
            .map(|s| {
                let nr = s.b[0] + s.b[1] * c1 + s.b[2] * c2;
                let ni = -s.b[1] * s1 - s.b[2] * s2;
                let dr = 1.0 + s.a[0] * c1 + s.a[1] * c2;
                let di = -s.a[0] * s1 - s.a[1] * s2;
                ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
            })
            .product()
    }
}

/// Linear interpolation of samples `(t, x)` (t increasing) at the times `at`; times outside
/// the record take the end values.
pub fn interpolate(t: &[f64], x: &[f64], at: &[f64]) -> Result<Vec<f64>, RecordError> {
    if t.len() != x.len() || t.is_empty() {
        return Err(RecordError::Length {
            what: "interpolation samples (time against value)".into(),
            expected: t.len(),
            got: x.len(),
        });
    }
    if t.windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(RecordError::Invalid(
            "interpolation times must increase strictly".into(),
        ));
    }
    let mut out = Vec::with_capacity(at.len());
    let mut j = 0;
    for &ta in at {
        if ta <= t[0] {
            out.push(x[0]);
            continue;
        }
        if ta >= t[t.len() - 1] {
            out.push(x[x.len() - 1]);
            continue;
        }
        if ta < t[j] {
            j = 0;
        }
        while t[j + 1] < ta {
            j += 1;
        }
        let f = (ta - t[j]) / (t[j + 1] - t[j]);
        out.push(x[j] + f * (x[j + 1] - x[j]));
    }
    Ok(out)
}

/// Resamples `(t, x)` at `rate_hz` from `t[0]` to the end of the record.
pub fn resample(t: &[f64], x: &[f64], rate_hz: f64) -> Result<(Vec<f64>, Vec<f64>), RecordError> {
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        return Err(RecordError::Invalid(format!(
            "resampling rate {rate_hz} Hz must be positive"
        )));
    }
    let (t0, t1) = match (t.first(), t.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => return Ok((Vec::new(), Vec::new())),
    };
    let n = ((t1 - t0) * rate_hz).floor() as usize + 1;
    let at: Vec<f64> = (0..n).map(|i| t0 + i as f64 / rate_hz).collect();
    let v = interpolate(t, x, &at)?;
    Ok((at, v))
}

/// Largest absolute value.
pub fn peak_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// Root mean square.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::{FRAC_1_SQRT_2, PI};

    #[test]
    fn butterworth_is_3db_down_at_cutoff_and_flat_at_dc() {
        for order in 1..=8 {
            let f = LowPass::butterworth(order, 500.0, 5000.0).unwrap();
            assert_relative_eq!(f.gain(500.0), FRAC_1_SQRT_2, epsilon = 1e-12);
            assert_relative_eq!(f.gain(0.0), 1.0, epsilon = 1e-12);
            // maximally flat: monotone decrease
            assert!(f.gain(100.0) > f.gain(400.0) && f.gain(400.0) > f.gain(1000.0));
        }
        // analogue Butterworth |H| = 1/sqrt(1+(w/wc)^(2N)) at the pre-warped frequency
        let f = LowPass::butterworth(4, 300.0, 5000.0).unwrap();
        let warp = |x: f64| (PI * x / 5000.0).tan();
        let r = warp(900.0) / warp(300.0);
        assert_relative_eq!(
            f.gain(900.0),
            1.0 / (1.0 + r.powi(8)).sqrt(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn sine_through_the_filter_has_the_predicted_amplitude() {
        let fs = 5000.0;
        let f = LowPass::butterworth(4, 300.0, fs).unwrap();
        let x: Vec<f64> = (0..20_000)
            .map(|i| (2.0 * PI * 300.0 * i as f64 / fs).sin())
            .collect();
        let y = f.apply(&x);
        assert_relative_eq!(peak_abs(&y[10_000..]), FRAC_1_SQRT_2, epsilon = 2e-3);
        let z = f.apply_zero_phase(&x);
        assert_relative_eq!(peak_abs(&z[5_000..15_000]), 0.5, epsilon = 2e-3);
        assert_relative_eq!(rms(&x[..10_000]), FRAC_1_SQRT_2, epsilon = 1e-3);
    }

    #[test]
    fn bad_filters_and_samples_are_errors() {
        assert!(LowPass::butterworth(0, 10.0, 100.0).is_err());
        assert!(LowPass::butterworth(2, 60.0, 100.0).is_err());
        assert!(LowPass::butterworth(2, 10.0, -1.0).is_err());
        assert!(interpolate(&[0.0, 0.0], &[1.0, 2.0], &[0.5]).is_err());
        assert!(interpolate(&[0.0], &[1.0, 2.0], &[0.5]).is_err());
    }

    #[test]
    fn resampling_is_linear_interpolation() {
        let t = [0.0, 1.0, 2.0];
        let x = [0.0, 10.0, 0.0];
        let (tt, v) = resample(&t, &x, 4.0).unwrap();
        assert_eq!(tt.len(), 9);
        assert_relative_eq!(v[2], 5.0);
        assert_relative_eq!(v[6], 5.0);
        let back = interpolate(&t, &x, &[1.5, 0.25, -1.0, 3.0]).unwrap();
        assert_eq!(back, vec![5.0, 2.5, 0.0, 0.0]);
    }
}
