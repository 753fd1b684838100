//! One random stream per (seed, task index), so that parallel work gives
//! the same result for any number of threads.

use rand_pcg::Pcg64Mcg;

/// SplitMix64's finaliser: neighbouring inputs give unrelated outputs.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of task `index` of a run seeded with `seed`.
pub fn stream(seed: u64, index: u64) -> Pcg64Mcg {
    let hi = splitmix(seed ^ 0x5EED_0000_0000_0000);
    let lo = splitmix(hi ^ splitmix(index));
    // An MCG state must be odd.
    Pcg64Mcg::new((((hi as u128) << 64) | lo as u128) | 1)
}
