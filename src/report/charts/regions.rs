//! The refinement's chart: the solution regions of each round in the two
//! free factors (or along the one), each round a colour, with the trust
//! region the next points were drawn from dashed and the chosen point as a
//! dot, so the region can be seen to shrink round by round.

use plotters::prelude::*;

use super::ChartError;
use super::style::{
    self, AxisScale, INK, LegendEntry, MARGIN, PanelSpec, REFERENCE, Swatch, series_colour,
};
use super::svg::render;

/// One round as the chart needs it (natural units of the free factors).
pub struct RoundRegions {
    pub label: String,
    /// Boxes: per region, (low, high) per free factor.
    pub regions: Vec<Vec<(f64, f64)>>,
    /// The trust region this round's points were drawn from (empty: none).
    pub trust: Vec<(f64, f64)>,
    pub chosen: Vec<f64>,
}

pub struct RegionsInput {
    pub title: String,
    /// Axis label and (low, high) bounds per free factor (one or two).
    pub axes: Vec<(String, f64, f64)>,
    pub rounds: Vec<RoundRegions>,
}

const CHART: &str = "refinement regions";

fn err(e: impl std::fmt::Display) -> ChartError {
    ChartError::Invalid {
        chart: CHART,
        what: e.to_string(),
    }
}

const WIDTH: u32 = 760;
const PANEL_H: u32 = 520;

/// The chart as an SVG document: the house frame (title, a legend strip
/// above the panel so it never hides a region) and one panel with the
/// major grid only, since the boxes are read against the axes, not a mesh.
pub fn regions_graph(input: &RegionsInput) -> Result<String, ChartError> {
    if input.rounds.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: "no round".into(),
        });
    }
    if !(1..=2).contains(&input.axes.len()) {
        return Err(err(format!(
            "{} free factors: the chart shows one or two",
            input.axes.len()
        )));
    }
    let (xl, x0, x1) = input.axes[0].clone();
    let two = input.axes.len() == 2;
    let (yl, y0, y1) = if two {
        input.axes[1].clone()
    } else {
        ("round".to_string(), -0.5, input.rounds.len() as f64 - 0.5)
    };
    let mut legend: Vec<LegendEntry> = input
        .rounds
        .iter()
        .enumerate()
        .map(|(k, r)| LegendEntry::new(Swatch::Band(series_colour(k)), r.label.clone()))
        .collect();
    if input.rounds.iter().any(|r| !r.trust.is_empty()) {
        legend.push(LegendEntry::new(
            Swatch::Dashed(REFERENCE),
            "trust region of the round's new runs",
        ));
    }
    legend.push(LegendEntry::new(Swatch::Marker(INK), "chosen point"));
    let width = WIDTH;
    let title_h = style::title_height(&input.title, width);
    let legend_h = style::legend_height(&legend, width);
    let top_h = title_h + 4 + legend_h + 6;
    let height = top_h + PANEL_H + MARGIN;
    let spec = PanelSpec {
        caption: None,
        x_range: (x0.min(x1), x0.max(x1)),
        y_range: (y0.min(y1), y0.max(y1)),
        x_scale: AxisScale::Linear,
        x_desc: xl,
        y_desc: yl,
        min_y_area: 0,
    };
    render(width, height, |root| {
        style::draw_title(root, &input.title)?;
        style::draw_legend(root, &legend, title_h + 4)?;
        let (_, body) = root.split_vertically(top_h);
        let body = body.margin(0, MARGIN, MARGIN, MARGIN);
        let mut chart = style::xy_panel(&body, &spec)?;
        for (k, r) in input.rounds.iter().enumerate() {
            let c = series_colour(k);
            let rect = |b: &[(f64, f64)]| -> [(f64, f64); 2] {
                if two {
                    [(b[0].0, b[1].0), (b[0].1, b[1].1)]
                } else {
                    [(b[0].0, k as f64 - 0.3), (b[0].1, k as f64 + 0.3)]
                }
            };
            for b in &r.regions {
                chart.draw_series(std::iter::once(Rectangle::new(
                    rect(b),
                    c.mix(0.18).filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(rect(b), c.stroke_width(2))))?;
            }
            if !r.trust.is_empty() {
                let [a, b] = rect(&r.trust);
                let pts = vec![(a.0, a.1), (b.0, a.1), (b.0, b.1), (a.0, b.1), (a.0, a.1)];
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(1)))?;
            }
            if let Some(&x) = r.chosen.first() {
                let y = if two { r.chosen[1] } else { k as f64 };
                chart.draw_series(std::iter::once(Circle::new((x, y), 5, c.filled())))?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_every_round_and_refuses_three_factors() {
        let round = |k: usize, w: f64| RoundRegions {
            label: format!("round {k}"),
            regions: vec![vec![(0.5 - w, 0.5 + w), (0.3 - w, 0.3 + w)]],
            trust: vec![(0.4 - w, 0.6 + w), (0.2 - w, 0.4 + w)],
            chosen: vec![0.5, 0.3],
        };
        let input = RegionsInput {
            title: "regions".into(),
            axes: vec![("mu_r".into(), 0.05, 0.75), ("e".into(), 0.051, 0.6)],
            rounds: vec![round(0, 0.2), round(1, 0.1), round(2, 0.03)],
        };
        let svg = regions_graph(&input).unwrap();
        for k in 0..3 {
            assert!(svg.contains(&format!("round {k}")));
        }
        let mut three = input;
        three.axes.push(("mu_s".into(), 0.1, 0.85));
        assert!(regions_graph(&three).is_err());
    }
}
