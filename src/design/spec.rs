//! The `[design]` table of a study: which sampler, and its settings.
//!
//! Every field that has a sensible default is optional, so that
//! `kind = "d_optimal"` plus `n = 40` is a complete design table.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The default number of random starts of the D-optimal exchange.
pub const DEFAULT_STARTS: usize = 100;
/// The default number of outer iterations of the Latin hypercube optimiser.
pub const DEFAULT_LHS_ITERATIONS: usize = 30;
/// The default number of independent Latin hypercube optimiser chains.
pub const DEFAULT_LHS_STARTS: usize = 2;

/// What the Latin hypercube optimiser maximises or minimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LhsCriterion {
    /// Maximin distance, through the Morris–Mitchell φ_p surrogate.
    Maximin,
    /// Centred L2 discrepancy (squared, as scipy's `qmc.discrepancy`).
    #[default]
    Cd,
}

/// A sampler and its settings, as written in a study's `[design]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SamplerSpec {
    /// Every combination of every factor's levels, plus replicated centre points.
    FullFactorial {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        center_points: Option<usize>,
    },
    /// `n` runs, one in each of `n` strata of every factor, optimised for
    /// space filling.
    LatinHypercube {
        n: usize,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        criterion: Option<LhsCriterion>,
        /// Outer iterations of the optimiser (default 30; 0 = random LHS).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        iterations: Option<usize>,
        /// Independent optimiser chains; the best is kept (default 2).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        starts: Option<usize>,
        /// Centre points appended to the hypercube (they are not part of it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        center_points: Option<usize>,
    },
    /// `n` runs in total (kept runs and centre points included) chosen from
    /// a candidate set to maximise det(X'X) for the study's model.
    DOptimal {
        n: usize,
        /// Random starts of the exchange (default 100).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        starts: Option<usize>,
        /// Candidate points, CSV in natural units with one column per factor
        /// (default: the full factorial of the factors' levels).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        candidates: Option<PathBuf>,
        /// Runs that must stay in the design (augmenting an existing one),
        /// CSV in natural units; other columns are ignored.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        keep: Option<PathBuf>,
        /// Replicated centre points, part of `n`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        center_points: Option<usize>,
        /// Candidates matching this condition (natural units) are removed,
        /// e.g. `c_j_per_m3 > 60000 && mu_s > 0.7`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        exclude: Option<String>,
    },
}

impl SamplerSpec {
    /// The sampler's name as written in `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            SamplerSpec::FullFactorial { .. } => "full_factorial",
            SamplerSpec::LatinHypercube { .. } => "latin_hypercube",
            SamplerSpec::DOptimal { .. } => "d_optimal",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_minimal_table_and_applies_no_hidden_values() {
        let s: SamplerSpec = toml::from_str("kind = \"d_optimal\"\nn = 40\n").unwrap();
        assert_eq!(
            s,
            SamplerSpec::DOptimal {
                n: 40,
                starts: None,
                candidates: None,
                keep: None,
                center_points: None,
                exclude: None
            }
        );
        let s: SamplerSpec =
            toml::from_str("kind = \"latin_hypercube\"\nn = 20\ncriterion = \"maximin\"\n")
                .unwrap();
        assert!(matches!(
            s,
            SamplerSpec::LatinHypercube {
                n: 20,
                criterion: Some(LhsCriterion::Maximin),
                ..
            }
        ));
    }

    #[test]
    fn refuses_unknown_fields_and_kinds() {
        let e = toml::from_str::<SamplerSpec>("kind = \"d_optimal\"\nn = 40\nstart = 5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("start"), "{e}");
        assert!(toml::from_str::<SamplerSpec>("kind = \"box_behnken\"\n").is_err());
    }
}
