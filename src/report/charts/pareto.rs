//! Pareto graph of effects: one bar per model term, sorted, with the
//! significance threshold marked.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::ChartError;
use super::style::{
    self, BLUE, INK, LegendEntry, MARGIN, PALE_BLUE, PALE_VERMILION, Swatch, TICK_MARK, TICK_PX,
    VERMILION, fmt_num, font, line_height, text_width,
};
use super::svg::render;

const CHART: &str = "Pareto graph";

/// What the bar heights are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EffectKind {
    /// Coefficient divided by its standard error.
    TValue,
    /// Coefficient on standardised (coded) factors.
    StandardisedEffect,
}

impl EffectKind {
    fn label(self) -> &'static str {
        match self {
            EffectKind::TValue => "t value",
            EffectKind::StandardisedEffect => "standardised effect",
        }
    }
}

/// Order of the bars.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParetoOrder {
    /// Signed values, largest positive on the left, largest negative on the
    /// right, as the published charts.
    Signed,
    /// Bar height |value|, largest on the left; the colour still gives the sign.
    Magnitude,
}

/// Everything the Pareto graph shows.
#[derive(Debug, Clone)]
pub struct ParetoInput {
    pub title: String,
    /// Response with its unit, e.g. "angle of repose (°)".
    pub response_label: String,
    /// (term name in the study's notation, value) in model order.
    pub effects: Vec<(String, f64)>,
    /// |value| above which a term is significant (e.g. the two-sided t
    /// critical value); must be ≥ 0.
    pub threshold: f64,
    pub value_kind: EffectKind,
    pub order: ParetoOrder,
}

/// Horizontal space per bar: wide for a few terms, at least this narrow.
const MIN_SLOT: f64 = 16.0;
const MAX_SLOT: f64 = 64.0;
/// Widest bar drawn, so a single term does not become a slab.
const MAX_BAR: f64 = 44.0;
/// Longest term name shown rotated before it is shortened with an ellipsis.
const MAX_ROTATED_LABEL: f64 = 200.0;
const PLOT_H: u32 = 380;

/// Draws the Pareto graph of `input` as an SVG document.
pub fn pareto_graph(input: &ParetoInput) -> Result<String, ChartError> {
    if input.effects.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: "the model has no terms".into(),
        });
    }
    if let Some((name, v)) = input.effects.iter().find(|(_, v)| !v.is_finite()) {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: format!("term {name} has a non-finite value {v}"),
        });
    }
    if !(input.threshold.is_finite() && input.threshold >= 0.0) {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: format!("threshold {} must be a finite number ≥ 0", input.threshold),
        });
    }

    let bars = ordered_bars(input);
    let n = bars.len();
    let thr = input.threshold;

    // Horizontal layout: the width grows with the number of terms.
    let y_range = style::axis_range(value_range(&bars, thr, input.order));
    let n_y = style::y_label_count(f64::from(PLOT_H));
    let y_area = style::y_label_area_width(y_range, n_y);
    let slot = (900.0 / n as f64).clamp(MIN_SLOT, MAX_SLOT);
    let right = 16u32;
    let width = (f64::from(2 * MARGIN + y_area + right) + slot * n as f64)
        .ceil()
        .max(760.0) as u32;
    let plot_w = f64::from(width - 2 * MARGIN - y_area - right);
    let slot = plot_w / n as f64;

    // Term names: horizontal when every one fits its slot, otherwise rotated.
    let widest = bars
        .iter()
        .map(|b| text_width(&b.name, TICK_PX))
        .fold(0.0, f64::max);
    let rotated = widest > slot - 6.0;
    let label_len = if rotated {
        widest.min(MAX_ROTATED_LABEL)
    } else {
        line_height(TICK_PX)
    };
    let x_area =
        (f64::from(2 * TICK_MARK) + label_len + 8.0 + line_height(style::LABEL_PX)).ceil() as u32;

    // Vertical layout: title, notes, legend, plot, term names.
    let legend = legend_entries(&bars, thr, input.order);
    let sign = if input.order == ParetoOrder::Signed {
        "±"
    } else {
        ""
    };
    let notes = vec![format!(
        "Response: {}. {}; dashed line{}: significance threshold {}{}.",
        input.response_label,
        style::count(n, "term"),
        if input.order == ParetoOrder::Signed {
            "s"
        } else {
            ""
        },
        sign,
        fmt_num(thr)
    )];
    let title_h = style::title_height(&input.title, width);
    let notes_h = style::notes_height(&notes, width);
    let legend_h = style::legend_height(&legend, width);
    let top_h = title_h + notes_h + 4 + legend_h + 6;
    let height = top_h + 8 + PLOT_H + x_area + MARGIN;

    render(width, height, |root| {
        style::draw_title(root, &input.title)?;
        style::draw_notes(root, &notes, title_h)?;
        style::draw_legend(root, &legend, title_h + notes_h + 4)?;

        let (_, body) = root.split_vertically(top_h);
        let body = body.margin(0, MARGIN, MARGIN, MARGIN);
        let mut chart = ChartBuilder::on(&body)
            .margin_top(8)
            .margin_right(right)
            .x_label_area_size(x_area)
            .y_label_area_size(y_area)
            .build_cartesian_2d(0f64..n as f64, y_range.0..y_range.1)?;
        let y_fmt = |v: &f64| fmt_num(*v);
        let y_desc = match input.order {
            ParetoOrder::Signed => input.value_kind.label().to_string(),
            ParetoOrder::Magnitude => format!("|{}|", input.value_kind.label()),
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_labels(n_y)
            .y_label_formatter(&y_fmt)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(style::LABEL_PX))
            .x_desc("model term")
            .y_desc(y_desc)
            .bold_line_style(style::GRID.stroke_width(1))
            .light_line_style(TRANSPARENT)
            .axis_style(INK.stroke_width(1))
            .set_all_tick_mark_size(TICK_MARK)
            .draw()?;

        // Bars, each capped by a short line at its value so that a zero
        // effect still shows where its bar would be.
        let half = (0.35f64).min(MAX_BAR / 2.0 / slot);
        for (i, b) in bars.iter().enumerate() {
            let c = i as f64 + 0.5;
            let colour = b.colour(thr);
            if b.height != 0.0 {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(c - half, 0.0), (c + half, b.height)],
                    colour.filled(),
                )))?;
            }
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(c - half, b.height), (c + half, b.height)],
                b.cap_colour(thr).stroke_width(2),
            )))?;
        }
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (n as f64, 0.0)],
            INK.stroke_width(1),
        )))?;
        let mut levels = vec![thr];
        if input.order == ParetoOrder::Signed {
            levels.push(-thr);
        }
        for level in levels {
            chart.draw_series(DashedLineSeries::new(
                vec![(0.0, level), (n as f64, level)],
                8,
                5,
                INK.stroke_width(2),
            ))?;
        }

        // Term names under the plot, centred on their bars.
        let (_, y_px) = chart.plotting_area().get_pixel_range();
        let top = y_px.end + 2 * TICK_MARK;
        for (i, b) in bars.iter().enumerate() {
            let (cx, _) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
            if rotated {
                let name = style::fit_text(&b.name, TICK_PX, MAX_ROTATED_LABEL);
                let st = font(TICK_PX)
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Right, VPos::Center));
                root.draw_text(&name, &st, (cx, top))?;
            } else {
                let st = font(TICK_PX).pos(Pos::new(HPos::Center, VPos::Top));
                root.draw_text(&b.name, &st, (cx, top))?;
            }
        }
        Ok(())
    })
}

/// One bar as drawn.
#[derive(Debug, Clone)]
struct Bar {
    name: String,
    value: f64,
    height: f64,
}

impl Bar {
    fn significant(&self, thr: f64) -> bool {
        self.value.abs() > thr
    }

    fn colour(&self, thr: f64) -> RGBColor {
        match (self.value >= 0.0, self.significant(thr)) {
            (true, true) => BLUE,
            (true, false) => PALE_BLUE,
            (false, true) => VERMILION,
            (false, false) => PALE_VERMILION,
        }
    }

    fn cap_colour(&self, _thr: f64) -> RGBColor {
        if self.value >= 0.0 { BLUE } else { VERMILION }
    }
}

/// Bars in drawing order. The sort is stable, so equal values keep the
/// model's term order and the output never depends on anything else.
fn ordered_bars(input: &ParetoInput) -> Vec<Bar> {
    let mut bars: Vec<Bar> = input
        .effects
        .iter()
        .map(|(name, v)| Bar {
            name: name.clone(),
            value: *v,
            height: match input.order {
                ParetoOrder::Signed => *v,
                ParetoOrder::Magnitude => v.abs(),
            },
        })
        .collect();
    match input.order {
        ParetoOrder::Signed => bars.sort_by(|a, b| b.value.total_cmp(&a.value)),
        ParetoOrder::Magnitude => bars.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs())),
    }
    bars
}

/// y range holding every bar, zero and the threshold line(s), with air above.
fn value_range(bars: &[Bar], thr: f64, order: ParetoOrder) -> (f64, f64) {
    let mut values: Vec<f64> = bars.iter().map(|b| b.height).collect();
    values.push(0.0);
    values.push(thr);
    if order == ParetoOrder::Signed {
        values.push(-thr);
    }
    let (lo, hi) = style::padded_range(values, 0.08);
    match order {
        // Bars start at 0; nothing below it to show.
        ParetoOrder::Magnitude => (0.0, hi),
        ParetoOrder::Signed => (lo, hi),
    }
}

fn legend_entries(bars: &[Bar], thr: f64, order: ParetoOrder) -> Vec<LegendEntry> {
    let has = |pos: bool, sig: bool| {
        bars.iter()
            .any(|b| (b.value >= 0.0) == pos && b.significant(thr) == sig)
    };
    let mut out = vec![];
    for (pos, sig, colour, label) in [
        (true, true, BLUE, "positive, significant"),
        (true, false, PALE_BLUE, "positive, not significant"),
        (false, true, VERMILION, "negative, significant"),
        (false, false, PALE_VERMILION, "negative, not significant"),
    ] {
        if has(pos, sig) {
            out.push(LegendEntry::new(Swatch::Bar(colour), label));
        }
    }
    let thr_label = match order {
        ParetoOrder::Signed => format!("threshold ±{}", fmt_num(thr)),
        ParetoOrder::Magnitude => format!("threshold {}", fmt_num(thr)),
    };
    out.push(LegendEntry::new(Swatch::Dashed(INK), thr_label));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(effects: &[(&str, f64)], order: ParetoOrder) -> ParetoInput {
        ParetoInput {
            title: "t".into(),
            response_label: "r".into(),
            effects: effects.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
            threshold: 2.0,
            value_kind: EffectKind::TValue,
            order,
        }
    }

    #[test]
    fn signed_order_puts_largest_positive_left_and_largest_negative_right() {
        let i = input(
            &[("A", -3.0), ("B", 5.0), ("C", 0.0), ("D", -7.0), ("E", 1.0)],
            ParetoOrder::Signed,
        );
        let names: Vec<_> = ordered_bars(&i).into_iter().map(|b| b.name).collect();
        assert_eq!(names, ["B", "E", "C", "A", "D"]);
    }

    #[test]
    fn magnitude_order_sorts_by_size_and_keeps_ties_in_model_order() {
        let i = input(
            &[("A", -3.0), ("B", 3.0), ("C", 0.5), ("D", -7.0)],
            ParetoOrder::Magnitude,
        );
        let bars = ordered_bars(&i);
        let names: Vec<_> = bars.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["D", "A", "B", "C"]);
        assert!(bars.iter().all(|b| b.height >= 0.0));
    }

    #[test]
    fn range_holds_bars_and_both_thresholds() {
        let i = input(&[("A", 0.5)], ParetoOrder::Signed);
        let (lo, hi) = value_range(&ordered_bars(&i), 2.0, ParetoOrder::Signed);
        assert!(lo < -2.0 && hi > 2.0);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(pareto_graph(&input(&[], ParetoOrder::Signed)).is_err());
        assert!(pareto_graph(&input(&[("A", f64::NAN)], ParetoOrder::Signed)).is_err());
        let mut i = input(&[("A", 1.0)], ParetoOrder::Signed);
        i.threshold = -1.0;
        assert!(pareto_graph(&i).is_err());
    }
}
