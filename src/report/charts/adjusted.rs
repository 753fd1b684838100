//! Adjusted response graph: one panel per factor with the runs' responses
//! adjusted to average out every other factor (partial residuals), the
//! model's effect of the factor with the others at their means, and the
//! effect's 95 % confidence band.

use plotters::prelude::*;

use super::ChartError;
use super::style::{
    self, AxisScale, BLUE, LegendEntry, MARGIN, PanelSpec, Swatch, VERMILION, finite_segments,
};
use super::svg::render;

const CHART: &str = "adjusted response graph";

/// One factor's panel.
#[derive(Debug, Clone)]
pub struct AdjustedPanel {
    /// Factor name with its unit, e.g. "rolling friction μr (-)".
    pub factor_label: String,
    /// Draw x on a log10 axis (ticks still in natural units); x must be > 0.
    pub log_x: bool,
    /// (factor value, adjusted response) per run; non-finite responses
    /// (blocked runs) are left out and counted in a note.
    pub points: Vec<(f64, f64)>,
    /// The model's effect of the factor, other factors at their means.
    pub line: Vec<(f64, f64)>,
    /// (factor value, lower, upper) of the effect's 95 % confidence band.
    pub band: Vec<(f64, f64, f64)>,
}

/// Everything the adjusted response graph shows.
#[derive(Debug, Clone)]
pub struct AdjustedInput {
    pub title: String,
    /// Response with its unit, e.g. "angle of repose (°)".
    pub response_label: String,
    pub panels: Vec<AdjustedPanel>,
    /// Extra lines under the title (e.g. "band from 2000 bootstrap refits").
    pub notes: Vec<String>,
}

/// Partial residuals of one factor: the effect line at each run's factor value
/// plus that run's residual, so a model that fits exactly puts every point on
/// the line. The fitting layer may compute these itself; this is the rule.
pub fn partial_residual_points(
    x: &[f64],
    effect: impl Fn(f64) -> f64,
    residuals: &[f64],
) -> Result<Vec<(f64, f64)>, ChartError> {
    if x.len() != residuals.len() {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: format!(
                "{} factor values but {} residuals",
                x.len(),
                residuals.len()
            ),
        });
    }
    Ok(x.iter()
        .zip(residuals)
        .map(|(&xi, &ri)| (xi, effect(xi) + ri))
        .collect())
}

const PANEL_W: u32 = 420;
const PANEL_H: u32 = 380;
/// Narrowest chart: one panel alone at [`PANEL_W`] would wrap its title,
/// notes and legend onto so many lines that they took a third of its height.
const MIN_WIDTH: u32 = 680;

/// Columns of the panel grid: a row for up to 3 factors, 2 × 2 for 4, then 3 wide.
fn columns(n: usize) -> usize {
    match n {
        0..=3 => n.max(1),
        4 => 2,
        _ => 3,
    }
}

/// Draws the adjusted response graph of `input` as an SVG document.
pub fn adjusted_response_graph(input: &AdjustedInput) -> Result<String, ChartError> {
    if input.panels.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: "no factor panels".into(),
        });
    }
    let panels: Vec<Transformed> = input
        .panels
        .iter()
        .map(transform)
        .collect::<Result<_, _>>()?;

    // One y range for all panels, so effect sizes compare at a glance.
    let y_range = style::padded_range(
        panels.iter().flat_map(|p| {
            p.points
                .iter()
                .map(|q| q.1)
                .chain(p.line.iter().map(|q| q.1))
                .chain(p.band.iter().flat_map(|b| [b.1, b.2]))
        }),
        0.06,
    );

    let n = panels.len();
    let cols = columns(n);
    let rows = n.div_ceil(cols);
    let width = (cols as u32 * PANEL_W).max(MIN_WIDTH) + 2 * MARGIN;

    let mut notes = input.notes.clone();
    let runs = |n: usize| format!("{n} run{}", if n == 1 { "" } else { "s" });
    // A blocked run lacks its response in every panel alike: one note then.
    if panels.iter().all(|t| t.hidden == panels[0].hidden) {
        if panels[0].hidden > 0 {
            notes.push(format!(
                "{} without a response (blocked or missing), not shown.",
                runs(panels[0].hidden)
            ));
        }
    } else {
        for (p, t) in input.panels.iter().zip(&panels) {
            if t.hidden > 0 {
                notes.push(format!(
                    "{}: {} without a response (blocked or missing), not shown.",
                    p.factor_label,
                    runs(t.hidden)
                ));
            }
        }
    }
    let legend = vec![
        LegendEntry::new(
            Swatch::Marker(VERMILION),
            "run, adjusted (partial residual)",
        ),
        LegendEntry::new(Swatch::Line(BLUE), "model effect (others at their means)"),
        LegendEntry::new(Swatch::Band(BLUE), "95 % confidence band"),
    ];
    let title_h = style::title_height(&input.title, width);
    let notes_h = style::notes_height(&notes, width);
    let legend_h = style::legend_height(&legend, width);
    let top_h = title_h + notes_h + 4 + legend_h + 6;
    let height = top_h + rows as u32 * PANEL_H + MARGIN;

    render(width, height, |root| {
        style::draw_title(root, &input.title)?;
        style::draw_notes(root, &notes, title_h)?;
        style::draw_legend(root, &legend, title_h + notes_h + 4)?;
        let (_, body) = root.split_vertically(top_h);
        let body = body.margin(0, MARGIN, MARGIN, MARGIN);
        let cells = body.split_evenly((rows, cols));
        let y_desc = format!("adjusted {}", input.response_label);
        for ((p, t), cell) in input.panels.iter().zip(&panels).zip(cells.iter()) {
            let x_desc = if p.log_x {
                format!("{}, log scale", p.factor_label)
            } else {
                p.factor_label.clone()
            };
            let x_range = style::padded_range(
                t.points
                    .iter()
                    .map(|q| q.0)
                    .chain(t.line.iter().map(|q| q.0))
                    .chain(t.band.iter().map(|b| b.0)),
                0.04,
            );
            let spec = PanelSpec {
                caption: None,
                x_range,
                y_range,
                x_scale: if p.log_x {
                    AxisScale::Log10
                } else {
                    AxisScale::Linear
                },
                x_desc,
                y_desc: y_desc.clone(),
                min_y_area: 0,
            };
            let cell = cell.margin(4, 8, 4, 8);
            let mut chart = style::xy_panel(&cell, &spec)?;
            if t.band.len() >= 2 {
                let outline: Vec<(f64, f64)> = t
                    .band
                    .iter()
                    .map(|b| (b.0, b.2))
                    .chain(t.band.iter().rev().map(|b| (b.0, b.1)))
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(
                    outline,
                    BLUE.mix(0.2).filled(),
                )))?;
            }
            for seg in finite_segments(t.line.iter().copied()) {
                chart.draw_series(LineSeries::new(seg, BLUE.stroke_width(2)))?;
            }
            chart.draw_series(
                t.points
                    .iter()
                    .map(|&q| Circle::new(q, 4, VERMILION.mix(0.85).filled())),
            )?;
        }
        Ok(())
    })
}

/// A panel in drawing coordinates (log10 x where asked), sorted by x.
struct Transformed {
    points: Vec<(f64, f64)>,
    line: Vec<(f64, f64)>,
    band: Vec<(f64, f64, f64)>,
    /// Runs left out because their response is not finite.
    hidden: usize,
}

fn transform(p: &AdjustedPanel) -> Result<Transformed, ChartError> {
    let fx = |x: f64| -> Result<f64, ChartError> {
        if !x.is_finite() || (p.log_x && x <= 0.0) {
            return Err(ChartError::Invalid {
                chart: CHART,
                what: format!(
                    "{}: factor value {x} cannot be drawn{}",
                    p.factor_label,
                    if p.log_x { " on a log axis" } else { "" }
                ),
            });
        }
        Ok(if p.log_x { x.log10() } else { x })
    };
    let mut points = vec![];
    let mut hidden = 0;
    for &(x, y) in &p.points {
        if y.is_finite() {
            points.push((fx(x)?, y));
        } else {
            hidden += 1;
        }
    }
    let mut line = p
        .line
        .iter()
        .map(|&(x, y)| Ok((fx(x)?, y)))
        .collect::<Result<Vec<_>, ChartError>>()?;
    let mut band = p
        .band
        .iter()
        .filter(|b| b.1.is_finite() && b.2.is_finite())
        .map(|&(x, lo, hi)| Ok((fx(x)?, lo, hi)))
        .collect::<Result<Vec<_>, ChartError>>()?;
    if line.is_empty() && points.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: format!("{}: neither points nor an effect line", p.factor_label),
        });
    }
    // Lines and the band outline are drawn in x order whatever order they came in.
    line.sort_by(|a, b| a.0.total_cmp(&b.0));
    band.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(Transformed {
        points,
        line,
        band,
        hidden,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_residuals_add_the_residual_to_the_effect() {
        let pts = partial_residual_points(&[1.0, 2.0], |x| 3.0 * x, &[0.5, -1.0]).unwrap();
        assert_eq!(pts, vec![(1.0, 3.5), (2.0, 5.0)]);
        assert!(partial_residual_points(&[1.0], |x| x, &[]).is_err());
    }

    #[test]
    fn grid_is_compact() {
        assert_eq!(columns(1), 1);
        assert_eq!(columns(3), 3);
        assert_eq!(columns(4), 2);
        assert_eq!(columns(5), 3);
    }

    #[test]
    fn log_axis_refuses_non_positive_values() {
        let p = AdjustedPanel {
            factor_label: "Y (Pa)".into(),
            log_x: true,
            points: vec![(0.0, 1.0)],
            line: vec![],
            band: vec![],
        };
        assert!(transform(&p).is_err());
    }
}
