//! Global sensitivity: first-order and total Sobol indices estimated on a
//! surrogate, with bootstrap confidence intervals.
//!
//! Sampling (Saltelli 2002/2010): two independent matrices `A` and `B` of
//! `N` rows drawn from the input distributions with a seeded generator
//! (plain Monte Carlo, not a quasi-random sequence: the rows are then
//! independent, which is what the row bootstrap assumes), and for each
//! factor `i` the matrix `AB_i` (= `A` with column `i` taken from `B`);
//! `N (k + 2)` evaluations. With `V` the variance of `f(A)` and `f(B)`
//! pooled (divisor `2N`), the estimators are those of Saltelli et al. 2010
//! (Comput. Phys. Commun. 181, 259–270, table 2):
//!
//! - first order (Saltelli 2010): `S_i = mean( (f(B) − f̂₀) (f(AB_i) − f(A)) ) / V`,
//!   with `f̂₀` the pooled mean: subtracting it leaves the expectation
//!   unchanged (`E f(AB_i) = E f(A)`) but stops the estimator's variance
//!   growing with the square of the response's mean (a porosity of 50 %
//!   varying by 1 % otherwise gives first-order intervals ±0.7 wide)
//! - total (Jansen 1999): `ST_i = mean( (f(A) − f(AB_i))² ) / (2V)`
//!
//! (SALib's `sobol.analyze` uses the same, without the centring). Confidence intervals: the rows are
//! resampled with replacement `R` times, every estimate (including `V`)
//! recomputed, and the percentile interval of the `R` values reported, with
//! their standard deviation.

use super::dist::Marginal;
use super::exact::ExactSobol;
use super::seeding::{CHUNK_ROWS, Purpose, stream};
use super::stats::quantile_sorted;
use super::surrogate::Surrogate;
use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The `A` and `B` matrices (row-major, `n × k`).
pub struct SaltelliDesign {
    pub n: usize,
    pub k: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    /// Factors that vary (a fixed input's indices are 0 and not estimated).
    pub varying: Vec<bool>,
}

impl SaltelliDesign {
    /// Draw `A` and `B` (row `j` of both from chunk `j / CHUNK_ROWS`'s
    /// stream, so the design is the same for any thread count).
    pub fn new(marginals: &[Marginal], n: usize, seed: u64) -> SaltelliDesign {
        let k = marginals.len();
        let chunks = n.div_ceil(CHUNK_ROWS);
        let parts: Vec<(Vec<f64>, Vec<f64>)> = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let len = CHUNK_ROWS.min(n - c * CHUNK_ROWS);
                let mut rng = stream(seed, Purpose::SobolDesign, c as u64);
                let mut a = Vec::with_capacity(len * k);
                let mut b = Vec::with_capacity(len * k);
                for _ in 0..len {
                    a.extend(marginals.iter().map(|m| m.sample(&mut rng)));
                    b.extend(marginals.iter().map(|m| m.sample(&mut rng)));
                }
                (a, b)
            })
            .collect();
        let (mut a, mut b) = (Vec::with_capacity(n * k), Vec::with_capacity(n * k));
        for (pa, pb) in parts {
            a.extend(pa);
            b.extend(pb);
        }
        SaltelliDesign {
            n,
            k,
            a,
            b,
            varying: marginals.iter().map(|m| !m.is_fixed()).collect(),
        }
    }

    /// Model evaluations on the design: `f(A)`, `f(B)`, and `f(AB_i)` for
    /// each varying factor (empty for a fixed one).
    fn evaluate(&self, model: &dyn Surrogate) -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
        let k = self.k;
        let chunks = self.n.div_ceil(CHUNK_ROWS);
        // Task (m, c): matrix m (0 = A, 1 = B, 2 + i = AB_i), chunk c.
        let tasks: Vec<(usize, usize)> = (0..2 + k)
            .filter(|&m| m < 2 || self.varying[m - 2])
            .flat_map(|m| (0..chunks).map(move |c| (m, c)))
            .collect();
        let results: Vec<Vec<f64>> = tasks
            .par_iter()
            .map(|&(m, c)| {
                let r0 = c * CHUNK_ROWS;
                let len = CHUNK_ROWS.min(self.n - r0);
                let rows = r0 * k..(r0 + len) * k;
                let mut out = vec![0.0; len];
                match m {
                    0 => model.predict_rows(&self.a[rows], &mut out),
                    1 => model.predict_rows(&self.b[rows], &mut out),
                    _ => {
                        let i = m - 2;
                        let mut ab = self.a[rows.clone()].to_vec();
                        for (row, brow) in ab.chunks_exact_mut(k).zip(self.b[rows].chunks_exact(k))
                        {
                            row[i] = brow[i];
                        }
                        model.predict_rows(&ab, &mut out);
                    }
                }
                out
            })
            .collect();
        let mut mats = vec![Vec::with_capacity(self.n); 2 + k];
        for (&(m, _), r) in tasks.iter().zip(results) {
            mats[m].extend(r);
        }
        let fa = std::mem::take(&mut mats[0]);
        let fb = std::mem::take(&mut mats[1]);
        (fa, fb, mats.into_iter().skip(2).collect())
    }
}

/// A point estimate with its bootstrap interval.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndexEstimate {
    pub value: f64,
    /// Percentile bootstrap interval at the report's confidence level.
    pub low: f64,
    pub high: f64,
    /// Standard deviation of the bootstrap estimates.
    pub sd: f64,
}

impl IndexEstimate {
    fn zero() -> IndexEstimate {
        IndexEstimate {
            value: 0.0,
            low: 0.0,
            high: 0.0,
            sd: 0.0,
        }
    }
    /// Does the interval contain `x`?
    pub fn contains(&self, x: f64) -> bool {
        self.low <= x && x <= self.high
    }
}

/// One factor's indices for one response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorIndices {
    pub factor: String,
    pub first: IndexEstimate,
    pub total: IndexEstimate,
    /// The exact values, when the model is a polynomial and every input is
    /// uniform on its model scale (or fixed).
    pub exact_first: Option<f64>,
    pub exact_total: Option<f64>,
}

/// Sobol indices of one response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolResult {
    pub response: String,
    /// `N`, rows of `A` and of `B`.
    pub base_samples: usize,
    /// Model evaluations used.
    pub evaluations: usize,
    pub bootstrap_resamples: usize,
    pub confidence: f64,
    /// Mean and variance of the response over the inputs (from `A` and `B`).
    pub mean: f64,
    pub variance: f64,
    pub indices: Vec<FactorIndices>,
    /// The exact decomposition, when available (see [`FactorIndices`]).
    pub exact: Option<ExactSobol>,
    /// Set when the indices could not be estimated as usual (e.g. the
    /// response does not vary).
    pub note: Option<String>,
}

/// `(V, S_i, ST_i)` on the rows `rows` (all rows if `None`).
fn estimates(
    fa: &[f64],
    fb: &[f64],
    fab: &[Vec<f64>],
    rows: Option<&[usize]>,
) -> (f64, Vec<f64>, Vec<f64>) {
    let n = rows.map_or(fa.len(), <[usize]>::len);
    let at = |j: usize| rows.map_or(j, |r| r[j]);
    let mut sum = 0.0;
    for j in 0..n {
        sum += fa[at(j)] + fb[at(j)];
    }
    let mean = sum / (2 * n) as f64;
    let mut ss = 0.0;
    for j in 0..n {
        let (a, b) = (fa[at(j)] - mean, fb[at(j)] - mean);
        ss += a * a + b * b;
    }
    let v = ss / (2 * n) as f64;
    let mut s1 = Vec::with_capacity(fab.len());
    let mut st = Vec::with_capacity(fab.len());
    for f in fab {
        if f.is_empty() {
            s1.push(0.0);
            st.push(0.0);
            continue;
        }
        let (mut a1, mut at_) = (0.0, 0.0);
        for j in 0..n {
            let r = at(j);
            a1 += (fb[r] - mean) * (f[r] - fa[r]);
            let d = fa[r] - f[r];
            at_ += d * d;
        }
        s1.push(a1 / n as f64 / v);
        st.push(at_ / (2 * n) as f64 / v);
    }
    (v, s1, st)
}

/// Estimate the indices of `model` on `design`. `names` label the factors;
/// `resamples` bootstrap resamples give intervals at `confidence`; the
/// bootstrap draws from streams `(seed, bootstrap, r)`.
pub fn sobol_indices(
    design: &SaltelliDesign,
    model: &dyn Surrogate,
    response: &str,
    names: &[String],
    resamples: usize,
    confidence: f64,
    seed: u64,
) -> SobolResult {
    let (fa, fb, fab) = design.evaluate(model);
    let n = design.n;
    let evaluations = n * (2 + design.varying.iter().filter(|v| **v).count());
    let pooled: f64 = fa.iter().chain(&fb).sum::<f64>() / (2 * n) as f64;
    let (v, s1, st) = estimates(&fa, &fb, &fab, None);
    let scale = fa.iter().chain(&fb).fold(0.0f64, |m, y| m.max(y.abs()));
    let mut result = SobolResult {
        response: response.to_string(),
        base_samples: n,
        evaluations,
        bootstrap_resamples: resamples,
        confidence,
        mean: pooled,
        variance: v,
        indices: Vec::new(),
        exact: None,
        note: None,
    };
    // Relative test: a "constant" fitted model still wobbles at 1e-16.
    let varies = v.is_finite() && v > 1e-24 * scale.max(1e-300).powi(2);
    if !varies {
        result.note = Some(if v.is_finite() {
            "the response does not vary over the inputs; all indices are 0".into()
        } else {
            "the model returned non-finite values on the inputs; indices not estimated".into()
        });
        result.indices = names
            .iter()
            .map(|f| FactorIndices {
                factor: f.clone(),
                first: IndexEstimate::zero(),
                total: IndexEstimate::zero(),
                exact_first: None,
                exact_total: None,
            })
            .collect();
        return result;
    }

    // Bootstrap: resample r uses stream (seed, bootstrap, r); all factors
    // share a resample's rows, as in SALib.
    let boots: Vec<(Vec<f64>, Vec<f64>)> = (0..resamples)
        .into_par_iter()
        .map(|r| {
            let mut rng = stream(seed, Purpose::SobolBootstrap, r as u64);
            let rows: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
            let (_, s1, st) = estimates(&fa, &fb, &fab, Some(&rows));
            (s1, st)
        })
        .collect();
    let lo_p = 0.5 * (1.0 - confidence);
    let hi_p = 0.5 * (1.0 + confidence);
    let interval = |value: f64, mut draws: Vec<f64>| -> IndexEstimate {
        if draws.is_empty() {
            return IndexEstimate {
                value,
                low: value,
                high: value,
                sd: 0.0,
            };
        }
        let (_, var) = super::stats::mean_var(&draws);
        draws.sort_by(f64::total_cmp);
        IndexEstimate {
            value,
            low: quantile_sorted(&draws, lo_p),
            high: quantile_sorted(&draws, hi_p),
            sd: var.sqrt(),
        }
    };
    result.indices = (0..design.k)
        .map(|i| {
            if !design.varying[i] {
                return FactorIndices {
                    factor: names[i].clone(),
                    first: IndexEstimate::zero(),
                    total: IndexEstimate::zero(),
                    exact_first: None,
                    exact_total: None,
                };
            }
            FactorIndices {
                factor: names[i].clone(),
                first: interval(s1[i], boots.iter().map(|b| b.0[i]).collect()),
                total: interval(st[i], boots.iter().map(|b| b.1[i]).collect()),
                exact_first: None,
                exact_total: None,
            }
        })
        .collect();
    result
}

impl SobolResult {
    /// Attach exact indices (from [`super::exact::exact_indices`]).
    pub fn with_exact(mut self, exact: ExactSobol) -> SobolResult {
        for (i, fi) in self.indices.iter_mut().enumerate() {
            fi.exact_first = exact.first.get(i).copied();
            fi.exact_total = exact.total.get(i).copied();
        }
        self.exact = Some(exact);
        self
    }
}
