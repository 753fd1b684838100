//! The calibration's results as data (`calibration/calibration.json`,
//! schema `repose.calibration/1`), as tables (`solutions.csv`,
//! `confirmation.csv`), as a section of `report.md` and as console text.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::confirm::Confirmation;
use super::intervals::BootstrapInversion;
use super::objective::{ObjectiveKind, ScaledTarget};
use crate::report::markdown::Section;
use crate::util::atomic::write_atomic;

pub const CALIBRATION_SCHEMA: &str = "repose.calibration/1";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedValue {
    pub name: String,
    pub value: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeFactor {
    pub name: String,
    pub unit: String,
    pub low: f64,
    pub high: f64,
}

/// One target at one solution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetResult {
    pub response: String,
    pub target: f64,
    pub predicted: f64,
    /// predicted − target.
    pub residual: f64,
    /// residual / scale.
    pub scaled_residual: f64,
    /// |residual| ≤ scale.
    pub met: bool,
}

/// A distinct minimum of the objective.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    /// 1 = best objective.
    pub rank: usize,
    pub objective: f64,
    pub meets_targets: bool,
    /// Starts that ended at this solution.
    pub starts: usize,
    /// Every factor, fixed ones included, in study order (natural units).
    pub point: Vec<NamedValue>,
    pub targets: Vec<TargetResult>,
}

impl Solution {
    pub fn value(&self, factor: &str) -> Option<f64> {
        self.point
            .iter()
            .find(|p| p.name == factor)
            .map(|p| p.value)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reach {
    /// The best solution meets every target within its scale.
    Reached,
    /// No point inside the bounds does: the best solution is the nearest.
    Unreachable,
}

/// A response at the chosen point: the fitted model's intervals, and the
/// spread of the response over the bootstrap re-calibrations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResponseAtPoint {
    pub response: String,
    pub unit: String,
    pub predicted: f64,
    pub ci: (f64, f64),
    pub pi: (f64, f64),
    pub bootstrap_ci: Option<(f64, f64)>,
    /// Percentile interval over the bootstrap re-calibrated points.
    pub calibrated_interval: Option<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    pub schema: String,
    pub study: String,
    pub objective: ObjectiveKind,
    pub objective_description: String,
    pub bounds: String,
    pub free: Vec<FreeFactor>,
    pub fixed: Vec<NamedValue>,
    pub targets: Vec<ScaledTarget>,
    pub starts: usize,
    pub seed: u64,
    pub status: Reach,
    pub message: String,
    /// Distinct minima, best first (at most `MAX_SOLUTIONS`).
    pub solutions: Vec<Solution>,
    /// Distinct minima found in all.
    pub minima_found: usize,
    /// The feasible set (every target met) as connected regions in the
    /// free factors, largest first (empty: no target set can be met).
    #[serde(default)]
    pub regions: Vec<super::regions::SolutionRegion>,
    /// What the targets leave open in the largest region, and what would
    /// pin it down.
    #[serde(default)]
    pub separation: Option<super::regions::Separation>,
    /// How much each target narrows the feasible set (two targets or more).
    #[serde(default)]
    pub narrowing: Option<super::narrowing::Narrowing>,
    pub level: f64,
    pub responses: Vec<ResponseAtPoint>,
    pub uncertainty: Option<BootstrapInversion>,
    pub uncertainty_note: Option<String>,
    pub confirmation: Confirmation,
    pub wall_s: f64,
}

/// Solutions kept in the files (a one-dimensional set of exact solutions,
/// such as one target with two free factors, gives many minima).
pub const MAX_SOLUTIONS: usize = 50;

/// A model's RMSE in its response's units near `x` (the RMSE is on the
/// fitted, possibly transformed, scale).
pub fn rmse_natural(m: &crate::fit::FittedModel, x: &[f64]) -> f64 {
    let y = m.predict(x);
    super::objective::rmse_in_units(&m.transform, y, m.rmse).unwrap_or(m.rmse)
}

fn g(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

/// A calibrated factor for display: name, value, interval.
struct ParameterLine(String, f64, Option<(f64, f64)>);

/// "within" or how far beyond the tolerance the runs' mean lies.
fn tolerance_cell(r: &super::confirm::ConfirmRow) -> String {
    match r.beyond_tolerance {
        None => "–".into(),
        Some(b) if b <= 0.0 => "within".into(),
        Some(b) => format!("{} beyond", crate::util::fmt::fmt_num(b)),
    }
}

fn yes_no(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => "yes",
        Some(false) => "no",
        None => "–",
    }
}

impl CalibrationReport {
    /// The chosen solution (rank 1).
    pub fn chosen(&self) -> &Solution {
        &self.solutions[0]
    }

    /// Write `calibration.json`, `solutions.csv` and `confirmation.csv`
    /// under `out/calibration/`.
    pub fn write(&self, out: &Path) -> std::io::Result<Vec<PathBuf>> {
        let dir = crate::layout::OutputLayout::new(out).calibration_dir();
        let json = dir.join("calibration.json");
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        write_atomic(&json, text.as_bytes())?;
        let sol = dir.join("solutions.csv");
        write_atomic(&sol, &self.solutions_csv()?)?;
        let conf = dir.join("confirmation.csv");
        write_atomic(&conf, &self.confirmation_csv()?)?;
        Ok(vec![json, sol, conf])
    }

    fn solutions_csv(&self) -> std::io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header: Vec<String> = vec![
            "rank".into(),
            "objective".into(),
            "meets_targets".into(),
            "starts".into(),
        ];
        if let Some(s) = self.solutions.first() {
            header.extend(s.point.iter().map(|p| p.name.clone()));
            for t in &s.targets {
                header.push(format!("{}_predicted", t.response));
                header.push(format!("{}_residual", t.response));
            }
        }
        w.write_record(&header).map_err(std::io::Error::other)?;
        for s in &self.solutions {
            let mut row: Vec<String> = vec![
                s.rank.to_string(),
                format!("{:e}", s.objective),
                s.meets_targets.to_string(),
                s.starts.to_string(),
            ];
            row.extend(s.point.iter().map(|p| format!("{}", p.value)));
            for t in &s.targets {
                row.push(format!("{}", t.predicted));
                row.push(format!("{}", t.residual));
            }
            w.write_record(&row).map_err(std::io::Error::other)?;
        }
        w.into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
    }

    fn confirmation_csv(&self) -> std::io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "response",
            "target",
            "predicted",
            "pi_low",
            "pi_high",
            "simulated",
            "runs",
            "deviation_pct",
            "deviation_from_target_pct",
            "inside_pi",
            "tolerance",
            "beyond_tolerance",
            "status",
            "note",
        ])
        .map_err(std::io::Error::other)?;
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
        let status = self.confirmation.headline();
        for r in &self.confirmation.rows {
            w.write_record([
                r.response.clone(),
                format!("{}", r.target),
                format!("{}", r.predicted),
                format!("{}", r.pi.0),
                format!("{}", r.pi.1),
                opt(r.simulated),
                r.values.len().to_string(),
                opt(r.deviation_pct),
                opt(r.deviation_from_target_pct),
                yes_no(r.inside_pi).to_string(),
                opt(r.tolerance),
                opt(r.beyond_tolerance),
                status.clone(),
                r.note.clone(),
            ])
            .map_err(std::io::Error::other)?;
        }
        w.into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
    }

    /// The calibrated factors: name, value and interval.
    fn parameter_lines(&self) -> Vec<ParameterLine> {
        let chosen = self.chosen();
        self.free
            .iter()
            .map(|f| {
                let iv = self.uncertainty.as_ref().and_then(|u| {
                    u.parameters
                        .iter()
                        .find(|p| p.factor == f.name)
                        .map(|p| (p.low, p.high))
                });
                ParameterLine(
                    f.name.clone(),
                    chosen.value(&f.name).unwrap_or(f64::NAN),
                    iv,
                )
            })
            .collect()
    }

    /// The section of `report.md`.
    pub fn section(&self) -> Section {
        let mut s = String::new();
        let pct = self.level * 100.0;
        let _ = writeln!(s, "{}\n", self.message);
        let _ = writeln!(
            s,
            "Objective: {}. Bounds: {}. {} starts (Latin hypercube, seed {}), {} distinct minima. Files: [calibration.json](calibration/calibration.json), [solutions.csv](calibration/solutions.csv), [confirmation.csv](calibration/confirmation.csv).\n",
            self.objective_description, self.bounds, self.starts, self.seed, self.minima_found
        );
        if !self.fixed.is_empty() {
            let _ = writeln!(
                s,
                "Fixed: {}.\n",
                self.fixed
                    .iter()
                    .map(|f| format!("{} = {}", f.name, f.value))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let _ = writeln!(s, "| target | value | scale | from |\n|---|---|---|---|");
        for t in &self.targets {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                t.response,
                t.value,
                g(t.scale),
                t.scale_source
            );
        }
        let _ = writeln!(
            s,
            "\n**Calibrated factors** ({pct:.0} % bootstrap intervals):\n\n| factor | value | interval |\n|---|---|---|"
        );
        for ParameterLine(name, v, iv) in self.parameter_lines() {
            let iv = iv.map_or("–".to_string(), |(a, b)| format!("{} to {}", g(a), g(b)));
            let _ = writeln!(s, "| {name} | {} | {iv} |", g(v));
        }
        if let Some(u) = &self.uncertainty {
            let _ = writeln!(
                s,
                "\nIntervals: {}; {} of {} bootstrap models could not meet every target.",
                u.method, u.unmet, u.models
            );
        }
        if let Some(n) = &self.uncertainty_note {
            let _ = writeln!(s, "\nNo bootstrap intervals: {n}.");
        }
        let _ = writeln!(
            s,
            "\n**Responses at the chosen point** ({pct:.0} %):\n\n| response | predicted | confidence | prediction | over re-calibrations |\n|---|---|---|---|---|"
        );
        for r in &self.responses {
            let _ = writeln!(
                s,
                "| {} | {} | {} to {} | {} to {} | {} |",
                r.response,
                g(r.predicted),
                g(r.ci.0),
                g(r.ci.1),
                g(r.pi.0),
                g(r.pi.1),
                r.calibrated_interval.map_or("–".into(), |(a, b)| format!(
                    "{} to {}",
                    g(a),
                    g(b)
                ))
            );
        }
        let _ = writeln!(
            s,
            "\n**Distinct solutions** (best {} of {}):\n",
            self.solutions.len().min(10),
            self.minima_found
        );
        let names: Vec<String> = self.free.iter().map(|f| f.name.clone()).collect();
        let _ = writeln!(
            s,
            "| rank | objective | meets targets | starts | {} | {} |",
            names.join(" | "),
            self.targets
                .iter()
                .map(|t| format!("{} residual", t.response))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(
            s,
            "|{}",
            "---|".repeat(4 + names.len() + self.targets.len())
        );
        for sol in self.solutions.iter().take(10) {
            let _ = writeln!(
                s,
                "| {} | {:.3e} | {} | {} | {} | {} |",
                sol.rank,
                sol.objective,
                if sol.meets_targets { "yes" } else { "no" },
                sol.starts,
                names
                    .iter()
                    .map(|n| g(sol.value(n).unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
                    .join(" | "),
                sol.targets
                    .iter()
                    .map(|t| g(t.residual))
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
        }
        if let Some(n) = &self.narrowing {
            s.push_str(&n.section());
        }
        let _ = writeln!(s, "\n**Confirmation**: {}.\n", self.confirmation.headline());
        if !self.confirmation.rows.is_empty()
            && self.confirmation.rows.iter().any(|r| r.simulated.is_some())
        {
            let _ = writeln!(
                s,
                "| target | value | predicted | prediction interval | simulated | runs | deviation % | inside the interval | within the tolerance |\n|---|---|---|---|---|---|---|---|---|"
            );
            for r in &self.confirmation.rows {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} to {} | {} | {} | {} | {} | {} |",
                    r.response,
                    r.target,
                    g(r.predicted),
                    g(r.pi.0),
                    g(r.pi.1),
                    r.simulated.map_or("–".into(), g),
                    r.values.len(),
                    r.deviation_pct.map_or("–".into(), |d| format!("{d:+.2}")),
                    yes_no(r.inside_pi),
                    tolerance_cell(r)
                );
            }
        }
        Section {
            title: "Calibration".into(),
            body: s,
        }
    }

    /// Console text: the calibrated factors, the solutions and the
    /// confirmation table.
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let pct = self.level * 100.0;
        let _ = writeln!(out, "calibration: {}", self.message);
        let _ = writeln!(
            out,
            "{:<12} {:>12}   {pct:.0} % interval",
            "factor", "value"
        );
        for ParameterLine(name, v, iv) in self.parameter_lines() {
            let iv = iv.map_or("–".to_string(), |(a, b)| format!("{} to {}", g(a), g(b)));
            let _ = writeln!(out, "{name:<12} {:>12}   {iv}", g(v));
        }
        if let Some(n) = &self.uncertainty_note {
            let _ = writeln!(out, "no bootstrap intervals: {n}");
        }
        let _ = writeln!(
            out,
            "{:<18} {:>10} {:>22} {:>22}",
            "response", "predicted", "prediction interval", "over re-calibrations"
        );
        for r in &self.responses {
            let _ = writeln!(
                out,
                "{:<18} {:>10} {:>22} {:>22}",
                r.response,
                g(r.predicted),
                format!("{} to {}", g(r.pi.0), g(r.pi.1)),
                r.calibrated_interval.map_or("–".into(), |(a, b)| format!(
                    "{} to {}",
                    g(a),
                    g(b)
                ))
            );
        }
        let _ = writeln!(
            out,
            "{} distinct minima; best {}:",
            self.minima_found,
            self.solutions.len().min(5)
        );
        for sol in self.solutions.iter().take(5) {
            let _ = writeln!(
                out,
                "  #{} objective {:.3e} {} ({} starts): {}",
                sol.rank,
                sol.objective,
                if sol.meets_targets {
                    "meets targets"
                } else {
                    "misses"
                },
                sol.starts,
                self.free
                    .iter()
                    .map(|f| format!("{}={}", f.name, g(sol.value(&f.name).unwrap_or(f64::NAN))))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let _ = writeln!(out, "confirmation: {}", self.confirmation.headline());
        if self.confirmation.rows.iter().any(|r| r.simulated.is_some()) {
            let _ = writeln!(
                out,
                "{:<18} {:>9} {:>10} {:>22} {:>10} {:>10} {:>7} {:>10}",
                "target",
                "value",
                "predicted",
                "prediction interval",
                "simulated",
                "dev. %",
                "inside",
                "tolerance"
            );
            for r in &self.confirmation.rows {
                let _ = writeln!(
                    out,
                    "{:<18} {:>9} {:>10} {:>22} {:>10} {:>10} {:>7} {:>10}",
                    r.response,
                    r.target,
                    g(r.predicted),
                    format!("{} to {}", g(r.pi.0), g(r.pi.1)),
                    r.simulated.map_or("–".into(), g),
                    r.deviation_pct.map_or("–".into(), |d| format!("{d:+.2}")),
                    yes_no(r.inside_pi),
                    tolerance_cell(r)
                );
            }
        }
        out
    }
}
