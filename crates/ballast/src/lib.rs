//! Ballast as it is: the pure geometry and statistics of the paper's ballast model
//! (section 2.1.1): silhouettes of stones (PNG) to outlines (marching squares), simplified
//! outlines filled with disks (the paper's 4 mm hexagonal fill, Fig. 2), a shipped library of
//! realistic outlines generated from Fourier shape descriptors (Mollon and Zhao 2012) and fed
//! through the same image path, sieve gradings with the 2D mass-to-area conversion and the
//! selection of stones that follows them (Fig. 3), and the type III sleeper cross-section
//! (548 disks of 5 mm, section 2.1.2).
//!
//! Nothing here knows the DEM. The output types ([`Stone`], [`SleeperTemplate`]) are plain
//! disk lists in the body's own frame plus outline, area and mass per thickness, so that a DEM
//! builder turns a stone into a bonded cluster ([`Stone::touching_pairs`]) or a rigid clump
//! (disks + [`Stone::mass_per_thickness`] + [`Stone::inertia_per_thickness`]) in a few lines.

pub mod bed;
pub mod calibrate;
pub mod contour;
pub mod error;
pub mod fill;
pub mod geom;
pub mod grading;
pub mod image;
pub mod library;
pub mod pack;
pub mod rng;
pub mod shapes;
pub mod shear;
pub mod simplify;
pub mod sleeper;
pub mod verification;
pub mod verify_dem;

pub use error::BallastError;
pub use fill::{Disk, FillQuality, FillSpec};
// STUBS
