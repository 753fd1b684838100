//! From fitted models to the charts of a study: the Pareto graph of
//! effects, the adjusted response graph, the diagnostics, per response.
//!
//! The adjusted points are partial residuals: for factor j and run i,
//! f_j(x_ij) + e_i, where f_j is the model with every other factor at its
//! mean over the runs (z = 0 on standardised factors) and e_i the run's
//! residual, both on the scale of the fit; a transformed response is shown
//! back on its own scale. The band is the 95 % confidence band of f_j, from
//! the bootstrap models when present, else from the model's covariance.

use std::path::{Path, PathBuf};

use super::charts::{
    self, AdjustedInput, AdjustedPanel, ChartError, DiagnosticsInput, EffectKind, FittedRun,
    OmittedRun, ParetoInput, ParetoOrder,
};
use crate::factor::Scale;
use crate::fit::FittedModel;
use crate::fit::bootstrap::percentile_interval;
use crate::fit::estimate::t_quantile;
use crate::fit::terms::Term;

/// Points along each factor's axis for the effect line.
const LINE_POINTS: usize = 41;

fn title(what: &str, label: &str) -> String {
    format!("{what}: {label}")
}

/// The Pareto graph input of a model: t values of every term but the
/// intercept, threshold the two-sided t critical value at `alpha`.
pub fn pareto_input(
    m: &FittedModel,
    response_label: &str,
    alpha: f64,
    order: ParetoOrder,
) -> ParetoInput {
    ParetoInput {
        title: title("Pareto graph of effects", response_label),
        response_label: response_label.to_string(),
        effects: m
            .terms
            .iter()
            .filter(|t| !t.powers.iter().all(|&p| p == 0))
            .map(|t| (t.name.clone(), t.t))
            .collect(),
        threshold: t_quantile(1.0 - alpha / 2.0, m.df_resid),
        value_kind: EffectKind::TValue,
        order,
    }
}

/// Natural value of a standardised factor value.
fn natural_of(m: &FittedModel, j: usize, z: f64) -> f64 {
    let f = &m.factors[j];
    let v = f.mean + z * f.sd;
    match f.scale {
        Scale::Linear => v,
        Scale::Log10 => 10f64.powf(v),
    }
}

/// The adjusted response graph input: one panel per factor in the model.
pub fn adjusted_input(
    m: &FittedModel,
    response_label: &str,
    factor_labels: &[String],
    design: &[(String, Vec<f64>)],
) -> AdjustedInput {
    let terms: Vec<Term> = m.term_list();
    let b = m.coefficients_std();
    let k = m.factors.len();
    let tq = t_quantile(0.975, m.df_resid);
    let s2 = m.rmse * m.rmse;
    let inv = |w: f64| m.transform.invert(w);
    let residual: Vec<f64> = m.diagnostics.iter().map(|d| d.residual).collect();
    let mut panels = Vec::new();
    for j in 0..k {
        if !terms.iter().any(|t| t.powers[j] > 0) {
            continue;
        }
        let f = &m.factors[j];
        // Effect on the fit's scale at standardised value z_j, others at 0.
        let row = |zj: f64| -> Vec<f64> {
            let mut z = vec![0.0; k];
            z[j] = zj;
            terms.iter().map(|t| t.eval(&z)).collect()
        };
        let effect = |zj: f64| -> f64 { row(zj).iter().zip(&b).map(|(r, c)| r * c).sum() };
        let (zlo, zhi) = (
            (f.to_model(f.low) - f.mean) / f.sd,
            (f.to_model(f.high) - f.mean) / f.sd,
        );
        let mut line = Vec::with_capacity(LINE_POINTS);
        let mut band = Vec::with_capacity(LINE_POINTS);
        for i in 0..LINE_POINTS {
            let zj = zlo + (zhi - zlo) * i as f64 / (LINE_POINTS - 1) as f64;
            let x = natural_of(m, j, zj);
            let r = row(zj);
            let w = effect(zj);
            line.push((x, inv(w)));
            let (lo, hi) = match &m.bootstrap {
                Some(bs) if !bs.draws.is_empty() => {
                    let vals: Vec<f64> = bs
                        .draws
                        .iter()
                        .map(|d| inv(d.iter().zip(&r).map(|(c, x)| c * x).sum()))
                        .collect();
                    percentile_interval(&vals, 0.95)
                }
                _ => {
                    let mut q = 0.0;
                    for (a, ra) in r.iter().enumerate() {
                        for (c, rc) in r.iter().enumerate() {
                            q += ra * m.cov_unscaled[a][c] * rc;
                        }
                    }
                    let h = tq * (s2 * q).sqrt();
                    (inv(w - h), inv(w + h))
                }
            };
            band.push((x, lo, hi));
        }
        // Partial residuals of the runs that entered the fit.
        let points: Vec<(f64, f64)> = m
            .diagnostics
            .iter()
            .zip(&residual)
            .filter_map(|(d, e)| {
                let xv = design
                    .iter()
                    .find(|(run, _)| run == &d.run)?
                    .1
                    .get(j)
                    .copied()?;
                let zj = (f.to_model(xv) - f.mean) / f.sd;
                Some((xv, inv(effect(zj) + e)))
            })
            .collect();
        panels.push(AdjustedPanel {
            factor_label: factor_labels
                .get(j)
                .cloned()
                .unwrap_or_else(|| f.name.clone()),
            log_x: f.scale == Scale::Log10,
            points,
            line,
            band,
        });
    }
    let band_source = match &m.bootstrap {
        Some(b) if !b.draws.is_empty() => format!(
            "band: 95 % percentile interval of {} bootstrap refits",
            b.draws.len()
        ),
        _ => "band: 95 % confidence interval of the model".to_string(),
    };
    let mut notes = vec![format!("other factors at their means; {band_source}")];
    if !m.dropped.is_empty() {
        notes.push(format!(
            "{} run(s) not in the fit: {}",
            m.dropped.len(),
            m.dropped
                .iter()
                .map(|d| d.run.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    AdjustedInput {
        title: title("Adjusted response graph", response_label),
        response_label: response_label.to_string(),
        panels,
        notes,
    }
}

/// The diagnostics input of a model.
pub fn diagnostics_input(m: &FittedModel, response_label: &str) -> DiagnosticsInput {
    DiagnosticsInput {
        title: title("Model diagnostics", response_label),
        response_label: response_label.to_string(),
        runs: m
            .diagnostics
            .iter()
            .map(|d| FittedRun {
                id: d.run.clone(),
                observed: m.transform.invert(d.observed),
                fitted: m.transform.invert(d.fitted),
            })
            .collect(),
        omitted: m
            .dropped
            .iter()
            .map(|d| OmittedRun {
                id: d.run.clone(),
                reason: if d.reason.contains("blocked") {
                    "blocked".into()
                } else if d.reason.contains("excluded") {
                    "excluded".into()
                } else {
                    "missing".into()
                },
            })
            .collect(),
    }
}

/// Write the charts of one response under `dir/charts/`.
pub fn write_model_charts(
    dir: &Path,
    m: &FittedModel,
    response_label: &str,
    factor_labels: &[String],
    design: &[(String, Vec<f64>)],
    alpha: f64,
) -> Result<ModelCharts, ChartError> {
    let c = crate::layout::OutputLayout::new(dir).charts_dir();
    std::fs::create_dir_all(&c).map_err(|e| ChartError::Draw(format!("{}: {e}", c.display())))?;
    let r = &m.response;
    let mut out = ModelCharts::default();
    // Each chart on its own: one that cannot be drawn (an intercept-only
    // model has no Pareto bars) neither stops the others nor leaves an
    // older run's file behind to be taken for this one.
    let charts: [(String, Result<String, ChartError>); 3] = [
        (
            model_chart_file(r, "pareto"),
            charts::pareto_graph(&pareto_input(m, response_label, alpha, ParetoOrder::Signed)),
        ),
        (
            model_chart_file(r, "adjusted"),
            charts::adjusted_response_graph(&adjusted_input(
                m,
                response_label,
                factor_labels,
                design,
            )),
        ),
        (
            model_chart_file(r, "diagnostics"),
            charts::diagnostics_graph(&diagnostics_input(m, response_label)),
        ),
    ];
    for (name, svg) in charts {
        let p = c.join(&name);
        match svg {
            Ok(svg) => {
                charts::write_svg(&p, &svg)
                    .map_err(|e| ChartError::Draw(format!("{}: {e}", p.display())))?;
                out.written.push(p);
            }
            Err(e) => {
                if p.exists() {
                    std::fs::remove_file(&p)
                        .map_err(|e| ChartError::Draw(format!("{}: {e}", p.display())))?;
                }
                out.not_drawn.push((name, e.to_string()));
            }
        }
    }
    Ok(out)
}

/// The file under `charts/` of a model chart (`kind`: pareto, adjusted or
/// diagnostics), for the writer and the report that links it.
pub fn model_chart_file(response: &str, kind: &str) -> String {
    format!("{response}_{kind}.svg")
}

/// The charts of one model: the files written, and the charts that could
/// not be drawn with the reason.
#[derive(Debug, Default)]
pub struct ModelCharts {
    pub written: Vec<PathBuf>,
    pub not_drawn: Vec<(String, String)>,
}

/// Read a run's time series (`series.csv`: t_s, discharged_g, in_funnel_g,
/// ke_translational_j) into the chart's input.
fn read_series(path: &Path, label: String) -> Option<charts::RunSeries> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let (mut t, mut m, mut ke) = (Vec::new(), Vec::new(), Vec::new());
    for rec in r.records() {
        let rec = rec.ok()?;
        t.push(rec.get(0)?.parse::<f64>().ok()?);
        m.push(rec.get(1)?.parse::<f64>().ok()?);
        ke.push(rec.get(3)?.parse::<f64>().ok()? * 1e3);
    }
    (!t.is_empty()).then_some(charts::RunSeries {
        label,
        time_s: t,
        discharged_mass_g: m,
        mass_flow_g: None,
        kinetic_energy_mj: Some(ke),
    })
}

/// The discharge time series of up to `max_runs` runs on one chart
/// (`charts/time_series.svg`), from the runs' `series.csv` files; `None`
/// when no run recorded one (a replay, say).
pub fn write_time_series_chart(
    dir: &Path,
    points: &[(String, Vec<f64>)],
    names: &[String],
    max_runs: usize,
) -> Result<Option<PathBuf>, ChartError> {
    let layout = crate::layout::OutputLayout::new(dir);
    let mut runs = Vec::new();
    for (i, (run, x)) in points.iter().enumerate() {
        if runs.len() >= max_runs {
            break;
        }
        let path = layout.point_series(i);
        let at: Vec<String> = names
            .iter()
            .zip(x)
            .map(|(n, v)| format!("{n} {}", super::charts::style::fmt_num(*v)))
            .collect();
        if let Some(s) = read_series(&path, format!("run {run} ({})", at.join(", "))) {
            runs.push(s);
        }
    }
    if runs.is_empty() {
        return Ok(None);
    }
    // More lines than `max_runs` are unreadable; the title says when the
    // chart leaves runs out, so no reader takes it for the whole design.
    let title = if runs.len() < points.len() {
        format!(
            "Discharge of {} of the {} simulated runs",
            runs.len(),
            points.len()
        )
    } else {
        "Discharge of the simulated runs".into()
    };
    let svg = charts::time_series_graph(&charts::SeriesInput {
        title,
        runs,
        flow_window_s: 0.025,
    })?;
    let p = layout.chart("time_series.svg");
    std::fs::create_dir_all(p.parent().expect("has a parent"))
        .map_err(|e| ChartError::Draw(e.to_string()))?;
    charts::write_svg(&p, &svg).map_err(|e| ChartError::Draw(format!("{}: {e}", p.display())))?;
    Ok(Some(p))
}
