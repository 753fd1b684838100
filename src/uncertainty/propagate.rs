//! Monte Carlo propagation of input uncertainty through the fitted model and
//! its bootstrap refits, with the simulator's own noise on top.
//!
//! The response is read as `Y = f_M(X) + ε`: `X` drawn from the (truncated)
//! input distributions; `M` one of the `B` bootstrap models, each equally
//! likely (model uncertainty); `ε ~ Normal(0, σ²)` the simulator's
//! seed-to-seed noise, independent of both. By the law of total variance,
//! conditioning on `X`,
//!
//! `Var Y = Var_X( f̄(X) ) + E_X[ Var_M f_M(X) ] + σ²`
//!
//! with `f̄(X)` the mean over the bootstrap models: input, model and noise
//! parts ([`VarianceParts`]); their sum is checked against the variance of
//! the joint sample. Without bootstrap models `f̄ = f₀` (the fitted model)
//! and the model part is zero; without a noise sd the noise part is zero.
//!
//! Apart, each source is summarised on its own:
//! - input: `f₀(X)`, the fitted model under the input distributions;
//! - model: `f_b(x₀)` over the bootstrap models at the nominal point `x₀`
//!   (each input's nominal value, see [`Marginal::nominal`]);
//! - noise: `Normal(f₀(x₀), σ²)`, summarised exactly;
//! - total: the joint sample of `Y` (each draw picks one bootstrap model at
//!   random and adds one noise draw).

use super::UncertaintyError;
use super::dist::Marginal;
use super::seeding::{CHUNK_ROWS, Purpose, response_chunk, stream};
use super::stats::{Histogram, Moments, Summary};
use super::surrogate::ResponseModels;
use rand::RngExt;
use rand::distr::Distribution as _;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The law-of-total-variance split of the joint variance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarianceParts {
    /// `Var_X f̄(X)`.
    pub input: f64,
    /// `E_X Var_M f_M(X)` (the variance over the `B` models, divisor `B`).
    pub model: f64,
    /// `σ²`.
    pub noise: f64,
    /// `input + model + noise`.
    pub sum: f64,
    /// Variance of the joint Monte Carlo sample: equal to `sum` up to
    /// Monte Carlo error.
    pub sampled_total: f64,
}

impl VarianceParts {
    /// Each part as a fraction of `sum` (zeros if nothing varies).
    pub fn shares(&self) -> (f64, f64, f64) {
        if self.sum > 0.0 {
            (
                self.input / self.sum,
                self.model / self.sum,
                self.noise / self.sum,
            )
        } else {
            (0.0, 0.0, 0.0)
        }
    }
}

/// Propagation results for one response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Propagation {
    pub response: String,
    /// `x₀`: each input's nominal value, natural units.
    pub nominal_point: Vec<f64>,
    /// `f₀(x₀)`.
    pub nominal_prediction: f64,
    /// Input uncertainty alone: `f₀(X)`.
    pub input: Summary,
    /// Model uncertainty alone: `f_b(x₀)`; `None` without bootstrap models.
    pub model: Option<Summary>,
    /// Simulator noise alone: `Normal(f₀(x₀), σ²)`; `None` without a noise sd.
    pub noise: Option<Summary>,
    /// All sources together: `f_M(X) + ε`.
    pub total: Summary,
    pub variance: VarianceParts,
    pub bootstrap_models: usize,
    pub histogram: Histogram,
}

/// One chunk's results for one response.
struct ResponseChunk {
    f0: Vec<f64>,
    total: Vec<f64>,
    fbar: Moments,
    /// Σ_j Var_M f_M(x_j) over the chunk's rows.
    model_var_sum: f64,
}

/// Draw `samples` input points and push them through every response's
/// models. Identical for any number of threads: chunk `c` draws its inputs
/// from stream `(seed, inputs, c)` and its model picks and noise from
/// `(seed, model-and-noise, response, c)`, and results are merged in chunk
/// order. All responses see the same input points.
pub fn propagate(
    marginals: &[Marginal],
    responses: &[ResponseModels],
    samples: usize,
    bins: usize,
    seed: u64,
) -> Result<Vec<Propagation>, UncertaintyError> {
    let k = marginals.len();
    if k == 0 {
        return Err(UncertaintyError::Settings("no inputs to propagate".into()));
    }
    if samples < 2 {
        return Err(UncertaintyError::Settings(format!(
            "samples is {samples}; propagation needs at least 2"
        )));
    }
    for r in responses {
        r.validate(k).map_err(|message| UncertaintyError::Model {
            response: r.response.clone(),
            message,
        })?;
    }
    let chunks = samples.div_ceil(CHUNK_ROWS);
    let per_chunk: Vec<Vec<ResponseChunk>> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let len = CHUNK_ROWS.min(samples - c * CHUNK_ROWS);
            let mut rng = stream(seed, Purpose::PropagationInputs, c as u64);
            let mut xs = vec![0.0; len * k];
            for row in xs.chunks_exact_mut(k) {
                for (x, m) in row.iter_mut().zip(marginals) {
                    *x = m.sample(&mut rng);
                }
            }
            responses
                .iter()
                .enumerate()
                .map(|(r, models)| run_chunk(models, &xs, len, seed, response_chunk(r, c)))
                .collect()
        })
        .collect();

    let nominal_point: Vec<f64> = marginals.iter().map(|m| m.nominal).collect();
    let mut out = Vec::with_capacity(responses.len());
    for (r, models) in responses.iter().enumerate() {
        let mut f0 = Vec::with_capacity(samples);
        let mut total = Vec::with_capacity(samples);
        let mut fbar = Moments::default();
        let mut model_var_sum = 0.0;
        for chunk in &per_chunk {
            let rc = &chunk[r];
            f0.extend_from_slice(&rc.f0);
            total.extend_from_slice(&rc.total);
            fbar = fbar.merge(rc.fbar);
            model_var_sum += rc.model_var_sum;
        }
        let sigma = models.noise_sd.unwrap_or(0.0);
        let nominal_prediction = models.model.predict(&nominal_point);
        let model = if models.bootstrap.is_empty() {
            None
        } else {
            let at_nominal: Vec<f64> = models
                .bootstrap
                .iter()
                .map(|m| m.predict(&nominal_point))
                .collect();
            Some(Summary::of_sample(&at_nominal))
        };
        let noise = models
            .noise_sd
            .map(|s| Summary::of_normal(nominal_prediction, s));
        let input_summary = Summary::of_sample(&f0);
        let total_summary = Summary::of_sample(&total);
        let input_var = fbar.variance();
        let model_var = model_var_sum / samples as f64;
        let noise_var = sigma * sigma;
        out.push(Propagation {
            response: models.response.clone(),
            nominal_point: nominal_point.clone(),
            nominal_prediction,
            histogram: Histogram::new(&f0, &total, bins),
            input: input_summary,
            model,
            noise,
            variance: VarianceParts {
                input: input_var,
                model: model_var,
                noise: noise_var,
                sum: input_var + model_var + noise_var,
                sampled_total: total_summary.sd * total_summary.sd,
            },
            total: total_summary,
            bootstrap_models: models.bootstrap.len(),
        });
    }
    Ok(out)
}

fn run_chunk(
    models: &ResponseModels,
    xs: &[f64],
    len: usize,
    seed: u64,
    index: u64,
) -> ResponseChunk {
    let mut f0 = vec![0.0; len];
    models.model.predict_rows(xs, &mut f0);
    let mut rng = stream(seed, Purpose::PropagationModelAndNoise, index);
    let nb = models.bootstrap.len();
    let (fbar_values, model_var_sum, mut chosen) = if nb == 0 {
        (f0.clone(), 0.0, f0.clone())
    } else {
        let pick: Vec<usize> = (0..len).map(|_| rng.random_range(0..nb)).collect();
        let mut chosen = vec![0.0; len];
        let mut mean = vec![0.0; len];
        let mut m2 = vec![0.0; len];
        let mut fb = vec![0.0; len];
        for (b, m) in models.bootstrap.iter().enumerate() {
            m.predict_rows(xs, &mut fb);
            let w = 1.0 / (b + 1) as f64;
            for j in 0..len {
                // Welford over the models, row by row.
                let d = fb[j] - mean[j];
                mean[j] += d * w;
                m2[j] += d * (fb[j] - mean[j]);
                if pick[j] == b {
                    chosen[j] = fb[j];
                }
            }
        }
        // Divisor B: the variance of the uniform mixture over the B models.
        let var_sum = m2.iter().sum::<f64>() / nb as f64;
        (mean, var_sum, chosen)
    };
    if let Some(sigma) = models.noise_sd.filter(|s| *s > 0.0) {
        for y in chosen.iter_mut() {
            let e: f64 = StandardNormal.sample(&mut rng);
            *y += sigma * e;
        }
    }
    ResponseChunk {
        fbar: Moments::of(&fbar_values),
        f0,
        total: chosen,
        model_var_sum,
    }
}
