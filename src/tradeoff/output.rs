//! Files of the trade-off study: the table as CSV, JSON and markdown, the
//! frontier chart (error against cost) and the preset files.

use super::summary::{COMPARED, Choice, Row};
use crate::report::charts::style::{BLUE, GRID, INK, REFERENCE, VERMILION};
use crate::report::charts::write_svg;
use crate::scene::SceneSettings;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn io(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

/// `tradeoff.csv`: one row per setting.
pub fn write_csv(rows: &[Row], path: &Path) -> Result<(), String> {
    let mut w = csv::Writer::from_path(path).map_err(|e| io(path, e))?;
    let mut head: Vec<String> = [
        "setting",
        "knob",
        "d_um",
        "mass_g",
        "young_pa",
        "step_fraction",
        "settle_ke_j_per_kg",
        "grains",
        "dt_s",
        "runs",
        "failed",
        "mean_wall_s",
        "mean_particle_steps",
        "max_rel_error_pct",
        "within_noise",
        "frontier",
    ]
    .map(String::from)
    .to_vec();
    for r in COMPARED {
        for k in ["mean", "sd", "error", "rel_error_pct"] {
            head.push(format!("{r}_{k}"));
        }
    }
    w.write_record(&head).map_err(|e| io(path, e))?;
    for r in rows {
        let s = &r.setting;
        let mut rec = vec![
            s.name.clone(),
            s.knob.label().to_string(),
            format!("{}", s.d_um),
            format!("{}", s.mass_g),
            format!("{:e}", s.young_pa),
            format!("{}", s.step_fraction),
            format!("{:e}", s.settle_ke_j_per_kg),
            r.grains.to_string(),
            format!("{:e}", r.dt_s),
            r.runs.to_string(),
            r.failed.to_string(),
            format!("{:.3}", r.mean_wall_s),
            format!("{:.0}", r.mean_particle_steps),
            format!("{:.3}", r.max_rel_error_pct),
            r.within_noise.to_string(),
            r.frontier.to_string(),
        ];
        for name in COMPARED {
            match r.responses.get(*name) {
                Some(v) => {
                    for x in [v.mean, v.sd, v.error, v.rel_error_pct] {
                        rec.push(format!("{x:.6}"));
                    }
                }
                None => rec.extend(std::iter::repeat_n(String::new(), 4)),
            }
        }
        w.write_record(&rec).map_err(|e| io(path, e))?;
    }
    w.flush().map_err(|e| io(path, e))
}

/// The markdown table (also printed by the command).
pub fn markdown(rows: &[Row], choice: &Choice) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| setting | knob | grains | dt (µs) | wall (s) | particle-steps | AoR (°) mean ± sd | err | porosity (%) | err | mdot (g/25ms) | err | NA-TKE (mJ/s) | err | max rel. err (%) | within noise | frontier |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let mut cells = vec![
            r.setting.name.clone(),
            r.setting.knob.label().to_string(),
            r.grains.to_string(),
            format!("{:.2}", r.dt_s * 1e6),
            format!("{:.1}", r.mean_wall_s),
            format!("{:.3e}", r.mean_particle_steps),
        ];
        for name in COMPARED {
            match r.responses.get(*name) {
                Some(v) => {
                    cells.push(format!("{:.3} ± {:.3}", v.mean, v.sd));
                    cells.push(format!("{:+.3}", v.error));
                }
                None => cells.extend(["–".to_string(), "–".to_string()]),
            }
        }
        // A setting with no numbers has no error to show (not "0.0").
        cells.push(if r.responses.is_empty() {
            "–".to_string()
        } else {
            format!("{:.1}", r.max_rel_error_pct)
        });
        cells.push(if r.within_noise { "yes" } else { "no" }.into());
        cells.push(if r.frontier { "yes" } else { "" }.into());
        if !r.missing.is_empty() {
            cells[0] = format!("{} (not measured: {})", cells[0], r.missing.join(", "));
        }
        if r.failed > 0 {
            cells[0] = format!("{} ({} of {} runs failed)", cells[0], r.failed, r.runs);
        }
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    let _ = writeln!(
        s,
        "\n**faithful** = `{}`: {}.\n\n**fast** = `{}`: {}.",
        choice.faithful, choice.faithful_why, choice.fast, choice.fast_why
    );
    s
}

/// The frontier chart: largest relative error (%) against particle-steps
/// (log scale), one point per setting, the frontier joined by a line, the
/// presets ringed.
pub fn frontier_svg(rows: &[Row], choice: &Choice, title: &str) -> Result<String, String> {
    let pts: Vec<(&Row, f64, f64)> = rows
        .iter()
        .filter(|r| r.failed == 0 && r.mean_particle_steps > 0.0)
        .map(|r| (r, r.mean_particle_steps, r.max_rel_error_pct))
        .filter(|p| p.2.is_finite())
        .collect();
    if pts.is_empty() {
        return Err("frontier chart: no setting with both a cost and an error".into());
    }
    let (xmin, xmax) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let ymax = pts.iter().map(|p| p.2).fold(1.0, f64::max) * 1.15;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (820, 560)).into_drawing_area();
        let e = |e: &dyn std::fmt::Display| format!("frontier chart: {e}");
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20).into_font().color(&INK))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(((xmin / 1.6)..(xmax * 1.6)).log_scale(), 0.0..ymax)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .light_line_style(GRID)
            .bold_line_style(GRID)
            .axis_style(INK)
            .x_desc("cost: particle-steps per run (mean over seeds)")
            .y_desc("largest relative error of a response vs reference (%)")
            .label_style(("sans-serif", 14).into_font().color(&INK))
            .axis_desc_style(("sans-serif", 16).into_font().color(&INK))
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .draw()
            .map_err(|x| e(&x))?;
        let mut front: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| p.0.frontier)
            .map(|p| (p.1, p.2))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        if front.len() > 1 {
            chart
                .draw_series(LineSeries::new(front, VERMILION.stroke_width(2)))
                .map_err(|x| e(&x))?;
        }
        for (r, x, y) in &pts {
            let colour = if r.frontier { VERMILION } else { BLUE };
            let colour = if r.setting.name == "reference" {
                REFERENCE
            } else {
                colour
            };
            chart
                .draw_series(std::iter::once(Circle::new((*x, *y), 5, colour.filled())))
                .map_err(|x| e(&x))?;
            let mut label = r.setting.name.clone();
            if r.setting.name == choice.fast {
                label.push_str(" [fast]");
            }
            if r.setting.name == choice.faithful {
                label.push_str(" [faithful]");
            }
            if label.contains('[') {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (*x, *y),
                        9,
                        INK.stroke_width(2),
                    )))
                    .map_err(|x| e(&x))?;
            }
            chart
                .draw_series(std::iter::once(Text::new(
                    label,
                    (*x, *y),
                    ("sans-serif", 13).into_font().color(&INK),
                )))
                .map_err(|x| e(&x))?;
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(out)
}

/// Write a scene preset file holding the whole scene of one setting (every
/// key, so it does not depend on another preset file).
pub fn write_preset(scene: &SceneSettings, path: &Path, header: &str) -> Result<(), String> {
    let value = toml::Value::try_from(scene).map_err(|e| io(path, e))?;
    let mut top = toml::Table::new();
    top.insert("scene".into(), value);
    let body = toml::to_string(&top).map_err(|e| io(path, e))?;
    let text: String = header
        .lines()
        .map(|l| format!("# {l}\n"))
        .chain(std::iter::once(format!("\n{body}")))
        .collect();
    // Round trip: the file must load as a scene.
    std::fs::write(path, text).map_err(|e| io(path, e))?;
    SceneSettings::from_toml_file(path).map(|_| ())
}

/// Write an SVG atomically.
pub fn write_chart(path: &Path, svg: &str) -> Result<(), String> {
    write_svg(path, svg).map_err(|e| io(path, e))
}
