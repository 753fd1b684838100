//! Exact Sobol indices of a polynomial with independent uniform inputs,
//! computed from its coefficients.
//!
//! Each input is uniform on an interval of the polynomial's model scale
//! (natural value, or log10 of it for a log10 factor: a log10 factor is read
//! as uniform on the log scale, as the designs space it). Write
//! `m_i = c_i + h_i u_i` with `u_i` uniform on [−1, 1], so
//! `z_i = α_i + β_i u_i` with `α_i = (c_i − centre_i)/scale_i` and
//! `β_i = h_i/scale_i`. Each power `z_i^p` expands binomially in `u_i`, and
//! each `u^q` in Legendre polynomials `P_n(u)`, which are orthogonal under
//! the uniform law with `E[P_n²] = 1/(2n+1)`. The polynomial becomes
//! `Σ_α d_α Π_i P_{α_i}(u_i)`: an orthogonal (ANOVA / polynomial-chaos)
//! expansion. The variance of the ANOVA component of a factor set `S` is the
//! sum of `d_α² Π_i 1/(2α_i+1)` over the `α` whose non-zero entries are
//! exactly `S`; first-order and total indices follow by summing.

use super::surrogate::PolynomialSurrogate;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The exact decomposition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExactSobol {
    pub mean: f64,
    pub variance: f64,
    /// First-order index per factor.
    pub first: Vec<f64>,
    /// Total index per factor.
    pub total: Vec<f64>,
    /// Share of the variance of each ANOVA component with non-zero variance:
    /// `(factor indices, share)`, largest first.
    pub components: Vec<(Vec<usize>, f64)>,
}

/// Legendre coefficients of `u^q` for `q = 0..=max`: `table[q][n]`.
fn power_to_legendre(max: usize) -> Vec<Vec<f64>> {
    let mut table = vec![vec![1.0]];
    for q in 1..=max {
        let prev = &table[q - 1];
        let mut next = vec![0.0; q + 1];
        // u·P_n = ((n+1) P_{n+1} + n P_{n−1}) / (2n+1)
        for (n, &c) in prev.iter().enumerate() {
            let d = (2 * n + 1) as f64;
            next[n + 1] += c * (n + 1) as f64 / d;
            if n > 0 {
                next[n - 1] += c * n as f64 / d;
            }
        }
        table.push(next);
    }
    table
}

fn binomial(p: usize, q: usize) -> f64 {
    (0..q).fold(1.0, |acc, i| acc * (p - i) as f64 / (i + 1) as f64)
}

/// The exact indices of `poly` with factor `i` uniform on `intervals[i]`
/// (model scale; equal ends hold the factor fixed).
pub fn exact_indices(
    poly: &PolynomialSurrogate,
    intervals: &[(f64, f64)],
) -> Result<ExactSobol, String> {
    poly.validate()?;
    let k = poly.centre.len();
    if intervals.len() != k {
        return Err(format!(
            "{} intervals for a polynomial in {k} factors",
            intervals.len()
        ));
    }
    if let Some(i) = intervals
        .iter()
        .position(|(a, b)| !(a.is_finite() && b.is_finite() && a <= b))
    {
        return Err(format!(
            "interval of factor {i} is [{}, {}]; it must be finite with low <= high",
            intervals[i].0, intervals[i].1
        ));
    }
    let max_power = poly
        .terms
        .iter()
        .flat_map(|t| t.powers.iter())
        .copied()
        .max()
        .unwrap_or(0) as usize;
    let legendre = power_to_legendre(max_power);
    let alpha: Vec<f64> = (0..k)
        .map(|i| (0.5 * (intervals[i].0 + intervals[i].1) - poly.centre[i]) / poly.scale[i])
        .collect();
    let beta: Vec<f64> = (0..k)
        .map(|i| 0.5 * (intervals[i].1 - intervals[i].0) / poly.scale[i])
        .collect();
    // Legendre coefficients of z_i^p, memoised per (factor, power).
    let univariate = |i: usize, p: usize| -> Vec<f64> {
        let mut d = vec![0.0; p + 1];
        for q in 0..=p {
            let c = binomial(p, q) * alpha[i].powi((p - q) as i32) * beta[i].powi(q as i32);
            if c != 0.0 {
                for (n, l) in legendre[q].iter().enumerate() {
                    d[n] += c * l;
                }
            }
        }
        d
    };

    let mut expansion: BTreeMap<Vec<u8>, f64> = BTreeMap::new();
    for (t, &c) in poly.terms.iter().zip(&poly.coefficients) {
        let mut partial: Vec<(Vec<u8>, f64)> = vec![(vec![0; k], c)];
        for i in t.factors() {
            let d = univariate(i, t.powers[i] as usize);
            let mut next = Vec::with_capacity(partial.len() * d.len());
            for (idx, v) in &partial {
                for (n, dn) in d.iter().enumerate() {
                    if *dn != 0.0 {
                        let mut j = idx.clone();
                        j[i] = n as u8;
                        next.push((j, v * dn));
                    }
                }
            }
            partial = next;
        }
        for (idx, v) in partial {
            *expansion.entry(idx).or_insert(0.0) += v;
        }
    }

    let mut mean = 0.0;
    let mut by_set: BTreeMap<Vec<usize>, f64> = BTreeMap::new();
    for (idx, d) in &expansion {
        let set: Vec<usize> = (0..k).filter(|&i| idx[i] > 0).collect();
        if set.is_empty() {
            mean += d;
            continue;
        }
        let norm: f64 = set
            .iter()
            .map(|&i| 1.0 / (2.0 * idx[i] as f64 + 1.0))
            .product();
        *by_set.entry(set).or_insert(0.0) += d * d * norm;
    }
    let variance: f64 = by_set.values().sum();
    let mut first = vec![0.0; k];
    let mut total = vec![0.0; k];
    let mut components: Vec<(Vec<usize>, f64)> = Vec::new();
    if variance > 0.0 {
        for (set, v) in &by_set {
            if set.len() == 1 {
                first[set[0]] += v / variance;
            }
            for &i in set {
                total[i] += v / variance;
            }
            if *v > 0.0 {
                components.push((set.clone(), v / variance));
            }
        }
        components.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    }
    Ok(ExactSobol {
        mean,
        variance,
        first,
        total,
        components,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::terms::Term;

    #[test]
    fn legendre_of_powers() {
        // u² = (1/3) P0 + (2/3) P2; u³ = (3/5) P1 + (2/5) P3 (standard tables).
        let t = power_to_legendre(3);
        assert!((t[2][0] - 1.0 / 3.0).abs() < 1e-15 && (t[2][2] - 2.0 / 3.0).abs() < 1e-15);
        assert!((t[3][1] - 0.6).abs() < 1e-15 && (t[3][3] - 0.4).abs() < 1e-15);
    }

    #[test]
    fn single_square_on_an_offset_interval() {
        // y = x² with x uniform on [0, 1]: mean 1/3, variance 1/5 − 1/9 = 4/45.
        let p = PolynomialSurrogate {
            terms: vec![Term::square(1, 0)],
            coefficients: vec![1.0],
            centre: vec![0.0],
            scale: vec![1.0],
            log10: vec![false],
        };
        let e = exact_indices(&p, &[(0.0, 1.0)]).unwrap();
        assert!((e.mean - 1.0 / 3.0).abs() < 1e-14);
        assert!((e.variance - 4.0 / 45.0).abs() < 1e-14);
        assert!((e.first[0] - 1.0).abs() < 1e-14);
    }
}
