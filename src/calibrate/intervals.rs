//! How sure the calibration is: the inversion repeated on bootstrap models,
//! and the model intervals at the chosen point.
//!
//! A bootstrap draw is the coefficient vector of one resample (on
//! standardised factors), so bootstrap model j predicts
//! transform⁻¹(Σ drawⱼ · row(x)). Draw j of every response comes from
//! resample j (the fit seeds resample j identically for each response), so
//! using the same j across the target responses keeps their errors paired.
//!
//! Each bootstrap model is inverted by a local search started at the chosen
//! solution rather than from fresh starts: with several distinct solutions a
//! fresh multi-start would jump between them from one resample to the next
//! and the interval would span both branches; the local search follows the
//! chosen branch as the surface moves. The percentile intervals of the
//! re-calibrated factors and of every response predicted there (by the same
//! bootstrap model) are reported.
//!
//! To stay fast a subset of the draws is used, evenly spaced through them
//! (the draws are already random, so the subset is fixed by the fit's seed);
//! the inversions run in parallel and are collected in draw order, the same
//! for any thread count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::invert::local_minimum;
use super::objective::{Objective, Problem, Surrogate};
use crate::fit::FittedModel;
use crate::fit::bootstrap::percentile_interval;

/// Bootstrap models inverted at most (enough for 95 % percentile limits).
pub const DEFAULT_BOOTSTRAP_MODELS: usize = 200;

/// A percentile interval of one calibrated factor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterInterval {
    pub factor: String,
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

/// A percentile interval of one response at the re-calibrated points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResponseInterval {
    pub response: String,
    pub low: f64,
    pub high: f64,
}

/// The inversion repeated on bootstrap models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BootstrapInversion {
    pub level: f64,
    /// Bootstrap models inverted.
    pub models: usize,
    /// Bootstrap models the fits hold (the fewest over the target responses).
    pub available: usize,
    /// Inversions whose bootstrap model could not meet every target.
    pub unmet: usize,
    pub parameters: Vec<ParameterInterval>,
    pub responses: Vec<ResponseInterval>,
    pub method: String,
}

/// One bootstrap model's calibrated free factors, responses, and whether it
/// met every target.
type Replicate = (Vec<f64>, Vec<f64>, bool);

/// Repeat the inversion on up to `max_models` bootstrap models.
/// `target_models[i]` is the model of `problem.targets[i]`; `all_models` are
/// the responses whose intervals are reported. Returns why not when a target
/// model has no bootstrap draws.
pub fn bootstrap_inversion(
    problem: &Problem,
    target_models: &[&FittedModel],
    all_models: &[&FittedModel],
    chosen_coded: &[f64],
    max_models: usize,
    obs: &dyn crate::observe::Observer,
) -> Result<BootstrapInversion, String> {
    let mut available = usize::MAX;
    for m in target_models {
        match &m.bootstrap {
            Some(b) if !b.draws.is_empty() => available = available.min(b.draws.len()),
            _ => {
                return Err(format!(
                    "the model of `{}` has no bootstrap draws (set [fit] bootstrap = true and refit)",
                    m.response
                ));
            }
        }
    }
    let level = target_models
        .first()
        .and_then(|m| m.bootstrap.as_ref())
        .map_or(0.95, |b| b.level);
    let n = max_models.min(available).max(1);
    let picks: Vec<usize> = (0..n).map(|i| i * available / n).collect();
    obs.event(crate::observe::Event::StageStarted {
        stage: "bootstrap inversions".into(),
        total: Some(n as u64),
    });
    let finished = std::sync::atomic::AtomicU64::new(0);
    let reps: Vec<Replicate> = picks
        .par_iter()
        .map(|&j| {
            let surrogates: Vec<Surrogate<'_>> = target_models
                .iter()
                .map(|m| Surrogate::bootstrap(m, j).expect("j < available draws"))
                .collect();
            let obj = Objective {
                problem,
                surrogates,
            };
            let f = |u: &[f64]| obj.at_coded(u);
            let coded = match local_minimum(&f, chosen_coded) {
                Ok(m) => m.coded,
                Err(_) => chosen_coded.to_vec(),
            };
            let x = problem.point(&coded);
            let met = problem
                .targets
                .iter()
                .zip(obj.predictions(&x))
                .all(|(t, p)| t.met(p));
            let free: Vec<f64> = problem.free.iter().map(|&i| x[i]).collect();
            let resp: Vec<f64> = all_models
                .iter()
                .map(|m| Surrogate::bootstrap(m, j).map_or(f64::NAN, |s| s.predict(&x)))
                .collect();
            obs.event(crate::observe::Event::Progress {
                stage: "bootstrap inversions".into(),
                done: finished.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1,
                note: String::new(),
            });
            (free, resp, met)
        })
        .collect();
    obs.event(crate::observe::Event::StageFinished {
        stage: "bootstrap inversions".into(),
        summary: format!("{n} inversions of bootstrap models"),
    });
    let chosen = problem.point(chosen_coded);
    let parameters = problem
        .free
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let v: Vec<f64> = reps.iter().map(|r| r.0[k]).collect();
            let (low, high) = percentile_interval(&v, level);
            ParameterInterval {
                factor: problem.factors[i].name.clone(),
                value: chosen[i],
                low,
                high,
            }
        })
        .collect();
    let responses = all_models
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let v: Vec<f64> = reps.iter().map(|r| r.1[k]).collect();
            let (low, high) = percentile_interval(&v, level);
            ResponseInterval {
                response: m.response.clone(),
                low,
                high,
            }
        })
        .collect();
    Ok(BootstrapInversion {
        level,
        models: n,
        available,
        unmet: reps.iter().filter(|r| !r.2).count(),
        parameters,
        responses,
        method: format!(
            "the inversion repeated on {n} of {available} bootstrap models (evenly spaced draws), each by a local search from the chosen solution; {:.0} % percentile intervals",
            level * 100.0
        ),
    })
}
