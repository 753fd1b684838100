//! The furniture around a chart's plots: the title line, the notes under
//! it and the legend strip (outside the plot area, so it never hides data).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::super::ChartError;
use super::*;

/// The title's lines in a chart `width` pixels wide: wrapped at spaces,
/// never cut (a title names what the chart shows; an ellipsis would hide
/// the response or the factor).
fn title_lines(text: &str, width: u32) -> Vec<String> {
    let max = f64::from(width) - 2.0 * f64::from(MARGIN);
    wrap_lines(text, TITLE_PX, max)
}

/// Height [`draw_title`] takes for `text` in a chart `width` pixels wide,
/// the top margin included.
pub fn title_height(text: &str, width: u32) -> u32 {
    MARGIN + title_lines(text, width).len() as u32 * line_height(TITLE_PX) as u32
}

/// Draws `text` centred at the top of `area` in the title style, wrapped
/// onto as many lines as it needs, and returns the height it used
/// ([`title_height`]).
pub fn draw_title(area: &DrawingArea<SVGBackend, Shift>, text: &str) -> Result<u32, ChartError> {
    let (w, _) = area.dim_in_pixel();
    let style = bold_font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Top));
    let step = line_height(TITLE_PX) as u32;
    for (i, line) in title_lines(text, w).iter().enumerate() {
        let y = MARGIN + i as u32 * step;
        area.draw_text(line, &style, ((w / 2) as i32, y as i32))?;
    }
    Ok(title_height(text, w))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notes_wrap_at_spaces() {
        let lines = wrap_lines("aaa bbb ccc ddd", TICK_PX, text_width("aaa bbb", TICK_PX));
        assert_eq!(lines, ["aaa bbb", "ccc ddd"]);
        assert_eq!(wrap_lines("short", TICK_PX, 500.0), ["short"]);
        let long = wrap_lines(&"y".repeat(80), TICK_PX, 100.0);
        assert_eq!(long.len(), 1);
        assert!(long[0].ends_with('…'));
    }
}
