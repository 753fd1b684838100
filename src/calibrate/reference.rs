//! A calibration to set beside repose's: a published answer (a paper's
//! calibrated parameters, the runs it took, the hours it took on its
//! machine) or an earlier calibration of the same powder. The report puts
//! the two side by side, with what repose's own answer cost.

use std::fmt::Write as _;

use super::report::CalibrationReport;
use crate::report::markdown::Section;
use crate::store::RunRecord;
use crate::util::stats::sig4;

/// The calibration a study compares with (`[calibration.reference]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Where it comes from, and on what it was made (program, scene).
    pub source: String,
    /// Its calibrated values, by factor name, in the study's factor order.
    pub values: Vec<(String, f64)>,
    /// Simulator runs it took.
    pub runs: Option<usize>,
    /// Wall hours it took, on `cpus` processors.
    pub wall_hours: Option<f64>,
    pub cpus: Option<usize>,
}

/// What a calibration spent: its simulator runs, their particle-steps and
/// their simulation time, summed over the records (so a chain that resumed
/// counts each run once, at the time it took when it ran).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spent {
    /// Design and refinement runs with a record, and how many failed.
    pub runs: usize,
    pub failed: usize,
    /// Confirming runs.
    pub confirming: usize,
    /// Summed over every run; `None` when a simulator does not count them.
    pub particle_steps: Option<f64>,
    pub simulation_s: f64,
}

impl Spent {
    pub fn of(records: &[Option<RunRecord>], cal: &CalibrationReport) -> Spent {
        let design: Vec<&RunRecord> = records.iter().flatten().collect();
        let confirming = &cal.confirmation.runs;
        let all = || design.iter().copied().chain(confirming.iter());
        let counted = all().all(|r| r.result.particle_steps.is_some());
        Spent {
            runs: design.len(),
            failed: design
                .iter()
                .filter(|r| r.result.status != crate::sim::Status::Done)
                .count(),
            confirming: confirming.len(),
            particle_steps: counted
                .then(|| all().filter_map(|r| r.result.particle_steps).sum::<f64>()),
            simulation_s: all().map(|r| r.result.wall_s).sum(),
        }
    }
}

/// The report's section: repose's answer with its intervals beside the
/// reference's, then the runs and the time each took.
pub fn section(reference: &Reference, cal: &CalibrationReport, spent: &Spent) -> Section {
    let mut b = String::new();
    let _ = writeln!(b, "Reference: {}.\n", reference.source);
    let _ = writeln!(b, "| | repose (this study) | reference |");
    let _ = writeln!(b, "|---|---|---|");
    let _ = writeln!(b, "| outcome | {} | – |", outcome(cal));
    let interval = |name: &str| {
        cal.uncertainty.as_ref().and_then(|u| {
            u.parameters
                .iter()
                .find(|p| p.factor == name)
                .map(|p| format!(" ({} to {})", sig4(p.low), sig4(p.high)))
        })
    };
    for f in &cal.free {
        let ours = cal.chosen().value(&f.name).map_or("–".to_string(), sig4);
        let theirs = reference
            .values
            .iter()
            .find(|(n, _)| n == &f.name)
            .map_or("not given".to_string(), |(_, v)| sig4(*v));
        let _ = writeln!(
            b,
            "| {} | {}{} | {} |",
            f.name,
            ours,
            interval(&f.name).unwrap_or_default(),
            theirs
        );
    }
    for (name, v) in &reference.values {
        if !cal.free.iter().any(|f| &f.name == name) {
            let ours = cal
                .fixed
                .iter()
                .find(|p| &p.name == name)
                .map_or("–".to_string(), |p| format!("{} (fixed)", sig4(p.value)));
            let _ = writeln!(b, "| {name} | {ours} | {} |", sig4(*v));
        }
    }
    for row in &cal.confirmation.rows {
        let simulated = row.simulated.map_or("not confirmed".to_string(), |s| {
            format!(
                "{} confirmed ({:+.2} % from the target), predicted {}",
                sig4(s),
                100.0 * (s - row.target) / row.target,
                sig4(row.predicted)
            )
        });
        let _ = writeln!(
            b,
            "| {} (target {}) | {} | – |",
            row.response,
            sig4(row.target),
            simulated
        );
    }
    let runs = format!(
        "{} ({} design and refinement{}, {} confirming)",
        spent.runs + spent.confirming,
        spent.runs,
        if spent.failed > 0 {
            format!(", {} failed or blocked", spent.failed)
        } else {
            String::new()
        },
        spent.confirming
    );
    let _ = writeln!(
        b,
        "| simulator runs | {runs} | {} |",
        reference.runs.map_or("–".to_string(), |n| n.to_string())
    );
    let _ = writeln!(
        b,
        "| particle-steps | {} | – |",
        spent
            .particle_steps
            .map_or("not counted".to_string(), |p| format!("{p:.3e}"))
    );
    let theirs = match (reference.wall_hours, reference.cpus) {
        (Some(h), Some(c)) => format!("{h} h on {c} CPUs ({:.0} CPU-hours)", h * c as f64),
        (Some(h), None) => format!("{h} h"),
        _ => "–".to_string(),
    };
    let _ = writeln!(
        b,
        "| simulation time | {:.2} h summed over the runs, on this machine | {theirs} |",
        spent.simulation_s / 3600.0
    );
    let _ = writeln!(
        b,
        "\nrepose's time is the runs' own wall times, summed (each run on the threads the study gives it): how long the chain takes depends on how many run at once. A difference in the answer comes from the scenes as much as from the programs: the geometry, the fill, the grain size and stiffness and the heap's size all move the angle and the porosity (the book's scene and speed–accuracy chapters)."
    );
    Section {
        title: "Against the reference".into(),
        body: b,
    }
}

fn outcome(cal: &CalibrationReport) -> String {
    let reach = if cal.chosen().meets_targets {
        "every target met by the models"
    } else {
        "unreachable: the nearest point"
    };
    format!("{reach}; {}", cal.confirmation.headline())
}
