//! Latin hypercube: `n` runs, one in each of `n` equal strata of every
//! factor, optimised for space filling by column-wise element exchanges
//! (the enhanced stochastic evolutionary algorithm of Jin, Chen & Sudjianto,
//! 2005, J. Stat. Plan. Inference 134:268–287) with O(n) criterion updates.
//!
//! Points sit at the centres of their strata: (k + ½)/n in the unit cube.

use super::rng::stream;
use super::spec::LhsCriterion;
use rand::RngExt;
use rand::seq::SliceRandom;
use rayon::prelude::*;

/// The optimised hypercube, in the unit cube, with its final criterion value.
pub struct Hypercube {
    /// `points[i][k]`: run i, factor k, in [0, 1].
    pub points: Vec<Vec<f64>>,
    /// The optimised criterion: CD² or the φ_p value.
    pub value: f64,
    /// Which chain gave the best value.
    pub best_start: usize,
}

/// A criterion that can be updated in O(n) when two runs exchange their
/// values in one column.
trait SwapCriterion {
    fn value(&self) -> f64;
    /// A quantity that orders exchanges as their change of value does (and
    /// is cheaper to compute): runs `i` and `j` exchanging column `k`.
    fn key(&self, cols: &[Vec<f64>], k: usize, i: usize, j: usize) -> f64;
    /// The change of value of an exchange whose key is `key`.
    fn delta_of_key(&self, key: f64) -> f64;
    /// Change of the value if runs `i` and `j` exchange column `k`.
    fn delta(&self, cols: &[Vec<f64>], k: usize, i: usize, j: usize) -> f64 {
        self.delta_of_key(self.key(cols, k, i, j))
    }
    /// Make that exchange (in `cols` too).
    fn apply(&mut self, cols: &mut [Vec<f64>], k: usize, i: usize, j: usize);
}

/// Squared centred L2 discrepancy, kept as its sums:
/// CD² = (13/12)^d − (2/n) Σ_i g_i + (1/n²) Σ_i Σ_l h_il.
struct Cd {
    n: usize,
    d: usize,
    g: Vec<f64>,
    h: Vec<f64>,
    sum_g: f64,
    sum_h: f64,
}

#[inline]
fn cd_t(u: f64) -> f64 {
    let z = (u - 0.5).abs();
    1.0 + 0.5 * z - 0.5 * z * z
}

#[inline]
fn cd_c(u: f64, v: f64) -> f64 {
    1.0 + 0.5 * (u - 0.5).abs() + 0.5 * (v - 0.5).abs() - 0.5 * (u - v).abs()
}

impl Cd {
    fn new(cols: &[Vec<f64>]) -> Self {
        let d = cols.len();
        let n = cols[0].len();
        let mut g = vec![1.0; n];
        let mut h = vec![1.0; n * n];
        for col in cols {
            for i in 0..n {
                g[i] *= cd_t(col[i]);
                for l in 0..n {
                    h[i * n + l] *= cd_c(col[i], col[l]);
                }
            }
        }
        let mut s = Cd {
            n,
            d,
            g,
            h,
            sum_g: 0.0,
            sum_h: 0.0,
        };
        s.resum();
        s
    }
    fn resum(&mut self) {
        self.sum_g = self.g.iter().sum();
        self.sum_h = self.h.iter().sum();
    }
    /// Changes of Σg and Σh for the exchange.
    fn parts(&self, col: &[f64], i: usize, j: usize) -> (f64, f64) {
        let n = self.n;
        let (a, b) = (col[i], col[j]);
        if a == b {
            return (0.0, 0.0);
        }
        let (ta, tb) = (cd_t(a), cd_t(b));
        let dg = self.g[i] * (tb / ta - 1.0) + self.g[j] * (ta / tb - 1.0);
        let mut off = 0.0;
        for (l, &xl) in col.iter().enumerate() {
            if l == i || l == j {
                continue;
            }
            let (ca, cb) = (cd_c(a, xl), cd_c(b, xl));
            off += self.h[i * n + l] * (cb / ca - 1.0) + self.h[j * n + l] * (ca / cb - 1.0);
        }
        let (da, db) = (1.0 + (a - 0.5).abs(), 1.0 + (b - 0.5).abs());
        let diag = self.h[i * n + i] * (db / da - 1.0) + self.h[j * n + j] * (da / db - 1.0);
        (dg, 2.0 * off + diag)
    }
}

impl SwapCriterion for Cd {
    fn value(&self) -> f64 {
        let nf = self.n as f64;
        (13.0f64 / 12.0).powi(self.d as i32) - 2.0 / nf * self.sum_g + self.sum_h / (nf * nf)
    }
    fn key(&self, cols: &[Vec<f64>], k: usize, i: usize, j: usize) -> f64 {
        let nf = self.n as f64;
        let (dg, dh) = self.parts(&cols[k], i, j);
        -2.0 / nf * dg + dh / (nf * nf)
    }
    fn delta_of_key(&self, key: f64) -> f64 {
        key
    }
    fn apply(&mut self, cols: &mut [Vec<f64>], k: usize, i: usize, j: usize) {
        let n = self.n;
        let col = &mut cols[k];
        let (a, b) = (col[i], col[j]);
        if a == b {
            return;
        }
        let (dg, dh) = self.parts(col, i, j);
        let (ta, tb) = (cd_t(a), cd_t(b));
        self.g[i] *= tb / ta;
        self.g[j] *= ta / tb;
        for (l, &xl) in col.iter().enumerate() {
            if l == i || l == j {
                continue;
            }
            let (ca, cb) = (cd_c(a, xl), cd_c(b, xl));
            self.h[i * n + l] *= cb / ca;
            self.h[l * n + i] = self.h[i * n + l];
            self.h[j * n + l] *= ca / cb;
            self.h[l * n + j] = self.h[j * n + l];
        }
        let (da, db) = (1.0 + (a - 0.5).abs(), 1.0 + (b - 0.5).abs());
        self.h[i * n + i] *= db / da;
        self.h[j * n + j] *= da / db;
        col.swap(i, j);
        self.sum_g += dg;
        self.sum_h += dh;
    }
}

/// Morris–Mitchell φ_p = (Σ_{i<l} d_il^−p)^{1/p} with p = 16, a smooth
/// stand-in for the minimum distance (minimising φ_p spreads the closest
/// pairs apart). Distances are scaled by `dref` so the sum stays in range.
struct PhiP {
    n: usize,
    d2: Vec<f64>,
    sum: f64,
    inv_dref2: f64,
}

/// x^−8 of a squared distance, that is d^−16.
#[inline]
fn pow_term(d2_scaled: f64) -> f64 {
    let x = 1.0 / d2_scaled;
    let x2 = x * x;
    let x4 = x2 * x2;
    x4 * x4
}

const PHI_P: f64 = 16.0;

impl PhiP {
    fn new(cols: &[Vec<f64>]) -> Self {
        let n = cols[0].len();
        let mut d2 = vec![0.0; n * n];
        for col in cols {
            for i in 0..n {
                for l in 0..n {
                    let t = col[i] - col[l];
                    d2[i * n + l] += t * t;
                }
            }
        }
        // The stratum width in every factor: no two midpoint-LHS runs are
        // closer than √d / n, so scaled distances stay ≥ √d.
        let dref = 1.0 / n as f64;
        let mut s = PhiP {
            n,
            d2,
            sum: 0.0,
            inv_dref2: 1.0 / (dref * dref),
        };
        s.resum();
        s
    }
    fn resum(&mut self) {
        let n = self.n;
        let mut sum = 0.0;
        for i in 0..n {
            for l in i + 1..n {
                sum += pow_term(self.d2[i * n + l] * self.inv_dref2);
            }
        }
        self.sum = sum;
    }
    fn sum_delta(&self, col: &[f64], i: usize, j: usize) -> f64 {
        let n = self.n;
        let (a, b) = (col[i], col[j]);
        if a == b {
            return 0.0;
        }
        let mut ds = 0.0;
        for (l, &xl) in col.iter().enumerate() {
            if l == i || l == j {
                continue;
            }
            let (ea, eb) = ((a - xl) * (a - xl), (b - xl) * (b - xl));
            let di = self.d2[i * n + l];
            let dj = self.d2[j * n + l];
            ds += pow_term((di - ea + eb) * self.inv_dref2) - pow_term(di * self.inv_dref2);
            ds += pow_term((dj - eb + ea) * self.inv_dref2) - pow_term(dj * self.inv_dref2);
        }
        ds
    }
}

impl SwapCriterion for PhiP {
    fn value(&self) -> f64 {
        self.sum.max(0.0).powf(1.0 / PHI_P)
    }
    /// The change of Σ d^−p: φ_p is monotone in it, and needs a power.
    fn key(&self, cols: &[Vec<f64>], k: usize, i: usize, j: usize) -> f64 {
        self.sum_delta(&cols[k], i, j)
    }
    fn delta_of_key(&self, key: f64) -> f64 {
        (self.sum + key).max(0.0).powf(1.0 / PHI_P) - self.value()
    }
    fn apply(&mut self, cols: &mut [Vec<f64>], k: usize, i: usize, j: usize) {
        let n = self.n;
        let col = &mut cols[k];
        let (a, b) = (col[i], col[j]);
        if a == b {
            return;
        }
        self.sum += self.sum_delta(col, i, j);
        for (l, &xl) in col.iter().enumerate() {
            if l == i || l == j {
                continue;
            }
            let (ea, eb) = ((a - xl) * (a - xl), (b - xl) * (b - xl));
            self.d2[i * n + l] += eb - ea;
            self.d2[l * n + i] = self.d2[i * n + l];
            self.d2[j * n + l] += ea - eb;
            self.d2[l * n + j] = self.d2[j * n + l];
        }
        col.swap(i, j);
    }
}

/// Settings of one optimisation.
#[derive(Clone, Copy, Debug)]
pub struct LhsSettings {
    pub n: usize,
    pub d: usize,
    pub criterion: LhsCriterion,
    pub iterations: usize,
    pub starts: usize,
    pub seed: u64,
}

/// Build the hypercube: `starts` independent chains in parallel, each
/// seeded from (seed, chain), the best kept (ties to the lower chain).
pub fn latin_hypercube(s: &LhsSettings) -> Hypercube {
    let results: Vec<(f64, Vec<Vec<f64>>)> = (0..s.starts.max(1))
        .into_par_iter()
        .map(|chain| one_chain(s, chain as u64))
        .collect();
    let (best_start, (value, cols)) = results
        .into_iter()
        .enumerate()
        .fold(
            None,
            |best: Option<(usize, (f64, Vec<Vec<f64>>))>, (i, r)| match best {
                Some((bi, b)) if b.0 <= r.0 => Some((bi, b)),
                _ => Some((i, r)),
            },
        )
        .expect("at least one chain");
    let points = (0..s.n)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect();
    Hypercube {
        points,
        value,
        best_start,
    }
}

fn one_chain(s: &LhsSettings, chain: u64) -> (f64, Vec<Vec<f64>>) {
    let mut rng = stream(s.seed, chain);
    let n = s.n;
    let mut cols: Vec<Vec<f64>> = (0..s.d)
        .map(|_| {
            let mut c: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) / n as f64).collect();
            c.shuffle(&mut rng);
            c
        })
        .collect();
    if n < 2 || s.iterations == 0 {
        let v = match s.criterion {
            LhsCriterion::Cd => Cd::new(&cols).value(),
            LhsCriterion::Maximin => PhiP::new(&cols).value(),
        };
        return (v, cols);
    }
    match s.criterion {
        LhsCriterion::Cd => {
            let mut c = Cd::new(&cols);
            let v = ese(&mut c, &mut cols, s, &mut rng, |c| c.resum());
            (v, cols)
        }
        LhsCriterion::Maximin => {
            let mut c = PhiP::new(&cols);
            let v = ese(&mut c, &mut cols, s, &mut rng, |c| c.resum());
            (v, cols)
        }
    }
}

/// The enhanced stochastic evolutionary search. Each inner step tries `j`
/// random exchanges in one column and takes the best, accepting it when
/// its change is below `threshold × U(0,1)`; the threshold is lowered while
/// the search improves and raised when it stalls (the paper's rules).
fn ese<C: SwapCriterion>(
    crit: &mut C,
    cols: &mut [Vec<f64>],
    s: &LhsSettings,
    rng: &mut rand_pcg::Pcg64Mcg,
    resum: impl Fn(&mut C),
) -> f64 {
    let n = s.n;
    let d = s.d;
    let pairs = n * (n - 1) / 2;
    // Paper's choices: J = n_e/5 capped at 50, M = 2 n_e d / J capped at 100.
    let j_tries = (pairs / 5).clamp(1, 50);
    let m_inner = (2 * pairs * d / j_tries).clamp(1, 100);
    let mut threshold = 0.005 * crit.value();
    let mut best_val = crit.value();
    let mut best_cols = cols.to_vec();
    for _ in 0..s.iterations {
        let old_best = best_val;
        let mut n_acc = 0usize;
        let mut n_imp = 0usize;
        for step in 0..m_inner {
            let k = step % d;
            let mut best_try: Option<(f64, usize, usize)> = None;
            for _ in 0..j_tries {
                let i = rng.random_range(0..n);
                let mut j = rng.random_range(0..n - 1);
                if j >= i {
                    j += 1;
                }
                let key = crit.key(cols, k, i, j);
                if best_try.is_none_or(|b| key < b.0) {
                    best_try = Some((key, i, j));
                }
            }
            let (key, i, j) = best_try.expect("j_tries >= 1");
            let dv = crit.delta_of_key(key);
            let u: f64 = rng.random();
            if dv <= threshold * u {
                crit.apply(cols, k, i, j);
                n_acc += 1;
                let v = crit.value();
                if v < best_val {
                    best_val = v;
                    best_cols
                        .iter_mut()
                        .zip(cols.iter())
                        .for_each(|(b, c)| b.copy_from_slice(c));
                    n_imp += 1;
                }
            }
        }
        // Incremental sums drift by rounding; refresh once per outer step.
        resum(crit);
        let acc = n_acc as f64 / m_inner as f64;
        let imp = n_imp as f64 / m_inner as f64;
        if best_val < old_best * (1.0 - 1e-9) {
            if acc > 0.1 && imp < acc {
                threshold *= 0.8;
            } else if !(acc > 0.1 && imp == acc) {
                threshold /= 0.8;
            }
        } else if acc < 0.1 {
            threshold /= 0.7;
        } else if acc > 0.8 {
            threshold *= 0.9;
        }
    }
    cols.iter_mut()
        .zip(&best_cols)
        .for_each(|(c, b)| c.copy_from_slice(b));
    // Recompute exactly rather than trust the running sums.
    let exact = match s.criterion {
        LhsCriterion::Cd => {
            let pts: Vec<Vec<f64>> = (0..n)
                .map(|i| cols.iter().map(|c| c[i]).collect())
                .collect();
            super::spacefill::centered_l2_discrepancy(&pts)
        }
        LhsCriterion::Maximin => PhiP::new(cols).value(),
    };
    exact
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::spacefill::centered_l2_discrepancy;

    #[test]
    fn incremental_cd_matches_the_direct_sum() {
        let mut rng = stream(3, 0);
        let n = 9;
        let mut cols: Vec<Vec<f64>> = (0..3)
            .map(|_| {
                let mut c: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) / n as f64).collect();
                c.shuffle(&mut rng);
                c
            })
            .collect();
        let mut c = Cd::new(&cols);
        for step in 0..50 {
            let (k, i, j) = (step % 3, step % n, (step * 5 + 1) % n);
            if i == j {
                continue;
            }
            let before = c.value();
            let dv = c.delta(&cols, k, i, j);
            c.apply(&mut cols, k, i, j);
            let pts: Vec<Vec<f64>> = (0..n)
                .map(|r| cols.iter().map(|cc| cc[r]).collect())
                .collect();
            let direct = centered_l2_discrepancy(&pts);
            assert!(
                (c.value() - direct).abs() < 1e-12,
                "{} vs {direct}",
                c.value()
            );
            assert!((before + dv - direct).abs() < 1e-12);
        }
    }

    #[test]
    fn incremental_phi_matches_recomputation() {
        let mut rng = stream(4, 0);
        let n = 8;
        let mut cols: Vec<Vec<f64>> = (0..2)
            .map(|_| {
                let mut c: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) / n as f64).collect();
                c.shuffle(&mut rng);
                c
            })
            .collect();
        let mut c = PhiP::new(&cols);
        for step in 0..30 {
            let (k, i, j) = (step % 2, step % n, (step * 3 + 2) % n);
            if i == j {
                continue;
            }
            let before = c.value();
            let dv = c.delta(&cols, k, i, j);
            c.apply(&mut cols, k, i, j);
            let fresh = PhiP::new(&cols).value();
            assert!((c.value() - fresh).abs() < 1e-9 * fresh);
            assert!((before + dv - fresh).abs() < 1e-9 * fresh);
        }
    }
}
