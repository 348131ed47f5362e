//! Local track and wheel defects. Each is a scenario entry (`[[defects]]`, `kind = ...`) and a
//! variant a caller (the diagnosis fit) can add programmatically with [`crate::Model::new`].
//! Every variant is "absent" when its size parameter is zero (gap, depth, length, amplitude,
//! relative change), so a fit can start from the healthy track and move away from it smoothly.

use crate::error::{check_range, Result, VtdmError};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The support layer a [`Defect::SupportChange`] acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layer {
    Pad,
    Ballast,
    Subgrade,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Defect {
    /// A gap `gap` (m) between the sleeper nearest `position` and its ballast: the ballast
    /// spring and damper act only once the sleeper has moved down by the gap (unilateral).
    HangingSleeper { position: f64, gap: f64 },
    /// Relative change of a layer's stiffness and damping for the sleepers with x in
    /// [start, start + length]: k -> k (1 + stiffness_change), c -> c (1 + damping_change).
    SupportChange {
        layer: Layer,
        start: f64,
        length: f64,
        #[serde(default)]
        stiffness_change: f64,
        #[serde(default)]
        damping_change: f64,
    },
    /// A dipped joint or weld: cosine dip of `depth` (m) and total `length` (m) centred on
    /// `position`: e(x) = -depth/2 (1 + cos(2 pi (x - position)/length)) for |x - position| < length/2.
    DippedJoint {
        position: f64,
        depth: f64,
        length: f64,
    },
    /// A wheel flat of chord `length` (m) on wheel `wheel` (1..=4), first meeting the rail at
    /// x = `first_contact`; depth d = L^2 / (16 R), rounded-flat profile
    /// -d/2 (1 - cos(2 pi s / L)) for 0 <= s < L, s = rolled distance mod 2 pi R.
    WheelFlat {
        wheel: usize,
        length: f64,
        first_contact: f64,
    },
    /// Rail corrugation: e(x) = amplitude sin(2 pi (x - start) / wavelength) for x in
    /// [start, start + extent].
    Corrugation {
        start: f64,
        extent: f64,
        wavelength: f64,
        amplitude: f64,
    },
}

impl Defect {
    /// Checks the defect against the model length `l` and wheel radius `r`.
    pub fn validate(&self, key: &str, l: f64, r: f64) -> Result<()> {
        let k = |s: &str| format!("{key}.{s}");
        match *self {
            Defect::HangingSleeper { position, gap } => {
                check_range(&k("position"), position, 0.0, l)?;
                check_range(&k("gap"), gap, 0.0, 0.05)?;
            }
            Defect::SupportChange {
                start,
                length,
                stiffness_change,
                damping_change,
                ..
            } => {
                check_range(&k("start"), start, 0.0, l)?;
                check_range(&k("length"), length, 0.0, l)?;
                check_range(&k("stiffness_change"), stiffness_change, -0.999, 1000.0)?;
                check_range(&k("damping_change"), damping_change, -1.0, 1000.0)?;
            }
            Defect::DippedJoint {
                position,
                depth,
                length,
            } => {
                check_range(&k("position"), position, 0.0, l)?;
                check_range(&k("depth"), depth, 0.0, 0.05)?;
                check_range(&k("length"), length, 0.0, 20.0)?;
                if depth > 0.0 && length == 0.0 {
                    return Err(VtdmError::invalid(
                        &k("length"),
                        0,
                        "must be > 0 when depth > 0",
                    ));
                }
            }
            Defect::WheelFlat {
                wheel,
                length,
                first_contact,
            } => {
                if !(1..=4).contains(&wheel) {
                    return Err(VtdmError::invalid(
                        &k("wheel"),
                        wheel,
                        "must be 1, 2, 3 or 4",
                    ));
                }
                check_range(&k("length"), length, 0.0, 0.5 * r)?;
                check_range(&k("first_contact"), first_contact, 0.0, l)?;
            }
            Defect::Corrugation {
                start,
                extent,
                wavelength,
                amplitude,
            } => {
                check_range(&k("start"), start, 0.0, l)?;
                check_range(&k("extent"), extent, 0.0, l)?;
                check_range(&k("wavelength"), wavelength, 0.005, 5.0)?;
                check_range(&k("amplitude"), amplitude, 0.0, 0.01)?;
            }
        }
        Ok(())
    }

    /// Rail-top elevation contributed at `x` by a rail-geometry defect (dip, corrugation), m.
    #[inline]
    pub fn rail_elevation(&self, x: f64) -> f64 {
        match *self {
            Defect::DippedJoint {
                position,
                depth,
                length,
            } if depth > 0.0 && (x - position).abs() < 0.5 * length => {
                -0.5 * depth * (1.0 + (2.0 * PI * (x - position) / length).cos())
            }
            Defect::Corrugation {
                start,
                extent,
                wavelength,
                amplitude,
            } if x >= start && x <= start + extent => {
                amplitude * (2.0 * PI * (x - start) / wavelength).sin()
            }
            _ => 0.0,
        }
    }

    /// Effective elevation change (m) seen by wheel `wheel` (0-based) at rail position `x` from
    /// a wheel flat of this wheel; wheel radius `r`.
    #[inline]
    pub fn wheel_elevation(&self, wheel: usize, x: f64, r: f64) -> f64 {
        match *self {
            Defect::WheelFlat {
                wheel: w,
                length,
                first_contact,
            } if w == wheel + 1 && length > 0.0 && x >= first_contact => {
                let s = (x - first_contact).rem_euclid(2.0 * PI * r);
                if s < length {
                    let d = length * length / (16.0 * r);
                    -0.5 * d * (1.0 - (2.0 * PI * s / length).cos())
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_size_means_absent() {
        let d = Defect::DippedJoint {
            position: 5.0,
            depth: 0.0,
            length: 1.0,
        };
        assert_eq!(d.rail_elevation(5.0), 0.0);
        let f = Defect::WheelFlat {
            wheel: 1,
            length: 0.0,
            first_contact: 1.0,
        };
        assert_eq!(f.wheel_elevation(0, 1.01, 0.43), 0.0);
        let d = Defect::DippedJoint {
            position: 5.0,
            depth: 1e-3,
            length: 1.0,
        };
        assert!((d.rail_elevation(5.0) + 1e-3).abs() < 1e-15);
        let f = Defect::WheelFlat {
            wheel: 2,
            length: 0.05,
            first_contact: 1.0,
        };
        let d = 0.05f64.powi(2) / (16.0 * 0.43);
        assert!((f.wheel_elevation(1, 1.025, 0.43) + d).abs() < 1e-12);
        assert_eq!(f.wheel_elevation(0, 1.025, 0.43), 0.0);
    }
}
