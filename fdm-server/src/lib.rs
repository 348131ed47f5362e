//! The FDM server's library: the coupling adapter ([`adapter`]), so that a program that runs
//! both sides in one process (the `track` crate's coupling verification) builds the same
//! FDM side `fdm-server serve` runs.

pub mod adapter;
