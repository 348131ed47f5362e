//! The DEM server's library: the coupling adapter ([`adapter`]), so that a program that runs
//! both sides in one process (the `track` crate's coupling verification) builds the same
//! DEM side `dem-server connect` runs.

pub mod adapter;
