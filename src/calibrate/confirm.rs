//! The confirmation: the simulator run at the calibrated point and compared
//! with the surrogates' predictions.
//!
//! A stochastic simulator is run with several seeds (the study's
//! `confirm_runs`, default 3; 1 for a deterministic one), each seed
//! the study seed's derived seed of index `CONFIRM_INDEX + k`, distinct from every design
//! run's. Each finished run is saved under `calibration/confirm/` and reused
//! when the stage runs again at the same point with the same seed (a DEM
//! confirmation can take minutes). A run that fails, such as a replay table
//! holding no run at the point, is reported as "cannot confirm" with its
//! reason; no value is ever made up for it.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::fit::FittedModel;
use crate::sim::{RunRequest, Simulator, Status};
use crate::store::{RUN_SCHEMA, RunRecord, Store};
use crate::util::fmt::fmt_num;

/// Index of the first confirmation run: beyond any design, so its seed
/// differs from every design run's.
pub const CONFIRM_INDEX: usize = 1 << 20;

/// One target compared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfirmRow {
    pub response: String,
    pub target: f64,
    pub predicted: f64,
    /// Prediction interval of one new run at the point.
    pub pi: (f64, f64),
    /// Mean of the finished runs' values.
    pub simulated: Option<f64>,
    /// Every finished run's value.
    pub values: Vec<f64>,
    /// 100 (simulated − predicted)/predicted.
    pub deviation_pct: Option<f64>,
    /// 100 (simulated − target)/target.
    pub deviation_from_target_pct: Option<f64>,
    /// Does the mean lie inside the prediction interval?
    pub inside_pi: Option<bool>,
    /// Runs whose value lies inside the prediction interval.
    pub runs_inside_pi: usize,
    /// The target's tolerance (its scale in the objective: the study's
    /// tolerance, or the model's RMSE when none is given).
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// How far the mean lies beyond the tolerance, in the response's units
    /// (0 when it is within).
    #[serde(default)]
    pub beyond_tolerance: Option<f64>,
    pub note: String,
}

impl ConfirmRow {
    /// Does the runs' mean lie within the target's tolerance?
    pub fn within_tolerance(&self) -> Option<bool> {
        self.beyond_tolerance.map(|b| b <= 0.0)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConfirmStatus {
    /// Met: every target's mean over the confirming runs lies within the
    /// target's tolerance.
    Met,
    /// Consistent but off target: every mean lies inside its prediction
    /// interval, so the models describe the simulator there, but at least
    /// one lies outside its target's tolerance. Records written before the
    /// grades said "confirmed" for inside the intervals, with no word on
    /// the tolerance; they read as this weaker grade.
    #[serde(alias = "confirmed")]
    OffTarget,
    /// Not confirmed: a mean lies outside its prediction interval and
    /// outside its tolerance, or a target has no value.
    NotConfirmed,
    /// No run gave values (the reason says why).
    CannotConfirm,
    /// The stage was not asked to run the simulator.
    NotRun,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confirmation {
    pub status: ConfirmStatus,
    pub reason: Option<String>,
    pub simulator: Option<String>,
    /// The runs made (or reused), with seeds and outcomes.
    pub runs: Vec<RunRecord>,
    pub rows: Vec<ConfirmRow>,
}

impl Confirmation {
    pub fn not_run(reason: &str) -> Self {
        Confirmation {
            status: ConfirmStatus::NotRun,
            reason: Some(reason.to_string()),
            simulator: None,
            runs: vec![],
            rows: vec![],
        }
    }

    /// Every target's mean lies inside its prediction interval.
    pub fn inside_intervals(&self) -> bool {
        !self.rows.is_empty() && self.rows.iter().all(|r| r.inside_pi == Some(true))
    }

    /// The targets whose mean lies beyond its tolerance, in words
    /// ("aor_deg 1.70 beyond its tolerance of 1 (mean 34.7 against 33)").
    pub fn misses(&self) -> Vec<String> {
        self.rows
            .iter()
            .filter_map(|r| {
                let (b, tol, mean) = (r.beyond_tolerance?, r.tolerance?, r.simulated?);
                (b > 0.0).then(|| {
                    format!(
                        "{} {} beyond its tolerance of {} (mean {} against {})",
                        r.response,
                        fmt_num(b),
                        fmt_num(tol),
                        fmt_num(mean),
                        fmt_num(r.target)
                    )
                })
            })
            .collect()
    }

    pub fn headline(&self) -> String {
        let n = self.runs.len();
        match self.status {
            ConfirmStatus::Met => format!(
                "met: every target's mean over the confirming runs lies within its tolerance ({n} run(s))"
            ),
            ConfirmStatus::OffTarget => format!(
                "consistent but off target: the runs agree with the models' prediction intervals, but {} ({n} run(s))",
                self.misses().join("; ")
            ),
            ConfirmStatus::NotConfirmed => {
                let mut why = vec!["a mean lies outside its prediction interval".to_string()];
                why.extend(self.misses());
                if let Some(r) = &self.reason {
                    why.push(r.clone());
                }
                format!("not confirmed: {} ({n} run(s))", why.join("; "))
            }
            ConfirmStatus::CannotConfirm => format!(
                "cannot confirm: {}",
                self.reason.as_deref().unwrap_or("no run gave values")
            ),
            ConfirmStatus::NotRun => format!(
                "not run: {}",
                self.reason.as_deref().unwrap_or("no simulator")
            ),
        }
    }
}

/// The grade of the compared targets `rows` (`failures`: the failed runs'
/// reasons): met when every mean lies within its tolerance; consistent but
/// off target when every mean lies inside its prediction interval but one
/// misses its tolerance; else not confirmed, or cannot confirm when no run
/// gave a value.
pub fn grade(rows: &[ConfirmRow], failures: &[String]) -> (ConfirmStatus, Option<String>) {
    if rows.iter().all(|r| r.simulated.is_none()) {
        let reason = if failures.is_empty() {
            "the runs gave no value for any target".to_string()
        } else {
            failures.join("; ")
        };
        (ConfirmStatus::CannotConfirm, Some(reason))
    } else if rows.iter().all(|r| r.within_tolerance() == Some(true)) {
        (ConfirmStatus::Met, None)
    } else if rows.iter().all(|r| r.inside_pi == Some(true)) {
        (ConfirmStatus::OffTarget, None)
    } else if rows.iter().any(|r| r.simulated.is_none()) {
        (
            ConfirmStatus::NotConfirmed,
            Some("some targets have no simulated value".to_string()),
        )
    } else {
        (ConfirmStatus::NotConfirmed, None)
    }
}

fn stored(path: &Path) -> Option<RunRecord> {
    // A link planted at the name is no record: the run is made again and
    // its record replaces the link.
    let text = crate::util::atomic::read_plain(path).ok()?;
    let rec: RunRecord = serde_json::from_str(&text).ok()?;
    (rec.schema == RUN_SCHEMA).then_some(rec)
}

/// Run the simulator at `point` and compare with the models of the targets
/// (`target_models[i]` for `study`'s target i) at prediction level `level`.
pub fn confirm(
    input: &super::CalibrationInput<'_>,
    sim: &dyn Simulator,
    point: &[f64],
    target_models: &[&FittedModel],
    targets: &[super::objective::ScaledTarget],
    level: f64,
    out: &Path,
) -> std::io::Result<Confirmation> {
    let cal = input.spec;
    let n_runs = cal
        .confirm_runs
        .unwrap_or(if sim.stochastic() { 3 } else { 1 })
        .max(1);
    let names = input.factor_names();
    let responses = input.responses;
    let layout = crate::layout::OutputLayout::new(out);
    let setup = sim.setup_fingerprint();
    // One confirming run: its stored record when it finished at this
    // point under this set-up, else run now and saved at once.
    let run = |k: usize| -> std::io::Result<RunRecord> {
        let index = CONFIRM_INDEX + k;
        let seed = crate::util::seed::derive(input.seed, index as u64);
        let path = layout.confirm_record(k);
        let reusable = |rec: &RunRecord| {
            rec.seed == seed
                && Store::matches(rec, &names, point)
                && Store::same_setup(rec, setup.as_deref())
                && rec.result.status == Status::Done
        };
        if let Some(rec) = stored(&path).filter(reusable) {
            return Ok(rec);
        }
        // Claimed as a design point is: two `run`s on one store confirm the
        // same point, and the second waits for the first's run and reads
        // its record instead of running into the same folder.
        let _claim = crate::store::claim::wait_claim(&layout.confirm_claim(k), 1)?;
        if let Some(rec) = stored(&path).filter(reusable) {
            return Ok(rec);
        }
        let work = layout.confirm_work_dir(k);
        crate::store::unlink_planted(&work);
        let label = format!("confirm-{}", k + 1);
        let req = RunRequest {
            index,
            run: &label,
            values: point,
            factor_names: &names,
            seed,
            work_dir: &work,
            responses,
        };
        let rec = crate::store::run_point(sim, &req);
        let text = serde_json::to_string_pretty(&rec).map_err(std::io::Error::other)?;
        crate::util::atomic::write_atomic(&path, text.as_bytes())?;
        Ok(rec)
    };
    // The runs are independent (each has its own seed), so a simulator
    // that may run several at once runs them on rayon's pool; the records
    // are the same, in the same order. A DEM run waiting on its own pool
    // lets the worker start the next run, so all the confirming runs share
    // the cores at once. For these few runs that ends sooner than whole
    // rounds: the quickstart's three on two cores end after about 1.5 runs'
    // time shared, after 2 runs' time two at a time.
    let runs: Vec<RunRecord> = if sim.parallel_runs() {
        use rayon::prelude::*;
        (0..n_runs)
            .into_par_iter()
            .map(run)
            .collect::<Result<_, _>>()?
    } else {
        (0..n_runs).map(run).collect::<Result<_, _>>()?
    };
    let done: Vec<&RunRecord> = runs
        .iter()
        .filter(|r| r.result.status == Status::Done)
        .collect();
    let failures: Vec<String> = runs
        .iter()
        .filter_map(|r| r.result.failure.as_ref().map(|f| format!("{}: {f}", r.run)))
        .collect();
    let mut rows = Vec::new();
    for (t, m) in targets.iter().zip(target_models) {
        let p = m.predict_with_intervals(point, level);
        let mut values = Vec::new();
        let mut why: BTreeMap<String, String> = BTreeMap::new();
        for r in &done {
            match r.result.value(&t.response) {
                Ok(v) if v.is_finite() => values.push(v),
                Ok(v) => {
                    why.insert(r.run.clone(), format!("non-finite value {v}"));
                }
                Err(e) => {
                    why.insert(r.run.clone(), e);
                }
            }
        }
        let simulated =
            (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64);
        let inside = |v: f64| v >= p.pi.0 && v <= p.pi.1;
        let mut note: Vec<String> = why.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        if done.is_empty() {
            note.extend(failures.iter().cloned());
        }
        rows.push(ConfirmRow {
            response: t.response.clone(),
            target: t.value,
            predicted: p.value,
            pi: p.pi,
            simulated,
            deviation_pct: simulated.map(|s| 100.0 * (s - p.value) / p.value),
            deviation_from_target_pct: simulated.map(|s| 100.0 * (s - t.value) / t.value),
            inside_pi: simulated.map(inside),
            runs_inside_pi: values.iter().filter(|v| inside(**v)).count(),
            tolerance: Some(t.scale),
            beyond_tolerance: simulated.map(|s| ((s - t.value).abs() - t.scale).max(0.0)),
            values,
            note: note.join("; "),
        });
    }
    let (status, reason) = grade(&rows, &failures);
    Ok(Confirmation {
        status,
        reason,
        simulator: Some(sim.describe()),
        runs,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A target of 33 ± 1 with prediction interval `pi` and runs' mean `mean`.
    fn row(pi: (f64, f64), mean: Option<f64>) -> ConfirmRow {
        let (target, tol) = (33.0, 1.0);
        ConfirmRow {
            response: "aor_deg".into(),
            target,
            predicted: 0.5 * (pi.0 + pi.1),
            pi,
            simulated: mean,
            values: mean.into_iter().collect(),
            deviation_pct: None,
            deviation_from_target_pct: None,
            inside_pi: mean.map(|m| m >= pi.0 && m <= pi.1),
            runs_inside_pi: 0,
            tolerance: Some(tol),
            beyond_tolerance: mean.map(|m| ((m - target).abs() - tol).max(0.0)),
            note: String::new(),
        }
    }

    fn confirmation(rows: Vec<ConfirmRow>) -> Confirmation {
        let (status, reason) = grade(&rows, &[]);
        Confirmation {
            status,
            reason,
            simulator: None,
            runs: vec![],
            rows,
        }
    }

    #[test]
    fn within_the_tolerance_is_met_even_outside_a_narrow_interval() {
        let c = confirmation(vec![row((31.0, 32.0), Some(33.5))]);
        assert_eq!(c.status, ConfirmStatus::Met);
        assert!(c.headline().starts_with("met:"), "{}", c.headline());
    }

    #[test]
    fn inside_the_interval_but_beyond_the_tolerance_is_off_target_by_how_much() {
        // The quickstart's case: the runs agree with the models and miss
        // the angle by 1.7° beyond its tolerance.
        let c = confirmation(vec![row((33.0, 36.0), Some(35.7))]);
        assert_eq!(c.status, ConfirmStatus::OffTarget);
        let h = c.headline();
        assert!(h.starts_with("consistent but off target"), "{h}");
        assert!(h.contains("aor_deg 1.7 beyond its tolerance of 1"), "{h}");
        assert!(c.inside_intervals());
    }

    #[test]
    fn outside_the_interval_and_the_tolerance_is_not_confirmed() {
        let c = confirmation(vec![
            row((31.0, 35.0), Some(33.2)),
            row((31.0, 35.0), Some(36.0)),
        ]);
        assert_eq!(c.status, ConfirmStatus::NotConfirmed);
        assert!(
            c.headline().starts_with("not confirmed"),
            "{}",
            c.headline()
        );
        let c = confirmation(vec![row((31.0, 35.0), Some(33.2)), row((31.0, 35.0), None)]);
        assert_eq!(c.status, ConfirmStatus::NotConfirmed);
        let c = confirmation(vec![row((31.0, 35.0), None)]);
        assert_eq!(c.status, ConfirmStatus::CannotConfirm);
    }

    #[test]
    fn records_from_before_the_grades_read_as_the_weaker_grade() {
        let s: ConfirmStatus = serde_json::from_str("\"confirmed\"").unwrap();
        assert_eq!(s, ConfirmStatus::OffTarget);
        assert_eq!(
            serde_json::to_string(&ConfirmStatus::Met).unwrap(),
            "\"met\""
        );
    }
}
