//! Files of the scene's trade: the table as markdown and CSV (one row per
//! setting and point), the frontier chart (the largest angle and porosity
//! errors over the points against the cost) and the preset files of the
//! chosen scenes.

use super::TradeoffError;
use super::plan::{Knob, POINTS};
use super::summary::{COMPARED, JUDGED, Row, Summary};
use crate::report::charts::style::{BLUE, GRID, INK, REFERENCE, VERMILION};
use crate::report::charts::write_svg;
use crate::scene::SceneSettings;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn io(path: &Path, e: impl std::fmt::Display) -> TradeoffError {
    TradeoffError::File {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn cell(v: Option<f64>, digits: usize, signed: bool) -> String {
    match v {
        Some(x) if x.is_finite() && signed => format!("{x:+.digits$}"),
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "–".into(),
    }
}

/// The markdown report of the trade (also printed by the command).
pub fn markdown(t: &Summary) -> String {
    let mut s = String::new();
    let sd = |r: &str| t.reference_sd.get(r).copied();
    let _ = writeln!(
        s,
        "Reference seed spread (pooled sd over the points): angle {}°, fixed-funnel angle {}°, porosity {} points, flow {} g/25 ms.\n",
        cell(sd("aor_deg"), 2, false),
        cell(sd("aor_cone_deg"), 2, false),
        cell(sd("porosity_pct"), 2, false),
        cell(sd("mdot_g_per_25ms"), 4, false)
    );
    let _ = writeln!(
        s,
        "| setting | knob | grains | dt (µs) | runs | wall (s) | particle-steps | max \\|ΔAoR\\| (°) | max \\|Δφ\\| (pts) | faithful | fast | frontier |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &t.rows {
        let mut name = r.setting.name.clone();
        if !r.complete {
            name.push_str(&format!(
                " ({} of {} runs)",
                r.runs,
                r.setting.seeds * POINTS.len()
            ));
        }
        if r.failed > 0 {
            name.push_str(&format!(" ({} failed)", r.failed));
        }
        let yes = |b: bool| if b { "yes" } else { "" };
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.setting.knob.label(),
            r.grains,
            r.dt_s * 1e6,
            r.runs,
            // No run yet: no cost to show (not a mean of nothing).
            if r.runs == 0 {
                "–".to_string()
            } else {
                format!("{:.1}", r.mean_wall_s)
            },
            if r.runs == 0 {
                "–".to_string()
            } else {
                format!("{:.3e}", r.mean_particle_steps)
            },
            cell(r.max_abs_error.get("aor_deg").copied(), 2, false),
            cell(r.max_abs_error.get("porosity_pct").copied(), 2, false),
            yes(r.faithful || r.setting.knob == Knob::Reference),
            yes(r.fast),
            yes(r.frontier)
        );
    }
    let _ = writeln!(
        s,
        "\n**faithful** = `{}`; **fast** = `{}`.\n\nPer point: mean over the seeds, and the error against the reference's mean at the same point.\n",
        t.faithful, t.fast
    );
    let _ = writeln!(
        s,
        "| setting | point | AoR (°) | ΔAoR | fixed-funnel AoR (°) | Δ | porosity (%) | Δφ | flow (g/25 ms) | Δ |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in &t.rows {
        for p in &r.points {
            let get = |k: &str| p.responses.get(k);
            let mut cells = vec![r.setting.name.clone(), p.point.clone()];
            for (k, d) in [
                ("aor_deg", 2),
                ("aor_cone_deg", 2),
                ("porosity_pct", 2),
                ("mdot_g_per_25ms", 4),
            ] {
                cells.push(match get(k) {
                    Some(v) if v.n > 1 => format!("{:.d$} ± {:.d$}", v.mean, v.sd),
                    Some(v) => format!("{:.d$}", v.mean),
                    None => "–".into(),
                });
                cells.push(cell(get(k).map(|v| v.error), d, true));
            }
            let _ = writeln!(s, "| {} |", cells.join(" | "));
        }
    }
    s
}

/// `tradeoff.csv`: one row per setting and point.
pub fn write_csv(t: &Summary, path: &Path) -> Result<(), TradeoffError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| io(path, e))?;
    let mut head: Vec<String> = [
        "setting",
        "knob",
        "point",
        "grains",
        "dt_s",
        "mass_g",
        "d_um",
        "youngs_modulus",
        "step_fraction",
        "settle_ke_j_per_kg",
        "fill_solid_fraction",
        "runs",
        "failed",
        "mean_wall_s",
        "mean_particle_steps",
        "faithful",
        "fast",
    ]
    .map(String::from)
    .to_vec();
    for r in COMPARED {
        for k in ["mean", "sd", "n", "error"] {
            head.push(format!("{r}_{k}"));
        }
    }
    w.write_record(&head).map_err(|e| io(path, e))?;
    for r in &t.rows {
        let k = &r.setting.knobs;
        for p in &r.points {
            let mut rec = vec![
                r.setting.name.clone(),
                r.setting.knob.label().to_string(),
                p.point.clone(),
                r.grains.to_string(),
                format!("{:e}", r.dt_s),
                format!("{}", k.mass_g),
                format!("{}", k.d_um),
                format!("{:e}", k.youngs_modulus),
                format!("{}", k.step_fraction),
                format!("{:e}", k.settle_ke_j_per_kg),
                format!("{}", k.fill_solid_fraction),
                p.runs.to_string(),
                p.failed.to_string(),
                format!("{:.3}", r.mean_wall_s),
                format!("{:.0}", r.mean_particle_steps),
                r.faithful.to_string(),
                r.fast.to_string(),
            ];
            for name in COMPARED {
                match p.responses.get(*name) {
                    Some(v) => {
                        rec.push(format!("{:.6}", v.mean));
                        rec.push(format!("{:.6}", v.sd));
                        rec.push(v.n.to_string());
                        rec.push(format!("{:.6}", v.error));
                    }
                    None => rec.extend(std::iter::repeat_n(String::new(), 4)),
                }
            }
            w.write_record(&rec).map_err(|e| io(path, e))?;
        }
    }
    w.flush().map_err(|e| io(path, e))
}

/// The frontier chart: two panels, the largest |error| over the points of
/// the angle (°) and of the porosity (points) against the cost per run
/// (particle-steps, log scale). The dashed lines are the fast tolerance
/// (1°, 0.5 points) and the reference's seed spread; the frontier settings
/// are vermilion, the chosen ones ringed.
pub fn frontier_svg(t: &Summary, title: &str) -> Result<String, TradeoffError> {
    let rows: Vec<&Row> = t
        .rows
        .iter()
        .filter(|r| r.mean_particle_steps > 0.0 && r.setting.knob != Knob::Reference)
        .filter(|r| r.complete && r.failed == 0)
        .collect();
    if rows.is_empty() {
        return Err(TradeoffError::Chart {
            chart: "frontier",
            message: "no complete setting besides the reference".into(),
        });
    }
    let reference = t.rows.iter().find(|r| r.setting.knob == Knob::Reference);
    let costs = rows
        .iter()
        .map(|r| r.mean_particle_steps)
        .chain(reference.map(|r| r.mean_particle_steps));
    let (xmin, xmax) = costs.fold((f64::INFINITY, 0.0f64), |a, c| (a.0.min(c), a.1.max(c)));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (1100, 520)).into_drawing_area();
        let e = |e: &dyn std::fmt::Display| TradeoffError::Chart {
            chart: "frontier",
            message: e.to_string(),
        };
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let root = root
            .titled(title, ("sans-serif", 20).into_font().color(&INK))
            .map_err(|x| e(&x))?;
        let panels = root.split_evenly((1, 2));
        for (panel, (resp, tol)) in panels.iter().zip(JUDGED) {
            let err = |r: &Row| r.max_abs_error.get(resp).copied().unwrap_or(f64::NAN);
            let spread = t.reference_sd.get(resp).copied().unwrap_or(f64::NAN);
            let ymax = rows
                .iter()
                .map(|r| err(r))
                .filter(|v| v.is_finite())
                .fold(1.5 * tol, f64::max)
                * 1.15;
            let unit = if resp == "aor_deg" {
                "largest |angle of repose error| over the points (°)"
            } else {
                "largest |porosity error| over the points (points)"
            };
            let mut chart = ChartBuilder::on(panel)
                .margin(12)
                .x_label_area_size(50)
                .y_label_area_size(60)
                .build_cartesian_2d(((xmin / 1.6)..(xmax * 1.6)).log_scale(), 0.0..ymax)
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .light_line_style(GRID)
                .bold_line_style(GRID)
                .axis_style(INK)
                .x_desc("cost: particle-steps per run")
                .y_desc(unit)
                .label_style(("sans-serif", 13).into_font().color(&INK))
                .axis_desc_style(("sans-serif", 14).into_font().color(&INK))
                .x_label_formatter(&|x| format!("{x:.0e}"))
                .draw()
                .map_err(|x| e(&x))?;
            for (level, colour) in [(tol, VERMILION), (spread, REFERENCE)] {
                if level.is_finite() {
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(xmin / 1.6, level), (xmax * 1.6, level)],
                            6,
                            4,
                            colour.stroke_width(1),
                        ))
                        .map_err(|x| e(&x))?;
                }
            }
            if let Some(r) = reference {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(
                        (r.mean_particle_steps, 0.0),
                        7,
                        REFERENCE.filled(),
                    )))
                    .map_err(|x| e(&x))?;
            }
            for r in &rows {
                let y = err(r);
                if !y.is_finite() {
                    continue;
                }
                let x = r.mean_particle_steps;
                let colour = if r.frontier { VERMILION } else { BLUE };
                chart
                    .draw_series(std::iter::once(Circle::new((x, y), 5, colour.filled())))
                    .map_err(|x| e(&x))?;
                let mut label = r.setting.name.clone();
                for (name, tag) in [(&t.fast, " [fast]"), (&t.faithful, " [faithful]")] {
                    if &r.setting.name == name {
                        label.push_str(tag);
                    }
                }
                if label.contains('[') {
                    chart
                        .draw_series(std::iter::once(Circle::new((x, y), 9, INK.stroke_width(2))))
                        .map_err(|x| e(&x))?;
                }
                chart
                    .draw_series(std::iter::once(Text::new(
                        label,
                        (x, y),
                        ("sans-serif", 12).into_font().color(&INK),
                    )))
                    .map_err(|x| e(&x))?;
            }
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(out)
}

/// Write a scene preset file holding the whole scene of one setting (every
/// key, so it does not depend on another preset file).
pub fn write_preset(scene: &SceneSettings, path: &Path, header: &str) -> Result<(), TradeoffError> {
    let mut value = toml::Value::try_from(scene).map_err(|e| io(path, e))?;
    // A whole-bed control volume takes no cylinder keys (the scene refuses
    // them as a likely mistake): leave them out of the file.
    if let Some(cv) = value
        .get_mut("measure")
        .and_then(|m| m.get_mut("porosity_cv"))
        .and_then(|c| c.as_table_mut())
        && cv.get("kind").and_then(|k| k.as_str()) == Some("bed")
    {
        for k in ["radius_mm", "bottom_mm", "height_mm"] {
            cv.remove(k);
        }
    }
    let mut top = toml::Table::new();
    top.insert("scene".into(), value);
    let body = toml::to_string(&top).map_err(|e| io(path, e))?;
    let text: String = header
        .lines()
        .map(|l| format!("# {l}\n"))
        .chain(std::iter::once(format!("\n{body}")))
        .collect();
    std::fs::write(path, text).map_err(|e| io(path, e))?;
    // Round trip: the file must load as a scene.
    SceneSettings::from_toml_file(path)
        .map(|_| ())
        .map_err(TradeoffError::Scene)
}

/// Write an SVG atomically.
pub fn write_chart(path: &Path, svg: &str) -> Result<(), TradeoffError> {
    write_svg(path, svg).map_err(|e| io(path, e))
}

#[cfg(test)]
mod preset_tests {
    use super::*;

    #[test]
    fn a_default_scene_round_trips_through_its_preset_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scene.toml");
        let scene = SceneSettings::default();
        write_preset(&scene, &path, "a test preset").unwrap();
        let back = SceneSettings::from_toml_file(&path).unwrap();
        assert_eq!(back.measure.porosity_cv, scene.measure.porosity_cv);
        assert!(
            std::fs::read_to_string(&path)
                .unwrap()
                .starts_with("# a test preset")
        );
    }
}
