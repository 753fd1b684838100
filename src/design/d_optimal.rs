//! D-optimal selection from a candidate set: a modified Fedorov exchange
//! (Cook & Nachtsheim 1980, Technometrics 22:315–324) from many random
//! starts, with determinant and inverse kept current by rank-one and
//! rank-two updates.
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
//!
//! A start is a random non-singular core (candidates in random order, each
//! taken while it raises the rank) completed greedily: the candidate of
//! largest prediction variance d_j is added until there are n runs (the
//! sequential D-optimal construction of Wynn 1970, which starts the exchange
//! close to a good design, so it needs few passes).

use super::linalg::{
    GrowingBasis, cholesky, dot, gram, inverse_from_cholesky, log_det_from_cholesky,
};
use super::rng::stream;
use rand::RngExt;
use rand::seq::SliceRandom;
use rayon::prelude::*;

/// How a start is completed after its random non-singular core.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fill {
    /// Further candidates in the same random order.
    Random,
    /// The candidate of largest prediction variance, one at a time.
    Greedy,
}

/// An exchange problem: model rows of the candidates, model rows that must
/// stay (kept runs and centre points), and how many runs to choose.
pub struct Exchange {
    p: usize,
    n_cand: usize,
    /// Candidate model rows, row-major N × p.
    rows: Vec<f64>,
    /// The same, column-major (p × N): a sweep over all candidates is then p
    /// contiguous `y += a x` passes, which the compiler vectorises.
    cols: Vec<f64>,
    /// Fixed model rows, row-major m × p.
    fixed: Vec<f64>,
    /// Runs chosen from the candidates (each candidate at most once).
    pub n_free: usize,
    pub fill: Fill,
    /// How many of the best distinct start designs are polished.
    pub polish_chains: usize,
    /// Rounds of iterated local search per polished design.
    pub polish_rounds: usize,
    /// Runs replaced at random in each round.
    pub kick: usize,
}

/// The best design found.
#[derive(Clone, Debug)]
pub struct Exchanged {
    /// Indices of the chosen candidates, in candidate order.
    pub chosen: Vec<usize>,
    /// Natural log of det(X'X) of the whole design (fixed rows included).
    pub log_det: f64,
    /// The start whose design, polished, gave it.
    pub best_start: usize,
    /// How many starts ended within 1e-6 (relative) of the best start
    /// (before polishing).
    pub starts_at_best: usize,
    /// How many starts ended with a non-singular design.
    pub starts_ok: usize,
}

/// An accepted exchange must raise det by more than this factor; smaller
/// gains are rounding noise and would keep a pass from ending.
const MIN_GAIN: f64 = 1e-9;
/// Defaults of the polishing phase (tuned on the published sizes: see
/// `explore_starts` in tests/design_d_optimal.rs).
const POLISH_CHAINS: usize = 4;
const POLISH_ROUNDS: usize = 30;
const KICK: usize = 4;
/// Passes between exact recomputations of M⁻¹ and d.
const REFRESH_EVERY: usize = 4;
/// Safety bound on passes of one start (passes typically number 3–8).
const MAX_PASSES: usize = 200;

/// A design under exchange: the chosen candidates, M⁻¹ and the prediction
/// variance d_j = x_j' M⁻¹ x_j of every candidate.
struct State {
    chosen: Vec<usize>,
    in_design: Vec<bool>,
    minv: Vec<f64>,
    d: Vec<f64>,
}

/// Scratch vectors of one start.
struct Scratch {
    v: Vec<f64>,
    a: Vec<f64>,
    dij: Vec<f64>,
    alpha: Vec<f64>,
}

impl Exchange {
    /// `candidates` and `fixed` are model rows (one value per term).
    pub fn new(candidates: &[Vec<f64>], fixed: &[Vec<f64>], p: usize, n_free: usize) -> Self {
        let n_cand = candidates.len();
        let rows: Vec<f64> = candidates.concat();
        let mut cols = vec![0.0; p * n_cand];
        for (j, r) in candidates.iter().enumerate() {
            for (c, &x) in r.iter().enumerate() {
                cols[c * n_cand + j] = x;
            }
        }
        Exchange {
            p,
            n_cand,
            rows,
            cols,
            fixed: fixed.concat(),
            n_free,
            fill: Fill::Greedy,
            polish_chains: POLISH_CHAINS,
            polish_rounds: POLISH_ROUNDS,
            kick: KICK,
        }
    }

    fn row(&self, j: usize) -> &[f64] {
        &self.rows[j * self.p..(j + 1) * self.p]
    }
    fn fixed_rows(&self) -> impl Iterator<Item = &[f64]> {
        self.fixed.chunks_exact(self.p)
    }

    /// out_j = x_j · v for every candidate j.
    fn sweep(&self, v: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (c, &vc) in v.iter().enumerate() {
            if vc == 0.0 {
                continue;
            }
            let col = &self.cols[c * self.n_cand..(c + 1) * self.n_cand];
            for (o, &x) in out.iter_mut().zip(col) {
                *o += vc * x;
            }
        }
    }

    /// Run `starts` starts in parallel; each is seeded from (seed, start),
    /// and the best is chosen with ties going to the lower start, so the
    /// result does not depend on the number of threads.
    pub fn best_of(&self, starts: usize, seed: u64) -> Option<Exchanged> {
        let results = self.all_starts(starts, seed);
        let starts_ok = results.iter().filter(|r| r.is_some()).count();
        // Rank the starts (log det down, then start index up) and polish the
        // best few distinct designs.
        let mut ranked: Vec<(usize, f64, Vec<usize>)> = results
            .iter()
            .enumerate()
            .filter_map(|(s, r)| {
                r.as_ref().map(|(ld, c)| {
                    let mut c = c.clone();
                    c.sort_unstable();
                    (s, *ld, c)
                })
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let phase1_best = ranked.first()?.1;
        let starts_at_best = ranked
            .iter()
            .filter(|r| r.1 >= phase1_best - 1e-6 * phase1_best.abs().max(1.0))
            .count();
        let mut seeds: Vec<(usize, f64, Vec<usize>)> = Vec::new();
        for r in ranked {
            if seeds.len() == self.polish_chains {
                break;
            }
            if !seeds.iter().any(|s| s.2 == r.2) {
                seeds.push(r);
            }
        }
        let polished: Vec<(usize, (f64, Vec<usize>))> = seeds
            .into_par_iter()
            .enumerate()
            .map(|(chain, (s, ld, c))| (s, self.polish(seed, chain as u64, (ld, c))))
            .collect();
        let mut best: Option<(usize, f64, Vec<usize>)> = None;
        for (s, (ld, c)) in polished {
            if best.as_ref().is_none_or(|b| ld > b.1) {
                best = Some((s, ld, c));
            }
        }
        let (best_start, log_det, mut chosen) = best?;
        chosen.sort_unstable();
        Some(Exchanged {
            chosen,
            log_det,
            best_start,
            starts_at_best,
            starts_ok,
        })
    }

    /// The outcome of every start (log det and chosen candidates), in start
    /// order; `None` where a start found no non-singular design.
    pub fn all_starts(&self, starts: usize, seed: u64) -> Vec<Option<(f64, Vec<usize>)>> {
        (0..starts.max(1))
            .into_par_iter()
            .map(|s| self.one_start(seed, s as u64))
            .collect()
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

    /// A random non-singular core: candidates in random order, each taken
    /// while it raises the rank. (A start taken in the candidates' own order
    /// can be singular, e.g. the first runs of a factorial in natural order.)
    /// With `Fill::Random` it is completed with the next candidates in that
    /// order.
    fn random_core(&self, rng: &mut rand_pcg::Pcg64Mcg) -> Option<Vec<usize>> {
        let mut order: Vec<usize> = (0..self.n_cand).collect();
        order.shuffle(rng);
        let mut basis = GrowingBasis::new();
        for r in self.fixed_rows() {
            basis.try_add(r);
        }
        let mut taken = vec![false; self.n_cand];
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
        if self.fill == Fill::Random {
            for &j in &order {
                if chosen.len() == self.n_free {
                    break;
                }
                if !taken[j] {
                    taken[j] = true;
                    chosen.push(j);
                }
            }
        }
        Some(chosen)
    }

    /// M⁻¹ and every d_j recomputed from the chosen runs; `None` if singular.
    fn refresh(&self, st: &mut State, sc: &mut Scratch) -> Option<()> {
        let p = self.p;
        let m = gram(
            self.fixed_rows()
                .chain(st.chosen.iter().map(|&j| self.row(j))),
            p,
        );
        let l = cholesky(&m, p)?;
        st.minv = inverse_from_cholesky(&l, p);
        // d_j = Σ_r x_jr (M⁻¹ x_j)_r, one row of M⁻¹ at a time over all j.
        st.d.fill(0.0);
        for r in 0..p {
            self.sweep(&st.minv[r * p..(r + 1) * p], &mut sc.alpha);
            let col = &self.cols[r * self.n_cand..(r + 1) * self.n_cand];
            for ((d, &g), &x) in st.d.iter_mut().zip(&sc.alpha).zip(col) {
                *d += g * x;
            }
        }
        Some(())
    }

    /// Add candidates of largest d_j (Sherman–Morrison: M⁻¹ and d_l lose
    /// (x_l' M⁻¹ x_j)² / (1 + d_j)) until there are `n_free` runs.
    fn greedy_fill(&self, st: &mut State, sc: &mut Scratch) {
        let p = self.p;
        while st.chosen.len() < self.n_free {
            let mut best = (f64::NEG_INFINITY, usize::MAX);
            for (j, &dj) in st.d.iter().enumerate() {
                if !st.in_design[j] && dj > best.0 {
                    best = (dj, j);
                }
            }
            let (dj, j) = best;
            if j == usize::MAX {
                return;
            }
            mul_sym(&st.minv, self.row(j), &mut sc.a);
            let s = 1.0 / (1.0 + dj);
            for r in 0..p {
                for c in 0..p {
                    st.minv[r * p + c] -= s * sc.a[r] * sc.a[c];
                }
            }
            self.sweep(&sc.a, &mut sc.alpha);
            for (d, &al) in st.d.iter_mut().zip(&sc.alpha) {
                *d -= s * al * al;
            }
            st.in_design[j] = true;
            st.chosen.push(j);
        }
    }

    /// One pass of the modified Fedorov exchange over the runs in random
    /// order; returns whether any exchange was made.
    fn pass(&self, st: &mut State, sc: &mut Scratch, rng: &mut rand_pcg::Pcg64Mcg) -> bool {
        let p = self.p;
        let mut slots: Vec<usize> = (0..st.chosen.len()).collect();
        slots.shuffle(rng);
        let mut improved = false;
        for &s in &slots {
            let i = st.chosen[s];
            mul_sym(&st.minv, self.row(i), &mut sc.v);
            let di = st.d[i];
            // Cauchy–Schwarz gives d_ij² ≤ d_i d_j, so Δ(i, j) ≤ 1 − d_i + d_j:
            // only candidates with d_j above d_i + (best − 1) can win, and
            // d_ij is computed for those alone.
            let mut best = (1.0 + MIN_GAIN, usize::MAX);
            let one_minus_di = 1.0 - di;
            for (j, &dj) in st.d.iter().enumerate() {
                if one_minus_di + dj <= best.0 || st.in_design[j] {
                    continue;
                }
                let dji = dot(self.row(j), &sc.v);
                let ratio = one_minus_di * (1.0 + dj) + dji * dji;
                if ratio > best.0 {
                    best = (ratio, j);
                }
            }
            let (_, jstar) = best;
            if jstar == usize::MAX {
                continue;
            }
            // Woodbury for M + x_j x_j' − x_i x_i':
            // M⁻¹ ← M⁻¹ − A K⁻¹ A', A = [M⁻¹x_j, M⁻¹x_i],
            // K = [[1 + d_j, d_ij], [d_ij, d_i − 1]], det K = −Δ.
            self.sweep(&sc.v, &mut sc.dij);
            mul_sym(&st.minv, self.row(jstar), &mut sc.a);
            let (dj, dji) = (st.d[jstar], sc.dij[jstar]);
            let det_k = (1.0 + dj) * (di - 1.0) - dji * dji;
            let (k00, k01, k11) = ((di - 1.0) / det_k, -dji / det_k, (1.0 + dj) / det_k);
            let (a, v) = (&sc.a, &sc.v);
            for r in 0..p {
                for c in 0..p {
                    st.minv[r * p + c] -=
                        k00 * a[r] * a[c] + k01 * (a[r] * v[c] + v[r] * a[c]) + k11 * v[r] * v[c];
                }
            }
            self.sweep(&sc.a, &mut sc.alpha);
            for ((d, &al), &bl) in st.d.iter_mut().zip(&sc.alpha).zip(&sc.dij) {
                *d -= k00 * al * al + 2.0 * k01 * al * bl + k11 * bl * bl;
            }
            st.in_design[i] = false;
            st.in_design[jstar] = true;
            st.chosen[s] = jstar;
            improved = true;
        }
        improved
    }

    fn state(&self, chosen: Vec<usize>) -> (State, Scratch) {
        let mut in_design = vec![false; self.n_cand];
        for &j in &chosen {
            in_design[j] = true;
        }
        let st = State {
            chosen,
            in_design,
            minv: Vec::new(),
            d: vec![0.0; self.n_cand],
        };
        let sc = Scratch {
            v: vec![0.0; self.p],
            a: vec![0.0; self.p],
            dij: vec![0.0; self.n_cand],
            alpha: vec![0.0; self.n_cand],
        };
        (st, sc)
    }

    /// Exchange passes until one improves nothing; `None` if singular.
    fn local_opt(
        &self,
        st: &mut State,
        sc: &mut Scratch,
        rng: &mut rand_pcg::Pcg64Mcg,
    ) -> Option<f64> {
        for pass in 0..MAX_PASSES {
            // Refresh M⁻¹ and d from scratch every few passes so rounding
            // from the updates cannot accumulate.
            if pass > 0 && pass % REFRESH_EVERY == 0 {
                self.refresh(st, sc)?;
            }
            if !self.pass(st, sc, rng) {
                break;
            }
        }
        self.log_det_of(&st.chosen)
    }

    /// One start: a random non-singular core, completed, then exchanged
    /// until a pass improves nothing.
    fn one_start(&self, seed: u64, start: u64) -> Option<(f64, Vec<usize>)> {
        let mut rng = stream(seed, start);
        let chosen = self.random_core(&mut rng)?;
        let (mut st, mut sc) = self.state(chosen);
        self.refresh(&mut st, &mut sc)?;
        self.greedy_fill(&mut st, &mut sc);
        let ld = self.local_opt(&mut st, &mut sc, &mut rng)?;
        Some((ld, st.chosen))
    }

    /// Iterated local search from a good design: replace `kick` random runs
    /// by random candidates outside the design, exchange to a local optimum,
    /// keep the result if det rose. Kicked designs sit near the optimum, so
    /// they converge in fewer passes than fresh starts and explore the
    /// neighbourhood of the best optima rather than the whole space.
    fn polish(&self, seed: u64, chain: u64, mut best: (f64, Vec<usize>)) -> (f64, Vec<usize>) {
        let outside = self.n_cand - best.1.len();
        if outside == 0 || best.1.is_empty() {
            return best;
        }
        let kick = self.kick.min(outside).min(best.1.len());
        // Streams above 2^32 never collide with the starts' streams.
        let mut rng = stream(seed, (1u64 << 32) + chain);
        for _ in 0..self.polish_rounds {
            let mut trial = best.1.clone();
            let mut in_design = vec![false; self.n_cand];
            for &j in &trial {
                in_design[j] = true;
            }
            for _ in 0..kick {
                let s = rng.random_range(0..trial.len());
                let mut j = rng.random_range(0..self.n_cand);
                while in_design[j] {
                    j = rng.random_range(0..self.n_cand);
                }
                in_design[trial[s]] = false;
                in_design[j] = true;
                trial[s] = j;
            }
            let (mut st, mut sc) = self.state(trial);
            if self.refresh(&mut st, &mut sc).is_none() {
                continue;
            }
            if let Some(ld) = self.local_opt(&mut st, &mut sc, &mut rng)
                && ld > best.0 + 1e-12 * best.0.abs().max(1.0)
            {
                best = (ld, st.chosen);
            }
        }
        best
    }
}

/// y = M x for a symmetric row-major p × p matrix.
#[inline]
fn mul_sym(m: &[f64], x: &[f64], y: &mut [f64]) {
    let p = x.len();
    y.fill(0.0);
    // Column by column (M symmetric: row c is column c), vectorisable.
    for (c, &xc) in x.iter().enumerate() {
        if xc == 0.0 {
            continue;
        }
        for (yr, &m_rc) in y.iter_mut().zip(&m[c * p..(c + 1) * p]) {
            *yr += m_rc * xc;
        }
    }
}
