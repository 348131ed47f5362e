//! Shared set-ups: a rigid block on a Winkler bed (the toy version of the issue's
//! `static_block_reaction` and `python_winkler_*` cases).
#![allow(dead_code)]

use coupling::toy::{RigidBlock, WinklerBed};
use coupling::{Schedule, SideConfig};

/// Bed points (13), block feet (11, over points 1..=11), slice thickness.
pub const N_BED: usize = 13;
pub const N_FEET: usize = 11;
pub const SPACING: f64 = 0.1;
pub const THICKNESS: f64 = 1.3;
/// Winkler spring per point (N/m per metre out of plane).
pub const K: f64 = 1.0e6;
pub const BLOCK_MASS: f64 = 1000.0;
pub const G: f64 = 9.81;
/// Contact stiffness: 1e9 N/m, stiffer than the paper's 1e8 so that the series spring
/// changes the toy's settlement by only 0.13 %.
pub const KN: f64 = 1.0e9;
pub const TOKEN: &str = "test-token-0123";

/// A damped bed that settles (about 16 e-foldings in 0.3 s).
pub fn damped(dt: f64) -> (WinklerBed, RigidBlock) {
    let bed = WinklerBed::new(N_BED, SPACING, K, 1.0, 1.0e4, dt);
    let block = RigidBlock::new(
        BLOCK_MASS,
        SPACING * (N_FEET - 1) as f64,
        N_FEET,
        KN,
        0.0,
        G,
        dt,
        [0.0, 0.0],
    );
    (bed, block)
}

/// An undamped bed with light points, for the period.
pub fn undamped(dt: f64) -> (WinklerBed, RigidBlock) {
    let bed = WinklerBed::new(N_BED, SPACING, K, 0.1, 0.0, dt);
    let block = RigidBlock::new(
        BLOCK_MASS,
        SPACING * (N_FEET - 1) as f64,
        N_FEET,
        KN,
        0.0,
        G,
        dt,
        [0.0, 0.0],
    );
    (bed, block)
}

pub fn cfgs(dt: f64) -> (SideConfig, SideConfig) {
    (
        SideConfig::new("winkler-toy", dt, THICKNESS, TOKEN),
        SideConfig::new("block-toy", dt, THICKNESS, TOKEN),
    )
}

pub fn sched(end_step: u64) -> Schedule {
    Schedule {
        end_step,
        checkpoint_at: vec![],
    }
}

/// Closed-form settlement of the loaded points: the block weight per metre shared by the
/// N_FEET loaded Winkler springs, u = m g / (t n k).
pub fn settlement_closed_form() -> f64 {
    BLOCK_MASS * G / (THICKNESS * N_FEET as f64 * K)
}

/// Closed-form period of the block on n springs k t in series with the contact spring kn:
/// T = 2 pi sqrt(m / (n k_eff)), k_eff = 1 / (1 / (k t) + 1 / kn).
pub fn period_closed_form() -> f64 {
    let k_eff = 1.0 / (1.0 / (K * THICKNESS) + 1.0 / KN);
    2.0 * std::f64::consts::PI * (BLOCK_MASS / (N_FEET as f64 * k_eff)).sqrt()
}

/// Mean period of a trace ([`coupling::toy::period_of`]); fails the test with fewer than two
/// crossings.
pub fn period_of(trace: &[f64], dt: f64) -> f64 {
    coupling::toy::period_of(trace, dt).expect("fewer than two crossings")
}

/// Mean settlement (m, downward positive) of the loaded bed points 1..=N_FEET.
pub fn loaded_settlement(bed: &WinklerBed) -> f64 {
    -(1..=N_FEET).map(|i| bed.state.x[i][1]).sum::<f64>() / N_FEET as f64
}

pub fn bits(v: &[[f64; 2]]) -> Vec<u64> {
    v.iter()
        .flat_map(|p| [p[0].to_bits(), p[1].to_bits()])
        .collect()
}
