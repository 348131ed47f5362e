//! Vehicle and track parameters. The structs mirror the scenario sections `[vehicle]` and
//! `[track]`; every default is the paper's value (Appendix Tables A1, A2) or, where the paper
//! gives none, the value of Zhai et al. (2004) with the reason stated.

use crate::error::{check_positive, check_range, Result, VtdmError};
use serde::{Deserialize, Serialize};

/// Standard gravity used for the static wheel load (the paper's "125 kN" is 25 t x 10 m/s2).
pub const GRAVITY: f64 = 9.81;

/// Full-vehicle parameters as printed in Table A1. The model is the half vehicle on one rail
/// (Zhai and Sun 1994): masses and inertias are halved internally, suspension values are per
/// side (see `docs/physics.md`, "How Table A1 is read").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Car body mass of the whole vehicle, kg (Table A1: 61927).
    pub car_mass: f64,
    /// Mass of one bogie frame, kg (Table A1: 7840).
    pub bogie_mass: f64,
    /// Mass of one wheelset, kg (Table A1: 5430).
    pub wheelset_mass: f64,
    /// Car body pitch ("nodding") inertia of the whole body, kg m2 (Table A1: 1.443e6).
    pub car_pitch_inertia: f64,
    /// Bogie pitch inertia of one bogie, kg m2. Table A1 prints 1.311e3, used as printed by
    /// default (a locomotive bogie is nearer 1e4; the scenario may override).
    pub bogie_pitch_inertia: f64,
    /// Wheel rolling radius, m (Table A1: 0.43), enters the Hertz constant G.
    pub wheel_radius: f64,
    /// Primary vertical stiffness per axle box ("each axis", one wheel of one side), N/m
    /// (Table A1: 2.123e6).
    pub primary_stiffness: f64,
    /// Primary vertical damping per axle box, N s/m (Table A1 prints N/m: 2.5e4).
    pub primary_damping: f64,
    /// Secondary vertical stiffness per bogie side, N/m (Table A1: 1.67e6).
    pub secondary_stiffness: f64,
    /// Secondary vertical damping per bogie side, N s/m (Table A1: 1.0e5).
    pub secondary_damping: f64,
    /// Half distance between bogie centres, m (Table A1: 4.5).
    pub bogie_semi_spacing: f64,
    /// Half wheelbase of a bogie, m (Table A1: 1.4).
    pub axle_semi_spacing: f64,
    /// Gravity, m/s2.
    pub gravity: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            car_mass: 61927.0,
            bogie_mass: 7840.0,
            wheelset_mass: 5430.0,
            car_pitch_inertia: 1.443e6,
            bogie_pitch_inertia: 1.311e3,
            wheel_radius: 0.43,
            primary_stiffness: 2.123e6,
            primary_damping: 2.5e4,
            secondary_stiffness: 1.67e6,
            secondary_damping: 1.0e5,
            bogie_semi_spacing: 4.5,
            axle_semi_spacing: 1.4,
            gravity: GRAVITY,
        }
    }
}

impl VehicleParams {
    /// Static load of one wheel, (Mc/8 + Mt/4 + Mw/2) g: the vehicle on its two bogies and four
    /// wheelsets is statically determinate, so this holds whatever the track deflection.
    pub fn static_wheel_load(&self) -> f64 {
        (self.car_mass / 8.0 + self.bogie_mass / 4.0 + self.wheelset_mass / 2.0) * self.gravity
    }

    /// Offsets of the four wheels ahead of the car centre, m (wheel 1 leads).
    pub fn wheel_offsets(&self) -> [f64; 4] {
        let (lc, lt) = (self.bogie_semi_spacing, self.axle_semi_spacing);
        [lc + lt, lc - lt, -lc + lt, -lc - lt]
    }

    pub fn validate(&self, p: &str) -> Result<()> {
        let k = |s: &str| format!("{p}.{s}");
        check_positive(&k("car_mass"), self.car_mass, 1e7)?;
        check_positive(&k("bogie_mass"), self.bogie_mass, 1e6)?;
        check_positive(&k("wheelset_mass"), self.wheelset_mass, 1e6)?;
        check_positive(&k("car_pitch_inertia"), self.car_pitch_inertia, 1e10)?;
        check_positive(&k("bogie_pitch_inertia"), self.bogie_pitch_inertia, 1e8)?;
        check_range(&k("wheel_radius"), self.wheel_radius, 0.1, 2.0)?;
        check_positive(&k("primary_stiffness"), self.primary_stiffness, 1e10)?;
        check_range(&k("primary_damping"), self.primary_damping, 0.0, 1e8)?;
        check_positive(&k("secondary_stiffness"), self.secondary_stiffness, 1e10)?;
        check_range(&k("secondary_damping"), self.secondary_damping, 0.0, 1e8)?;
        check_positive(&k("bogie_semi_spacing"), self.bogie_semi_spacing, 50.0)?;
        check_positive(&k("axle_semi_spacing"), self.axle_semi_spacing, 10.0)?;
        if self.axle_semi_spacing >= self.bogie_semi_spacing {
            return Err(VtdmError::invalid(
                &k("axle_semi_spacing"),
                self.axle_semi_spacing,
                "must be smaller than bogie_semi_spacing (wheels of the two bogies would cross)",
            ));
        }
        check_range(&k("gravity"), self.gravity, 0.0, 100.0)?;
        Ok(())
    }
}

/// How the ballast mass and stiffness and the subgrade stiffness per half sleeper are found.
/// The pyramid model of Zhai, Wang and Lin (2004) unless a value is given directly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PyramidParams {
    /// Ballast density, kg/m3 (Table A2: 1800).
    pub density: f64,
    /// Ballast Young's modulus, Pa (Table A2: 1.0e8).
    pub youngs_modulus: f64,
    /// Ballast depth, m (Table A2: 0.6).
    pub thickness: f64,
    /// Load-spreading (internal friction) angle of the pyramid, degrees. Not in the paper;
    /// 35 degrees as in Zhai et al. (2004).
    pub spread_angle_deg: f64,
    /// Effective supporting length of a half sleeper (across the track), m. Not in the paper;
    /// 0.95 m as in Zhai et al. (2004).
    pub support_length: f64,
    /// Sleeper bottom width (along the track), m. Not in the paper; 0.3 m for a type III
    /// concrete sleeper (about 0.32 m at the base, 0.28 m mean).
    pub support_width: f64,
    /// Subgrade K30 plate modulus, Pa/m. The paper's text calls it "K30 modulus 1e8"; the
    /// subgrade spring is this times the pyramid's base area.
    pub subgrade_k30: f64,
}

impl Default for PyramidParams {
    fn default() -> Self {
        PyramidParams {
            density: 1800.0,
            youngs_modulus: 1.0e8,
            thickness: 0.6,
            spread_angle_deg: 35.0,
            support_length: 0.95,
            support_width: 0.3,
            subgrade_k30: 1.0e8,
        }
    }
}

/// Track parameters (Table A2), uniform over the model unless a defect or a per-sleeper entry
/// changes one sleeper. Values given directly here override the pyramid model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackParams {
    /// Rail Young's modulus, Pa (Table A2: 2.14e11).
    pub rail_youngs_modulus: f64,
    /// Rail second moment of area, m4. Table A2 prints 3.217e-5 (the 60 kg/m rail's value;
    /// Table 2 gives 4489 cm4 = 4.489e-5 for the 75 kg/m rail). The paper's VTDM used Table
    /// A2, so its value is the default here.
    pub rail_inertia: f64,
    /// Rail mass per metre, kg/m (Table A2: 74.414).
    pub rail_mass: f64,
    /// Sleeper spacing, m (0.6 m, section 3.2.1).
    pub sleeper_spacing: f64,
    /// Number of sleepers; the model length is `sleeper_count * sleeper_spacing`, sleeper i at
    /// (i + 1/2) spacing. 0 chooses it from the run length (see `Scenario`).
    pub sleeper_count: usize,
    /// Number of simply supported rail modes. 0 chooses it from `max_mode_wavelength`.
    pub mode_count: usize,
    /// When `mode_count` is 0: the shortest modal half wavelength l/N, m, so that N = l / this.
    /// 0.15 m (four modes per sleeper bay): the peak force over a dip converges at 0.3 m, but
    /// the sleeper-passing ripple of the wheel force, the rail's bending between discrete
    /// supports, needs the shorter modes. Against the peer code ROSE (verify case
    /// `rose_sleeper_ripple`, 942 N) it is 36 % low at 0.3 m and within 3 % at 0.15 m.
    pub mode_half_wavelength: f64,
    /// Half-sleeper mass, kg (Table A2: 175).
    pub sleeper_mass: f64,
    /// Rail pad stiffness, N/m (Table A2: 1.2e8).
    pub pad_stiffness: f64,
    /// Rail pad damping, N s/m (Table A2: 5e4).
    pub pad_damping: f64,
    /// Ballast damping per half sleeper, N s/m (Table A2: 5.88e4).
    pub ballast_damping: f64,
    /// Shear stiffness between neighbouring ballast masses, N/m (Table A2: 5.0e7).
    pub shear_stiffness: f64,
    /// Shear damping between neighbouring ballast masses, N s/m (Table A2: 4e4).
    pub shear_damping: f64,
    /// Switches the ballast shear coupling on (Zhai's model) or off.
    pub shear_coupling: bool,
    /// Subgrade damping per half sleeper, N s/m. Not in Table A2; 3.115e4 as in Zhai et al. (2004).
    pub subgrade_damping: f64,
    /// Ballast vibrating mass per half sleeper, kg; `None` uses the pyramid model.
    pub ballast_mass: Option<f64>,
    /// Ballast stiffness per half sleeper, N/m; `None` uses the pyramid model.
    pub ballast_stiffness: Option<f64>,
    /// Subgrade stiffness per half sleeper, N/m; `None` uses the pyramid model (K30 x area).
    pub subgrade_stiffness: Option<f64>,
    /// Pyramid model inputs.
    pub pyramid: PyramidParams,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            rail_youngs_modulus: 2.14e11,
            rail_inertia: 3.217e-5,
            rail_mass: 74.414,
            sleeper_spacing: 0.6,
            sleeper_count: 0,
            mode_count: 0,
            mode_half_wavelength: 0.15,
            sleeper_mass: 175.0,
            pad_stiffness: 1.2e8,
            pad_damping: 5.0e4,
            ballast_damping: 5.88e4,
            shear_stiffness: 5.0e7,
            shear_damping: 4.0e4,
            shear_coupling: true,
            subgrade_damping: 3.115e4,
            ballast_mass: None,
            ballast_stiffness: None,
            subgrade_stiffness: None,
            pyramid: PyramidParams::default(),
        }
    }
}

impl TrackParams {
    pub fn validate(&self, p: &str) -> Result<()> {
        let k = |s: &str| format!("{p}.{s}");
        check_positive(&k("rail_youngs_modulus"), self.rail_youngs_modulus, 1e13)?;
        check_positive(&k("rail_inertia"), self.rail_inertia, 1e-2)?;
        check_positive(&k("rail_mass"), self.rail_mass, 1e4)?;
        check_range(&k("sleeper_spacing"), self.sleeper_spacing, 0.1, 5.0)?;
        if self.sleeper_count != 0 && !(10..=5000).contains(&self.sleeper_count) {
            return Err(VtdmError::invalid(
                &k("sleeper_count"),
                self.sleeper_count,
                "must be 0 (automatic) or in [10, 5000]",
            ));
        }
        if self.mode_count > 20000 {
            return Err(VtdmError::invalid(
                &k("mode_count"),
                self.mode_count,
                "must be 0 (automatic) or in [1, 20000]",
            ));
        }
        check_range(
            &k("mode_half_wavelength"),
            self.mode_half_wavelength,
            0.01,
            5.0,
        )?;
        check_positive(&k("sleeper_mass"), self.sleeper_mass, 1e5)?;
        check_positive(&k("pad_stiffness"), self.pad_stiffness, 1e12)?;
        check_range(&k("pad_damping"), self.pad_damping, 0.0, 1e9)?;
        check_range(&k("ballast_damping"), self.ballast_damping, 0.0, 1e9)?;
        check_range(&k("shear_stiffness"), self.shear_stiffness, 0.0, 1e12)?;
        check_range(&k("shear_damping"), self.shear_damping, 0.0, 1e9)?;
        check_range(&k("subgrade_damping"), self.subgrade_damping, 0.0, 1e9)?;
        if let Some(v) = self.ballast_mass {
            check_positive(&k("ballast_mass"), v, 1e6)?;
        }
        if let Some(v) = self.ballast_stiffness {
            check_positive(&k("ballast_stiffness"), v, 1e12)?;
        }
        if let Some(v) = self.subgrade_stiffness {
            check_positive(&k("subgrade_stiffness"), v, 1e12)?;
        }
        let py = &self.pyramid;
        let kp = |s: &str| format!("{p}.pyramid.{s}");
        check_positive(&kp("density"), py.density, 2e4)?;
        check_positive(&kp("youngs_modulus"), py.youngs_modulus, 1e12)?;
        check_range(&kp("thickness"), py.thickness, 0.01, 5.0)?;
        check_range(&kp("spread_angle_deg"), py.spread_angle_deg, 1.0, 80.0)?;
        check_range(&kp("support_length"), py.support_length, 0.05, 5.0)?;
        check_range(&kp("support_width"), py.support_width, 0.05, 2.0)?;
        if py.support_width >= self.sleeper_spacing {
            return Err(VtdmError::invalid(
                &kp("support_width"),
                py.support_width,
                "must be smaller than track.sleeper_spacing",
            ));
        }
        check_positive(&kp("subgrade_k30"), py.subgrade_k30, 1e12)?;
        Ok(())
    }
}
