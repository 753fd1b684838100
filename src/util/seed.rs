//! The one seeding function: SplitMix64 (Steele, Lea & Flood 2014), whose
//! finaliser turns neighbouring inputs into unrelated outputs. Every seeded
//! stream in repose is derived through it, so a run, a resample or a chunk
//! of Monte Carlo work draws the same numbers whatever thread runs it.

/// SplitMix64's increment (the golden ratio in 64 bits).
pub const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's finaliser: a bijective mix with good avalanche.
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One SplitMix64 step from state `z`.
pub fn splitmix64(z: u64) -> u64 {
    mix(z.wrapping_add(GOLDEN))
}

/// The seed of item `index` (0-based) of something seeded with `seed`:
/// design point `index` of a study, packing stage `index` of a run.
pub fn derive(seed: u64, index: u64) -> u64 {
    mix(seed.wrapping_add(index.wrapping_add(1).wrapping_mul(GOLDEN)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // The first outputs of SplitMix64 seeded with 0 (Vigna's reference
        // implementation, splitmix64.c): state += golden, then mix.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(GOLDEN), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(derive(0, 0), splitmix64(0));
        assert_ne!(derive(7, 1), derive(7, 2));
    }
}
