//! The efficiency report of any design (made here or read from a table),
//! computed on the coded factors (−1 … +1).

use super::linalg::{cholesky, inverse_from_cholesky};
use super::spacefill::{centered_l2_discrepancy, coded_to_unit, min_distance};
use crate::fit::terms::{Term, model_matrix};
use serde::Serialize;

/// What a design offers the model. Values that do not exist for a singular
/// design are `None` (written as `null`), never NaN or infinity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignReport {
    /// The model the report is for (named by `write_design`, which knows
    /// the factors' names).
    #[serde(skip)]
    pub terms: Vec<Term>,
    /// Runs, centre points included.
    pub n: usize,
    /// Model terms.
    pub p: usize,
    /// Rank of the model matrix X.
    pub rank: usize,
    /// X'X is singular (rank < p): the model cannot be fitted on this design.
    pub singular: bool,
    /// Natural logarithm of det(X'X), coded units.
    pub log_det_xtx: Option<f64>,
    /// D-efficiency |X'X|^(1/p) / n, coded units.
    pub d_efficiency: Option<f64>,
    /// Largest variance inflation factor over the non-intercept terms.
    pub max_vif: Option<f64>,
    /// VIF per term, in the model's term order (`None` for the intercept).
    pub vif: Vec<Option<f64>>,
    /// Condition number of X (largest over smallest singular value);
    /// that of X'X is its square.
    pub condition_number: Option<f64>,
    /// Runs at the centre of the coded region (all factors 0).
    pub centre_points: usize,
    /// Distinct points (replicates counted once).
    pub distinct_points: usize,
    /// Smallest distance between two runs in the unit cube [0, 1]^k
    /// (0 with replicates; `None` with fewer than two runs).
    pub min_distance: Option<f64>,
    /// Squared centred L2 discrepancy in the unit cube (as scipy's
    /// `qmc.discrepancy(method="CD")`).
    pub centered_l2_discrepancy: f64,
}

/// Report on a design given in coded units, for the model `terms`.
pub fn report(design_coded: &[Vec<f64>], terms: &[Term]) -> DesignReport {
    let n = design_coded.len();
    let p = terms.len();
    let unit = coded_to_unit(design_coded);
    let centre_points = design_coded
        .iter()
        .filter(|r| r.iter().all(|c| c.abs() < 1e-9))
        .count();
    let distinct_points = {
        let mut keys: Vec<Vec<i64>> = design_coded
            .iter()
            .map(|r| r.iter().map(|x| (x * 1e9).round() as i64).collect())
            .collect();
        keys.sort();
        keys.dedup();
        keys.len()
    };
    let mut out = DesignReport {
        terms: terms.to_vec(),
        n,
        p,
        rank: 0,
        singular: true,
        log_det_xtx: None,
        d_efficiency: None,
        max_vif: None,
        vif: vec![None; p],
        condition_number: None,
        centre_points,
        distinct_points,
        min_distance: min_distance(&unit),
        centered_l2_discrepancy: centered_l2_discrepancy(&unit),
    };
    if n == 0 || p == 0 {
        return out;
    }
    let x = model_matrix(terms, design_coded);
    let Ok(sv) = x.singular_values() else {
        return out;
    };
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    let tol = smax * (n.max(p) as f64) * f64::EPSILON;
    out.rank = sv.iter().filter(|&&s| s > tol).count();
    if out.rank < p || smax == 0.0 {
        return out;
    }
    let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
    out.singular = false;
    let log_det: f64 = sv.iter().map(|s| 2.0 * s.ln()).sum();
    out.log_det_xtx = Some(log_det);
    out.d_efficiency = Some((log_det / p as f64).exp() / n as f64);
    out.condition_number = Some(smax / smin);
    out.vif = vif(design_coded, terms);
    out.max_vif = out.vif.iter().flatten().cloned().reduce(f64::max);
    out
}

/// Variance inflation factors 1/(1 − R_j²), R_j² from regressing term j on
/// the others: the diagonal of the inverse correlation matrix of the
/// non-intercept columns. Without an intercept in the model the columns are
/// not centred (the uncentred analogue). `None` where undefined.
fn vif(rows: &[Vec<f64>], terms: &[Term]) -> Vec<Option<f64>> {
    let n = rows.len();
    let has_intercept = terms.iter().any(Term::is_intercept);
    let cols: Vec<usize> = (0..terms.len())
        .filter(|&j| !terms[j].is_intercept())
        .collect();
    let q = cols.len();
    let mut out = vec![None; terms.len()];
    if q == 0 {
        return out;
    }
    let mut z: Vec<Vec<f64>> = cols
        .iter()
        .map(|&j| rows.iter().map(|r| terms[j].eval(r)).collect())
        .collect();
    for col in z.iter_mut() {
        if has_intercept {
            let mean = col.iter().sum::<f64>() / n as f64;
            col.iter_mut().for_each(|v| *v -= mean);
        }
        let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            return out;
        }
        col.iter_mut().for_each(|v| *v /= norm);
    }
    let mut r = vec![0.0; q * q];
    for a in 0..q {
        for b in a..q {
            let s: f64 = z[a].iter().zip(&z[b]).map(|(u, v)| u * v).sum();
            r[a * q + b] = s;
            r[b * q + a] = s;
        }
    }
    let Some(l) = cholesky(&r, q) else {
        return out;
    };
    let inv = inverse_from_cholesky(&l, q);
    for (a, &j) in cols.iter().enumerate() {
        let v = inv[a * q + a];
        if v.is_finite() {
            out[j] = Some(v);
        }
    }
    out
}

/// One line: n, p, log det, D-efficiency, VIF, condition, space filling.
pub fn summary_line(r: &DesignReport) -> String {
    let f = |v: Option<f64>, d: usize| v.map_or("–".to_string(), |x| format!("{x:.d$}"));
    format!(
        "n = {}, p = {}, ln det(X'X) = {}, D-efficiency = {}, max VIF = {}, condition = {}, min distance = {}, CD2 = {:.5}{}",
        r.n,
        r.p,
        f(r.log_det_xtx, 2),
        f(r.d_efficiency, 4),
        f(r.max_vif, 2),
        f(r.condition_number, 2),
        f(r.min_distance, 3),
        r.centered_l2_discrepancy,
        if r.singular {
            " — SINGULAR: the model cannot be fitted on this design"
        } else {
            ""
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::terms::{full_quadratic, interaction_model, linear_model};

    fn two_level_factorial(k: usize) -> Vec<Vec<f64>> {
        (0..1usize << k)
            .map(|m| {
                (0..k)
                    .map(|i| if m >> i & 1 == 1 { 1.0 } else { -1.0 })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn orthogonal_two_level_factorial_is_fully_efficient() {
        // 2^3 with intercept, linear and interactions: X'X = 8 I (p = 7),
        // so log det = 7 ln 8, D-efficiency 1, every VIF 1, κ(X) = 1.
        let d = two_level_factorial(3);
        let terms = interaction_model(3);
        let r = report(&d, &terms);
        assert_eq!((r.n, r.p, r.rank), (8, 7, 7));
        assert!((r.log_det_xtx.unwrap() - 7.0 * 8f64.ln()).abs() < 1e-12);
        assert!((r.d_efficiency.unwrap() - 1.0).abs() < 1e-12);
        assert!((r.max_vif.unwrap() - 1.0).abs() < 1e-12);
        assert!((r.condition_number.unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(r.vif[0], None);
        assert_eq!(r.centre_points, 0);
        // Corners of the unit cube: nearest neighbours at distance 1.
        assert!((r.min_distance.unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn centre_points_count_and_a_singular_design_gives_no_nan() {
        let mut d = two_level_factorial(2);
        d.push(vec![0.0, 0.0]);
        d.push(vec![0.0, 0.0]);
        // Squares of a two-level design plus centres: x1² and x2² are equal
        // columns, so the quadratic model is singular.
        let r = report(&d, &full_quadratic(2));
        assert_eq!((r.n, r.centre_points, r.distinct_points), (6, 2, 5));
        assert!(r.singular);
        assert_eq!(r.rank, 5);
        assert_eq!(r.log_det_xtx, None);
        assert_eq!(r.max_vif, None);
        assert_eq!(r.min_distance, Some(0.0));
        let json = serde_json::to_string(&r).unwrap();
        assert!(json.contains("\"log_det_xtx\":null"), "{json}");
        // The linear model on the same runs: X'X = diag(6, 4, 4).
        let r = report(&d, &linear_model(2));
        assert!((r.log_det_xtx.unwrap() - 96f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn vif_of_a_correlated_pair() {
        // Two correlated columns: with an intercept, VIF = 1/(1 − r²).
        let d = vec![
            vec![-1.0, -1.0],
            vec![-1.0, 1.0],
            vec![1.0, 1.0],
            vec![1.0, 1.0],
            vec![0.5, -1.0],
        ];
        let r = report(&d, &linear_model(2));
        let x1: Vec<f64> = d.iter().map(|r| r[0]).collect();
        let x2: Vec<f64> = d.iter().map(|r| r[1]).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (m1, m2) = (mean(&x1), mean(&x2));
        let sxy: f64 = x1.iter().zip(&x2).map(|(a, b)| (a - m1) * (b - m2)).sum();
        let sxx: f64 = x1.iter().map(|a| (a - m1).powi(2)).sum();
        let syy: f64 = x2.iter().map(|b| (b - m2).powi(2)).sum();
        let corr2 = sxy * sxy / (sxx * syy);
        assert!((r.max_vif.unwrap() - 1.0 / (1.0 - corr2)).abs() < 1e-10);
    }
}
