//! D-optimal selection from a candidate set: a modified Fedorov exchange
//! (Cook & Nachtsheim 1980, Technometrics 22:315–324) from many random
//! starts, with determinant and inverse kept current by rank-two updates.
//!
//! For a design with information matrix M = X'X, exchanging the run with
//! model row x_i for the candidate x_j multiplies det M by
//!
//! ```text
//! Δ(i, j) = (1 − d_i)(1 + d_j) + d_ij²,   d_ij = x_i' M⁻¹ x_j,  d_i = d_ii,
//! ```
//!
//! so one sweep over the candidates costs one matrix–vector product
//! (N × p), and an accepted exchange updates M⁻¹ and every d_j in
//! O(N p + p²) through the Woodbury identity. Each run in turn is exchanged
//! for its best candidate until a whole pass improves nothing.

use super::linalg::{GrowingBasis, cholesky, dot, gram, inverse_from_cholesky, log_det_from_cholesky, mat_vec};
use super::rng::stream;
use rand::seq::SliceRandom;
use rayon::prelude::*;

/// An exchange problem: model rows of the candidates, model rows that must
/// stay (kept runs and centre points), and how many runs to choose.
pub struct Exchange<'a> {
    /// Candidate model rows, row-major N × p.
    pub candidates: &'a [f64],
    /// Fixed model rows, row-major m × p.
    pub fixed: &'a [f64],
    pub p: usize,
    /// Runs chosen from the candidates (each candidate at most once).
    pub n_free: usize,
}

/// The best design found.
#[derive(Clone, Debug)]
pub struct Exchanged {
    /// Indices of the chosen candidates, in candidate order.
    pub chosen: Vec<usize>,
    /// Natural log of det(X'X) of the whole design (fixed rows included).
    pub log_det: f64,
    /// The start that found it.
    pub best_start: usize,
    /// How many starts ended within 1e-6 (relative) of the best.
    pub starts_at_best: usize,
    /// How many starts ended with a non-singular design.
    pub starts_ok: usize,
}

/// An accepted exchange must raise det by more than this factor; smaller
/// gains are rounding noise and would keep a pass from ending.
const MIN_GAIN: f64 = 1e-9;
/// Safety bound on passes of one start (passes typically number 3–8).
const MAX_PASSES: usize = 200;

impl Exchange<'_> {
    fn n_cand(&self) -> usize {
        self.candidates.len() / self.p
    }
    fn row(&self, j: usize) -> &[f64] {
        &self.candidates[j * self.p..(j + 1) * self.p]
    }
    fn fixed_rows(&self) -> impl Iterator<Item = &[f64]> {
        self.fixed.chunks_exact(self.p)
    }

    /// Run `starts` starts in parallel; each is seeded from (seed, start),
    /// and the best is chosen with ties going to the lower start, so the
    /// result does not depend on the number of threads.
    pub fn best_of(&self, starts: usize, seed: u64) -> Option<Exchanged> {
        let results: Vec<Option<(f64, Vec<usize>)>> = (0..starts.max(1))
            .into_par_iter()
            .map(|s| self.one_start(seed, s as u64))
            .collect();
        let starts_ok = results.iter().filter(|r| r.is_some()).count();
        let mut best: Option<(usize, f64, Vec<usize>)> = None;
        for (s, r) in results.iter().enumerate() {
            if let Some((ld, chosen)) = r
                && best.as_ref().is_none_or(|b| *ld > b.1)
            {
                best = Some((s, *ld, chosen.clone()));
            }
        }
        let (best_start, log_det, mut chosen) = best?;
        let starts_at_best = results
            .iter()
            .flatten()
            .filter(|(ld, _)| *ld >= log_det - 1e-6 * log_det.abs().max(1.0))
            .count();
        chosen.sort_unstable();
        Some(Exchanged {
            chosen,
            log_det,
            best_start,
            starts_at_best,
            starts_ok,
        })
    }

    /// The exact log det of fixed rows plus the chosen candidates, or
    /// `None` when singular.
    pub fn log_det_of(&self, chosen: &[usize]) -> Option<f64> {
        let m = gram(
            self.fixed_rows().chain(chosen.iter().map(|&j| self.row(j))),
            self.p,
        );
        cholesky(&m, self.p).map(|l| log_det_from_cholesky(&l, self.p))
    }

    /// A random non-singular start: candidates in random order, each taken
    /// while it raises the rank, then the next ones in that order until
    /// there are `n_free`. (A start taken in the candidates' own order can be
    /// singular, e.g. the first runs of a factorial in natural order.)
    fn random_start(&self, rng: &mut rand_pcg::Pcg64Mcg) -> Option<Vec<usize>> {
        let n = self.n_cand();
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(rng);
        let mut basis = GrowingBasis::new();
        for r in self.fixed_rows() {
            basis.try_add(r);
        }
        let mut taken = vec![false; n];
        let mut chosen = Vec::with_capacity(self.n_free);
        for &j in &order {
            if basis.rank() == self.p || chosen.len() == self.n_free {
                break;
            }
            if basis.try_add(self.row(j)) {
                taken[j] = true;
                chosen.push(j);
            }
        }
        if basis.rank() < self.p {
            return None;
        }
        for &j in &order {
            if chosen.len() == self.n_free {
                break;
            }
            if !taken[j] {
                taken[j] = true;
                chosen.push(j);
            }
        }
        Some(chosen)
    }

    /// One start: a random non-singular design improved by exchanges.
    fn one_start(&self, seed: u64, start: u64) -> Option<(f64, Vec<usize>)> {
        let mut rng = stream(seed, start);
        let mut chosen = self.random_start(&mut rng)?;
        let p = self.p;
        let n_cand = self.n_cand();
        let mut in_design = vec![false; n_cand];
        for &j in &chosen {
            in_design[j] = true;
        }
        let mut d = vec![0.0; n_cand];
        let mut dij = vec![0.0; n_cand];
        let mut alpha = vec![0.0; n_cand];
        let mut v = vec![0.0; p];
        let mut a = vec![0.0; p];
        let mut slots: Vec<usize> = (0..chosen.len()).collect();
        let mut minv;
        for _ in 0..MAX_PASSES {
            // Refresh M⁻¹ and the variances d_j from scratch each pass, so
            // rounding from the rank-two updates cannot accumulate.
            let m = gram(
                self.fixed_rows().chain(chosen.iter().map(|&j| self.row(j))),
                p,
            );
            let l = cholesky(&m, p)?;
            minv = inverse_from_cholesky(&l, p);
            for (j, dj) in d.iter_mut().enumerate() {
                mat_vec(&minv, self.row(j), &mut v);
                *dj = dot(self.row(j), &v);
            }
            let mut improved = false;
            slots.shuffle(&mut rng);
            for &s in &slots {
                let i = chosen[s];
                let xi = self.row(i);
                mat_vec(&minv, xi, &mut v);
                let di = dot(xi, &v);
                let mut best = (1.0 + MIN_GAIN, usize::MAX);
                for j in 0..n_cand {
                    let dj_i = dot(self.row(j), &v);
                    dij[j] = dj_i;
                    if in_design[j] {
                        continue;
                    }
                    let ratio = (1.0 - di) * (1.0 + d[j]) + dj_i * dj_i;
                    if ratio > best.0 {
                        best = (ratio, j);
                    }
                }
                let (ratio, jstar) = best;
                if jstar == usize::MAX {
                    continue;
                }
                // Woodbury for M + x_j x_j' − x_i x_i':
                // M⁻¹ ← M⁻¹ − A K⁻¹ A', A = [M⁻¹x_j, M⁻¹x_i],
                // K = [[1 + d_j, d_ij], [d_ij, d_i − 1]], det K = −ratio.
                let xj = self.row(jstar);
                mat_vec(&minv, xj, &mut a);
                let (dj, dji) = (d[jstar], dij[jstar]);
                let det_k = (1.0 + dj) * (di - 1.0) - dji * dji;
                let (k00, k01, k11) = ((di - 1.0) / det_k, -dji / det_k, (1.0 + dj) / det_k);
                for r in 0..p {
                    for c in 0..p {
                        minv[r * p + c] -= k00 * a[r] * a[c]
                            + k01 * (a[r] * v[c] + v[r] * a[c])
                            + k11 * v[r] * v[c];
                    }
                }
                for (l, al) in alpha.iter_mut().enumerate() {
                    *al = dot(self.row(l), &a);
                }
                for l in 0..n_cand {
                    let (al, bl) = (alpha[l], dij[l]);
                    d[l] -= k00 * al * al + 2.0 * k01 * al * bl + k11 * bl * bl;
                }
                debug_assert!(ratio > 1.0);
                in_design[i] = false;
                in_design[jstar] = true;
                chosen[s] = jstar;
                improved = true;
            }
            if !improved {
                break;
            }
        }
        let ld = self.log_det_of(&chosen)?;
        Some((ld, chosen))
    }
}
