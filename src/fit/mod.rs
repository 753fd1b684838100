//! Response-surface fitting: terms, least squares, ANOVA, term selection,
//! bootstrap, diagnostics and transforms.
//!
//! [`fit_response`] carries one response from its runs to a
//! [`FittedModel`]: it drops runs without a value (saying why), applies the
//! transform, standardises the factors, fits, eliminates terms, bootstraps,
//! and converts the coefficients to natural units.

pub mod bootstrap;
pub mod estimate;
pub mod model;
pub mod natural;
pub mod ols;
pub mod select;
pub mod terms;
pub mod transform;

use std::fmt;

use faer::Mat;
use serde::{Deserialize, Serialize};

pub use bootstrap::{BootstrapKind, BootstrapSpec};
pub use model::{FittedModel, Prediction};
pub use terms::Term;
pub use transform::Transform;

use crate::factor::Factor;
use estimate::{EstimateError, estimate};
use model::{DroppedRun, FactorScaling, MODEL_SCHEMA, NaturalRow, TermRow};
use natural::NaturalMap;
use select::{Removal, SelectionLog, next_removal};
use transform::boxcox_lambda;

/// The runs of one response: factor values in natural units, and the
/// response value or the reason it is missing.
#[derive(Clone, Debug)]
pub struct ResponseData {
    pub response: String,
    pub unit: String,
    pub factors: Vec<Factor>,
    pub runs: Vec<String>,
    pub x: Vec<Vec<f64>>,
    pub y: Vec<Result<f64, String>>,
}

/// Which transform to use for a response.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TransformChoice {
    #[default]
    None,
    Log,
    /// Box–Cox with the given λ, or the maximum-likelihood λ if none.
    BoxCox {
        lambda: Option<f64>,
    },
}

/// How to fit one response.
#[derive(Clone, Debug)]
pub struct FitOptions {
    pub terms: Vec<Term>,
    pub select: bool,
    pub alpha: f64,
    pub transform: TransformChoice,
    pub bootstrap: Option<BootstrapSpec>,
    pub seed: u64,
    /// Runs left out of this response by the study, with the reason.
    pub exclude: Vec<(String, String)>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FitError {
    TooFewRuns {
        response: String,
        runs: usize,
        terms: usize,
    },
    ConstantFactor {
        response: String,
        factor: String,
    },
    Aliased {
        response: String,
        message: String,
    },
    Transform {
        response: String,
        run: String,
        value: f64,
    },
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::TooFewRuns {
                response,
                runs,
                terms,
            } => write!(
                f,
                "response `{response}`: {runs} usable runs for {terms} model terms; a fit needs more runs than terms: add runs or drop terms (for example `terms = \"...\"` in [fit], or `--terms`)"
            ),
            FitError::ConstantFactor { response, factor } => write!(
                f,
                "response `{response}`: factor `{factor}` has the same value in every usable run; remove its terms from the model"
            ),
            FitError::Aliased { response, message } => write!(
                f,
                "response `{response}`: {message}; drop one of the aliased terms from the model or add runs that separate them"
            ),
            FitError::Transform {
                response,
                run,
                value,
            } => write!(
                f,
                "response `{response}`: run {run} has value {value}, which a log or Box-Cox transform cannot take (values must be > 0); use no transform, or exclude the run with a reason"
            ),
        }
    }
}

impl std::error::Error for FitError {}

/// Runs at identical factor settings share a group (for pure error).
fn replicate_groups(x: &[Vec<f64>]) -> Vec<usize> {
    let mut keys: Vec<&Vec<f64>> = Vec::new();
    x.iter()
        .map(|row| match keys.iter().position(|k| *k == row) {
            Some(g) => g,
            None => {
                keys.push(row);
                keys.len() - 1
            }
        })
        .collect()
}

/// Fit one response.
pub fn fit_response(data: &ResponseData, opts: &FitOptions) -> Result<FittedModel, FitError> {
    let response = data.response.clone();
    let names: Vec<String> = data.factors.iter().map(|f| f.name.clone()).collect();
    // 1. The usable runs, and why the others are out.
    let usable = usable_runs(data, opts);
    let n = usable.ys.len();
    if n <= opts.terms.len() {
        return Err(FitError::TooFewRuns {
            response,
            runs: n,
            terms: opts.terms.len(),
        });
    }
    // 2. Standardised factors on the model scale.
    let (scaling, z) = standardise(data, opts, &usable.xs)?;
    let groups = replicate_groups(&usable.xs);
    let fail = |e: EstimateError, terms: &[Term]| estimate_error(e, &response, &names, terms);
    // 3. The transform.
    let transform = choose_transform(opts, &z, &usable.ys, &fail)?;
    for (run, &v) in usable.runs.iter().zip(&usable.ys) {
        if !transform.accepts(v) {
            return Err(FitError::Transform {
                response,
                run: run.clone(),
                value: v,
            });
        }
    }
    let w: Vec<f64> = usable.ys.iter().map(|&v| transform.apply(v)).collect();
    // 4. Fit, then eliminate terms while the least significant is above alpha.
    let fit_terms = |t: &[Term]| {
        let x = terms::model_matrix(t, &z);
        estimate(&x, &w, &groups, &usable.runs)
            .map(|r| (r, x))
            .map_err(|e| fail(e, t))
    };
    let mut terms_now = opts.terms.clone();
    let ((mut est, mut diag), mut x) = fit_terms(&terms_now)?;
    let selection = if opts.select {
        let mut removed = Vec::new();
        while let Some(j) = next_removal(&terms_now, &est.p_values, opts.alpha) {
            removed.push(Removal {
                term: terms_now[j].name(&names),
                p: est.p_values[j],
            });
            terms_now.remove(j);
            ((est, diag), x) = fit_terms(&terms_now)?;
        }
        Some(SelectionLog {
            alpha: opts.alpha,
            start_terms: opts.terms.len(),
            removed,
        })
    } else {
        None
    };
    // 5. What the residuals say about a transform (only if none was chosen).
    let transform_advice = if transform == Transform::None {
        ols::LeastSquares::new(x.as_ref())
            .ok()
            .and_then(|ls| boxcox_lambda(&ls, &w))
    } else {
        None
    };
    // 6. Bootstrap of the final model.
    let boot = match &opts.bootstrap {
        Some(spec) => Some(
            bootstrap::bootstrap(&x, &w, spec, opts.seed)
                .map_err(|r| fail(EstimateError::Rank(r), &terms_now))?,
        ),
        None => None,
    };
    // 7. Natural units, the table of terms and what to warn about.
    let natural = natural_rows(&terms_now, &scaling, &est, &names);
    let term_rows = term_rows(&terms_now, &natural, &est, boot.as_ref(), &names);
    let condition_number = condition_number(&x);
    let warnings = fit_warnings(condition_number, &diag);
    Ok(FittedModel {
        schema: MODEL_SCHEMA.to_string(),
        response: data.response.clone(),
        unit: data.unit.clone(),
        n_runs: n,
        runs: usable.runs,
        transform,
        factors: scaling,
        terms: term_rows,
        natural,
        r2: est.r2,
        r2_adj: est.r2_adj,
        r2_pred: est.r2_pred,
        rmse: est.rmse,
        press: est.press,
        df_resid: est.df_resid,
        f_model: est.f_model,
        p_model: est.p_model,
        condition_number,
        anova: est.anova,
        cov_unscaled: (0..est.p)
            .map(|i| (0..est.p).map(|j| est.cov_unscaled[(i, j)]).collect())
            .collect(),
        diagnostics: diag,
        dropped: usable.dropped,
        selection,
        transform_advice,
        bootstrap: boot,
        warnings,
    })
}

/// The runs a fit can use, and why each other one is out.
struct Usable {
    runs: Vec<String>,
    xs: Vec<Vec<f64>>,
    ys: Vec<f64>,
    dropped: Vec<DroppedRun>,
}

fn usable_runs(data: &ResponseData, opts: &FitOptions) -> Usable {
    let mut u = Usable {
        runs: Vec::new(),
        xs: Vec::new(),
        ys: Vec::new(),
        dropped: Vec::new(),
    };
    for ((run, x), y) in data.runs.iter().zip(&data.x).zip(&data.y) {
        let drop = |reason: String| DroppedRun {
            run: run.clone(),
            reason,
        };
        if let Some((_, why)) = opts.exclude.iter().find(|(r, _)| r == run) {
            u.dropped
                .push(drop(format!("excluded by the study: {why}")));
            continue;
        }
        match y {
            Ok(v) if v.is_finite() => {
                u.runs.push(run.clone());
                u.xs.push(x.clone());
                u.ys.push(*v);
            }
            Ok(v) => u.dropped.push(drop(format!("value {v} is not a number"))),
            Err(why) => u.dropped.push(drop(why.clone())),
        }
    }
    u
}

/// Each factor on its model scale, centred and scaled by the runs' mean
/// and standard deviation, and the runs in those units. A factor that does
/// not vary is an error when a term uses it.
fn standardise(
    data: &ResponseData,
    opts: &FitOptions,
    xs: &[Vec<f64>],
) -> Result<(Vec<FactorScaling>, Vec<Vec<f64>>), FitError> {
    let m: Vec<Vec<f64>> = xs
        .iter()
        .map(|r| {
            data.factors
                .iter()
                .zip(r)
                .map(|(f, v)| f.to_model(*v))
                .collect()
        })
        .collect();
    let mut scaling = Vec::with_capacity(data.factors.len());
    for (i, f) in data.factors.iter().enumerate() {
        let col: Vec<f64> = m.iter().map(|r| r[i]).collect();
        let (mean, mut sd) = crate::util::stats::mean_sd(&col);
        if sd.is_nan() || sd <= 1e-12 * mean.abs().max(1e-300) {
            if opts.terms.iter().any(|t| t.powers[i] > 0) {
                return Err(FitError::ConstantFactor {
                    response: data.response.clone(),
                    factor: f.name.clone(),
                });
            }
            sd = 1.0;
        }
        scaling.push(FactorScaling {
            name: f.name.clone(),
            unit: f.unit.clone(),
            scale: f.scale,
            low: f.low,
            high: f.high,
            mean,
            sd,
        });
    }
    let z = m
        .iter()
        .map(|r| {
            r.iter()
                .zip(&scaling)
                .map(|(v, s)| (v - s.mean) / s.sd)
                .collect()
        })
        .collect();
    Ok((scaling, z))
}

/// An estimation error as the fit's error, naming the terms.
fn estimate_error(e: EstimateError, response: &str, names: &[String], terms: &[Term]) -> FitError {
    match e {
        EstimateError::TooFewRuns { runs, terms } | EstimateError::NoResidualDf { runs, terms } => {
            FitError::TooFewRuns {
                response: response.to_string(),
                runs,
                terms,
            }
        }
        EstimateError::Rank(r) => {
            let tn: Vec<String> = terms.iter().map(|t| t.name(names)).collect();
            FitError::Aliased {
                response: response.to_string(),
                message: r.describe(&tn),
            }
        }
    }
}

/// The study's transform; Box–Cox without a λ takes the maximum-likelihood
/// one of the full model (1 when there is none).
fn choose_transform(
    opts: &FitOptions,
    z: &[Vec<f64>],
    ys: &[f64],
    fail: &dyn Fn(EstimateError, &[Term]) -> FitError,
) -> Result<Transform, FitError> {
    Ok(match opts.transform {
        TransformChoice::None => Transform::None,
        TransformChoice::Log => Transform::Log,
        TransformChoice::BoxCox { lambda: Some(l) } => Transform::BoxCox { lambda: l },
        TransformChoice::BoxCox { lambda: None } => {
            let x = terms::model_matrix(&opts.terms, z);
            let ls = ols::LeastSquares::new(x.as_ref())
                .map_err(|r| fail(EstimateError::Rank(r), &opts.terms))?;
            match boxcox_lambda(&ls, ys) {
                Some(a) => Transform::BoxCox { lambda: a.lambda },
                None => Transform::BoxCox { lambda: 1.0 },
            }
        }
    })
}

/// The coefficients in natural units, with their standard errors.
fn natural_rows(
    terms: &[Term],
    scaling: &[FactorScaling],
    est: &estimate::Estimate,
    names: &[String],
) -> Vec<NaturalRow> {
    let centre: Vec<f64> = scaling.iter().map(|s| s.mean).collect();
    let spread: Vec<f64> = scaling.iter().map(|s| s.sd).collect();
    let nat = NaturalMap::new(terms, &centre, &spread);
    let bn = nat.coefficients(&est.coefficients);
    let cov_scaled = Mat::from_fn(est.p, est.p, |i, j| est.sigma2 * est.cov_unscaled[(i, j)]);
    let se_n = nat.standard_errors(&cov_scaled);
    nat.terms
        .iter()
        .zip(bn.iter().zip(&se_n))
        .map(|(t, (b, s))| NaturalRow {
            name: t.name(names),
            powers: t.powers.clone(),
            estimate: *b,
            se: *s,
            t: b / s,
            p: estimate::t_p_value(b / s, est.df_resid),
        })
        .collect()
}

/// One row per term of the final model: natural and standardised
/// estimates, their tests, VIF and the bootstrap interval.
fn term_rows(
    terms: &[Term],
    natural: &[NaturalRow],
    est: &estimate::Estimate,
    boot: Option<&bootstrap::BootstrapResult>,
    names: &[String],
) -> Vec<TermRow> {
    terms
        .iter()
        .enumerate()
        .map(|(j, t)| {
            let ci = boot.map(|b| b.coefficient_interval(j));
            TermRow {
                name: t.name(names),
                powers: t.powers.clone(),
                estimate: natural
                    .iter()
                    .find(|r| r.powers == t.powers)
                    .map_or(f64::NAN, |r| r.estimate),
                estimate_std: est.coefficients[j],
                se: est.standard_errors[j],
                t: est.t[j],
                p: est.p_values[j],
                vif: if t.is_intercept() {
                    None
                } else {
                    Some(est.vif[j])
                },
                ci_low: ci.map(|c| c.0),
                ci_high: ci.map(|c| c.1),
            }
        })
        .collect()
}

/// The model matrix's condition number on standardised factors (infinite
/// when singular).
fn condition_number(x: &Mat<f64>) -> f64 {
    x.singular_values()
        .ok()
        .and_then(|s| {
            let max = s.iter().cloned().fold(0.0, f64::max);
            let min = s.iter().cloned().fold(f64::INFINITY, f64::min);
            (min > 0.0).then_some(max / min)
        })
        .unwrap_or(f64::INFINITY)
}

/// An ill-conditioned model matrix, and every run the diagnostics flag.
fn fit_warnings(condition_number: f64, diag: &[estimate::RunDiagnostic]) -> Vec<String> {
    let mut warnings = Vec::new();
    if condition_number > 1e6 {
        warnings.push(format!(
            "the model matrix is ill-conditioned (condition number {condition_number:.3e} on standardised factors): coefficients are unreliable"
        ));
    }
    for d in diag {
        if !d.flags.is_empty() {
            warnings.push(format!("run {}: {}", d.run, d.flags.join("; ")));
        }
    }
    warnings
}
