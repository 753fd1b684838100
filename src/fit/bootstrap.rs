//! Bootstrap confidence for a fitted model: resample runs (cases) or
//! residuals, refit, and read percentile intervals.
//!
//! Each resample draws from its own generator, seeded from the study's seed
//! and the resample's index, and the results are collected in index order:
//! the same intervals for any number of threads.
//!
//! The residual bootstrap is the default for designed experiments: the
//! design is fixed by the experimenter, so resampling cases (which can
//! repeat runs and drop others) produces designs nobody chose, some of them
//! singular. Case resamples whose model matrix is rank-deficient, or whose
//! condition number is a hundred times that of the design, are counted and
//! left out, never allowed into an interval.

use faer::Mat;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::ols::{LeastSquares, fitted};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BootstrapKind {
    /// y* = fitted + resampled modified residuals e/√(1−h), centred.
    #[default]
    Residual,
    /// Resample whole runs with replacement.
    Case,
}

/// Bootstrap settings of a study (`[fit.bootstrap]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BootstrapSpec {
    #[serde(default)]
    pub kind: BootstrapKind,
    #[serde(default = "default_resamples")]
    pub resamples: usize,
    /// Two-sided confidence level of the percentile intervals.
    #[serde(default = "default_level")]
    pub level: f64,
}

fn default_resamples() -> usize {
    2000
}
fn default_level() -> f64 {
    0.95
}

impl Default for BootstrapSpec {
    fn default() -> Self {
        BootstrapSpec {
            kind: BootstrapKind::Residual,
            resamples: default_resamples(),
            level: default_level(),
        }
    }
}

/// The draws and what was left out.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BootstrapResult {
    pub kind: BootstrapKind,
    pub level: f64,
    pub requested: usize,
    /// Draws of the coefficients (standardised factors), one per usable resample.
    pub draws: Vec<Vec<f64>>,
    pub rank_deficient: usize,
    pub ill_conditioned: usize,
    pub why: String,
}

/// A generator for resample `index` of a run seeded with `seed`.
pub fn resample_rng(seed: u64, index: u64) -> Pcg64 {
    // SplitMix64's finaliser of (seed, index): nearby seeds give unrelated
    // streams.
    use crate::util::seed::{GOLDEN, mix};
    Pcg64::seed_from_u64(mix(seed ^ index.wrapping_mul(GOLDEN)))
}

/// Run the bootstrap for the model matrix `x` and response `y`.
pub fn bootstrap(
    x: &Mat<f64>,
    y: &[f64],
    spec: &BootstrapSpec,
    seed: u64,
) -> Result<BootstrapResult, super::ols::RankDeficiency> {
    let n = x.nrows();
    let ls = LeastSquares::new(x.as_ref())?;
    let b = ls.solve(y);
    let fit = fitted(x.as_ref(), &b);
    let draws: Vec<Option<Vec<f64>>> = match spec.kind {
        BootstrapKind::Residual => {
            let h = ls.leverage();
            let mut r: Vec<f64> = y
                .iter()
                .zip(&fit)
                .zip(&h)
                .map(|((y, f), h)| (y - f) / (1.0 - h).max(1e-12).sqrt())
                .collect();
            let mean = r.iter().sum::<f64>() / n as f64;
            r.iter_mut().for_each(|v| *v -= mean);
            (0..spec.resamples)
                .into_par_iter()
                .map(|i| {
                    let mut rng = resample_rng(seed, i as u64);
                    let ys: Vec<f64> = fit.iter().map(|f| f + r[rng.random_range(0..n)]).collect();
                    Some(ls.solve(&ys))
                })
                .collect()
        }
        BootstrapKind::Case => {
            let limit = 100.0 * ls.condition_estimate;
            (0..spec.resamples)
                .into_par_iter()
                .map(|i| {
                    let mut rng = resample_rng(seed, i as u64);
                    let idx: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
                    let xs = Mat::from_fn(n, x.ncols(), |r, c| x[(idx[r], c)]);
                    let ys: Vec<f64> = idx.iter().map(|&k| y[k]).collect();
                    match LeastSquares::new(xs.as_ref()) {
                        Ok(l) if l.condition_estimate <= limit => Some(l.solve(&ys)),
                        Ok(_) => Some(Vec::new()),
                        Err(_) => None,
                    }
                })
                .collect()
        }
    };
    let rank_deficient = draws.iter().filter(|d| d.is_none()).count();
    let ill_conditioned = draws
        .iter()
        .filter(|d| matches!(d, Some(v) if v.is_empty()))
        .count();
    let draws: Vec<Vec<f64>> = draws
        .into_iter()
        .flatten()
        .filter(|v| !v.is_empty())
        .collect();
    let why = match spec.kind {
        BootstrapKind::Residual => "residual bootstrap: the design is fixed, so the runs stay and their errors are resampled (modified residuals e/sqrt(1-h), centred)".to_string(),
        BootstrapKind::Case => format!(
            "case bootstrap: runs resampled with replacement; {rank_deficient} rank-deficient and {ill_conditioned} ill-conditioned resamples (condition > 100 x the design's) left out of {}",
            spec.resamples
        ),
    };
    Ok(BootstrapResult {
        kind: spec.kind,
        level: spec.level,
        requested: spec.resamples,
        draws,
        rank_deficient,
        ill_conditioned,
        why,
    })
}

pub use crate::util::stats::quantile_sorted;

/// Percentile interval of `values` at two-sided `level`.
pub fn percentile_interval(values: &[f64], level: f64) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let a = 0.5 * (1.0 - level);
    (quantile_sorted(&v, a), quantile_sorted(&v, 1.0 - a))
}

impl BootstrapResult {
    /// Percentile interval of coefficient `j`.
    pub fn coefficient_interval(&self, j: usize) -> (f64, f64) {
        let v: Vec<f64> = self.draws.iter().map(|d| d[j]).collect();
        percentile_interval(&v, self.level)
    }
    /// Bootstrap standard error of coefficient `j`.
    pub fn coefficient_se(&self, j: usize) -> f64 {
        let v: Vec<f64> = self.draws.iter().map(|d| d[j]).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
    }
}
