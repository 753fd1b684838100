//! The learning curve of a calibration: distance of the calibrated point
//! from the full table's answer against the runs used, for one-shot designs
//! (each repeat a dot, the median a line) and for adaptive refinement
//! (each repeat a line through its rounds), with the "there" line.

use plotters::prelude::*;

use super::ChartError;
use super::style::{BLUE, GRID, INK, LABEL_PX, REFERENCE, TICK_PX, TITLE_PX, VERMILION, font};

pub struct LearningInput {
    pub title: String,
    /// (runs, distance) of every one-shot design.
    pub one_shot: Vec<(usize, f64)>,
    /// (runs, median distance) of the one-shot designs.
    pub one_shot_median: Vec<(usize, f64)>,
    /// One trace of (runs, distance) per adaptive repeat.
    pub adaptive: Vec<Vec<(usize, f64)>>,
    pub within: f64,
    pub y_label: String,
}

const CHART: &str = "learning curve";

fn err(e: impl std::fmt::Display) -> ChartError {
    ChartError::Invalid {
        chart: CHART,
        what: e.to_string(),
    }
}

pub fn learning_graph(input: &LearningInput) -> Result<String, ChartError> {
    let all: Vec<(usize, f64)> = input
        .one_shot
        .iter()
        .copied()
        .chain(input.adaptive.iter().flatten().copied())
        .filter(|p| p.1.is_finite())
        .collect();
    if all.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: "no design was fitted".into(),
        });
    }
    let floor = 1e-3;
    let x0 = all.iter().map(|p| p.0).min().unwrap_or(0) as f64 - 1.0;
    let x1 = all.iter().map(|p| p.0).max().unwrap_or(1) as f64 + 1.0;
    let y1 = all.iter().map(|p| p.1).fold(input.within * 2.0, f64::max) * 1.5;
    let clamp = |d: f64| d.max(floor);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (820, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&input.title, font(TITLE_PX))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(84)
            .build_cartesian_2d(x0..x1, (floor..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            // The major grid only: a minor mesh over a log axis buries the traces.
            .light_line_style(TRANSPARENT)
            .bold_line_style(GRID)
            .axis_style(INK)
            .x_desc("simulator runs")
            .y_desc(input.y_label.as_str())
            .label_style(font(TICK_PX))
            .axis_desc_style(font(LABEL_PX))
            .y_label_formatter(&|y| format!("{y:.3}"))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, input.within), (x1, input.within)],
                6,
                4,
                REFERENCE.stroke_width(1),
            ))
            .map_err(err)?
            .label(format!("within {}", input.within))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], REFERENCE));
        chart
            .draw_series(
                input
                    .one_shot
                    .iter()
                    .map(|&(n, d)| Circle::new((n as f64, clamp(d)), 2, BLUE.mix(0.45).filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                input
                    .one_shot_median
                    .iter()
                    .map(|&(n, d)| (n as f64, clamp(d))),
                BLUE.stroke_width(2),
            ))
            .map_err(err)?
            .label("one-shot D-optimal design (median; dots: repeats)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLUE.stroke_width(2)));
        for (k, t) in input.adaptive.iter().enumerate() {
            chart
                .draw_series(
                    t.iter()
                        .map(|&(n, d)| Circle::new((n as f64, clamp(d)), 3, VERMILION.filled())),
                )
                .map_err(err)?;
            let s = chart
                .draw_series(LineSeries::new(
                    t.iter().map(|&(n, d)| (n as f64, clamp(d))),
                    VERMILION.mix(0.8).stroke_width(2),
                ))
                .map_err(err)?;
            if k == 0 {
                s.label("adaptive refinement (one line per repeat)")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], VERMILION.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(INK)
            .label_font(font(TICK_PX))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_both_kinds_and_refuses_nothing() {
        let input = LearningInput {
            title: "t".into(),
            one_shot: vec![(10, 0.2), (12, 0.05), (14, 0.0)],
            one_shot_median: vec![(10, 0.2), (12, 0.05), (14, 0.0)],
            adaptive: vec![vec![(10, 0.2), (14, 0.01)]],
            within: 0.02,
            y_label: "distance".into(),
        };
        let svg = learning_graph(&input).unwrap();
        assert!(svg.contains("adaptive refinement") && svg.contains("one-shot"));
        let empty = LearningInput {
            one_shot: vec![],
            one_shot_median: vec![],
            adaptive: vec![],
            ..input
        };
        assert!(learning_graph(&empty).is_err());
    }
}
