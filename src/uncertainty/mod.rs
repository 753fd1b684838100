//! Uncertainty on the surrogate: propagate input uncertainty, model
//! uncertainty and simulator noise to each response, and rank the factors
//! by their Sobol indices.
//!
//! This stage does not know how models are fitted. It works on
//! [`Surrogate`]s (a closure via [`from_fn`], or a [`PolynomialSurrogate`]
//! that the fitting layer converts its models to), taking `x` in natural
//! units, one value per factor.
//!
//! # Entry point
//!
//! ```text
//! run(inputs, factors, responses, settings, seed) -> Result<UncertaintyReport, UncertaintyError>
//! ```
//!
//! - `inputs`: one [`InputDistribution`] per factor (any order; every factor
//!   exactly once). From the study's map `factor → distribution` use
//!   [`resolve_inputs`], which holds an unlisted factor fixed at a given
//!   point (the calibrated parameter set) or at its centre. Study syntax:
//!   `[uncertainty.inputs]` then `mu_s = { kind = "normal", mean = 0.61, sd = 0.03 }`;
//!   kinds `normal {mean, sd}`, `lognormal {median | mu, sigma}`,
//!   `uniform {low?, high?}`, `triangular {low, mode, high}`,
//!   `fixed {value}`, all in natural units and truncated to the factor's range
//!   (see [`dist`]).
//! - `responses`: per response a [`ResponseModels`]: the fitted model, its
//!   bootstrap refits (may be empty) and the simulator's seed-to-seed sd from
//!   repeated runs (if known). [`from_fit::response_models`] builds it from
//!   a `FittedModel` (its bootstrap draws become the refits; a log or
//!   Box–Cox fit is back-transformed, and then has no exact indices).
//! - `settings`: [`UncertaintySettings`] (serde, every field defaulted).
//! - `seed`: everything random derives from it; the result is identical for
//!   any number of rayon threads.
//!
//! It returns an [`UncertaintyReport`]: per response the propagation
//! ([`propagate`]: input / model / noise apart and together, with the law of
//! total variance split) and the Sobol indices ([`sobol`]: Saltelli sampling,
//! Saltelli-2010 first-order and Jansen total estimators, bootstrap
//! intervals; plus exact indices for a polynomial, [`exact`]). The report
//! writes `uncertainty.json`, `sobol.csv`, `propagation.csv` and SVG charts
//! ([`UncertaintyReport::write`]) and a `report.md` section
//! ([`UncertaintyReport::markdown`]).
//!
//! Sobol indices are computed over each factor's whole range by default
//! (uniform, log-uniform for a log10 factor: "which input matters most over
//! the whole range"); `sobol_over = "inputs"` uses the propagation's
//! distributions instead (a fixed input then has index 0).

pub mod charts;
pub mod dist;
pub mod exact;
pub mod from_fit;
pub mod propagate;
pub mod report;
pub mod seeding;
pub mod sobol;
pub mod stats;
pub mod surrogate;

pub use dist::{Distribution, InputDistribution, InputError, Marginal, resolve_inputs};
pub use propagate::{Budget, Propagation, VarianceParts, propagate};
pub use report::{ResponseUncertainty, UncertaintyReport};
pub use sobol::{SaltelliDesign, SobolResult, sobol_indices};
pub use surrogate::{FnSurrogate, PolynomialSurrogate, ResponseModels, Surrogate, from_fn};

use crate::factor::Factor;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Anything that stops this stage, with a message a user can act on.
#[derive(Debug, thiserror::Error)]
pub enum UncertaintyError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("uncertainty, response `{response}`: {message}")]
    Model { response: String, message: String },
    #[error("uncertainty settings: {0}")]
    Settings(String),
    #[error("writing {path}: {message}")]
    Write { path: PathBuf, message: String },
}

/// Which distributions the Sobol indices are computed under.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SobolOver {
    /// Each factor uniform over its whole range (log-uniform for log10).
    #[default]
    Ranges,
    /// The propagation's input distributions.
    Inputs,
}

/// Settings of the stage (`[uncertainty]` in the study file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UncertaintySettings {
    /// Monte Carlo draws for the propagation.
    pub samples: usize,
    /// `N`, base samples of the Saltelli design (`N (k + 2)` evaluations).
    pub sobol_samples: usize,
    /// Bootstrap resamples for the Sobol confidence intervals.
    pub sobol_bootstrap: usize,
    /// Confidence level of the Sobol intervals.
    pub confidence: f64,
    /// Histogram bins per response.
    pub bins: usize,
    /// Most bootstrap refits used per response (the first ones).
    pub bootstrap_models: usize,
    /// Draws at which every refit is evaluated for the variance split.
    pub split_samples: usize,
    pub sobol_over: SobolOver,
}

impl Default for UncertaintySettings {
    fn default() -> Self {
        UncertaintySettings {
            samples: 100_000,
            sobol_samples: 8192,
            sobol_bootstrap: 500,
            confidence: 0.95,
            bins: 40,
            bootstrap_models: 200,
            split_samples: 10_000,
            sobol_over: SobolOver::Ranges,
        }
    }
}

/// The most samples of any kind the stage may draw: more would take hours
/// or exhaust memory, and no estimate here needs them.
pub const MAX_SAMPLES: usize = 10_000_000;

impl UncertaintySettings {
    pub fn validate(&self) -> Result<(), UncertaintyError> {
        let bad = |m: String| Err(UncertaintyError::Settings(m));
        for (key, v) in [
            ("samples", self.samples),
            ("sobol_samples", self.sobol_samples),
            ("sobol_bootstrap", self.sobol_bootstrap),
            ("bins", self.bins),
            ("bootstrap_models", self.bootstrap_models),
            ("split_samples", self.split_samples),
        ] {
            if v > MAX_SAMPLES {
                return bad(format!("`{key}` is {v}; it may be at most {MAX_SAMPLES}"));
            }
        }
        if self.samples < 2 {
            return bad(format!(
                "samples is {}; it must be at least 2",
                self.samples
            ));
        }
        if self.sobol_samples < 2 {
            return bad(format!(
                "sobol_samples is {}; it must be at least 2",
                self.sobol_samples
            ));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return bad(format!(
                "confidence is {}; it must be between 0 and 1 (e.g. 0.95)",
                self.confidence
            ));
        }
        if self.split_samples < 2 {
            return bad(format!(
                "split_samples is {}; it must be at least 2",
                self.split_samples
            ));
        }
        if self.bins == 0 {
            return bad("bins must be at least 1".into());
        }
        Ok(())
    }
}

/// Check the inputs as the stage would use them, without drawing.
pub fn check_inputs(
    inputs: &[InputDistribution],
    factors: &[Factor],
) -> Result<(), UncertaintyError> {
    marginals_for(inputs, factors).map(|_| ())
}

/// One truncated sampler per factor, in the factors' order.
fn marginals_for(
    inputs: &[InputDistribution],
    factors: &[Factor],
) -> Result<Vec<Marginal>, UncertaintyError> {
    if let Some(u) = inputs
        .iter()
        .find(|d| !factors.iter().any(|f| f.name == d.factor))
    {
        let known: Vec<&str> = factors.iter().map(|f| f.name.as_str()).collect();
        return Err(InputError {
            factor: u.factor.clone(),
            message: format!(
                "not a factor of the study; the factors are: {}",
                known.join(", ")
            ),
        }
        .into());
    }
    factors
        .iter()
        .map(|f| {
            let mut found = inputs.iter().filter(|d| d.factor == f.name);
            match (found.next(), found.next()) {
                (Some(d), None) => Ok(Marginal::new(&d.distribution, f)?),
                (None, _) => Err(InputError {
                    factor: f.name.clone(),
                    message: "has no distribution; give one, or `fixed` to hold it".into(),
                }
                .into()),
                (Some(_), Some(_)) => Err(InputError {
                    factor: f.name.clone(),
                    message: "has more than one distribution".into(),
                }
                .into()),
            }
        })
        .collect()
}

/// Run the stage: propagation and Sobol indices for every response.
pub fn run(
    inputs: &[InputDistribution],
    factors: &[Factor],
    responses: &[ResponseModels],
    settings: &UncertaintySettings,
    seed: u64,
) -> Result<UncertaintyReport, UncertaintyError> {
    settings.validate()?;
    if factors.is_empty() {
        return Err(UncertaintyError::Settings(
            "the study has no factors".into(),
        ));
    }
    let marginals = marginals_for(inputs, factors)?;
    let budget = propagate::Budget {
        samples: settings.samples,
        models: settings.bootstrap_models,
        split_samples: settings.split_samples,
        bins: settings.bins,
    };
    let propagation = propagate(&marginals, responses, budget, seed)?;
    let sobol_marginals = match settings.sobol_over {
        SobolOver::Ranges => factors
            .iter()
            .map(Marginal::whole_range)
            .collect::<Result<Vec<_>, _>>()?,
        SobolOver::Inputs => marginals.clone(),
    };
    let design = SaltelliDesign::new(&sobol_marginals, settings.sobol_samples, seed);
    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    let intervals: Option<Vec<(f64, f64)>> = sobol_marginals
        .iter()
        .zip(factors)
        .map(|(m, f)| m.model_scale_interval(f))
        .collect();
    let mut out = Vec::with_capacity(responses.len());
    for (r, p) in responses.iter().zip(propagation) {
        let mut s = sobol_indices(
            &design,
            r.model.as_ref(),
            &r.response,
            &names,
            settings.sobol_bootstrap,
            settings.confidence,
            seed,
        );
        if let (Some(poly), Some(iv)) = (r.model.as_polynomial(), intervals.as_ref())
            && s.note.is_none()
        {
            let e = exact::exact_indices(poly, iv).map_err(|message| UncertaintyError::Model {
                response: r.response.clone(),
                message,
            })?;
            s = s.with_exact(e);
        }
        out.push(ResponseUncertainty {
            response: r.response.clone(),
            propagation: p,
            sobol: s,
        });
    }
    Ok(UncertaintyReport {
        seed,
        settings: settings.clone(),
        inputs: report::InputSummary::list(&marginals, factors),
        sobol_inputs: report::InputSummary::list(&sobol_marginals, factors),
        responses: out,
    })
}

/// Time a million evaluations of a 6-factor, 28-term full-quadratic
/// [`PolynomialSurrogate`] on the chunked parallel path the propagation uses
/// (rayon over chunks of [`seeding::CHUNK_ROWS`] rows; the inputs are drawn
/// beforehand and not timed). Returns seconds.
pub fn bench_million() -> f64 {
    use crate::fit::terms::full_quadratic;
    use rayon::prelude::*;
    let k = 6;
    let n = 1_000_000;
    let terms = full_quadratic(k);
    let coefficients: Vec<f64> = (0..terms.len()).map(|t| 1.0 / (1.0 + t as f64)).collect();
    let factors: Vec<Factor> = (0..k)
        .map(|i| Factor::new(&format!("x{i}"), 0.0, 1.0 + i as f64))
        .collect();
    let poly = PolynomialSurrogate::coded(terms, coefficients, &factors);
    let mut rng = seeding::stream(1, seeding::Purpose::PropagationInputs, 0);
    let xs: Vec<f64> = (0..n * k)
        .map(|j| rand::RngExt::random::<f64>(&mut rng) * (1.0 + (j % k) as f64))
        .collect();
    let mut out = vec![0.0; n];
    let start = std::time::Instant::now();
    out.par_chunks_mut(seeding::CHUNK_ROWS)
        .zip(xs.par_chunks(seeding::CHUNK_ROWS * k))
        .for_each(|(o, x)| poly.predict_rows(x, o));
    let secs = start.elapsed().as_secs_f64();
    std::hint::black_box(&out);
    secs
}
