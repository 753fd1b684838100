//! Tables written under the output folder, each as CSV and JSON.
//!
//! - `tables/<response>_coefficients.csv`: term, estimate (natural units),
//!   estimate_std (standardised factors), se, t, p, vif, ci_low, ci_high
//!   (bootstrap percentile interval of estimate_std).
//! - `tables/<response>_natural.csv`: the natural-unit equation: term,
//!   estimate, se, t, p (log10 factors enter as log10 of their value).
//! - `tables/<response>_anova.csv`: source, df, ss, ms, f, p.
//! - `tables/<response>_diagnostics.csv`: run, observed, fitted, residual,
//!   leverage, studentized, cooks_distance, flags.
//! - `fits.json` / `fits.csv`: one row per response: n_runs, terms, r2,
//!   r2_adj, r2_pred, rmse, press, transform, bootstrap, dropped runs.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::fit::FittedModel;
use crate::util::atomic::write_atomic;

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

fn write_csv(path: &Path, header: &[&str], rows: Vec<Vec<String>>) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(std::io::Error::other)?;
    for r in rows {
        w.write_record(&r).map_err(std::io::Error::other)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    write_atomic(path, &bytes)
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    write_atomic(path, text.as_bytes())
}

/// Write the per-response tables; returns the files written.
pub fn write_model_tables(dir: &Path, m: &FittedModel) -> std::io::Result<Vec<PathBuf>> {
    let layout = crate::layout::OutputLayout::new(dir);
    let r = &m.response;
    let coef = layout.table(r, "coefficients", "csv");
    write_csv(
        &coef,
        &[
            "term",
            "estimate",
            "estimate_std",
            "se",
            "t",
            "p",
            "vif",
            "ci_low",
            "ci_high",
        ],
        m.terms
            .iter()
            .map(|x| {
                vec![
                    x.name.clone(),
                    format!("{}", x.estimate),
                    format!("{}", x.estimate_std),
                    format!("{}", x.se),
                    format!("{}", x.t),
                    format!("{}", x.p),
                    opt(x.vif),
                    opt(x.ci_low),
                    opt(x.ci_high),
                ]
            })
            .collect(),
    )?;
    write_json(&layout.table(r, "coefficients", "json"), &m.terms)?;
    let nat = layout.table(r, "natural", "csv");
    write_csv(
        &nat,
        &["term", "estimate", "se", "t", "p"],
        m.natural
            .iter()
            .map(|x| {
                vec![
                    x.name.clone(),
                    format!("{}", x.estimate),
                    format!("{}", x.se),
                    format!("{}", x.t),
                    format!("{}", x.p),
                ]
            })
            .collect(),
    )?;
    write_json(&layout.table(r, "natural", "json"), &m.natural)?;
    let anova = layout.table(r, "anova", "csv");
    write_csv(
        &anova,
        &["source", "df", "ss", "ms", "f", "p"],
        m.anova
            .iter()
            .map(|a| {
                vec![
                    a.source.clone(),
                    format!("{}", a.df),
                    format!("{}", a.ss),
                    opt(a.ms),
                    opt(a.f),
                    opt(a.p),
                ]
            })
            .collect(),
    )?;
    write_json(&layout.table(r, "anova", "json"), &m.anova)?;
    let diag = layout.table(r, "diagnostics", "csv");
    write_csv(
        &diag,
        &[
            "run",
            "observed",
            "fitted",
            "residual",
            "leverage",
            "studentized",
            "cooks_distance",
            "flags",
        ],
        m.diagnostics
            .iter()
            .map(|d| {
                vec![
                    d.run.clone(),
                    format!("{}", d.observed),
                    format!("{}", d.fitted),
                    format!("{}", d.residual),
                    format!("{}", d.leverage),
                    format!("{}", d.studentized),
                    format!("{}", d.cooks_distance),
                    d.flags.join("; "),
                ]
            })
            .collect(),
    )?;
    write_json(&layout.table(r, "diagnostics", "json"), &m.diagnostics)?;
    Ok(vec![coef, nat, anova, diag])
}

/// One line of the fit summary.
#[derive(Clone, Debug, Serialize)]
pub struct FitSummaryRow {
    pub response: String,
    pub status: String,
    pub n_runs: Option<usize>,
    pub terms: Option<usize>,
    pub r2: Option<f64>,
    pub r2_adj: Option<f64>,
    pub r2_pred: Option<f64>,
    pub rmse: Option<f64>,
    pub press: Option<f64>,
    pub transform: String,
    pub bootstrap: String,
    pub dropped: Vec<String>,
}

impl FitSummaryRow {
    pub fn from_model(m: &FittedModel) -> Self {
        FitSummaryRow {
            response: m.response.clone(),
            status: "fitted".into(),
            n_runs: Some(m.n_runs),
            terms: Some(m.terms.len()),
            r2: Some(m.r2),
            r2_adj: Some(m.r2_adj),
            r2_pred: Some(m.r2_pred),
            rmse: Some(m.rmse),
            press: Some(m.press),
            transform: m.transform.describe(),
            bootstrap: m.bootstrap.as_ref().map_or("none".into(), |b| {
                format!(
                    "{:?} ({} of {} resamples used)",
                    b.kind,
                    b.draws.len(),
                    b.requested
                )
                .to_lowercase()
            }),
            dropped: m
                .dropped
                .iter()
                .map(|d| format!("run {}: {}", d.run, d.reason))
                .collect(),
        }
    }

    pub fn failed(response: &str, why: &str) -> Self {
        FitSummaryRow {
            response: response.into(),
            status: format!("not fitted: {why}"),
            n_runs: None,
            terms: None,
            r2: None,
            r2_adj: None,
            r2_pred: None,
            rmse: None,
            press: None,
            transform: String::new(),
            bootstrap: String::new(),
            dropped: vec![],
        }
    }
}

pub fn write_fit_summary(dir: &Path, rows: &[FitSummaryRow]) -> std::io::Result<()> {
    let layout = crate::layout::OutputLayout::new(dir);
    write_json(&layout.fits("json"), &rows)?;
    write_csv(
        &layout.fits("csv"),
        &[
            "response",
            "status",
            "n_runs",
            "terms",
            "r2",
            "r2_adj",
            "r2_pred",
            "rmse",
            "press",
            "transform",
            "bootstrap",
            "dropped",
        ],
        rows.iter()
            .map(|r| {
                vec![
                    r.response.clone(),
                    r.status.clone(),
                    r.n_runs.map_or(String::new(), |v| v.to_string()),
                    r.terms.map_or(String::new(), |v| v.to_string()),
                    opt(r.r2),
                    opt(r.r2_adj),
                    opt(r.r2_pred),
                    opt(r.rmse),
                    opt(r.press),
                    r.transform.clone(),
                    r.bootstrap.clone(),
                    r.dropped.join("; "),
                ]
            })
            .collect(),
    )
}
