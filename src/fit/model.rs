//! A fitted response surface as it is saved (`models/<response>.json`),
//! loaded and used to predict.
//!
//! Schema `repose.model/1`: the response and its transform; the factors with
//! the centre and spread used to standardise them (on the model scale: log10
//! of the value for a log10 factor); one row per term with its estimate on
//! standardised factors, standard error, t, p, VIF and bootstrap interval;
//! the natural-unit equation; the fit statistics, ANOVA, per-run diagnostics,
//! the selection log and the bootstrap draws.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::bootstrap::{BootstrapResult, percentile_interval};
use super::estimate::{AnovaRow, RunDiagnostic, t_quantile};
use super::select::SelectionLog;
use super::terms::Term;
use super::transform::{Transform, TransformAdvice};
use crate::factor::Scale;

pub const MODEL_SCHEMA: &str = "repose.model/1";

/// No coefficient or RMSE of a model of bounded responses
/// ([`crate::sim::PHYSICAL_BOUND`]) on standardised factors comes near
/// this; a model file holding one is damaged or edited.
pub const MODEL_BOUND: f64 = 1e15;

/// How a factor enters the model: z = (model value − mean)/sd.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FactorScaling {
    pub name: String,
    pub unit: String,
    pub scale: Scale,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub low: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub high: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub mean: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub sd: f64,
}

impl FactorScaling {
    pub fn to_model(&self, natural: f64) -> f64 {
        match self.scale {
            Scale::Linear => natural,
            Scale::Log10 => natural.log10(),
        }
    }
    pub fn standardise(&self, natural: f64) -> f64 {
        (self.to_model(natural) - self.mean) / self.sd
    }
}

/// One term of the model as fitted on standardised factors.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TermRow {
    pub name: String,
    pub powers: Vec<u8>,
    /// Coefficient of this monomial in the natural-unit equation.
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub estimate: f64,
    /// Coefficient on standardised factors (the effect size).
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub estimate_std: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub se: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub t: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub p: f64,
    pub vif: Option<f64>,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
}

/// One coefficient of the natural-unit equation (a user can type it into a
/// spreadsheet; log10 factors enter as log10 of their value).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NaturalRow {
    pub name: String,
    pub powers: Vec<u8>,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub estimate: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub se: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub t: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub p: f64,
}

/// A run left out of this response's fit, and why.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DroppedRun {
    pub run: String,
    pub reason: String,
}

/// A prediction with its intervals, on the response's own scale.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Prediction {
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub value: f64,
    /// Confidence interval of the mean response.
    pub ci: (f64, f64),
    /// Prediction interval of a new run.
    pub pi: (f64, f64),
    /// Bootstrap percentile interval of the mean response, when present.
    pub bootstrap_ci: Option<(f64, f64)>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FittedModel {
    pub schema: String,
    pub response: String,
    pub unit: String,
    pub n_runs: usize,
    pub runs: Vec<String>,
    pub transform: Transform,
    pub factors: Vec<FactorScaling>,
    pub terms: Vec<TermRow>,
    pub natural: Vec<NaturalRow>,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub r2: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub r2_adj: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub r2_pred: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub rmse: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub press: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub df_resid: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub f_model: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub p_model: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub condition_number: f64,
    pub anova: Vec<AnovaRow>,
    /// (XᵀX)⁻¹ on standardised factors, for intervals.
    pub cov_unscaled: Vec<Vec<f64>>,
    pub diagnostics: Vec<RunDiagnostic>,
    pub dropped: Vec<DroppedRun>,
    pub selection: Option<SelectionLog>,
    pub transform_advice: Option<TransformAdvice>,
    pub bootstrap: Option<BootstrapResult>,
    pub warnings: Vec<String>,
}

impl FittedModel {
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }

    pub fn term_list(&self) -> Vec<Term> {
        self.terms
            .iter()
            .map(|t| Term {
                powers: t.powers.clone(),
            })
            .collect()
    }

    pub fn coefficients_std(&self) -> Vec<f64> {
        self.terms.iter().map(|t| t.estimate_std).collect()
    }

    /// Standardised factor values for a natural point.
    pub fn standardise(&self, natural: &[f64]) -> Vec<f64> {
        self.factors
            .iter()
            .zip(natural)
            .map(|(f, x)| f.standardise(*x))
            .collect()
    }

    /// The model row (monomials of standardised factors) at a natural point.
    pub fn row(&self, natural: &[f64]) -> Vec<f64> {
        let z = self.standardise(natural);
        self.terms
            .iter()
            .map(|t| {
                Term {
                    powers: t.powers.clone(),
                }
                .eval(&z)
            })
            .collect()
    }

    /// Prediction on the transformed scale (the scale of the fit).
    pub fn predict_transformed(&self, natural: &[f64]) -> f64 {
        let z = self.standardise(natural);
        self.terms
            .iter()
            .map(|t| {
                let mut v = t.estimate_std;
                for (zi, &p) in z.iter().zip(&t.powers) {
                    for _ in 0..p {
                        v *= zi;
                    }
                }
                v
            })
            .sum()
    }

    /// Prediction in the response's units.
    pub fn predict(&self, natural: &[f64]) -> f64 {
        self.transform.invert(self.predict_transformed(natural))
    }

    /// Prediction from the natural-unit equation (for checking and for users
    /// who copy the equation elsewhere).
    pub fn predict_natural_equation(&self, natural: &[f64]) -> f64 {
        let m: Vec<f64> = self
            .factors
            .iter()
            .zip(natural)
            .map(|(f, x)| f.to_model(*x))
            .collect();
        let w: f64 = self
            .natural
            .iter()
            .map(|t| {
                t.estimate
                    * Term {
                        powers: t.powers.clone(),
                    }
                    .eval(&m)
            })
            .sum();
        self.transform.invert(w)
    }

    /// Value, confidence and prediction intervals at `level` (e.g. 0.95).
    pub fn predict_with_intervals(&self, natural: &[f64], level: f64) -> Prediction {
        let r = self.row(natural);
        let w = self.predict_transformed(natural);
        let mut q = 0.0;
        for (i, ri) in r.iter().enumerate() {
            for (j, rj) in r.iter().enumerate() {
                q += ri * self.cov_unscaled[i][j] * rj;
            }
        }
        let s2 = self.rmse * self.rmse;
        let tq = t_quantile(0.5 + 0.5 * level, self.df_resid);
        let se_mean = (s2 * q).sqrt();
        let se_new = (s2 * (1.0 + q)).sqrt();
        let inv = |v: f64| self.transform.invert(v);
        let bootstrap_ci = self.bootstrap.as_ref().map(|b| {
            let vals: Vec<f64> = b
                .draws
                .iter()
                .map(|d| inv(d.iter().zip(&r).map(|(c, x)| c * x).sum()))
                .collect();
            percentile_interval(&vals, level)
        });
        Prediction {
            value: inv(w),
            ci: (inv(w - tq * se_mean), inv(w + tq * se_mean)),
            pi: (inv(w - tq * se_new), inv(w + tq * se_new)),
            bootstrap_ci,
        }
    }

    /// Predictions of each bootstrap model at a point (response units).
    pub fn bootstrap_predictions(&self, natural: &[f64]) -> Vec<f64> {
        let Some(b) = &self.bootstrap else {
            return Vec::new();
        };
        let r = self.row(natural);
        b.draws
            .iter()
            .map(|d| {
                self.transform
                    .invert(d.iter().zip(&r).map(|(c, x)| c * x).sum())
            })
            .collect()
    }

    /// A point from `name=value` pairs; every factor must be given.
    pub fn point_from_named(&self, values: &BTreeMap<String, f64>) -> Result<Vec<f64>, String> {
        let unknown: Vec<&String> = values
            .keys()
            .filter(|k| !self.factors.iter().any(|f| &f.name == *k))
            .collect();
        if !unknown.is_empty() {
            return Err(format!(
                "unknown factor(s) {:?}; the model's factors are {}",
                unknown,
                self.factor_names().join(", ")
            ));
        }
        let missing: Vec<String> = self
            .factors
            .iter()
            .filter(|f| !values.contains_key(&f.name))
            .map(|f| f.name.clone())
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "missing value(s) for {}; give every factor, e.g. --at \"{}\"",
                missing.join(", "),
                self.factors
                    .iter()
                    .map(|f| format!("{}={}", f.name, f.low))
                    .collect::<Vec<_>>()
                    .join(",")
            ));
        }
        Ok(self.factors.iter().map(|f| values[&f.name]).collect())
    }

    /// Write the model, unless [`Self::validate`] refuses it: a model file
    /// that `load` would call damaged is never written.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        self.validate().map_err(|(key, why)| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("{}: not written: {key}: {why}", path.display()),
            )
        })?;
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        crate::util::atomic::write_atomic(path, text.as_bytes())
    }

    pub fn load(path: &Path) -> Result<Self, String> {
        let text = crate::util::input::read_text(path)
            .map_err(|e| format!("{}: cannot read the model: {e}", path.display()))?;
        let model: FittedModel = serde_json::from_str(&text).map_err(|e| {
            format!(
                "{}:{}:{}: not a repose model file ({e}); models are written by `repose fit` as models/<response>.json",
                path.display(),
                e.line(),
                e.column()
            )
        })?;
        if model.schema != MODEL_SCHEMA {
            return Err(format!(
                "{}: model schema `{}` is not `{MODEL_SCHEMA}`; refit with this version of repose",
                path.display(),
                model.schema
            ));
        }
        model.validate().map_err(|(key, why)| {
            format!(
                "{}:{}: {why}; the file is damaged or edited by hand: refit with `repose fit` to write it again",
                path.display(),
                line_of(&text, key)
            )
        })?;
        Ok(model)
    }

    /// Check what a prediction relies on: sizes that agree, finite numbers,
    /// residual degrees of freedom. Returns the offending key and why.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let k = self.factors.len();
        let p = self.terms.len();
        if k == 0 {
            return Err(("factors", "the model has no factors".into()));
        }
        for f in &self.factors {
            if ![f.low, f.high, f.mean, f.sd].iter().all(|v| v.is_finite()) || f.sd <= 0.0 {
                return Err((
                    "factors",
                    format!(
                        "factor `{}` has a non-finite range or scaling, or sd {} ≤ 0",
                        f.name, f.sd
                    ),
                ));
            }
            if f.low >= f.high {
                return Err((
                    "factors",
                    format!(
                        "factor `{}` has the range {} to {}: low must be below high",
                        f.name, f.low, f.high
                    ),
                ));
            }
        }
        if p == 0 {
            return Err(("terms", "the model has no terms".into()));
        }
        for t in &self.terms {
            if t.powers.len() != k {
                return Err((
                    "terms",
                    format!(
                        "term `{}` has {} powers for {k} factors",
                        t.name,
                        t.powers.len()
                    ),
                ));
            }
            if !t.estimate_std.is_finite() {
                return Err((
                    "terms",
                    format!("term `{}` has a non-finite coefficient", t.name),
                ));
            }
            if t.estimate_std.abs() > MODEL_BOUND {
                return Err((
                    "terms",
                    format!(
                        "term `{}` has the coefficient {:e}, beyond any fit of a measured response (|c| > {MODEL_BOUND:e})",
                        t.name, t.estimate_std
                    ),
                ));
            }
        }
        if self.cov_unscaled.len() != p || self.cov_unscaled.iter().any(|r| r.len() != p) {
            return Err((
                "cov_unscaled",
                format!(
                    "cov_unscaled is {}×{} but the model has {p} terms",
                    self.cov_unscaled.len(),
                    self.cov_unscaled.first().map_or(0, Vec::len)
                ),
            ));
        }
        if self.cov_unscaled.iter().flatten().any(|v| !v.is_finite()) {
            return Err((
                "cov_unscaled",
                "cov_unscaled holds a non-finite value".into(),
            ));
        }
        if let Some(i) = (0..p).find(|&i| self.cov_unscaled[i][i] < 0.0) {
            return Err((
                "cov_unscaled",
                format!(
                    "cov_unscaled has the negative variance {} for term `{}`: its intervals would be NaN",
                    self.cov_unscaled[i][i], self.terms[i].name
                ),
            ));
        }
        if !(self.df_resid.is_finite() && self.df_resid >= 1.0) {
            return Err((
                "df_resid",
                format!(
                    "df_resid is {}: a model needs at least one residual degree of freedom (more runs than terms) for its intervals",
                    self.df_resid
                ),
            ));
        }
        // A least-squares fit of n runs on p terms leaves n − p; anything
        // else is an edit (and an absurd one, e.g. 1e10, would make every
        // interval a normal's while claiming a fit's).
        if self.df_resid != self.n_runs as f64 - p as f64 {
            return Err((
                "df_resid",
                format!(
                    "df_resid is {}, but a fit of {} runs on {p} terms leaves {}",
                    self.df_resid,
                    self.n_runs,
                    self.n_runs as f64 - p as f64
                ),
            ));
        }
        if !(self.rmse.is_finite() && (0.0..=MODEL_BOUND).contains(&self.rmse)) {
            return Err(("rmse", format!("rmse is {}", self.rmse)));
        }
        if let Some(b) = &self.bootstrap
            && let Some(d) = b
                .draws
                .iter()
                .find(|d| d.len() != p || d.iter().any(|v| !v.is_finite()))
        {
            return Err((
                "bootstrap",
                format!(
                    "a bootstrap draw has {} coefficients (or a non-finite one) for {p} terms",
                    d.len()
                ),
            ));
        }
        Ok(())
    }

    /// Factors of `natural` outside the model's fitted range, as
    /// "name = value (range low–high)".
    pub fn extrapolation(&self, natural: &[f64]) -> Vec<String> {
        self.factors
            .iter()
            .zip(natural)
            .filter(|(f, x)| **x < f.low.min(f.high) || **x > f.low.max(f.high))
            .map(|(f, x)| format!("{} = {x} (range {}–{})", f.name, f.low, f.high))
            .collect()
    }
}

/// The 1-based line of a model file where `"key":` first appears (1 if it
/// does not).
fn line_of(text: &str, key: &str) -> usize {
    let needle = format!("\"{key}\":");
    text.lines()
        .position(|l| l.contains(&needle))
        .map_or(1, |i| i + 1)
}
