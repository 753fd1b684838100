//! Time series of simulation runs: discharged mass, mass flow and kinetic
//! energy against time, several runs on one chart.

use plotters::prelude::*;

use super::ChartError;
use super::style::{self, AxisScale, LegendEntry, MARGIN, PanelSpec, Swatch, finite_segments};
use super::svg::render;

const CHART: &str = "time series";

/// One run's recorded series, sampled at `time_s`.
#[derive(Debug, Clone)]
pub struct RunSeries {
    /// Legend text, e.g. "run 3" or "run 3 (μs 0.5, μr 0.1)".
    pub label: String,
    /// Strictly increasing sample times (s).
    pub time_s: Vec<f64>,
    /// Mass discharged so far (g), one per sample.
    pub discharged_mass_g: Vec<f64>,
    /// Mass discharged in the window ending at each sample (g); `None`
    /// derives it from the discharged mass with [`mass_flow_per_window`].
    pub mass_flow_g: Option<Vec<f64>>,
    /// Kinetic energy of all particles (mJ), if the simulator records it.
    pub kinetic_energy_mj: Option<Vec<f64>>,
}

/// Everything the time-series chart shows.
#[derive(Debug, Clone)]
pub struct SeriesInput {
    pub title: String,
    pub runs: Vec<RunSeries>,
    /// Window of the mass flow (s), e.g. 0.025 for "g per 25 ms".
    pub flow_window_s: f64,
}

/// Mass discharged in the `window` seconds before each sample, m(t) − m(t − w),
/// with m interpolated linearly between samples and held at its first value
/// before the first sample (nothing has flowed before the record starts).
pub fn mass_flow_per_window(
    time_s: &[f64],
    mass_g: &[f64],
    window_s: f64,
) -> Result<Vec<f64>, ChartError> {
    if time_s.len() != mass_g.len() {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: format!("{} times but {} masses", time_s.len(), mass_g.len()),
        });
    }
    if !(window_s.is_finite() && window_s > 0.0) {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: format!("flow window {window_s} s must be > 0"),
        });
    }
    if time_s
        .windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        || time_s.iter().any(|t| !t.is_finite())
    {
        return Err(ChartError::Invalid {
            chart: CHART,
            what: "sample times must be finite and strictly increasing".into(),
        });
    }
    let at = |t: f64| -> f64 {
        // Index of the first sample later than t.
        let j = time_s.partition_point(|&s| s <= t);
        if j == 0 {
            mass_g[0]
        } else if j == time_s.len() {
            mass_g[j - 1]
        } else {
            let (t0, t1) = (time_s[j - 1], time_s[j]);
            let f = (t - t0) / (t1 - t0);
            mass_g[j - 1] + f * (mass_g[j] - mass_g[j - 1])
        }
    };
    Ok(time_s
        .iter()
        .zip(mass_g)
        .map(|(&t, &m)| m - at(t - window_s))
        .collect())
}

/// One panel: its axis description and each run's (t, value) series, if any.
type Quantity<'a> = (String, Vec<Option<&'a [(f64, f64)]>>);

/// A run ready to draw: (t, value) per quantity.
struct Prepared {
    mass: Vec<(f64, f64)>,
    flow: Vec<(f64, f64)>,
    energy: Option<Vec<(f64, f64)>>,
}

fn prepare(run: &RunSeries, window: f64) -> Result<Prepared, ChartError> {
    let n = run.time_s.len();
    let check = |what: &str, len: usize| {
        if len == n {
            Ok(())
        } else {
            Err(ChartError::Invalid {
                chart: CHART,
                what: format!("{}: {n} sample times but {len} values of {what}", run.label),
            })
        }
    };
    check("discharged mass", run.discharged_mass_g.len())?;
    let flow = match &run.mass_flow_g {
        Some(f) => {
            check("mass flow", f.len())?;
            f.clone()
        }
        None if n == 0 => vec![],
        None => mass_flow_per_window(&run.time_s, &run.discharged_mass_g, window)?,
    };
    if let Some(e) = &run.kinetic_energy_mj {
        check("kinetic energy", e.len())?;
    }
    let pair = |v: &[f64]| run.time_s.iter().copied().zip(v.iter().copied()).collect();
    Ok(Prepared {
        mass: pair(&run.discharged_mass_g),
        flow: pair(&flow),
        energy: run.kinetic_energy_mj.as_deref().map(pair),
    })
}

const PANEL_W: u32 = 900;
const PANEL_H: u32 = 300;

/// Draws the time series of `input` as an SVG document: discharged mass and
/// mass flow, and kinetic energy when any run records it.
pub fn time_series_graph(input: &SeriesInput) -> Result<String, ChartError> {
    if input.runs.is_empty() {
        return Err(ChartError::Empty {
            chart: CHART,
            what: "no runs".into(),
        });
    }
    let runs: Vec<Prepared> = input
        .runs
        .iter()
        .map(|r| prepare(r, input.flow_window_s))
        .collect::<Result<_, _>>()?;
    let window_ms = input.flow_window_s * 1000.0;
    let mut quantities: Vec<Quantity> = vec![
        (
            "discharged mass (g)".into(),
            runs.iter().map(|r| Some(r.mass.as_slice())).collect(),
        ),
        (
            format!("mass flow (g per {} ms)", style::fmt_num(window_ms)),
            runs.iter().map(|r| Some(r.flow.as_slice())).collect(),
        ),
    ];
    if runs.iter().any(|r| r.energy.is_some()) {
        quantities.push((
            "kinetic energy (mJ)".into(),
            runs.iter().map(|r| r.energy.as_deref()).collect(),
        ));
    }

    let mut notes = vec![];
    let empty: Vec<&str> = input
        .runs
        .iter()
        .filter(|r| r.time_s.is_empty())
        .map(|r| r.label.as_str())
        .collect();
    if !empty.is_empty() {
        notes.push(format!("No samples, not shown: {}.", empty.join(", ")));
    }
    if quantities.len() == 3 {
        let no_energy: Vec<&str> = input
            .runs
            .iter()
            .filter(|r| r.kinetic_energy_mj.is_none() && !r.time_s.is_empty())
            .map(|r| r.label.as_str())
            .collect();
        if !no_energy.is_empty() {
            notes.push(format!(
                "No kinetic energy recorded: {}.",
                no_energy.join(", ")
            ));
        }
    }
    let legend: Vec<LegendEntry> = input
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let c = style::series_colour(i);
            let swatch = if style::series_dashed(i) {
                Swatch::Dashed(c)
            } else {
                Swatch::Line(c)
            };
            LegendEntry::new(swatch, r.label.clone())
        })
        .collect();
    let width = PANEL_W + 2 * MARGIN;
    let title_h = style::title_height(&input.title, width);
    let notes_h = style::notes_height(&notes, width);
    let legend_h = style::legend_height(&legend, width);
    let top_h = title_h + notes_h + 4 + legend_h + 6;
    let height = top_h + quantities.len() as u32 * PANEL_H + MARGIN;

    let x_range = style::padded_range(runs.iter().flat_map(|r| r.mass.iter().map(|p| p.0)), 0.02);

    render(width, height, |root| {
        style::draw_title(root, &input.title)?;
        style::draw_notes(root, &notes, title_h)?;
        style::draw_legend(root, &legend, title_h + notes_h + 4)?;
        let (_, body) = root.split_vertically(top_h);
        let body = body.margin(0, MARGIN, MARGIN, MARGIN);
        let cells = body.split_evenly((quantities.len(), 1));
        let specs: Vec<PanelSpec> = quantities
            .iter()
            .map(|(desc, per_run)| PanelSpec {
                caption: None,
                x_range,
                y_range: style::padded_range(
                    per_run
                        .iter()
                        .flatten()
                        .flat_map(|s| s.iter().map(|p| p.1))
                        .chain([0.0]),
                    0.05,
                ),
                x_scale: AxisScale::Linear,
                x_desc: "time (s)".into(),
                y_desc: desc.clone(),
                min_y_area: 0,
            })
            .collect();
        // Stacked panels share the time axis: line their plots up.
        // Each cell loses 4 px of margin on every side before its panel.
        let (cell_w, cell_h) = cells.first().map_or((0, 0), |c| c.dim_in_pixel());
        let y_area = specs
            .iter()
            .map(|s| style::panel_y_area(s, cell_w.saturating_sub(8), cell_h.saturating_sub(8)))
            .max()
            .unwrap_or(0);
        for (((_, per_run), cell), spec) in quantities.iter().zip(cells.iter()).zip(specs) {
            let spec = PanelSpec {
                min_y_area: y_area,
                ..spec
            };
            let cell = cell.margin(4, 4, 4, 4);
            let mut chart = style::xy_panel(&cell, &spec)?;
            for (i, s) in per_run.iter().enumerate() {
                let Some(s) = s else { continue };
                let colour = style::series_colour(i);
                for seg in finite_segments(s.iter().copied()) {
                    if seg.len() == 1 {
                        chart.draw_series(std::iter::once(Circle::new(
                            seg[0],
                            3,
                            colour.filled(),
                        )))?;
                    } else if style::series_dashed(i) {
                        chart.draw_series(DashedLineSeries::new(
                            seg,
                            8,
                            4,
                            colour.stroke_width(2),
                        ))?;
                    } else {
                        chart.draw_series(LineSeries::new(seg, colour.stroke_width(2)))?;
                    }
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flow_of_a_steady_discharge_is_rate_times_window() {
        // m = 2 g/s · t sampled every 10 ms: 0.05 g per 25 ms once 25 ms have passed.
        let t: Vec<f64> = (0..=20).map(|i| i as f64 * 0.01).collect();
        let m: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let f = mass_flow_per_window(&t, &m, 0.025).unwrap();
        assert!(f[0].abs() < 1e-12, "nothing flows before the record starts");
        assert!((f[1] - 0.02).abs() < 1e-12);
        for v in &f[3..] {
            assert!((v - 0.05).abs() < 1e-12, "{v}");
        }
    }

    #[test]
    fn bad_series_are_errors() {
        assert!(mass_flow_per_window(&[0.0, 0.0], &[0.0, 1.0], 0.025).is_err());
        assert!(mass_flow_per_window(&[0.0], &[0.0, 1.0], 0.025).is_err());
        assert!(mass_flow_per_window(&[0.0, 1.0], &[0.0, 1.0], 0.0).is_err());
    }
}
