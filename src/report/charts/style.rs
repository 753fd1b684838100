//! Shared look of every chart: sizes, colours, fonts, number formatting, text
//! measurement, the title line, the legend strip and the x–y panel frame.
//!
//! Sizes are given in the pixels a viewer draws at 100 % zoom. plotters writes
//! `font-size = size / 1.24` into the SVG, so [`font`] scales back up by 1.24;
//! the smallest text (ticks, notes) is 14 px.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::ChartError;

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

/// A number for a tick label or a note: at most 4 significant digits, no
/// trailing zeros, scientific notation outside 0.001 ≤ |v| < 100 000.
pub fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".to_string();
    }
    // Rounding noise from tick arithmetic (e.g. 1e-17 for 0) prints as 0.
    if v.abs() < 1e-12 {
        return "0".to_string();
    }
    let a = v.abs();
    let s = if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.3e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{}", trim_zeros(mantissa), exponent)
    } else {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        trim_zeros(&format!("{v:.decimals$}")).to_string()
    };
    if s == "-0" { "0".to_string() } else { s }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// "1 run", "3 runs": a count with its noun.
pub fn count(n: usize, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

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

/// Draws `text` centred at the top of `area` in the title style and returns
/// the height it used.
pub fn draw_title(area: &DrawingArea<SVGBackend, Shift>, text: &str) -> Result<u32, ChartError> {
    let (w, _) = area.dim_in_pixel();
    let max = f64::from(w) - 2.0 * f64::from(MARGIN);
    let shown = fit_text(text, TITLE_PX, max);
    let style = bold_font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top));
    area.draw_text(&shown, &style, ((w / 2) as i32, MARGIN as i32))?;
    Ok(MARGIN + line_height(TITLE_PX) as u32)
}

/// `text` broken at spaces into lines of at most `max` pixels; a word
/// longer than a line is shortened with an ellipsis.
pub fn wrap_lines(text: &str, px: f64, max: f64) -> Vec<String> {
    let mut lines = vec![];
    let mut current = String::new();
    for word in text.split(' ') {
        let candidate = if current.is_empty() {
            word.to_string()
        } else {
            format!("{current} {word}")
        };
        if current.is_empty() || text_width(&candidate, px) <= max {
            current = candidate;
        } else {
            lines.push(fit_text(&current, px, max));
            current = word.to_string();
        }
    }
    lines.push(fit_text(&current, px, max));
    lines
}

/// The note lines of a chart `width` pixels wide, each note wrapped.
fn note_lines(notes: &[String], width: u32) -> Vec<String> {
    let max = f64::from(width) - 2.0 * f64::from(MARGIN);
    notes
        .iter()
        .flat_map(|n| wrap_lines(n, NOTE_PX, max))
        .collect()
}

/// Height [`draw_notes`] takes for `notes` in a chart `width` pixels wide.
pub fn notes_height(notes: &[String], width: u32) -> u32 {
    note_lines(notes, width).len() as u32 * line_height(NOTE_PX) as u32
}

/// Draws notes (left aligned, wrapped to the chart's width) starting at
/// `top` and returns the height used.
pub fn draw_notes(
    area: &DrawingArea<SVGBackend, Shift>,
    notes: &[String],
    top: u32,
) -> Result<u32, ChartError> {
    let (w, _) = area.dim_in_pixel();
    let style = font(NOTE_PX).pos(Pos::new(HPos::Left, VPos::Top));
    let step = line_height(NOTE_PX) as u32;
    let lines = note_lines(notes, w);
    for (i, line) in lines.iter().enumerate() {
        let y = top + i as u32 * step;
        area.draw_text(line, &style, (MARGIN as i32, y as i32))?;
    }
    Ok(lines.len() as u32 * step)
}

/// What a legend entry's swatch looks like.
#[derive(Debug, Clone, Copy)]
pub enum Swatch {
    /// A filled circle (data points).
    Marker(RGBColor),
    /// A solid line.
    Line(RGBColor),
    /// A dashed line.
    Dashed(RGBColor),
    /// A filled rectangle (bars).
    Bar(RGBColor),
    /// A pale filled rectangle (confidence band).
    Band(RGBColor),
}

/// One legend entry.
#[derive(Debug, Clone)]
pub struct LegendEntry {
    pub swatch: Swatch,
    pub label: String,
}

impl LegendEntry {
    pub fn new(swatch: Swatch, label: impl Into<String>) -> Self {
        LegendEntry {
            swatch,
            label: label.into(),
        }
    }
}

const SWATCH_W: u32 = 26;
const SWATCH_GAP: u32 = 6;
const ENTRY_GAP: u32 = 22;

fn entry_width(e: &LegendEntry, max: f64) -> u32 {
    let text = text_width(&e.label, TICK_PX).min(max - f64::from(SWATCH_W + SWATCH_GAP));
    SWATCH_W + SWATCH_GAP + text.ceil() as u32
}

/// Entries placed row by row in `width` pixels: (row, x offset) per entry.
fn legend_layout(entries: &[LegendEntry], width: u32) -> Vec<(u32, u32)> {
    let max = f64::from(width.saturating_sub(2 * MARGIN)).max(80.0);
    let mut out = Vec::with_capacity(entries.len());
    let (mut row, mut x) = (0u32, 0u32);
    for e in entries {
        let w = entry_width(e, max);
        if x > 0 && f64::from(x + w) > max {
            row += 1;
            x = 0;
        }
        out.push((row, x));
        x += w + ENTRY_GAP;
    }
    out
}

/// Height the legend strip of `entries` needs in a chart `width` pixels wide.
pub fn legend_height(entries: &[LegendEntry], width: u32) -> u32 {
    match legend_layout(entries, width).last() {
        Some(&(rows, _)) => (rows + 1) * line_height(TICK_PX + 4.0) as u32 + 4,
        None => 0,
    }
}

/// Draws the legend strip with its top at `top`, starting at the left margin.
/// Legends sit outside the plot area so they never hide data.
pub fn draw_legend(
    area: &DrawingArea<SVGBackend, Shift>,
    entries: &[LegendEntry],
    top: u32,
) -> Result<u32, ChartError> {
    let (w, _) = area.dim_in_pixel();
    let max = f64::from(w.saturating_sub(2 * MARGIN)).max(80.0);
    let row_h = line_height(TICK_PX + 4.0) as u32;
    let label_style = font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center));
    for (e, &(row, x)) in entries.iter().zip(legend_layout(entries, w).iter()) {
        let x0 = (MARGIN + x) as i32;
        let cy = (top + row * row_h + row_h / 2) as i32;
        let x1 = x0 + SWATCH_W as i32;
        match e.swatch {
            Swatch::Marker(c) => {
                area.draw(&Circle::new(((x0 + x1) / 2, cy), 4, c.filled()))?;
            }
            Swatch::Line(c) => {
                area.draw(&PathElement::new(
                    vec![(x0, cy), (x1, cy)],
                    c.stroke_width(2),
                ))?;
            }
            Swatch::Dashed(c) => {
                area.draw(&plotters::element::DashedPathElement::new(
                    vec![(x0, cy), (x1, cy)],
                    6,
                    4,
                    c.stroke_width(2),
                ))?;
            }
            Swatch::Bar(c) => {
                area.draw(&Rectangle::new(
                    [(x0 + 4, cy - 6), (x1 - 4, cy + 6)],
                    c.filled(),
                ))?;
            }
            Swatch::Band(c) => {
                area.draw(&Rectangle::new(
                    [(x0, cy - 6), (x1, cy + 6)],
                    c.mix(0.25).filled(),
                ))?;
            }
        }
        let room = max - f64::from(x + SWATCH_W + SWATCH_GAP);
        let shown = fit_text(&e.label, TICK_PX, room);
        area.draw_text(&shown, &label_style, (x1 + SWATCH_GAP as i32, cy))?;
    }
    Ok(legend_height(entries, w))
}

/// How the numbers of an axis are shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisScale {
    /// Values drawn as they are.
    Linear,
    /// Values are log10 of the quantity; ticks are labelled in natural units.
    Log10,
}

impl AxisScale {
    fn format(self, v: f64) -> String {
        match self {
            AxisScale::Linear => fmt_num(v),
            AxisScale::Log10 => fmt_log_tick(v),
        }
    }
}

/// Everything needed to frame one x–y panel.
#[derive(Debug, Clone)]
pub struct PanelSpec {
    /// Caption above the panel, if any (e.g. the factor of an adjusted panel).
    pub caption: Option<String>,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub x_scale: AxisScale,
    pub x_desc: String,
    pub y_desc: String,
    /// Narrowest y label area, to line up stacked panels (0: as needed).
    pub min_y_area: u32,
}

impl PanelSpec {
    /// The spec with ranges plotters can draw ([`axis_range`]).
    fn drawable(&self) -> PanelSpec {
        PanelSpec {
            x_range: axis_range(self.x_range),
            y_range: axis_range(self.y_range),
            ..self.clone()
        }
    }
}

/// The tick labels plotters will draw for `n` key points of `range`.
fn tick_labels(range: (f64, f64), n: usize, scale: AxisScale) -> Vec<String> {
    let range = axis_range(range);
    RangedCoordf64::from(range.0..range.1)
        .key_points(n)
        .into_iter()
        .map(|v| scale.format(v))
        .collect()
}

/// Number of y key points for a plot `plot_h` pixels high: labels at least
/// 2.5 lines apart, 2 to 6 of them.
pub fn y_label_count(plot_h: f64) -> usize {
    (plot_h / (line_height(TICK_PX) * 2.5))
        .floor()
        .clamp(2.0, 6.0) as usize
}

/// Width of a y label area: the widest tick label of `range` with `n` key
/// points, its distance from the axis (2 × TICK_MARK in plotters) and one line
/// for the rotated axis description at the outer edge.
pub fn y_label_area_width(range: (f64, f64), n: usize) -> u32 {
    let widest = tick_labels(range, n, AxisScale::Linear)
        .iter()
        .map(|l| text_width(l, TICK_PX))
        .fold(0.0, f64::max);
    (widest + f64::from(2 * TICK_MARK) + 6.0 + line_height(LABEL_PX)).ceil() as u32
}

/// Most labels (≤ `max_n`) whose widest label still leaves a gap of 16 px
/// between neighbours along `length` pixels.
fn fitting_label_count(range: (f64, f64), length: f64, scale: AxisScale, max_n: usize) -> usize {
    for n in (2..=max_n).rev() {
        let labels = tick_labels(range, n, scale);
        let widest = labels
            .iter()
            .map(|l| text_width(l, TICK_PX))
            .fold(0.0, f64::max);
        let count = labels.len().max(1) as f64;
        if count * (widest + 16.0) <= length {
            return n;
        }
    }
    2
}

/// Where everything of a panel goes, decided before plotters draws.
struct Layout {
    caption_h: u32,
    x_area: u32,
    y_area: u32,
    right: u32,
    n_x: usize,
    n_y: usize,
    plot_w: f64,
    x_desc: Vec<String>,
    y_desc: Vec<String>,
}

/// Splits `text` into at most two lines that fit `max` pixels, breaking at
/// the space that best balances them; what still does not fit is shortened.
pub fn wrap_text(text: &str, px: f64, max: f64) -> Vec<String> {
    if text_width(text, px) <= max {
        return vec![text.to_string()];
    }
    let chars: Vec<char> = text.chars().collect();
    let best = chars
        .iter()
        .enumerate()
        .filter(|(_, c)| **c == ' ')
        .map(|(i, _)| i)
        .min_by_key(|&i| (i as i64 * 2 - chars.len() as i64).abs());
    match best {
        Some(i) => {
            let first: String = chars[..i].iter().collect();
            let second: String = chars[i + 1..].iter().collect();
            vec![fit_text(&first, px, max), fit_text(&second, px, max)]
        }
        None => vec![fit_text(text, px, max)],
    }
}

/// Lays out a panel `w` × `h`: the x description may take two lines, which
/// costs plot height, which may change the y ticks and so the y area width.
fn layout(spec: &PanelSpec, w: u32, h: u32) -> Layout {
    let spec = &spec.drawable();
    let caption_h = if spec.caption.is_some() {
        line_height(LABEL_PX) as u32 + 8
    } else {
        0
    };
    let right = 16u32;
    let desc_h = line_height(LABEL_PX);
    let ticks_h = line_height(TICK_PX) + f64::from(2 * TICK_MARK) + 4.0;
    let mut x_lines = 1usize;
    loop {
        let x_area = (ticks_h + desc_h * x_lines as f64).ceil() as u32;
        let plot_h = f64::from(h.saturating_sub(x_area + caption_h + 8));
        let n_y = y_label_count(plot_h);
        let y_desc = wrap_text(&spec.y_desc, LABEL_PX, plot_h);
        let y_area = (f64::from(y_label_area_width(spec.y_range, n_y))
            + desc_h * (y_desc.len() as f64 - 1.0))
            .ceil() as u32;
        let y_area = y_area.max(spec.min_y_area);
        let plot_w = f64::from(w.saturating_sub(y_area + right));
        let x_desc = wrap_text(&spec.x_desc, LABEL_PX, plot_w);
        if x_desc.len() > x_lines {
            x_lines = x_desc.len();
            continue;
        }
        return Layout {
            caption_h,
            x_area,
            y_area,
            right,
            n_x: fitting_label_count(spec.x_range, plot_w, spec.x_scale, 8),
            n_y,
            plot_w,
            x_desc,
            y_desc,
        };
    }
}

/// Width of the y label area [`xy_panel`] gives `spec` in a panel `w` × `h`;
/// stacked panels take the largest so that their plots line up.
pub fn panel_y_area(spec: &PanelSpec, w: u32, h: u32) -> u32 {
    layout(spec, w, h).y_area
}

/// Chart context of one panel drawn over plotters' default mesh.
pub type Panel<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Frames a panel in `area`: caption, axes with descriptions and ticks sized
/// so that labels neither collide nor leave the area, light grid.
pub fn xy_panel<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    spec: &PanelSpec,
) -> Result<Panel<'a, 'b>, ChartError> {
    let (w, h) = area.dim_in_pixel();
    let spec = &spec.drawable();
    let lay = layout(spec, w, h);
    let (n_y, plot_w) = (lay.n_y, lay.plot_w);

    // The caption is drawn here rather than by plotters, whose caption sits
    // flush on the plot where the top tick label reaches up into it.
    if let Some(caption) = &spec.caption {
        let shown = fit_text(caption, LABEL_PX, f64::from(w) - 8.0);
        let style = bold_font(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Top));
        area.draw_text(&shown, &style, ((w / 2) as i32, 0))?;
    }
    let mut chart = ChartBuilder::on(area)
        .margin_right(lay.right)
        .margin_top(lay.caption_h + 8)
        .x_label_area_size(lay.x_area)
        .y_label_area_size(lay.y_area)
        .build_cartesian_2d(
            spec.x_range.0..spec.x_range.1,
            spec.y_range.0..spec.y_range.1,
        )?;
    let x_fmt = |v: &f64| spec.x_scale.format(*v);
    let y_fmt = |v: &f64| fmt_num(*v);
    // plotters places log10 ticks evenly in the exponent (3.162e6 …); a log
    // axis gets its own ticks at round natural values instead, drawn below.
    let log_ticks = match spec.x_scale {
        AxisScale::Log10 => Some(log_ticks(spec.x_range, plot_w)),
        AxisScale::Linear => None,
    };
    let n_x = if log_ticks.is_some() { 0 } else { lay.n_x };
    chart
        .configure_mesh()
        .x_labels(n_x)
        .y_labels(n_y)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(font(TICK_PX))
        .bold_line_style(GRID.stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(INK.stroke_width(1))
        .set_all_tick_mark_size(TICK_MARK)
        .draw()?;

    // Axis descriptions, one or two lines each: x centred under the tick
    // labels, y rotated at the outer edge reading upwards, first line outermost.
    let (x0, y0) = area.get_base_pixel();
    let (x_px, y_px) = chart.plotting_area().get_pixel_range();
    let bottom = y_px.end - 1 - y0;
    let desc_h = line_height(LABEL_PX) as i32;
    let x_mid = (x_px.start + x_px.end) / 2 - x0;
    let y_mid = (y_px.start + y_px.end) / 2 - y0;
    let x_top = bottom + 2 * TICK_MARK + line_height(TICK_PX) as i32 + 4;
    let x_style = font(LABEL_PX).pos(Pos::new(HPos::Center, VPos::Top));
    for (i, line) in lay.x_desc.iter().enumerate() {
        area.draw_text(line, &x_style, (x_mid, x_top + i as i32 * desc_h))?;
    }
    let y_style = font(LABEL_PX)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Top));
    for (i, line) in lay.y_desc.iter().enumerate() {
        area.draw_text(line, &y_style, (i as i32 * desc_h, y_mid))?;
    }

    if let Some(ticks) = log_ticks {
        let label_style = font(TICK_PX).pos(Pos::new(HPos::Center, VPos::Top));
        for t in ticks {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(t, spec.y_range.0), (t, spec.y_range.1)],
                GRID.stroke_width(1),
            )))?;
            let (px, _) = chart.backend_coord(&(t, spec.y_range.0));
            let px = px - x0;
            area.draw(&PathElement::new(
                vec![(px, bottom), (px, bottom + TICK_MARK)],
                INK.stroke_width(1),
            ))?;
            area.draw_text(&fmt_log_tick(t), &label_style, (px, bottom + 2 * TICK_MARK))?;
        }
    }
    Ok(chart)
}

/// Ticks (as log10 values) of a log axis over the log10 range `r` drawn
/// `length` pixels long: decades when at least three fit in the range, else
/// 1-2-5 steps, else round steps in natural units; thinned until the labels
/// keep 16 px apart.
pub fn log_ticks(r: (f64, f64), length: f64) -> Vec<f64> {
    // log10 of any positive f64 lies within ±324: wider ends (or NaN) would
    // have the decades below counted through the whole of i32.
    let r = (r.0.clamp(-400.0, 400.0), r.1.clamp(-400.0, 400.0));
    if r.0.is_nan() || r.1.is_nan() {
        return vec![];
    }
    let (lo, hi) = (r.0.min(r.1), r.0.max(r.1));
    let fits = |t: &[f64]| {
        let widest = t
            .iter()
            .map(|v| text_width(&fmt_log_tick(*v), TICK_PX))
            .fold(0.0, f64::max);
        t.len() as f64 * (widest + 16.0) <= length
    };
    let thin = |t: Vec<f64>| -> Vec<f64> {
        let mut step = 1;
        loop {
            let kept: Vec<f64> = t.iter().copied().step_by(step).collect();
            if kept.len() <= 2 || fits(&kept) {
                return kept;
            }
            step += 1;
        }
    };
    let at = |mults: &[f64]| -> Vec<f64> {
        let mut t = vec![];
        for k in (lo.floor() as i32)..=(hi.ceil() as i32) {
            for m in mults {
                let v = k as f64 + m.log10();
                if v >= lo - 1e-9 && v <= hi + 1e-9 {
                    t.push(v);
                }
            }
        }
        t
    };
    let decades = at(&[1.0]);
    if decades.len() >= 3 {
        return thin(decades);
    }
    let steps = at(&[1.0, 2.0, 5.0]);
    if steps.len() >= 3 {
        return thin(steps);
    }
    // Less than a factor of 5 wide: round values in natural units.
    let natural = (10f64.powf(lo), 10f64.powf(hi));
    let natural = axis_range(natural);
    for n in (2..=8).rev() {
        let t: Vec<f64> = RangedCoordf64::from(natural.0..natural.1)
            .key_points(n)
            .into_iter()
            .filter(|v| *v > 0.0)
            .map(f64::log10)
            .collect();
        if t.len() <= 2 || fits(&t) {
            return t;
        }
    }
    vec![]
}

/// Splits a polyline at non-finite points so gaps in the data stay gaps.
pub fn finite_segments(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![];
    let mut current = vec![];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            current.push((x, y));
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_exact_enough() {
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(-1e-17), "0");
        assert_eq!(fmt_num(2.5), "2.5");
        assert_eq!(fmt_num(-0.25), "-0.25");
        assert_eq!(fmt_num(12.0), "12");
        assert_eq!(fmt_num(1234.5678), "1235");
        assert_eq!(fmt_num(1e6), "1e6");
        assert_eq!(fmt_num(3.162_277_66e6), "3.162e6");
        assert_eq!(fmt_num(0.0005), "5e-4");
        assert_eq!(fmt_log_tick(2.0), "100");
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

    #[test]
    fn log_ticks_fall_on_round_values() {
        let nat = |t: Vec<f64>| -> Vec<String> { t.into_iter().map(fmt_log_tick).collect() };
        // Three decades: the decades.
        assert_eq!(
            nat(log_ticks((6.0, 9.0), 400.0)),
            ["1e6", "1e7", "1e8", "1e9"]
        );
        // One decade: 1-2-5.
        assert_eq!(nat(log_ticks((0.0, 1.0), 400.0)), ["1", "2", "5", "10"]);
        // 2e6 … 5e6: round natural steps, all inside the range.
        let t = log_ticks((2e6f64.log10(), 5e6f64.log10()), 400.0);
        assert!(t.len() >= 3, "{t:?}");
        for v in &t {
            let x = 10f64.powf(*v);
            assert!((2e6 - 1.0..=5e6 + 1.0).contains(&x), "{x}");
            assert!(
                (x / 5e5 - (x / 5e5).round()).abs() < 1e-6,
                "{x} is a multiple of 5e5"
            );
        }
        // Twelve decades in a short axis are thinned.
        assert!(log_ticks((-6.0, 6.0), 150.0).len() < 13);
    }

    #[test]
    fn long_descriptions_wrap_onto_two_balanced_lines() {
        let text = "residual mass flow rate (g per 25 ms)";
        assert_eq!(wrap_text(text, LABEL_PX, 1000.0), [text]);
        let lines = wrap_text(text, LABEL_PX, 250.0);
        assert_eq!(lines, ["residual mass flow", "rate (g per 25 ms)"]);
        // No space to break at: shortened instead.
        let one = wrap_text(&"x".repeat(100), LABEL_PX, 250.0);
        assert_eq!(one.len(), 1);
        assert!(one[0].ends_with('…'));
    }

    #[test]
    fn notes_wrap_at_spaces() {
        let lines = wrap_lines("aaa bbb ccc ddd", TICK_PX, text_width("aaa bbb", TICK_PX));
        assert_eq!(lines, ["aaa bbb", "ccc ddd"]);
        assert_eq!(wrap_lines("short", TICK_PX, 500.0), ["short"]);
        let long = wrap_lines(&"y".repeat(80), TICK_PX, 100.0);
        assert_eq!(long.len(), 1);
        assert!(long[0].ends_with('…'));
    }

    #[test]
    fn gaps_split_lines() {
        let s = finite_segments([(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 4.0)]);
        assert_eq!(s, vec![vec![(0.0, 1.0)], vec![(2.0, 3.0), (3.0, 4.0)]]);
    }

    /// Every range a chart may be asked to draw gets its ticks in bounded
    /// time: plotters' tick search never ended on a width that overflows
    /// (ends near ±f64::MAX, as from a response of 1e308).
    #[test]
    fn ticks_are_bounded_for_any_range() {
        let ranges = [
            (-f64::MAX, f64::MAX),
            (0.0, 1e308),
            (1e308, 1e308),
            (1e20, 1e20 + 1.0),
            (-1e-300, 1e-300),
            (5e-324, 1e-323),
            (f64::NAN, 1.0),
            (f64::NEG_INFINITY, f64::INFINITY),
            (3.0, 3.0),
        ];
        // Before, the first range never returned: the test hung.
        for r in ranges {
            let a = axis_range(r);
            assert!(
                a.0.is_finite() && a.1.is_finite() && a.0 < a.1,
                "{r:?} -> {a:?}"
            );
            for n in 2..=8 {
                assert!(tick_labels(r, n, AxisScale::Linear).len() <= 4 * n, "{r:?}");
            }
            let _ = log_ticks(r, 400.0);
            let _ = padded_range([r.0, r.1], 0.05);
        }
    }
}
