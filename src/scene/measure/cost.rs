//! The cost of a run: wall-clock time and particle-steps.
//!
//! Wall time depends on the machine and its load; particle-steps (the number
//! of particles integrated, summed over steps) does not, and is what compares
//! runs across machines and with the published cluster hours (multiply by a
//! solver's particle-steps per second to predict a wall time).

use std::time::Instant;

/// Counts particle-steps and measures wall time from its creation.
#[derive(Clone, Debug)]
pub struct CostMeter {
    start: Instant,
    particle_steps: u64,
    steps: u64,
}

impl Default for CostMeter {
    fn default() -> Self {
        Self::new()
    }
}

impl CostMeter {
    pub fn new() -> Self {
        CostMeter {
            start: Instant::now(),
            particle_steps: 0,
            steps: 0,
        }
    }
    /// Record `steps` steps taken with `particles` particles.
    pub fn add(&mut self, particles: usize, steps: u64) {
        self.particle_steps += particles as u64 * steps;
        self.steps += steps;
    }
    pub fn particle_steps(&self) -> u64 {
        self.particle_steps
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn wall_seconds(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
    /// Wall time in hours (the `ct_h` response).
    pub fn wall_hours(&self) -> f64 {
        self.wall_seconds() / 3600.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_particle_steps() {
        let mut c = CostMeter::new();
        c.add(1000, 50);
        c.add(990, 10);
        assert_eq!(c.particle_steps(), 50_000 + 9_900);
        assert_eq!(c.steps(), 60);
        assert!(c.wall_hours() >= 0.0 && c.wall_hours() < 1.0);
    }
}
