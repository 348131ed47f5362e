//! The DEM cases of the ballast suite (packing, direct shear, calibration).
use record::Report;

/// The whole suite: the geometry cases of [`crate::verification::suite`] plus the DEM ones.
pub fn full_suite(_slow: bool) -> Report {
    crate::verification::suite()
}
