//! The DEM cases of the ballast suite (issue 6): packing density, the direct shear box (servo,
//! rigid-block check, peaks, Mohr-Coulomb angle) and calibration. Each compares with
//! something not computed here: the target density of the paper, Coulomb's law for two rigid
//! blocks, the published range of ballast friction angles, the friction that made the data.

use crate::bed::Bed;
use crate::calibrate::CalibrationToml;
use crate::error::BallastError;
use crate::pack::{pack, shipped_library, PackScenario};
use crate::shear::{mohr_coulomb, rigid_blocks, shear_test, ShearCurve, ShearToml};
use record::{Case, Report};
use std::path::{Path, PathBuf};

/// The scenario directory of the repository (scenarios/ballast).
pub fn scenario_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/ballast")
}

/// The compacted small bed of `bed_bulk_density` (pack-small-bed.toml): (reached density, target).
pub fn small_bed(library: &[Vec<crate::geom::P2>]) -> Result<(Bed, f64), BallastError> {
    let sc = PackScenario::from_file(&scenario_dir().join("pack-small-bed.toml"))?;
    let r = pack(&sc, library, false)?;
    Ok((r.bed, sc.pack.target_density_kg_m3))
}

/// The packed shear-box sample (pack-shear-box.toml).
pub fn shear_sample(library: &[Vec<crate::geom::P2>]) -> Result<Bed, BallastError> {
    let sc = PackScenario::from_file(&scenario_dir().join("pack-shear-box.toml"))?;
    Ok(pack(&sc, library, false)?.bed)
}

/// The shear-box sample with another selection seed (another sample of the same grading).
pub fn shear_sample_seed(library: &[Vec<crate::geom::P2>], seed: u64) -> Result<Bed, BallastError> {
    let mut sc = PackScenario::from_file(&scenario_dir().join("pack-shear-box.toml"))?;
    if let Some(g) = sc.grading.as_mut() {
        g.selection.seed = seed;
    }
    Ok(pack(&sc, library, false)?.bed)
}

/// Mean shear stress (Pa) of a curve over the shear displacements [u0, u1]: the mobilised
/// strength, a less noisy statistic than the peak (a maximum of a fluctuating signal).
pub fn mean_tau(c: &ShearCurve, u0: f64, u1: f64) -> f64 {
    let v: Vec<f64> =
        c.u.iter()
            .zip(&c.tau)
            .filter(|(u, _)| **u >= u0 && **u <= u1)
            .map(|(_, t)| *t)
            .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The shear settings of the verification runs (shear-verify.toml).
pub fn verify_shear() -> Result<ShearToml, BallastError> {
    Ok(
        crate::shear::ShearScenario::from_file(&scenario_dir().join("shear-verify.toml"))?
            .0
            .shear,
    )
}

/// The four tests of the suite at 20, 50, 100, 150 kPa.
pub fn four_tests(bed: &Bed, sh: &ShearToml) -> Result<Vec<ShearCurve>, BallastError> {
    sh.normal_stresses_kpa
        .iter()
        .map(|s| shear_test(bed, &bed.dem, sh, s * 1e3, None))
        .collect()
}

/// Rigid blocks in the box, mu 0.7, 100 kPa: peak tau / mean sigma.
pub fn rigid_ratio() -> Result<f64, BallastError> {
    let c = rigid_blocks(&crate::bed::DemSpec::default(), &rigid_shear(), 1e5, 0.7)?;
    Ok(c.peak().0 / c.mean_sigma())
}

/// Peaks (Pa) of the rigid-block sample at `sigmas` with friction `mu` and stiffness `kn`.
pub fn rigid_peaks(sigmas: &[f64], mu: f64, kn: f64) -> Result<Vec<f64>, BallastError> {
    let spec = crate::bed::DemSpec {
        kn,
        ks: kn,
        ..crate::bed::DemSpec::default()
    };
    sigmas
        .iter()
        .map(|&s| rigid_blocks(&spec, &rigid_shear(), s, mu).map(|c| c.peak().0))
        .collect()
}

fn rigid_shear() -> ShearToml {
    // PFC's proportional servo: this case checks the box, the force sums and the wall slip
    // law; the PI servo of the ballast tests (tuned on the compliance of a granular sample)
    // oscillates on two rigid blocks (kn n_c of 40 contacts, no compliance) and gave 0.57
    ShearToml {
        servo_integral_time_s: 0.0,
        shear_displacement_m: 0.004,
        shear_speed_m_s: 0.02,
        consolidation_time_s: 0.01,
        record_every_m: 0.0002,
        ..ShearToml::default()
    }
}

/// The calibration check: peaks made by the model at friction 0.6 (kn 3e8 N/m) at 50 and
/// 150 kPa, then calibration of (friction, kn) from friction 0.9 and kn 6e8 N/m. The sample is
/// the rigid-block box (fast, and its peaks depend on friction alone, tau = mu sigma): on
/// the ballast sample the peaks change by about 1 % for 5 % of friction near 0.6 (79 stones),
/// less than their scatter (docs/verification.md), so friction is not
/// identifiable there to 5 %. Returns the recovered friction and the calibration.
pub fn calibration_check() -> Result<(f64, crate::calibrate::Calibration), BallastError> {
    let sig = [50e3, 150e3];
    let truth = rigid_peaks(&sig, 0.6, 3e8)?;
    let cal = CalibrationToml {
        normal_stresses_kpa: sig.iter().map(|s| s / 1e3).collect(),
        target_peaks_kpa: truth.iter().map(|t| t / 1e3).collect(),
        start_friction: 0.9,
        start_kn: 6e8,
        // not -0.15: the first reflection would land exactly on 0.6 (objective 0 by
        // construction); -0.13 makes the simplex converge to it
        step_friction: -0.13,
        step_log10_kn: 0.3,
        max_evaluations: 40,
        tolerance: 1e-8,
    };
    let r = crate::calibrate::calibrate_with(|mu, kn| rigid_peaks(&sig, mu, kn), &cal, false)?;
    Ok((r.best[0], r))
}

/// Friction of the synthetic data of [`calibration_check_ballast`], its start, the stress,
/// the window of the mobilised strength and the samples' seeds.
pub const BALLAST_CAL_TRUTH: f64 = 0.6;
pub const BALLAST_CAL_START: f64 = 0.9;
pub const BALLAST_CAL_SIGMA: f64 = 100e3;
pub const BALLAST_CAL_WINDOW: [f64; 2] = [0.002, 0.010];
pub const BALLAST_CAL_SEEDS: [u64; 2] = [143, 144];

/// Mobilised strength of the ballast samples at friction `mu`: the mean shear stress over
/// [`BALLAST_CAL_WINDOW`] at [`BALLAST_CAL_SIGMA`], averaged over the samples (Pa).
pub fn ballast_strength(beds: &[Bed], mu: f64) -> Result<f64, BallastError> {
    let sh = calibration_shear();
    let mut sum = 0.0;
    for bed in beds {
        let spec = crate::bed::DemSpec {
            friction: mu,
            ..bed.dem.clone()
        };
        let c = shear_test(bed, &spec, &sh, BALLAST_CAL_SIGMA, None)?;
        sum += mean_tau(&c, BALLAST_CAL_WINDOW[0], BALLAST_CAL_WINDOW[1]);
    }
    Ok(sum / beds.len() as f64)
}

/// The calibration check on the ballast sample itself: the strength made by the model at
/// friction 0.6 on two samples (seeds 143, 144 of the shear-box grading), then Nelder-Mead on
/// friction alone from 0.9 (kn stays at Table 1's 3e8 N/m: the strength does not identify it,
/// docs) on the squared relative misfit. Returns (recovered friction, evaluations).
pub fn calibration_check_ballast(
    library: &[Vec<crate::geom::P2>],
) -> Result<(f64, usize), BallastError> {
    let beds: Vec<Bed> = BALLAST_CAL_SEEDS
        .iter()
        .map(|&s| shear_sample_seed(library, s))
        .collect::<Result<_, _>>()?;
    let truth = ballast_strength(&beds, BALLAST_CAL_TRUTH)?;
    let mut n = 0usize;
    let (x, _) = crate::calibrate::nelder_mead(
        |x: &[f64; 1]| -> Result<f64, BallastError> {
            n += 1;
            if !(0.05..=3.0).contains(&x[0]) {
                return Ok(1e6);
            }
            let s = ballast_strength(&beds, x[0])?;
            Ok(((s - truth) / truth).powi(2))
        },
        [BALLAST_CAL_START],
        // not -0.15: the simplex's first reflection would land exactly on 0.6, where the
        // synthetic data reproduce themselves bit for bit (objective 0 by construction, not
        // by identifiability: that version "passed")
        [-0.13],
        12,
        1e-6,
    )?;
    Ok((x[0], n))
}

/// Short fast shear of the ballast sample (the sensitivity scan of `examples/cal_scan.rs`).
pub fn calibration_shear() -> ShearToml {
    ShearToml {
        shear_displacement_m: 0.010,
        shear_speed_m_s: 0.04,
        consolidation_time_s: 0.02,
        record_every_m: 0.0005,
        ..ShearToml::default()
    }
}

/// The whole suite: the geometry cases of [`crate::verification::suite`] plus the DEM ones.
/// `slow` false skips the four-stress shear and the calibration.
pub fn full_suite(slow: bool) -> Report {
    full_suite_with(slow, false)
}

/// [`full_suite`]; `full` adds the long case `calibration_recovers_friction_ballast`.
pub fn full_suite_with(slow: bool, full: bool) -> Report {
    let mut rep = crate::verification::suite();
    let nan = f64::NAN;
    let lib = match shipped_library() {
        Ok(l) => l,
        Err(e) => {
            rep.push(Case::relative(
                "bed_bulk_density",
                nan,
                1800.0,
                0.03,
                "kg/m^3",
                &e.to_string(),
            ));
            return rep;
        }
    };
    match small_bed(&lib) {
        Ok((bed, target)) => rep.push(Case::relative(
            "bed_bulk_density",
            bed.bulk_density,
            target,
            0.03,
            "kg/m^3",
            "paper 2.1.1: ballast layer about 1800 kg/m^3; pack-small-bed.toml (1.2 m x 0.3 m box, China grading), rho_b = sum m / (W h t) under the plate",
        )),
        Err(e) => rep.push(Case::relative("bed_bulk_density", nan, 1800.0, 0.03, "kg/m^3", &e.to_string())),
    }
    match rigid_ratio() {
        Ok(r) => rep.push(Case::relative(
            "rigid_blocks_shear_ratio",
            r,
            0.7,
            0.02,
            "-",
            "Coulomb: two rigid blocks sliding in the shear box (interface mu 0.7, 100 kPa servo, no gravity): peak tau / sigma = mu",
        )),
        Err(e) => rep.push(Case::relative("rigid_blocks_shear_ratio", nan, 0.7, 0.02, "-", &e.to_string())),
    }
    if !slow {
        return rep;
    }
    let bed = match shear_sample(&lib) {
        Ok(b) => b,
        Err(e) => {
            rep.push(Case::absolute(
                "servo_normal_stress_error",
                nan,
                0.0,
                0.05,
                "-",
                &e.to_string(),
            ));
            return rep;
        }
    };
    rep.push(Case::relative(
        "shear_sample_bulk_density",
        bed.bulk_density,
        1850.0,
        0.03,
        "kg/m^3",
        "paper 3.1: direct shear sample at 1850 kg/m^3 (pack-shear-box.toml, 0.4 m box)",
    ));
    match verify_shear().and_then(|sh| four_tests(&bed, &sh)) {
        Ok(curves) => {
            let err = curves
                .iter()
                .map(|c| c.servo_error(0.002))
                .fold(0.0, f64::max);
            rep.push(Case::absolute(
                "servo_normal_stress_error",
                err,
                0.0,
                0.05,
                "-",
                "largest |sigma - target| / target of the plate (0.5 mm averages) after the first 2 mm, 20-150 kPa (shear-verify.toml)",
            ));
            let p: Vec<f64> = curves.iter().map(|c| c.peak().0).collect();
            let rising = p.windows(2).all(|w| w[1] > w[0]);
            rep.push(Case::absolute(
                "peak_shear_increases_with_normal",
                if rising { 1.0 } else { 0.0 },
                1.0,
                0.0,
                "-",
                "issue 6 / paper Fig. 14: peaks rise with the normal stress (20, 50, 100, 150 kPa)",
            ));
            let s: Vec<f64> = curves.iter().map(|c| c.target).collect();
            let (phi, _) = mohr_coulomb(&s, &p);
            rep.push(Case::relative(
                "peak_friction_angle_deg",
                phi,
                57.5,
                12.5 / 57.5,
                "deg",
                "fresh ballast, large direct shear: phi_peak about 45-70 deg above 20 kPa (docs/ballast-sources.md 3: Sweta & Hussaini 64.5 deg; Indraratna et al. 2012 60-70 deg (mem); Huang et al. 2009 45-55 deg (mem)); pass = inside 45-70",
            ));
        }
        Err(e) => rep.push(Case::absolute(
            "servo_normal_stress_error",
            nan,
            0.0,
            0.05,
            "-",
            &e.to_string(),
        )),
    }
    match calibration_check() {
        Ok((mu, _)) => rep.push(Case::relative(
            "calibration_recovers_friction",
            mu,
            0.6,
            0.05,
            "-",
            "peaks made by the model at mu 0.6 (rigid-block sample, 50 and 150 kPa); Nelder-Mead on (mu, log10 kn) from mu 0.9, kn 6e8 (the ballast sample's case is calibration_recovers_friction_ballast, verify --full)",
        )),
        Err(e) => rep.push(Case::relative("calibration_recovers_friction", nan, 0.6, 0.05, "-", &e.to_string())),
    }
    if full {
        let note = "synthetic data on the ballast sample itself: mean shear stress over 2-10 mm at 100 kPa, averaged over two samples (seeds 143, 144), made at mu 0.6; Nelder-Mead on mu from 0.9 (kn fixed)";
        match calibration_check_ballast(&lib) {
            Ok((mu, _)) => rep.push(Case::relative(
                "calibration_recovers_friction_ballast",
                mu,
                BALLAST_CAL_TRUTH,
                0.05,
                "-",
                note,
            )),
            Err(e) => rep.push(Case::relative(
                "calibration_recovers_friction_ballast",
                nan,
                BALLAST_CAL_TRUTH,
                0.05,
                "-",
                &e.to_string(),
            )),
        }
    }
    rep
}
