//! Run guards: a run that goes unstable stops with a [`SimFailure`] naming
//! the cause, the time and the particle, never with numbers that look like
//! results (the book's model chapter, "Time step").

use thiserror::Error;

/// Limits checked while stepping.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Guards {
    /// Largest allowed overlap delta / R (R the smaller radius of a contact).
    pub max_overlap_ratio: f64,
    /// Check the energy every this many steps (0: never).
    pub energy_check_every: u64,
    /// Allowed growth of mechanical energy (kinetic + gravitational) above
    /// its reference, as a multiple of the reference scale
    /// (kinetic energy at the reference + sum m |g| R). Damped granular
    /// systems only lose energy, so an instability shows as growth.
    pub energy_growth: f64,
}

impl Default for Guards {
    fn default() -> Self {
        Self {
            max_overlap_ratio: 0.25,
            energy_check_every: 10,
            energy_growth: 1.0,
        }
    }
}

/// Why a run was stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum FailureCause {
    /// A position, velocity or force became NaN or infinite.
    NotFinite,
    /// An overlap exceeded `max_overlap_ratio` of the radius.
    Overlap { ratio: f64, limit: f64 },
    /// Mechanical energy grew beyond what the system can supply.
    EnergyBlowUp { energy: f64, reference: f64 },
}

impl std::fmt::Display for FailureCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FailureCause::NotFinite => {
                write!(f, "numerical instability: a value became NaN or infinite")
            }
            FailureCause::Overlap { ratio, limit } => write!(
                f,
                "numerical instability: overlap reached {:.3} of the radius (limit {:.3}); the time step is probably too large, or the grains too soft for the load they carry",
                ratio, limit
            ),
            FailureCause::EnergyBlowUp { energy, reference } => write!(
                f,
                "numerical instability: mechanical energy grew to {energy:.6e} J from {reference:.6e} J; the time step is probably too large"
            ),
        }
    }
}

/// A run that failed: the cause, the simulated time and (when one particle is
/// to blame) that particle's id.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("simulation failed at t = {time:.6e} s (step {step}){}: {cause}", particle.map(|p| format!(", particle {p}")).unwrap_or_default())]
pub struct SimFailure {
    pub cause: FailureCause,
    pub time: f64,
    pub step: u64,
    pub particle: Option<u64>,
}

impl SimFailure {
    /// Whether the failure is one of the instability causes (always true
    /// today; kept so callers can match on intent).
    pub fn is_instability(&self) -> bool {
        matches!(
            self.cause,
            FailureCause::NotFinite
                | FailureCause::Overlap { .. }
                | FailureCause::EnergyBlowUp { .. }
        )
    }
}
