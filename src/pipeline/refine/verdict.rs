//! A round's calibration judged for the stopping rule: how many regions,
//! how wide the intervals against their tolerances, whether the
//! confirmation is met, and whether the simulator itself misses the targets.

use crate::calibrate::CalibrationReport;
use crate::calibrate::confirm::ConfirmStatus;
use crate::calibrate::refine::{RefineSpec, RoundVerdict};
use crate::calibrate::regions::Region;
use crate::study::Study;

/// The verdict of a calibration under `spec`; `met_by_run` is the stored
/// run that meets every target best, if one does.
pub fn verdict(
    spec: &RefineSpec,
    cal: &CalibrationReport,
    met_by_run: Option<String>,
) -> RoundVerdict {
    let intervals = cal
        .free
        .iter()
        .map(|f| {
            let tol = spec
                .tolerance
                .get(&f.name)
                .copied()
                .unwrap_or(0.05 * (f.high - f.low).abs());
            let width = cal
                .uncertainty
                .as_ref()
                .and_then(|u| u.parameters.iter().find(|p| p.factor == f.name))
                .map_or(f64::INFINITY, |p| p.high - p.low);
            (f.name.clone(), width, tol)
        })
        .collect();
    // Confirmed: the runs gave values and each target's mean lies within
    // its tolerance (the scale of the objective) of the target: the
    // confirmation's grade "met".
    let confirmed = cal.confirmation.status == ConfirmStatus::Met;
    RoundVerdict {
        regions: cal.regions.len(),
        intervals,
        confirmed,
        simulator_out_of_reach: simulator_out_of_reach(cal),
        met_by_run,
    }
}

/// Does the simulator itself miss the targets where the models say they
/// cannot be met? Only then is "unreachable" the simulator's verdict and
/// not a poor model's: the confirming runs lie inside the prediction
/// intervals, and each target the models miss at the nearest point the
/// runs' mean misses on the same side by more than its tolerance.
fn simulator_out_of_reach(cal: &CalibrationReport) -> bool {
    if !cal.confirmation.inside_intervals() {
        return false;
    }
    let chosen = cal.chosen();
    let mut any_missed = false;
    for t in &cal.targets {
        let Some(pred) = chosen.targets.iter().find(|r| r.response == t.response) else {
            return false;
        };
        if t.met(pred.predicted) {
            continue;
        }
        any_missed = true;
        let sim = cal
            .confirmation
            .rows
            .iter()
            .find(|r| r.response == t.response)
            .and_then(|r| r.simulated);
        let Some(sim) = sim else { return false };
        let same_side = (sim - t.value).signum() == (pred.predicted - t.value).signum();
        if !same_side || t.met(sim) {
            return false;
        }
    }
    any_missed
}

/// The coded regions of a report (back from natural units).
pub(crate) fn coded_regions(study: &Study, cal: &CalibrationReport) -> Vec<Region> {
    let coded = |name: &str, v: f64| {
        study
            .factor_index(name)
            .map_or(0.0, |i| study.factors[i].to_coded(v))
    };
    cal.regions
        .iter()
        .map(|r| Region {
            cells: r.cells,
            extent_coded: r
                .extent
                .iter()
                .map(|(n, a, b)| {
                    let (ca, cb) = (coded(n, *a), coded(n, *b));
                    (ca.min(cb), ca.max(cb))
                })
                .collect(),
            best_coded: r.best.iter().map(|(n, v)| coded(n, *v)).collect(),
            best_objective: 0.0,
        })
        .collect()
}

pub(super) fn chosen_free(cal: &CalibrationReport) -> Vec<(String, f64)> {
    cal.free
        .iter()
        .map(|f| {
            let v = cal.chosen().value(&f.name).unwrap_or(f64::NAN);
            (f.name.clone(), v)
        })
        .collect()
}
