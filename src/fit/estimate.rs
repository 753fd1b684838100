//! Everything one least-squares fit gives: coefficients with their standard
//! errors, t and p; the ANOVA; R², adjusted and predicted R²; per-run
//! diagnostics; VIF. Works on a model matrix already built (standardised
//! factors); knows nothing of studies or units.

use faer::Mat;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, Normal, StudentsT};

use super::ols::{LeastSquares, RankDeficiency, fitted};

/// One line of an ANOVA table.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AnovaRow {
    pub source: String,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub df: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub ss: f64,
    pub ms: Option<f64>,
    pub f: Option<f64>,
    pub p: Option<f64>,
}

/// Per-run influence measures.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunDiagnostic {
    pub run: String,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub observed: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub fitted: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub residual: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub leverage: f64,
    /// Externally studentized residual (deleted-t).
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub studentized: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub cooks_distance: f64,
    /// Which usual limits this run exceeds (empty if none).
    pub flags: Vec<String>,
}

/// The results of one fit, on the scale the model matrix was built on.
#[derive(Clone, Debug)]
pub struct Estimate {
    pub n: usize,
    pub p: usize,
    pub coefficients: Vec<f64>,
    pub standard_errors: Vec<f64>,
    pub t: Vec<f64>,
    pub p_values: Vec<f64>,
    /// (XᵀX)⁻¹.
    pub cov_unscaled: Mat<f64>,
    pub fitted: Vec<f64>,
    pub residuals: Vec<f64>,
    pub leverage: Vec<f64>,
    pub sse: f64,
    pub sst: f64,
    pub df_resid: f64,
    pub sigma2: f64,
    pub r2: f64,
    pub r2_adj: f64,
    pub press: f64,
    pub r2_pred: f64,
    pub rmse: f64,
    pub f_model: f64,
    pub p_model: f64,
    /// VIF per column (NaN for the intercept column).
    pub vif: Vec<f64>,
    pub anova: Vec<AnovaRow>,
    pub condition_estimate: f64,
}

/// Why a fit could not be made.
#[derive(Clone, Debug, PartialEq)]
pub enum EstimateError {
    TooFewRuns { runs: usize, terms: usize },
    NoResidualDf { runs: usize, terms: usize },
    Rank(RankDeficiency),
}

/// Two-sided p of a t statistic.
pub fn t_p_value(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return if t.is_nan() { f64::NAN } else { 0.0 };
    }
    let dist = StudentsT::new(0.0, 1.0, df).expect("df > 0");
    2.0 * dist.sf(t.abs())
}

/// Upper tail of an F statistic.
pub fn f_p_value(f: f64, df1: f64, df2: f64) -> f64 {
    if !f.is_finite() {
        return if f.is_nan() { f64::NAN } else { 0.0 };
    }
    FisherSnedecor::new(df1, df2).expect("df > 0").sf(f)
}

/// Above these degrees of freedom [`t_quantile`] uses its expansion: statrs'
/// inverse is exact to rounding up to here, loses digits from about 1e5
/// (1e-4 at 1e6, a tenth at 1e7) and does not return from about 3e7, which
/// a damaged or edited model file can hold. The expansion's first left-out
/// term is below 1e-13 here.
const T_EXPANSION_DF: f64 = 1000.0;

/// Quantile of Student's t with `df` degrees of freedom at probability `q`.
pub fn t_quantile(q: f64, df: f64) -> f64 {
    if df <= T_EXPANSION_DF {
        return StudentsT::new(0.0, 1.0, df).expect("df > 0").inverse_cdf(q);
    }
    // The Cornish–Fisher expansion about the normal quantile in powers of
    // 1/df (Abramowitz & Stegun 1964, 26.7.5), four terms.
    let z = Normal::standard().inverse_cdf(q);
    let z2 = z * z;
    let g1 = z * (z2 + 1.0) / 4.0;
    let g2 = z * ((5.0 * z2 + 16.0) * z2 + 3.0) / 96.0;
    let g3 = z * (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) / 384.0;
    let g4 = z * ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) / 92160.0;
    let v = 1.0 / df;
    z + v * (g1 + v * (g2 + v * (g3 + v * g4)))
}

/// Fit `y` on `x` (whose column `intercept` is the constant, if any).
/// `groups[i]` identifies runs at identical settings (for pure error).
pub fn estimate(
    x: &Mat<f64>,
    y: &[f64],
    groups: &[usize],
    runs: &[String],
) -> Result<(Estimate, Vec<RunDiagnostic>), EstimateError> {
    let (n, p) = (x.nrows(), x.ncols());
    if n < p {
        return Err(EstimateError::TooFewRuns { runs: n, terms: p });
    }
    if n == p {
        return Err(EstimateError::NoResidualDf { runs: n, terms: p });
    }
    let ls = LeastSquares::new(x.as_ref()).map_err(EstimateError::Rank)?;
    let b = ls.solve(y);
    let fit = fitted(x.as_ref(), &b);
    let resid: Vec<f64> = y.iter().zip(&fit).map(|(a, f)| a - f).collect();
    let sse: f64 = resid.iter().map(|r| r * r).sum();
    let mean = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let df_resid = (n - p) as f64;
    let sigma2 = sse / df_resid;
    let cov = ls.cov_unscaled();
    let se: Vec<f64> = (0..p).map(|j| (sigma2 * cov[(j, j)]).sqrt()).collect();
    let t: Vec<f64> = b.iter().zip(&se).map(|(b, s)| b / s).collect();
    let pv: Vec<f64> = t.iter().map(|&t| t_p_value(t, df_resid)).collect();
    let h = ls.leverage();
    let press: f64 = resid
        .iter()
        .zip(&h)
        .map(|(e, h)| (e / (1.0 - h)).powi(2))
        .sum();
    let r2 = 1.0 - sse / sst;
    let r2_adj = 1.0 - (1.0 - r2) * (n as f64 - 1.0) / df_resid;
    let df_model = (p - 1) as f64;
    let ssm = sst - sse;
    let f_model = (ssm / df_model) / sigma2;
    let p_model = if p > 1 {
        f_p_value(f_model, df_model, df_resid)
    } else {
        f64::NAN
    };

    // VIF_j = C_jj · Σ(x_ij − x̄_j)², valid with an intercept in the model.
    let vif: Vec<f64> = (0..p)
        .map(|j| {
            let col: Vec<f64> = (0..n).map(|i| x[(i, j)]).collect();
            let m = col.iter().sum::<f64>() / n as f64;
            let ss: f64 = col.iter().map(|v| (v - m).powi(2)).sum();
            if ss < 1e-300 {
                f64::NAN
            } else {
                cov[(j, j)] * ss
            }
        })
        .collect();

    let mut anova = vec![
        AnovaRow {
            source: "Model".into(),
            df: df_model,
            ss: ssm,
            ms: Some(ssm / df_model),
            f: Some(f_model),
            p: Some(p_model),
        },
        AnovaRow {
            source: "Residual".into(),
            df: df_resid,
            ss: sse,
            ms: Some(sigma2),
            f: None,
            p: None,
        },
    ];
    // Lack of fit against pure error, when some settings are replicated.
    let n_groups = groups.iter().copied().max().map_or(0, |m| m + 1);
    let df_pe = n as f64 - n_groups as f64;
    let df_lof = n_groups as f64 - p as f64;
    if df_pe > 0.0 && df_lof > 0.0 {
        let mut sums = vec![(0.0, 0usize); n_groups];
        for (g, v) in groups.iter().zip(y) {
            sums[*g].0 += v;
            sums[*g].1 += 1;
        }
        let sspe: f64 = groups
            .iter()
            .zip(y)
            .map(|(g, v)| (v - sums[*g].0 / sums[*g].1 as f64).powi(2))
            .sum();
        let sslof = sse - sspe;
        let f = (sslof / df_lof) / (sspe / df_pe);
        anova.push(AnovaRow {
            source: "Lack of fit".into(),
            df: df_lof,
            ss: sslof,
            ms: Some(sslof / df_lof),
            f: Some(f),
            p: Some(f_p_value(f, df_lof, df_pe)),
        });
        anova.push(AnovaRow {
            source: "Pure error".into(),
            df: df_pe,
            ss: sspe,
            ms: Some(sspe / df_pe),
            f: None,
            p: None,
        });
    }
    anova.push(AnovaRow {
        source: "Total (corrected)".into(),
        df: n as f64 - 1.0,
        ss: sst,
        ms: None,
        f: None,
        p: None,
    });

    let diagnostics = run_diagnostics(runs, y, &fit, &resid, &h, sse, p);
    Ok((
        Estimate {
            n,
            p,
            coefficients: b,
            standard_errors: se,
            t,
            p_values: pv,
            cov_unscaled: cov,
            fitted: fit,
            residuals: resid,
            leverage: h,
            sse,
            sst,
            df_resid,
            sigma2,
            r2,
            r2_adj,
            press,
            r2_pred: 1.0 - press / sst,
            rmse: sigma2.sqrt(),
            f_model,
            p_model,
            vif,
            anova,
            condition_estimate: ls.condition_estimate,
        },
        diagnostics,
    ))
}

/// Leverage above 2p/n, |deleted-t| above 3 and Cook's distance above 4/n
/// are the usual limits; a run beyond any is flagged, never dropped.
fn run_diagnostics(
    runs: &[String],
    y: &[f64],
    fit: &[f64],
    resid: &[f64],
    h: &[f64],
    sse: f64,
    p: usize,
) -> Vec<RunDiagnostic> {
    let n = y.len();
    let nf = n as f64;
    let pf = p as f64;
    let s2 = sse / (nf - pf);
    (0..n)
        .map(|i| {
            let e = resid[i];
            let hi = h[i];
            let one_m_h = (1.0 - hi).max(1e-300);
            let df_del = nf - pf - 1.0;
            let s2_del = if df_del > 0.0 {
                ((sse - e * e / one_m_h) / df_del).max(0.0)
            } else {
                f64::NAN
            };
            let studentized = e / (s2_del.sqrt() * one_m_h.sqrt());
            let cooks = e * e * hi / (pf * s2 * one_m_h * one_m_h);
            let mut flags = Vec::new();
            if hi > 2.0 * pf / nf {
                flags.push(format!("leverage {hi:.3} > 2p/n = {:.3}", 2.0 * pf / nf));
            }
            if studentized.abs() > 3.0 {
                flags.push(format!("studentized residual {studentized:.2} beyond ±3"));
            }
            if cooks > 4.0 / nf {
                flags.push(format!(
                    "Cook's distance {cooks:.3} > 4/n = {:.3}",
                    4.0 / nf
                ));
            }
            RunDiagnostic {
                run: runs[i].clone(),
                observed: y[i],
                fitted: fit[i],
                residual: e,
                leverage: hi,
                studentized,
                cooks_distance: cooks,
                flags,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// scipy's quantiles, each checked against mpmath by its generator
    /// (`tests/fixtures/fit/make_t_quantiles.py`), from a fit's few degrees
    /// of freedom to a model file's absurd 1e308.
    #[test]
    fn t_quantiles_match_scipy_at_any_degrees_of_freedom() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/fit/t_quantiles.json"
        );
        let fixture: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let rows = fixture["quantiles"].as_array().unwrap();
        assert!(rows.len() >= 80);
        for row in rows {
            let (p, df, expected) = (
                row["p"].as_f64().unwrap(),
                row["df"].as_f64().unwrap(),
                row["t"].as_f64().unwrap(),
            );
            for (q, want) in [(p, expected), (1.0 - p, -expected)] {
                let got = t_quantile(q, df);
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs(),
                    "t quantile at q {q}, df {df:e}: {got}, scipy {want}"
                );
            }
        }
    }
}
