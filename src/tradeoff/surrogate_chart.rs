//! The surrogate trade's chart (normalised held-out RMSE against the number
//! of runs, one panel per published table, one line per method) and its
//! markdown table.

use super::surrogate::{Method, TradeRow};
use crate::report::charts::style::{BLUE, GREEN, GRID, INK, ORANGE, PURPLE, VERMILION};
use plotters::prelude::*;
use std::fmt::Write as _;

fn colour(m: Method) -> RGBColor {
    match m {
        Method::DOptimal => VERMILION,
        Method::Maximin => BLUE,
        Method::Random => GREEN,
        Method::LatinHypercube => ORANGE,
        Method::FullFactorial => PURPLE,
    }
}

/// Two panels side by side (or one per table in `tables`).
pub fn trade_svg(rows: &[TradeRow], tables: &[String]) -> Result<String, super::TradeoffError> {
    let e = |x: &dyn std::fmt::Display| super::TradeoffError::Chart {
        chart: "surrogate",
        message: x.to_string(),
    };
    let mut out = String::new();
    {
        let w = 480 * tables.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut out, (w, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let panels = root.split_evenly((1, tables.len().max(1)));
        for (panel, name) in panels.iter().zip(tables) {
            let mine: Vec<&TradeRow> = rows.iter().filter(|r| &r.table == name).collect();
            let fin = |r: &&&TradeRow| r.mean_nrmse.is_finite();
            let xs: Vec<f64> = mine.iter().map(|r| r.runs as f64).collect();
            let (x0, x1) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| {
                (a.0.min(x), a.1.max(x))
            });
            if !x0.is_finite() {
                return Err(e(&format!("no rows for {name}")));
            }
            let ymax = mine
                .iter()
                .filter(fin)
                .map(|r| r.mean_nrmse)
                .fold(0.5, f64::max)
                * 1.1;
            let mut chart = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", 20).into_font().color(&INK))
                .margin(12)
                .x_label_area_size(50)
                .y_label_area_size(60)
                .build_cartesian_2d((x0 - 1.0)..(x1 + 1.0), 0.0..ymax)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .light_line_style(GRID)
                .bold_line_style(GRID)
                .axis_style(INK)
                .x_desc("runs in the design")
                .y_desc("held-out RMSE / response sd")
                .label_style(("sans-serif", 14).into_font().color(&INK))
                .axis_desc_style(("sans-serif", 16).into_font().color(&INK))
                .draw()
                .map_err(|x| e(&x))?;
            for m in Method::EVERY {
                if !mine.iter().any(|r| r.method == m) {
                    continue;
                }
                let pts: Vec<(f64, f64)> = mine
                    .iter()
                    .filter(|r| r.method == m)
                    .filter(fin)
                    .map(|r| (r.runs as f64, r.mean_nrmse))
                    .collect();
                let c = colour(m);
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(|x| e(&x))?
                    .label(m.label())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(|x| e(&x))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(GRID)
                .label_font(("sans-serif", 14).into_font().color(&INK))
                .draw()
                .map_err(|x| e(&x))?;
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(out)
}

/// The table: one row per (table, runs), one column per method (mean
/// normalised RMSE over the responses and seeds).
pub fn trade_markdown(rows: &[TradeRow]) -> String {
    let mut s = String::from(
        "| data | runs | D-optimal | maximin | random | Latin hypercube | full factorial | failed fits (D / maximin / random / LHS / FF) |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut keys: Vec<(String, usize)> = rows.iter().map(|r| (r.table.clone(), r.runs)).collect();
    keys.dedup();
    for (t, n) in keys {
        let get = |m: Method| {
            rows.iter()
                .find(|r| r.table == t && r.runs == n && r.method == m)
        };
        let v: Vec<String> = Method::EVERY
            .iter()
            .map(|&m| {
                get(m)
                    .map(|r| {
                        if r.mean_nrmse.is_finite() {
                            format!("{:.3}", r.mean_nrmse)
                        } else {
                            "no fit".to_string()
                        }
                    })
                    .unwrap_or_default()
            })
            .collect();
        let f: Vec<String> = Method::EVERY
            .iter()
            .map(|&m| {
                get(m)
                    .map(|r| r.failed_fits.to_string())
                    .unwrap_or_default()
            })
            .collect();
        let _ = writeln!(s, "| {t} | {n} | {} | {} |", v.join(" | "), f.join(" / "));
    }
    s
}
