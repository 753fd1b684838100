//! One random stream per (seed, task index), so that parallel work gives
//! the same result for any number of threads.

use rand_pcg::Pcg64Mcg;

use crate::util::seed::splitmix64 as splitmix;

/// The generator of task `index` of a run seeded with `seed`.
pub fn stream(seed: u64, index: u64) -> Pcg64Mcg {
    let hi = splitmix(seed ^ 0x5EED_0000_0000_0000);
    let lo = splitmix(hi ^ splitmix(index));
    // An MCG state must be odd.
    Pcg64Mcg::new((((hi as u128) << 64) | lo as u128) | 1)
}
