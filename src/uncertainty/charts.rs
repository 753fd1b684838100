//! The two charts of this stage, as SVG strings: the spread of a response
//! (histogram, inputs alone against all sources) and its Sobol indices
//! (bars with bootstrap intervals, exact values marked).

use super::propagate::Propagation;
use super::sobol::SobolResult;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const SIZE: (u32, u32) = (800, 500);
const INPUT_COLOUR: RGBColor = RGBColor(31, 119, 180);
const TOTAL_COLOUR: RGBColor = RGBColor(214, 39, 40);
const FIRST_COLOUR: RGBColor = RGBColor(31, 119, 180);
const TOTAL_INDEX_COLOUR: RGBColor = RGBColor(255, 127, 14);

fn drawing<E: std::fmt::Debug>(e: E) -> String {
    format!("drawing the chart failed: {e:?}")
}

/// Histogram of one response: `x_label` names the response axis
/// (e.g. `angle of repose (deg)`).
pub fn histogram_svg(p: &Propagation, x_label: &str) -> Result<String, String> {
    let h = &p.histogram;
    let (x0, x1) = (h.edges[0], h.edges[h.edges.len() - 1]);
    let ymax = h
        .input
        .iter()
        .chain(&h.total)
        .copied()
        .max()
        .unwrap_or(1)
        .max(1) as f64
        * 1.1;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("Spread of {}", p.response), ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_label)
            .y_desc("count")
            .draw()
            .map_err(drawing)?;
        let bars = |counts: &[u64], colour: RGBColor| {
            h.edges
                .windows(2)
                .zip(counts.to_vec())
                .map(move |(e, c)| {
                    Rectangle::new([(e[0], 0.0), (e[1], c as f64)], colour.mix(0.45).filled())
                })
                .collect::<Vec<_>>()
        };
        chart
            .draw_series(bars(&h.input, INPUT_COLOUR))
            .map_err(drawing)?
            .label("inputs only (fitted model)")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], INPUT_COLOUR.filled()));
        chart
            .draw_series(bars(&h.total, TOTAL_COLOUR))
            .map_err(drawing)?
            .label("inputs + model + simulator noise")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], TOTAL_COLOUR.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .draw()
            .map_err(drawing)?;
        root.present().map_err(drawing)?;
    }
    Ok(buf)
}

/// Bar chart of first-order and total indices, with bootstrap intervals
/// and the exact values (when known) as black crosses.
pub fn sobol_svg(s: &SobolResult) -> Result<String, String> {
    let k = s.indices.len();
    let ylo = s
        .indices
        .iter()
        .map(|i| i.first.low.min(i.total.low))
        .fold(-0.05f64, f64::min);
    let yhi = s
        .indices
        .iter()
        .map(|i| i.first.high.max(i.total.high))
        .fold(1.05f64, f64::max);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Sobol indices of {}", s.response),
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(-0.5..(k as f64 - 0.5), ylo..yhi)
            .map_err(drawing)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_desc("factor")
            .y_desc(format!(
                "Sobol index ({:.0} % bootstrap interval)",
                100.0 * s.confidence
            ))
            .draw()
            .map_err(drawing)?;
        let w = 0.35;
        let series = [
            ("first order S1", FIRST_COLOUR, -0.2, true),
            ("total ST", TOTAL_INDEX_COLOUR, 0.2, false),
        ];
        for (label, colour, offset, first) in series {
            let pick = |i: usize| {
                if first {
                    &s.indices[i].first
                } else {
                    &s.indices[i].total
                }
            };
            chart
                .draw_series((0..k).map(|i| {
                    let x = i as f64 + offset;
                    Rectangle::new(
                        [(x - w / 2.0, 0.0), (x + w / 2.0, pick(i).value)],
                        colour.filled(),
                    )
                }))
                .map_err(drawing)?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled())
                });
            // Interval whiskers with caps.
            chart
                .draw_series((0..k).flat_map(|i| {
                    let x = i as f64 + offset;
                    let e = pick(i);
                    let c = w / 4.0;
                    [
                        PathElement::new(vec![(x, e.low), (x, e.high)], BLACK.stroke_width(1)),
                        PathElement::new(
                            vec![(x - c, e.low), (x + c, e.low)],
                            BLACK.stroke_width(1),
                        ),
                        PathElement::new(
                            vec![(x - c, e.high), (x + c, e.high)],
                            BLACK.stroke_width(1),
                        ),
                    ]
                }))
                .map_err(drawing)?;
        }
        let exact: Vec<(f64, f64)> = s
            .indices
            .iter()
            .enumerate()
            .flat_map(|(i, fi)| {
                [
                    fi.exact_first.map(|v| (i as f64 - 0.2, v)),
                    fi.exact_total.map(|v| (i as f64 + 0.2, v)),
                ]
            })
            .flatten()
            .collect();
        if !exact.is_empty() {
            chart
                .draw_series(
                    exact
                        .iter()
                        .map(|&p| Cross::new(p, 6, BLACK.stroke_width(2))),
                )
                .map_err(drawing)?
                .label("exact (from the polynomial)")
                .legend(|(x, y)| Cross::new((x + 7, y), 5, BLACK.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .draw()
            .map_err(drawing)?;
        // Factor names under their bars (the numeric axis has no labels).
        let style = ("sans-serif", 15)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top));
        for (i, fi) in s.indices.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(i as f64, ylo));
            root.draw(&Text::new(fi.factor.clone(), (px, py + 6), style.clone()))
                .map_err(drawing)?;
        }
        root.present().map_err(drawing)?;
    }
    Ok(buf)
}
