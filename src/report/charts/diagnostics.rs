//! Model diagnostics: predicted against observed (with the 1:1 line),
//! residuals against fitted (with the zero line) and the normal quantile plot
//! of the residuals (with the normal line of their mean and SD).

use plotters::coord::Shift;
use plotters::prelude::*;
use statrs::distribution::{ContinuousCDF, Normal};

use super::ChartError;
use super::style::{self, AxisScale, BLUE, LegendEntry, MARGIN, PanelSpec, REFERENCE, Swatch};
use super::svg::render;

const CHART: &str = "diagnostics";

/// A run that entered the fit.
#[derive(Debug, Clone)]
pub struct FittedRun {
    pub id: String,
    pub observed: f64,
    /// The model's prediction at the run's settings.
    pub fitted: f64,
}

/// A run of the design that did not enter the fit.
#[derive(Debug, Clone)]
pub struct OmittedRun {
    pub id: String,
    /// Why, in a word or two: "blocked", "missing", "failed".
    pub reason: String,
}

/// Everything the diagnostic charts show.
#[derive(Debug, Clone)]
pub struct DiagnosticsInput {
    pub title: String,
    /// Response with its unit, e.g. "angle of repose (°)".
    pub response_label: String,
    pub runs: Vec<FittedRun>,
    /// Listed in a note on every diagnostic chart.
    pub omitted: Vec<OmittedRun>,
}

/// Normal scores of a sample of `n`: the standard normal quantiles at Blom's
/// plotting positions (i − 3/8) / (n + 1/4), i = 1..n, in increasing order.
pub fn normal_scores(n: usize) -> Vec<f64> {
    let z = Normal::standard();
    (1..=n)
        .map(|i| z.inverse_cdf((i as f64 - 0.375) / (n as f64 + 0.25)))
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    PredictedObserved,
    ResidualsFitted,
    NormalQuantile,
}

const PANEL_W: u32 = 440;
const PANEL_H: u32 = 400;

/// Predicted against observed with the 1:1 line.
pub fn predicted_vs_observed_graph(input: &DiagnosticsInput) -> Result<String, ChartError> {
    draw(input, &[Kind::PredictedObserved])
}

/// Residuals against fitted values with the zero line.
pub fn residuals_vs_fitted_graph(input: &DiagnosticsInput) -> Result<String, ChartError> {
    draw(input, &[Kind::ResidualsFitted])
}

/// Normal quantile plot of the residuals.
pub fn normal_quantile_graph(input: &DiagnosticsInput) -> Result<String, ChartError> {
    draw(input, &[Kind::NormalQuantile])
}

/// The three diagnostic panels side by side in one chart.
pub fn diagnostics_graph(input: &DiagnosticsInput) -> Result<String, ChartError> {
    draw(
        input,
        &[
            Kind::PredictedObserved,
            Kind::ResidualsFitted,
            Kind::NormalQuantile,
        ],
    )
}

fn check(input: &DiagnosticsInput) -> Result<(), ChartError> {
    if input.runs.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: "no fitted runs".into(),
        });
    }
    if let Some(r) = input
        .runs
        .iter()
        .find(|r| !(r.observed.is_finite() && r.fitted.is_finite()))
    {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: format!(
                "run {} has observed {} and fitted {}; list it as omitted instead",
                r.id, r.observed, r.fitted
            ),
        });
    }
    Ok(())
}

/// "2 runs not shown: 7 (blocked), 12 (missing)."
fn omitted_note(omitted: &[OmittedRun]) -> Option<String> {
    if omitted.is_empty() {
        return None;
    }
    let list: Vec<String> = omitted
        .iter()
        .map(|o| format!("{} ({})", o.id, o.reason))
        .collect();
    Some(format!(
        "{} run{} not shown: {}.",
        omitted.len(),
        if omitted.len() == 1 { "" } else { "s" },
        list.join(", ")
    ))
}

fn draw(input: &DiagnosticsInput, kinds: &[Kind]) -> Result<String, ChartError> {
    check(input)?;
    let width = kinds.len() as u32 * PANEL_W + 2 * MARGIN;
    let mut notes = vec![format!(
        "Response: {}. {} in the fit.",
        input.response_label,
        style::count(input.runs.len(), "run")
    )];
    notes.extend(omitted_note(&input.omitted));
    let mut legend = vec![LegendEntry::new(Swatch::Marker(BLUE), "run")];
    for k in kinds {
        legend.push(LegendEntry::new(
            Swatch::Dashed(REFERENCE),
            match k {
                Kind::PredictedObserved => "1:1 line",
                Kind::ResidualsFitted => "zero line",
                Kind::NormalQuantile => "normal line (residuals' mean and SD)",
            },
        ));
    }
    let title_h = style::title_height(&input.title, width);
    let notes_h = style::notes_height(&notes, width);
    let legend_h = style::legend_height(&legend, width);
    let top_h = title_h + notes_h + 4 + legend_h + 6;
    let height = top_h + PANEL_H + MARGIN;

    render(width, height, |root| {
        style::draw_title(root, &input.title)?;
        style::draw_notes(root, &notes, title_h)?;
        style::draw_legend(root, &legend, title_h + notes_h + 4)?;
        let (_, body) = root.split_vertically(top_h);
        let body = body.margin(0, MARGIN, MARGIN, MARGIN);
        let cells = body.split_evenly((1, kinds.len()));
        for (k, cell) in kinds.iter().zip(cells.iter()) {
            panel(&cell.margin(4, 8, 4, 8), *k, input)?;
        }
        Ok(())
    })
}

fn panel(
    area: &DrawingArea<SVGBackend, Shift>,
    kind: Kind,
    input: &DiagnosticsInput,
) -> Result<(), ChartError> {
    let resp = &input.response_label;
    let residuals: Vec<f64> = input.runs.iter().map(|r| r.observed - r.fitted).collect();
    let (caption, points, x_desc, y_desc): (&str, Vec<(f64, f64)>, String, String) = match kind {
        Kind::PredictedObserved => (
            "Predicted against observed",
            input.runs.iter().map(|r| (r.observed, r.fitted)).collect(),
            format!("observed {resp}"),
            format!("predicted {resp}"),
        ),
        Kind::ResidualsFitted => (
            "Residuals against fitted",
            input
                .runs
                .iter()
                .zip(&residuals)
                .map(|(r, e)| (r.fitted, *e))
                .collect(),
            format!("fitted {resp}"),
            format!("residual {resp}"),
        ),
        Kind::NormalQuantile => {
            let mut sorted = residuals.clone();
            sorted.sort_by(f64::total_cmp);
            (
                "Normal quantile plot of residuals",
                normal_scores(sorted.len())
                    .into_iter()
                    .zip(sorted)
                    .collect(),
                "standard normal quantile (-)".to_string(),
                format!("residual {resp}"),
            )
        }
    };
    let (x_range, y_range) = match kind {
        // Same scale on both axes so the 1:1 line is the diagonal.
        Kind::PredictedObserved => {
            let r = style::padded_range(points.iter().flat_map(|p| [p.0, p.1]), 0.06);
            (r, r)
        }
        // Zero in the middle: the eye judges the spread on either side.
        Kind::ResidualsFitted => {
            let m = residuals.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            (
                style::padded_range(points.iter().map(|p| p.0), 0.06),
                style::padded_range([-m, m], 0.08),
            )
        }
        Kind::NormalQuantile => (
            style::padded_range(points.iter().map(|p| p.0), 0.08),
            style::padded_range(points.iter().map(|p| p.1), 0.08),
        ),
    };
    let spec = PanelSpec {
        caption: Some(caption.to_string()),
        x_range,
        y_range,
        x_scale: AxisScale::Linear,
        x_desc,
        y_desc,
        min_y_area: 0,
    };
    let mut chart = style::xy_panel(area, &spec)?;
    let reference: Vec<(f64, f64)> = match kind {
        Kind::PredictedObserved => vec![(x_range.0, x_range.0), (x_range.1, x_range.1)],
        Kind::ResidualsFitted => vec![(x_range.0, 0.0), (x_range.1, 0.0)],
        Kind::NormalQuantile => {
            let n = residuals.len() as f64;
            let mean = residuals.iter().sum::<f64>() / n;
            let sd = if residuals.len() > 1 {
                (residuals.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            // The line is clipped to the y range by hand: plotters does not clip.
            clip_line(x_range, y_range, mean, sd)
        }
    };
    if reference.len() == 2 {
        chart.draw_series(DashedLineSeries::new(
            reference,
            8,
            5,
            REFERENCE.stroke_width(2),
        ))?;
    }
    chart.draw_series(
        points
            .iter()
            .map(|&p| Circle::new(p, 4, BLUE.mix(0.85).filled())),
    )?;
    Ok(())
}

/// The part of y = a + b x inside the box, as its two end points (none if
/// the line misses the box).
fn clip_line(x: (f64, f64), y: (f64, f64), a: f64, b: f64) -> Vec<(f64, f64)> {
    let (mut x0, mut x1) = x;
    if b != 0.0 {
        let (xa, xb) = ((y.0 - a) / b, (y.1 - a) / b);
        let (lo, hi) = if xa < xb { (xa, xb) } else { (xb, xa) };
        x0 = x0.max(lo);
        x1 = x1.min(hi);
    } else if a < y.0 || a > y.1 {
        return vec![];
    }
    if x0 >= x1 {
        return vec![];
    }
    vec![(x0, a + b * x0), (x1, a + b * x1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_scores_match_scipy() {
        // scipy.stats.norm.ppf((np.arange(1, 6) - 0.375) / 5.25), scipy 1.17.1
        let expected = [
            -1.179_761_117_612,
            -0.497_200_570_682,
            0.0,
            0.497_200_570_682,
            1.179_761_117_612,
        ];
        for (z, e) in normal_scores(5).iter().zip(expected) {
            assert!((z - e).abs() < 1e-8, "{z} vs {e}");
        }
        assert_eq!(normal_scores(1), vec![0.0]);
    }

    #[test]
    fn clipped_line_stays_in_the_box() {
        let seg = clip_line((-2.0, 2.0), (-1.0, 1.0), 0.0, 1.0);
        assert_eq!(seg, vec![(-1.0, -1.0), (1.0, 1.0)]);
        assert!(clip_line((-2.0, 2.0), (-1.0, 1.0), 5.0, 0.0).is_empty());
        assert_eq!(
            clip_line((0.0, 1.0), (-1.0, 1.0), 0.5, 0.0),
            vec![(0.0, 0.5), (1.0, 0.5)]
        );
    }

    #[test]
    fn omitted_runs_are_named() {
        let note = omitted_note(&[
            OmittedRun {
                id: "7".into(),
                reason: "blocked".into(),
            },
            OmittedRun {
                id: "12".into(),
                reason: "missing".into(),
            },
        ]);
        assert_eq!(
            note.as_deref(),
            Some("2 runs not shown: 7 (blocked), 12 (missing).")
        );
        assert_eq!(omitted_note(&[]), None);
    }
}
