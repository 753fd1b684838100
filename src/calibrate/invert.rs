//! Inverting the surrogates: many space-filling starts, a bounded local
//! search from each, a polish, then the minima clustered into distinct
//! solutions and ranked.
//!
//! Bounds. argmin's Nelder–Mead is unconstrained (CRATES.md), so each free
//! factor's coded value u ∈ [−1, 1] is written u = sin(v) with v unbounded:
//! every v is a feasible point, and a bound is reached exactly (v = ±π/2)
//! rather than only approached, as it would be with a logistic map. This
//! matters for unreachable targets, whose nearest point usually sits on a
//! bound. (The same transform is MINUIT's for bounded parameters.)
//!
//! Starts: a Latin hypercube over the free factors (one stratum per start and
//! factor), drawn from a generator seeded by the study seed, so the starts and
//! hence the answers are the same on every machine and for any thread count
//! (the starts are solved in parallel and collected in order).
//!
//! Polish: Nelder–Mead stalls on long valleys; restarting it from its best
//! vertex with a small fresh simplex and a tight tolerance (a standard
//! remedy, e.g. Numerical Recipes §10.5) takes the minimum to near machine
//! precision in the cost.
//!
//! Distinct solutions: minima closer than `CLUSTER_RADIUS` (Euclidean, coded
//! units, where each factor's range has width 2) are the same solution; the
//! best member represents it.

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rand::RngExt;
use rayon::prelude::*;

use crate::fit::bootstrap::resample_rng;

/// Minima closer than this in coded units (range width 2) are one solution.
pub const CLUSTER_RADIUS: f64 = 0.05;
/// First search: initial simplex edge in v (radians) and iteration cap.
const SEARCH_STEP: f64 = 0.3;
const SEARCH_ITERS: u64 = 400;
const SEARCH_SD_TOL: f64 = 1e-12;
/// Polish: small fresh simplex, tight tolerance.
const POLISH_STEP: f64 = 0.02;
const POLISH_ITERS: u64 = 400;
const POLISH_SD_TOL: f64 = 1e-16;
/// Stream of the start generator (kept apart from the bootstrap's streams).
const START_STREAM: u64 = 0xCA11_B8A7;

/// The objective seen by argmin: a function of v with u = sin(v).
struct SineMapped<'a, F> {
    f: &'a F,
}

impl<F: Fn(&[f64]) -> f64> CostFunction for SineMapped<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, v: &Self::Param) -> Result<f64, Error> {
        let u: Vec<f64> = v.iter().map(|x| x.sin()).collect();
        Ok((self.f)(&u))
    }
}

fn nelder_mead<F: Fn(&[f64]) -> f64>(
    f: &F,
    v0: &[f64],
    step: f64,
    sd_tol: f64,
    iters: u64,
) -> Result<(Vec<f64>, f64), Error> {
    let mut simplex = vec![v0.to_vec()];
    for i in 0..v0.len() {
        let mut v = v0.to_vec();
        // Step towards the interior so a start on a bound moves inwards.
        v[i] += if v0[i] > 0.0 { -step } else { step };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(sd_tol)?;
    let res = Executor::new(SineMapped { f }, solver)
        .configure(|s| s.max_iters(iters))
        .run()?;
    let state = res.state();
    let best = state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| v0.to_vec());
    Ok((best, state.get_best_cost()))
}

/// A local minimum found from one start (coded free-factor values).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalMinimum {
    pub coded: Vec<f64>,
    pub objective: f64,
}

/// Local search from coded `start`, then the polish. The result is always
/// inside the bounds (it is a sine).
pub fn local_minimum<F: Fn(&[f64]) -> f64>(f: &F, start: &[f64]) -> Result<LocalMinimum, Error> {
    let v0: Vec<f64> = start.iter().map(|u| u.clamp(-1.0, 1.0).asin()).collect();
    let (v1, _) = nelder_mead(f, &v0, SEARCH_STEP, SEARCH_SD_TOL, SEARCH_ITERS)?;
    let (v2, c2) = nelder_mead(f, &v1, POLISH_STEP, POLISH_SD_TOL, POLISH_ITERS)?;
    Ok(LocalMinimum {
        coded: v2.iter().map(|v| v.sin()).collect(),
        objective: c2,
    })
}

/// A Latin hypercube of `n` points in [−1, 1]^dim, seeded.
pub fn latin_hypercube(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = resample_rng(seed, START_STREAM);
    let mut pts = vec![vec![0.0; dim]; n];
    for d in 0..dim {
        // Fisher–Yates permutation of the strata.
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            perm.swap(i, j);
        }
        for (i, p) in pts.iter_mut().enumerate() {
            let jitter: f64 = rng.random();
            p[d] = -1.0 + 2.0 * (perm[i] as f64 + jitter) / n as f64;
        }
    }
    pts
}

/// A distinct solution: the best of the minima that fell together.
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    pub coded: Vec<f64>,
    pub objective: f64,
    /// How many starts ended here.
    pub starts: usize,
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Group minima within `radius` of a better one; ranked best first.
pub fn cluster(mut minima: Vec<LocalMinimum>, radius: f64) -> Vec<Cluster> {
    minima.sort_by(|a, b| a.objective.total_cmp(&b.objective));
    let mut out: Vec<Cluster> = Vec::new();
    for m in minima {
        match out
            .iter_mut()
            .find(|c| distance(&c.coded, &m.coded) < radius)
        {
            Some(c) => c.starts += 1,
            None => out.push(Cluster {
                coded: m.coded,
                objective: m.objective,
                starts: 1,
            }),
        }
    }
    out
}

/// Minimise `f` over [−1, 1]^dim from `starts` Latin-hypercube starts (the
/// centre of the box is always one of them) and return the distinct minima,
/// best first.
pub fn multistart<F: Fn(&[f64]) -> f64 + Sync>(
    f: &F,
    dim: usize,
    starts: usize,
    seed: u64,
) -> Result<Vec<Cluster>, Error> {
    let mut pts = vec![vec![0.0; dim]];
    if starts > 1 {
        pts.extend(latin_hypercube(starts - 1, dim, seed));
    }
    let minima: Vec<LocalMinimum> = pts
        .par_iter()
        .map(|p| local_minimum(f, p))
        .collect::<Result<_, _>>()?;
    Ok(cluster(minima, CLUSTER_RADIUS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_fills_every_stratum() {
        let n = 16;
        let pts = latin_hypercube(n, 3, 7);
        for d in 0..3 {
            let mut hit = vec![false; n];
            for p in &pts {
                assert!((-1.0..=1.0).contains(&p[d]));
                hit[((p[d] + 1.0) / 2.0 * n as f64).floor() as usize] = true;
            }
            assert!(hit.iter().all(|h| *h), "dimension {d}: {hit:?}");
        }
    }

    #[test]
    fn bounded_minimum_lands_on_the_bound() {
        // Unconstrained minimum at u = 2, outside the box: the answer is 1.
        let f = |u: &[f64]| (u[0] - 2.0).powi(2) + (u[1] + 0.5).powi(2);
        let m = local_minimum(&f, &[0.0, 0.0]).unwrap();
        assert!((m.coded[0] - 1.0).abs() < 1e-6, "{m:?}");
        assert!((m.coded[1] + 0.5).abs() < 1e-6, "{m:?}");
        assert!((m.objective - 1.0).abs() < 1e-10);
    }

    #[test]
    fn clustering_merges_near_minima() {
        let ms = vec![
            LocalMinimum {
                coded: vec![0.5],
                objective: 1e-9,
            },
            LocalMinimum {
                coded: vec![0.51],
                objective: 1e-12,
            },
            LocalMinimum {
                coded: vec![-0.5],
                objective: 1e-10,
            },
        ];
        let c = cluster(ms, CLUSTER_RADIUS);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].coded, vec![0.51]);
        assert_eq!(c[0].starts, 2);
        assert_eq!(c[1].coded, vec![-0.5]);
    }
}
