//! Coefficients in natural units from a fit on standardised factors.
//!
//! The fit uses z_i = (m_i − c_i)/s_i (m the factor on its model scale, c
//! the mean, s the standard deviation of the runs). Each monomial in z is a
//! polynomial in m; collecting terms gives a linear map A with
//! b_natural = A b_standardised, and Cov_natural = A Cov Aᵀ. The natural
//! equation can hold terms the standardised model lacks (the parents of a
//! non-hierarchical term): every divisor of every model term appears.

use faer::Mat;

use super::terms::{Term, sort_canonical};

/// The natural-unit terms (all divisors of the model's terms) and the map A.
pub struct NaturalMap {
    pub terms: Vec<Term>,
    /// rows: natural terms, columns: standardised terms.
    pub a: Mat<f64>,
}

fn binomial(n: u32, k: u32) -> f64 {
    (1..=k).fold(1.0, |acc, i| acc * (n - k + i) as f64 / i as f64)
}

/// All monomials dividing `t`.
fn divisors(t: &Term) -> Vec<Term> {
    let mut out = vec![Term {
        powers: vec![0; t.powers.len()],
    }];
    for (i, &p) in t.powers.iter().enumerate() {
        let mut next = Vec::new();
        for d in &out {
            for k in 0..=p {
                let mut e = d.clone();
                e.powers[i] = k;
                next.push(e);
            }
        }
        out = next;
    }
    out
}

impl NaturalMap {
    pub fn new(std_terms: &[Term], centre: &[f64], scale: &[f64]) -> Self {
        let mut terms: Vec<Term> = Vec::new();
        for t in std_terms {
            for d in divisors(t) {
                if !terms.contains(&d) {
                    terms.push(d);
                }
            }
        }
        sort_canonical(&mut terms);
        let mut a = Mat::<f64>::zeros(terms.len(), std_terms.len());
        for (j, t) in std_terms.iter().enumerate() {
            for d in divisors(t) {
                // Coefficient of Π m_i^{d_i} in Π ((m_i − c_i)/s_i)^{p_i}.
                let mut coef = 1.0;
                for i in 0..t.powers.len() {
                    let (p, k) = (t.powers[i] as u32, d.powers[i] as u32);
                    coef *= binomial(p, k) * (-centre[i]).powi((p - k) as i32)
                        / scale[i].powi(p as i32);
                }
                let row = terms.iter().position(|x| *x == d).expect("divisor listed");
                a[(row, j)] += coef;
            }
        }
        NaturalMap { terms, a }
    }

    pub fn coefficients(&self, b_std: &[f64]) -> Vec<f64> {
        (0..self.a.nrows())
            .map(|i| (0..self.a.ncols()).map(|j| self.a[(i, j)] * b_std[j]).sum())
            .collect()
    }

    /// Standard errors of the natural coefficients, sqrt(diag(A C Aᵀ)).
    pub fn standard_errors(&self, cov: &Mat<f64>) -> Vec<f64> {
        let (r, c) = (self.a.nrows(), self.a.ncols());
        (0..r)
            .map(|i| {
                let mut v = 0.0;
                for j in 0..c {
                    let aij = self.a[(i, j)];
                    if aij == 0.0 {
                        continue;
                    }
                    for k in 0..c {
                        v += aij * cov[(j, k)] * self.a[(i, k)];
                    }
                }
                v.max(0.0).sqrt()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::terms::full_quadratic;

    #[test]
    fn natural_equation_equals_standardised_one() {
        let terms = full_quadratic(2);
        let centre = [3.0, -1.0];
        let scale = [0.5, 2.0];
        let b: Vec<f64> = (0..terms.len()).map(|i| 0.3 * i as f64 - 0.7).collect();
        let map = NaturalMap::new(&terms, &centre, &scale);
        let bn = map.coefficients(&b);
        for m in [[2.0, 0.5], [3.3, -4.0], [0.0, 0.0]] {
            let z = [(m[0] - centre[0]) / scale[0], (m[1] - centre[1]) / scale[1]];
            let ys: f64 = terms.iter().zip(&b).map(|(t, c)| c * t.eval(&z)).sum();
            let yn: f64 = map.terms.iter().zip(&bn).map(|(t, c)| c * t.eval(&m)).sum();
            assert!((ys - yn).abs() < 1e-12 * ys.abs().max(1.0), "{ys} {yn}");
        }
    }
}
