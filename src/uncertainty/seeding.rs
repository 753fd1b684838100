//! Random streams that do not depend on the number of threads: every chunk
//! of work draws from its own generator, seeded from (seed, purpose, index),
//! so a chunk's numbers are the same whichever thread runs it and in
//! whatever order.

use rand::SeedableRng;
use rand_pcg::Pcg64;

/// Rows per chunk of Monte Carlo work. Fixed (not derived from the thread
/// count) because it decides which stream each row draws from.
pub const CHUNK_ROWS: usize = 4096;

/// What a stream is for, so that two stages sharing a seed do not share
/// numbers.
#[derive(Clone, Copy, Debug)]
#[repr(u64)]
pub enum Purpose {
    PropagationInputs = 1,
    PropagationModelAndNoise = 2,
    SobolDesign = 3,
    SobolBootstrap = 4,
}

use crate::util::seed::splitmix64;

/// The generator for chunk `index` of `purpose` under `seed`.
pub fn stream(seed: u64, purpose: Purpose, index: u64) -> Pcg64 {
    let h = splitmix64(splitmix64(splitmix64(seed) ^ purpose as u64) ^ index);
    Pcg64::seed_from_u64(h)
}

/// Index for a (response, chunk) pair, so each response has its own streams.
pub fn response_chunk(response: usize, chunk: usize) -> u64 {
    ((response as u64) << 32) | chunk as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_and_repeat() {
        let a: u64 = stream(7, Purpose::SobolDesign, 0).random();
        let b: u64 = stream(7, Purpose::SobolDesign, 1).random();
        let c: u64 = stream(7, Purpose::SobolBootstrap, 0).random();
        let a2: u64 = stream(7, Purpose::SobolDesign, 0).random();
        assert_eq!(a, a2);
        assert_ne!(a, b);
        assert_ne!(a, c);
    }
}
