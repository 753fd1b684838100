//! Least squares through a column-pivoted QR factorisation (never the normal
//! equations), with rank detection that names the aliased terms.
//!
//! One factorisation serves many right-hand sides: the residual bootstrap
//! solves 2000 of them against the same model matrix.

use faer::{Mat, MatRef, Par};

/// |R_kk| below this fraction of the largest |R_jj| counts as an exact
/// linear dependence: a column that adds nothing the others do not give.
pub const RANK_TOLERANCE: f64 = 1e-10;

/// A factorised model matrix X = Q R Pᵀ.
#[derive(Clone, Debug)]
pub struct LeastSquares {
    n: usize,
    p: usize,
    /// Thin Q, n × p, columns in pivoted order.
    q: Mat<f64>,
    /// R, p × p upper triangular, pivoted order.
    r: Mat<f64>,
    /// R⁻¹, p × p upper triangular, pivoted order.
    r_inv: Mat<f64>,
    /// `perm[k]` is the original column at pivoted position k.
    perm: Vec<usize>,
    /// max |R_kk| / min |R_kk|: a cheap estimate of the condition number.
    pub condition_estimate: f64,
}

/// The model matrix does not have full column rank.
#[derive(Clone, Debug, PartialEq)]
pub struct RankDeficiency {
    pub rank: usize,
    pub columns: usize,
    /// Each aliased column, with the columns it is a combination of.
    pub aliases: Vec<(usize, Vec<usize>)>,
}

impl RankDeficiency {
    /// "mu_s^2 = combination of Intercept, mu_s" for each aliased term.
    pub fn describe(&self, names: &[String]) -> String {
        let parts: Vec<String> = self
            .aliases
            .iter()
            .map(|(j, with)| {
                let w: Vec<&str> = with.iter().map(|&i| names[i].as_str()).collect();
                if w.is_empty() {
                    format!("`{}` is identically zero on these runs", names[*j])
                } else {
                    format!("`{}` is aliased with {}", names[*j], w.join(" + "))
                }
            })
            .collect();
        format!(
            "the model matrix has rank {} for {} terms: {}",
            self.rank,
            self.columns,
            parts.join("; ")
        )
    }
}

impl LeastSquares {
    /// Factorise `x` (n × p, n >= p). Fails with the aliased columns when the
    /// rank is below p.
    pub fn new(x: MatRef<'_, f64>) -> Result<Self, RankDeficiency> {
        let (n, p) = (x.nrows(), x.ncols());
        assert!(
            n >= p,
            "LeastSquares::new needs at least as many rows as columns"
        );
        // Sequential: small matrices, and the same bits for any thread count.
        faer::set_global_parallelism(Par::Seq);
        let qr = x.col_piv_qr();
        let r = qr.thin_R().to_owned();
        let (fwd, _) = qr.P().arrays();
        let perm: Vec<usize> = fwd.to_vec();
        let diag: Vec<f64> = (0..p).map(|k| r[(k, k)].abs()).collect();
        let rmax = diag.iter().cloned().fold(0.0, f64::max);
        let rank = diag
            .iter()
            .take_while(|&&d| d > RANK_TOLERANCE * rmax)
            .count();
        if rank < p || rmax == 0.0 {
            return Err(Self::aliases(&r, &perm, rank));
        }
        let rmin = diag.iter().cloned().fold(f64::INFINITY, f64::min);
        let mut r_inv = Mat::<f64>::identity(p, p);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            r.as_ref(),
            r_inv.as_mut(),
            Par::Seq,
        );
        Ok(LeastSquares {
            n,
            p,
            q: qr.compute_thin_Q(),
            r,
            r_inv,
            perm,
            condition_estimate: rmax / rmin,
        })
    }

    /// Which pivoted-out columns are combinations of which kept ones:
    /// solve R11 c = R12 for each dropped column.
    fn aliases(r: &Mat<f64>, perm: &[usize], rank: usize) -> RankDeficiency {
        let p = r.ncols();
        let mut out = Vec::new();
        for k in rank..p {
            let mut c: Vec<f64> = (0..rank).map(|i| r[(i, k)]).collect();
            for i in (0..rank).rev() {
                let mut s = c[i];
                for j in i + 1..rank {
                    s -= r[(i, j)] * c[j];
                }
                c[i] = s / r[(i, i)];
            }
            let cmax = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let mut with: Vec<usize> = (0..rank)
                .filter(|&i| cmax > 0.0 && c[i].abs() > 1e-8 * cmax)
                .map(|i| perm[i])
                .collect();
            with.sort_unstable();
            out.push((perm[k], with));
        }
        out.sort_by_key(|a| a.0);
        RankDeficiency {
            rank,
            columns: p,
            aliases: out,
        }
    }

    pub fn nrows(&self) -> usize {
        self.n
    }
    pub fn ncols(&self) -> usize {
        self.p
    }

    /// Coefficients b minimising |y − X b|, in the original column order.
    pub fn solve(&self, y: &[f64]) -> Vec<f64> {
        let (n, p) = (self.n, self.p);
        // c = Qᵀ y
        let mut c = vec![0.0; p];
        for (k, ck) in c.iter_mut().enumerate() {
            let col = self.q.col(k);
            let mut s = 0.0;
            for i in 0..n {
                s += col[i] * y[i];
            }
            *ck = s;
        }
        // b_piv = R⁻¹ c, then undo the pivoting.
        let mut b = vec![0.0; p];
        for i in 0..p {
            let mut s = 0.0;
            for (j, cj) in c.iter().enumerate().skip(i) {
                s += self.r_inv[(i, j)] * cj;
            }
            b[self.perm[i]] = s;
        }
        b
    }

    /// X b, from the factorisation alone: Q R Pᵀ b.
    pub fn fitted_from_coefficients(&self, b: &[f64]) -> Vec<f64> {
        let p = self.p;
        // u = R Pᵀ b
        let u: Vec<f64> = (0..p)
            .map(|i| (i..p).map(|j| self.r[(i, j)] * b[self.perm[j]]).sum())
            .collect();
        (0..self.n)
            .map(|i| (0..p).map(|k| self.q[(i, k)] * u[k]).sum())
            .collect()
    }

    /// (XᵀX)⁻¹ in the original column order: R⁻¹R⁻ᵀ, un-pivoted.
    pub fn cov_unscaled(&self) -> Mat<f64> {
        let p = self.p;
        let mut out = Mat::<f64>::zeros(p, p);
        for a in 0..p {
            for b in a..p {
                let mut s = 0.0;
                for k in b..p {
                    s += self.r_inv[(a, k)] * self.r_inv[(b, k)];
                }
                let (i, j) = (self.perm[a], self.perm[b]);
                out[(i, j)] = s;
                out[(j, i)] = s;
            }
        }
        out
    }

    /// Diagonal of the hat matrix, |row i of Q|².
    pub fn leverage(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| (0..self.p).map(|k| self.q[(i, k)].powi(2)).sum())
            .collect()
    }
}

/// X b for a model matrix stored as rows.
pub fn fitted(x: MatRef<'_, f64>, b: &[f64]) -> Vec<f64> {
    (0..x.nrows())
        .map(|i| (0..x.ncols()).map(|j| x[(i, j)] * b[j]).sum())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_an_exact_system() {
        // y = 1 + 2 a − 3 b exactly.
        let rows = [
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, 0.0, 1.0],
            [1.0, 2.0, 5.0],
        ];
        let x = Mat::from_fn(4, 3, |i, j| rows[i][j]);
        let y: Vec<f64> = rows.iter().map(|r| 1.0 + 2.0 * r[1] - 3.0 * r[2]).collect();
        let ls = LeastSquares::new(x.as_ref()).unwrap();
        let b = ls.solve(&y);
        for (got, want) in b.iter().zip([1.0, 2.0, -3.0]) {
            assert!((got - want).abs() < 1e-12, "{b:?}");
        }
        let h: f64 = ls.leverage().iter().sum();
        assert!((h - 3.0).abs() < 1e-12, "trace of the hat matrix is p");
    }

    #[test]
    fn names_an_exact_alias() {
        // Column 2 = 2 × column 1.
        let x = Mat::from_fn(5, 3, |i, j| match j {
            0 => 1.0,
            1 => i as f64,
            _ => 2.0 * i as f64,
        });
        let err = LeastSquares::new(x.as_ref()).unwrap_err();
        assert_eq!(err.rank, 2);
        assert_eq!(err.aliases.len(), 1);
        let names: Vec<String> = ["Intercept", "a", "b"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let text = err.describe(&names);
        assert!(text.contains("`a`") || text.contains("`b`"), "{text}");
    }
}
