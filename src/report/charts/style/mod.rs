//! Shared look of every chart: sizes, colours, fonts, number formatting and
//! text measurement here; the title line, notes and legend strip in
//! `frame`; the x–y panel with its axes and ticks in `panel`.
//!
//! Sizes are given in the pixels a viewer draws at 100 % zoom. plotters writes
//! `font-size = size / 1.24` into the SVG, so [`font`] scales back up by 1.24;
//! the smallest text (ticks, notes) is 14 px.

use plotters::prelude::*;

mod frame;
mod panel;

pub use frame::*;
pub use panel::*;

/// Font family written into the SVG; the viewer resolves it, no font is embedded.
pub const FONT: &str = "sans-serif";
/// Chart title, bold.
pub const TITLE_PX: f64 = 20.0;
/// Axis descriptions and panel captions.
pub const LABEL_PX: f64 = 16.0;
/// Tick labels, term names, legend entries.
pub const TICK_PX: f64 = 14.0;
/// Notes under the title (omitted runs, threshold).
pub const NOTE_PX: f64 = 14.0;
/// plotters divides the requested size by this when it writes `font-size`.
const PLOTTERS_FONT_SCALE: f64 = 1.24;
/// Average advance of a sans-serif glyph in em, taken generously (DejaVu Sans
/// digits are 0.64 em, Liberation Sans 0.56 em) so that layouts leave room.
const GLYPH_EM: f64 = 0.62;

/// Empty border around every chart, so strokes at the edge stay on the canvas.
pub const MARGIN: u32 = 12;
/// Tick mark length used by every panel (plotters keeps labels 2× this away).
pub const TICK_MARK: i32 = 5;

/// Text and axes.
pub const INK: RGBColor = RGBColor(33, 33, 33);
/// Grid lines.
pub const GRID: RGBColor = RGBColor(224, 224, 224);
/// Reference lines (1:1, zero, normal line): neutral so data stay in front.
pub const REFERENCE: RGBColor = RGBColor(110, 110, 110);

/// Okabe–Ito palette: distinguishable with the common colour-vision deficiencies.
pub const BLUE: RGBColor = RGBColor(0, 114, 178);
pub const VERMILION: RGBColor = RGBColor(213, 94, 0);
pub const GREEN: RGBColor = RGBColor(0, 158, 115);
pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
pub const SKY: RGBColor = RGBColor(86, 180, 233);
pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
pub const YELLOW: RGBColor = RGBColor(240, 228, 66);
pub const BLACK_INK: RGBColor = RGBColor(0, 0, 0);

/// Pale tints for the not-significant bars of the Pareto graph.
pub const PALE_BLUE: RGBColor = RGBColor(166, 206, 227);
pub const PALE_VERMILION: RGBColor = RGBColor(244, 190, 160);

const SERIES_CYCLE: [RGBColor; 7] = [BLUE, VERMILION, GREEN, PURPLE, ORANGE, SKY, BLACK_INK];

/// Colour of the `i`-th series of a multi-series chart (cycles after 7).
pub fn series_colour(i: usize) -> RGBColor {
    SERIES_CYCLE[i % SERIES_CYCLE.len()]
}

/// Whether the `i`-th series is dashed: the second round of colours is, so
/// that runs 1 and 8 stay apart.
pub fn series_dashed(i: usize) -> bool {
    (i / SERIES_CYCLE.len()) % 2 == 1
}

/// The size to ask plotters for so that it writes `font-size` = `px` exactly
/// (px · 1.24 / 1.24 can miss by one ulp, which would print as 13.000000000000002).
fn plotters_size(px: f64) -> f64 {
    let mut s = px * PLOTTERS_FONT_SCALE;
    for _ in 0..16 {
        let back = s / PLOTTERS_FONT_SCALE;
        if back == px {
            break;
        }
        s = if back < px {
            s.next_up()
        } else {
            s.next_down()
        };
    }
    s
}

/// Text style of `px` pixels (as drawn), in the chart's ink colour.
pub fn font(px: f64) -> TextStyle<'static> {
    (FONT, plotters_size(px)).into_font().color(&INK)
}

/// Bold text style of `px` pixels.
pub fn bold_font(px: f64) -> TextStyle<'static> {
    (FONT, plotters_size(px), FontStyle::Bold)
        .into_font()
        .color(&INK)
}

/// Estimated drawn width of `text` at `px` pixels (upper side of typical fonts).
pub fn text_width(text: &str, px: f64) -> f64 {
    text.chars().count() as f64 * px * GLYPH_EM
}

/// Height reserved for one line of text at `px` pixels.
pub fn line_height(px: f64) -> f64 {
    (px * 1.3).ceil()
}

/// `text` shortened with an ellipsis so that it fits `max_width` pixels.
pub fn fit_text(text: &str, px: f64, max_width: f64) -> String {
    if text_width(text, px) <= max_width {
        return text.to_string();
    }
    let keep = ((max_width / (px * GLYPH_EM)).floor() as usize).saturating_sub(1);
    let mut out: String = text.chars().take(keep).collect();
    out.push('…');
    out
}

pub use crate::util::fmt::{count, fmt_num};

/// Tick label of a log10-transformed axis: the value in natural units.
pub fn fmt_log_tick(log10_value: f64) -> String {
    fmt_num(10f64.powf(log10_value))
}

/// Smallest and largest finite value of `values`, widened by `pad` of the span
/// on each side; a single value or an empty list still gives a usable range.
pub fn padded_range(values: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if !span.is_finite() {
        // Values near ±f64::MAX: padding would overflow to infinity.
        return axis_range((lo, hi));
    }
    if span <= f64::EPSILON * lo.abs().max(1.0) * 16.0 {
        // One value: open a window of ±10 % (or ±0.5 around zero).
        let half = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 0.5 };
        return (lo - half, hi + half);
    }
    (lo - pad * span, hi + pad * span)
}

/// The largest magnitude an axis end may have: plotters' tick search
/// divides the range's width by powers of ten until few enough ticks fit,
/// and a width that overflows to infinity (ends near ±f64::MAX) never
/// gets there.
pub const AXIS_LIMIT: f64 = 1e300;

/// `r` as an axis plotters can put ticks on in a bounded number of steps,
/// for any finite (or infinite, or NaN) ends: ends clamped to
/// ±[`AXIS_LIMIT`], in order, and at least a few ulps apart, so that
/// neither the width overflows nor its tick step falls below the ends'
/// precision.
pub fn axis_range(r: (f64, f64)) -> (f64, f64) {
    let clamp = |v: f64, fallback: f64| {
        if v.is_nan() {
            fallback
        } else {
            v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
        }
    };
    let (a, b) = (clamp(r.0, 0.0), clamp(r.1, 1.0));
    let (lo, hi) = (a.min(b), a.max(b));
    let least = 1e-9 * lo.abs().max(hi.abs()).max(1e-300);
    if hi - lo >= least {
        return (lo, hi);
    }
    let mid = 0.5 * lo + 0.5 * hi;
    let half = (0.1 * mid.abs()).max(0.5 * least).max(1e-300);
    (
        clamp(mid - half, -AXIS_LIMIT),
        clamp(mid + half, AXIS_LIMIT),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_print_the_natural_value() {
        assert_eq!(fmt_log_tick(2.0), "100");
        assert_eq!(fmt_log_tick(6.5), "3.162e6");
    }

    #[test]
    fn font_sizes_come_out_whole() {
        for px in [TITLE_PX, LABEL_PX, TICK_PX, NOTE_PX] {
            assert_eq!(plotters_size(px) / PLOTTERS_FONT_SCALE, px);
        }
    }

    #[test]
    fn ranges_are_never_empty() {
        assert_eq!(padded_range([], 0.05), (0.0, 1.0));
        assert_eq!(padded_range([0.0, 0.0], 0.05), (-0.5, 0.5));
        let (lo, hi) = padded_range([10.0], 0.05);
        assert!((lo - 9.0).abs() < 1e-12 && (hi - 11.0).abs() < 1e-12);
        let (lo, hi) = padded_range([0.0, 10.0, f64::NAN], 0.1);
        assert!((lo + 1.0).abs() < 1e-12 && (hi - 11.0).abs() < 1e-12);
    }

    #[test]
    fn long_text_is_shortened_to_fit() {
        let t = fit_text(&"x".repeat(200), TICK_PX, 100.0);
        assert!(text_width(&t, TICK_PX) <= 100.0);
        assert!(t.ends_with('…'));
        assert_eq!(fit_text("short", TICK_PX, 100.0), "short");
    }
}
