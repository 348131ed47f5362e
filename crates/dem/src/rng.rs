//! A deterministic pseudo-random generator (SplitMix64, Steele, Lea and Flood 2014). Seeded
//! scenario groups and the test beds need the same numbers on every machine and thread count;
//! a dozen lines give that without a dependency. The ballast crate draws from the same
//! generator.

/// Advances `state` and returns the next 64 random bits.
pub fn splitmix_u64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Deterministic pseudo-random numbers in [0, 1) with 53 random bits.
pub fn splitmix(state: &mut u64) -> f64 {
    (splitmix_u64(state) >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        // First outputs for seed 1234567 of the reference C implementation (Vigna,
        // splitmix64.c).
        let mut s = 1234567;
        assert_eq!(splitmix_u64(&mut s), 6457827717110365317);
        assert_eq!(splitmix_u64(&mut s), 3203168211198807973);
    }

    #[test]
    fn uniform_in_unit_interval() {
        let mut s = 7;
        for _ in 0..10_000 {
            let u = splitmix(&mut s);
            assert!((0.0..1.0).contains(&u), "{u}");
        }
    }
}
