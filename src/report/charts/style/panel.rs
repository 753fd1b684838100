//! One x–y panel: its axis scales, tick labels and their room, the layout
//! of descriptions and ticks around the plot, log ticks, and line series
//! split at gaps.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::super::ChartError;
use super::*;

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
