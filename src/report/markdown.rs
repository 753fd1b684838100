//! `report.md`: the study's short report, linking every table and chart.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::factor::{Factor, Scale};
use crate::fit::FittedModel;
use crate::layout::OutputLayout;
use crate::store::RunRecord;

/// A section a later stage adds (charts, calibration, uncertainty).
pub struct Section {
    pub title: String,
    pub body: String,
}

fn fmt_p(p: f64) -> String {
    if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

/// What the report says of the study itself.
pub struct ReportHeader<'a> {
    pub name: &'a str,
    pub title: &'a str,
    pub description: &'a str,
    /// The study file's name as shown.
    pub source: String,
    pub seed: u64,
    pub factors: &'a [Factor],
    /// The term-selection threshold of the fits.
    pub alpha: f64,
}

/// Write `report.md` under `out`.
pub fn write_report(
    study: &ReportHeader<'_>,
    out: &Path,
    simulator: &str,
    records: &[Option<RunRecord>],
    fits: &[(String, Result<FittedModel, String>)],
    sections: &[Section],
) -> std::io::Result<PathBuf> {
    let layout = OutputLayout::new(out);
    let mut s = String::new();
    header(&mut s, study, simulator, records, &layout);
    failed_runs(&mut s, records);
    models_table(&mut s, study, fits);
    for (name, f) in fits {
        if let Ok(m) = f {
            model_section(&mut s, name, m, &layout);
        }
    }
    for sec in sections {
        let _ = writeln!(s, "## {}\n\n{}\n", sec.title, sec.body.trim_end());
    }
    let path = layout.report();
    crate::util::atomic::write_atomic(&path, s.as_bytes())?;
    let title = if study.title.is_empty() {
        study.name
    } else {
        study.title
    };
    super::html::write_html(layout.root(), title, &s)?;
    Ok(path)
}

/// Title, description, the study's line, simulator, design and factors,
/// and the time-series chart when one was drawn.
fn header(
    s: &mut String,
    study: &ReportHeader<'_>,
    simulator: &str,
    records: &[Option<RunRecord>],
    layout: &OutputLayout,
) {
    let title = if study.title.is_empty() {
        study.name
    } else {
        study.title
    };
    let _ = writeln!(s, "# {title}\n");
    if !study.description.is_empty() {
        let _ = writeln!(s, "{}\n", study.description);
    }
    let done = records
        .iter()
        .flatten()
        .filter(|r| r.result.failure.is_none())
        .count();
    let failed = records.iter().flatten().count() - done;
    let pending = records.iter().filter(|r| r.is_none()).count();
    let _ = writeln!(
        s,
        "Study `{}` ({}), seed {}.\n",
        study.name, study.source, study.seed
    );
    let _ = writeln!(s, "- Simulator: {simulator}");
    let _ = writeln!(
        s,
        "- Design: {} points; {done} done, {} failed, {pending} pending — [design.csv](design.csv), [results.csv](results.csv)",
        records.len(),
        failed
    );
    let _ = writeln!(
        s,
        "- Factors: {}\n",
        study
            .factors
            .iter()
            .map(|f| format!(
                "{} ({} to {} {}{})",
                f.name,
                f.low,
                f.high,
                f.unit,
                if f.scale == Scale::Log10 {
                    ", log10"
                } else {
                    ""
                }
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if layout.chart("time_series.svg").exists() {
        let _ = writeln!(
            s,
            "![Discharged mass, mass flow and kinetic energy of the runs](charts/time_series.svg)\n"
        );
    }
}

/// The failed runs with their reasons, when there are any.
fn failed_runs(s: &mut String, records: &[Option<RunRecord>]) {
    let failed: Vec<&RunRecord> = records
        .iter()
        .flatten()
        .filter(|r| r.result.failure.is_some())
        .collect();
    if !failed.is_empty() {
        let _ = writeln!(
            s,
            "## Failed runs\n\nKept in the design, left out of every fit (never read as zeros):\n"
        );
        for r in &failed {
            let _ = writeln!(
                s,
                "- run {}: {}",
                r.run,
                r.result.failure.as_deref().unwrap_or("")
            );
        }
        let _ = writeln!(s);
    }
}

/// The fitted models' summary table (a row per response, fitted or not).
fn models_table(
    s: &mut String,
    study: &ReportHeader<'_>,
    fits: &[(String, Result<FittedModel, String>)],
) {
    let _ = writeln!(s, "## Fitted models\n");
    let _ = writeln!(
        s,
        "Least squares on standardised factors (pivoted QR); terms selected by hierarchical backward elimination at p > {} unless switched off. Summary: [fits.csv](fits.csv).\n",
        study.alpha
    );
    let _ = writeln!(
        s,
        "| response | runs | terms | R² | adj. R² | pred. R² | RMSE | transform | model |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (name, f) in fits {
        match f {
            Ok(m) => {
                let _ = writeln!(
                    s,
                    "| {name} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} | [json](models/{name}.json), [coefficients](tables/{name}_coefficients.csv), [ANOVA](tables/{name}_anova.csv), [diagnostics](tables/{name}_diagnostics.csv) |",
                    m.n_runs,
                    m.terms.len(),
                    m.r2,
                    m.r2_adj,
                    m.r2_pred,
                    m.rmse,
                    m.transform.describe()
                );
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "| {name} | – | – | – | – | – | – | – | not fitted: {e} |"
                );
            }
        }
    }
    let _ = writeln!(s);
}

/// One model's section: its charts, tests, selection, bootstrap, terms,
/// left-out and flagged runs.
fn model_section(s: &mut String, name: &str, m: &FittedModel, layout: &OutputLayout) {
    let _ = writeln!(s, "### {name}\n");
    // Only the charts this run drew (pipeline/mod.rs says why one is
    // missing, e.g. no Pareto bars for an intercept-only model).
    let file = |chart: &str| crate::report::figures::model_chart_file(name, chart);
    let drawn = |chart: &str| layout.chart(&file(chart)).exists();
    for (chart, title, image) in [
        ("pareto", "Pareto graph of effects", true),
        ("adjusted", "Adjusted response graph", true),
        (
            "diagnostics",
            "Diagnostics: predicted against observed, residuals, normal quantiles",
            false,
        ),
    ] {
        let bang = if image { "!" } else { "" };
        let _ = if drawn(chart) {
            writeln!(s, "{bang}[{title}](charts/{})\n", file(chart))
        } else {
            writeln!(s, "*{title}: not drawn for this model.*\n")
        };
    }
    let model_row = m.anova.iter().find(|a| a.source == "Model");
    if model_row.is_some_and(|a| a.df == 0.0) {
        // No F test without terms (it would print F = -inf on 0 df).
        let _ = writeln!(
            s,
            "No terms beyond the intercept: the model is the mean of the runs."
        );
    } else if let Some(a) = model_row {
        let _ = writeln!(
            s,
            "Model F = {:.3} on {} and {} df, p = {}.",
            a.f.unwrap_or(f64::NAN),
            a.df,
            m.df_resid,
            fmt_p(a.p.unwrap_or(f64::NAN))
        );
    }
    if let Some(lof) = m.anova.iter().find(|a| a.source == "Lack of fit") {
        let _ = writeln!(
            s,
            "Lack of fit F = {:.3}, p = {}.",
            lof.f.unwrap_or(f64::NAN),
            fmt_p(lof.p.unwrap_or(f64::NAN))
        );
    }
    if let Some(sel) = &m.selection {
        if sel.removed.is_empty() {
            let _ = writeln!(s, "Term selection removed nothing.");
        } else {
            let _ = writeln!(
                s,
                "Term selection removed {} of {} terms: {}.",
                sel.removed.len(),
                sel.start_terms,
                sel.removed
                    .iter()
                    .map(|r| format!("{} (p = {})", r.term, fmt_p(r.p)))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    if let Some(b) = &m.bootstrap {
        let _ = writeln!(
            s,
            "Bootstrap: {} ({} of {} resamples used).",
            b.why,
            b.draws.len(),
            b.requested
        );
    }
    if let Some(a) = &m.transform_advice {
        let _ = writeln!(s, "Transform check (Box–Cox): {}.", a.message);
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| term | estimate (natural) | effect (standardised) | SE | t | p |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for t in &m.terms {
        let _ = writeln!(
            s,
            "| {} | {:.6e} | {:.4} | {:.4} | {:.3} | {} |",
            t.name,
            t.estimate,
            t.estimate_std,
            t.se,
            t.t,
            fmt_p(t.p)
        );
    }
    let _ = writeln!(s);
    if !m.dropped.is_empty() {
        let _ = writeln!(
            s,
            "Runs left out: {}.\n",
            m.dropped
                .iter()
                .map(|d| format!("{} ({})", d.run, d.reason))
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    let flagged: Vec<String> = m
        .diagnostics
        .iter()
        .filter(|d| !d.flags.is_empty())
        .map(|d| format!("run {}: {}", d.run, d.flags.join(", ")))
        .collect();
    if !flagged.is_empty() {
        let _ = writeln!(s, "Runs beyond the usual limits (kept; check them):\n");
        for f in flagged {
            let _ = writeln!(s, "- {f}");
        }
        let _ = writeln!(s);
    }
}
