//! Vehicle-track coupled dynamics after Zhai and Sun (1994) and Zhai, Wang and Cai (2009), as
//! used by the paper (section 2.4, Appendix Tables A1, A2) to make the moving wheel loads of the
//! coupled DEM/FDM model: a half vehicle (car body, two bogies, four wheelsets) on a rail
//! modelled as an Euler-Bernoulli beam by modal superposition on discrete pads, half-sleepers,
//! ballast masses with shear coupling and subgrade springs; nonlinear Hertz contact; track
//! irregularity from a file or a named PSD; local defects; Zhai's explicit integrator and
//! Newmark's average acceleration as a cross-check.
//!
//! Equations and sources: `docs/physics.md`.

// Index loops mirror the equations (sleeper i, mode k, wheel j) and keep several arrays in step.
#![allow(clippy::needless_range_loop)]

pub mod contact;
pub mod defect;
pub mod dsm;
pub mod error;
pub mod integrate;
pub mod irregularity;
pub mod model;
pub mod output;
pub mod params;
pub mod pyramid;
pub mod scenario;
pub mod verify;

pub use defect::{Defect, Layer};
pub use error::VtdmError;
pub use integrate::{run, Integrator, Sample};
pub use model::Model;
pub use params::{TrackParams, VehicleParams};
pub use scenario::Scenario;
