//! Calibration: invert the fitted response surfaces to find factor values
//! whose predicted responses hit the laboratory's targets, say how sure that
//! is, and confirm it with the simulator.
//!
//! [`calibrate`] is the stage's entry point:
//!
//! 1. the problem: the study's `[calibration]` fixes some factors; the rest
//!    are free within the design's bounds; each target gets a scale
//!    ([`objective`]);
//! 2. the inversion: many seeded Latin-hypercube starts, a bounded
//!    Nelder–Mead (argmin) with a sine map onto the bounds and a polish from
//!    each, the minima clustered into distinct solutions and ranked
//!    ([`invert`]); when the best cannot meet every target the report says
//!    "unreachable" and gives that nearest point and each residual;
//! 3. the uncertainty: the inversion repeated on bootstrap models, and the
//!    fitted models' confidence and prediction intervals at the chosen point
//!    ([`uncertainty`]);
//! 4. the confirmation: the simulator at the chosen point ([`confirm`]);
//! 5. the files `calibration/calibration.json`, `solutions.csv`,
//!    `confirmation.csv` and a section for `report.md` ([`report`]).
//!
//! Everything random is seeded by the study seed and independent of the
//! number of threads.

pub mod confirm;
pub mod invert;
pub mod objective;
pub mod report;
pub mod uncertainty;

use std::path::Path;
use std::time::Instant;

use anyhow::{Result, anyhow, bail};

use crate::fit::FittedModel;
use crate::sim::Simulator;
use crate::study::Study;
use confirm::Confirmation;
use invert::multistart;
use objective::{Objective, ObjectiveKind, Problem, ScaledTarget, Surrogate};
use report::{
    CALIBRATION_SCHEMA, FreeFactor, MAX_SOLUTIONS, NamedValue, ResponseAtPoint, TargetResult,
};
pub use report::{CalibrationReport, Reach, Solution};
use uncertainty::{DEFAULT_BOOTSTRAP_MODELS, bootstrap_inversion};

/// Check that a model was fitted on the study's factors, in its order.
fn check_factors(study: &Study, m: &FittedModel) -> Result<()> {
    let want = study.factor_names();
    let have = m.factor_names();
    if want != have {
        bail!(
            "the model of `{}` was fitted on factors {} but the study has {}; refit with `repose fit`",
            m.response,
            have.join(", "),
            want.join(", ")
        );
    }
    Ok(())
}

/// Calibrate `study` against its `[calibration]` targets with the fitted
/// `models` (one per response; every target response needs one, the others
/// are reported at the chosen point). With a `simulator` the chosen point is
/// confirmed by running it; with `None` the confirmation is marked not run.
/// Writes `out/calibration/…` and returns the report; `quiet` hides the
/// progress bar.
pub fn calibrate(
    study: &Study,
    models: &[FittedModel],
    simulator: Option<&dyn Simulator>,
    out: &Path,
    quiet: bool,
) -> Result<CalibrationReport> {
    let t0 = Instant::now();
    let cal = study.calibration.as_ref().ok_or_else(|| {
        anyhow!(
            "{} has no [calibration] section: add targets (and fixed factors) to calibrate",
            study.display_name()
        )
    })?;
    for m in models {
        check_factors(study, m)?;
    }
    let target_models: Vec<&FittedModel> = cal
        .targets
        .iter()
        .map(|t| {
            models.iter().find(|m| m.response == t.response).ok_or_else(|| {
                anyhow!(
                    "no fitted model of target response `{}`; fit it first (`repose fit`), its fit may have failed",
                    t.response
                )
            })
        })
        .collect::<Result<_>>()?;
    // Report every study response that has a model, in study order.
    let all_models: Vec<&FittedModel> = study
        .responses
        .iter()
        .filter_map(|r| models.iter().find(|m| m.response == r.name))
        .collect();

    let factors = study.factors.clone();
    let mut base: Vec<f64> = factors.iter().map(|f| f.from_coded(0.0)).collect();
    for &(i, v) in &cal.fixed {
        base[i] = v;
    }
    let free: Vec<usize> = (0..factors.len())
        .filter(|i| !cal.fixed.iter().any(|(j, _)| j == i))
        .collect();
    let kind = if cal.desirability {
        ObjectiveKind::Desirability
    } else {
        ObjectiveKind::LeastSquares
    };
    let problem = Problem {
        factors: factors.clone(),
        base,
        free: free.clone(),
        targets: cal
            .targets
            .iter()
            .zip(&target_models)
            .map(|(t, m)| ScaledTarget::new(t, m))
            .collect(),
        kind,
    };
    let fitted = Objective {
        problem: &problem,
        surrogates: target_models.iter().map(|m| Surrogate::fitted(m)).collect(),
    };
    let f = |u: &[f64]| fitted.at_coded(u);
    let clusters = multistart(&f, free.len(), cal.starts, study.seed)
        .map_err(|e| anyhow!("the inversion failed: {e}"))?;
    if clusters.is_empty() {
        bail!("the inversion found no minimum");
    }
    let solution = |rank: usize, c: &invert::Cluster| -> Solution {
        let x = problem.point(&c.coded);
        let pred = fitted.predictions(&x);
        let targets: Vec<TargetResult> = problem
            .targets
            .iter()
            .zip(&pred)
            .map(|(t, &p)| TargetResult {
                response: t.response.clone(),
                target: t.value,
                predicted: p,
                residual: p - t.value,
                scaled_residual: (p - t.value) / t.scale,
                met: t.met(p),
            })
            .collect();
        Solution {
            rank,
            objective: c.objective,
            meets_targets: targets.iter().all(|t| t.met),
            starts: c.starts,
            point: factors
                .iter()
                .zip(&x)
                .map(|(f, &v)| NamedValue {
                    name: f.name.clone(),
                    value: v,
                })
                .collect(),
            targets,
        }
    };
    let solutions: Vec<Solution> = clusters
        .iter()
        .take(MAX_SOLUTIONS)
        .enumerate()
        .map(|(k, c)| solution(k + 1, c))
        .collect();
    let chosen = &solutions[0];
    let chosen_coded = clusters[0].coded.clone();
    let x = problem.point(&chosen_coded);
    let fmt_point = || {
        free.iter()
            .map(|&i| format!("{} = {:.4}", factors[i].name, x[i]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (status, message) = if chosen.meets_targets {
        let others = solutions.iter().filter(|s| s.meets_targets).count() - 1;
        (
            Reach::Reached,
            format!(
                "every target met within its scale at {}{}",
                fmt_point(),
                if others > 0 {
                    format!(
                        "; {others} other distinct solution(s) meet them too (see the solutions table)"
                    )
                } else {
                    String::new()
                }
            ),
        )
    } else {
        let missed: Vec<String> = chosen
            .targets
            .iter()
            .filter(|t| !t.met)
            .map(|t| {
                format!(
                    "{} (target {}, nearest {:.4}, residual {:+.4})",
                    t.response, t.target, t.predicted, t.residual
                )
            })
            .collect();
        (
            Reach::Unreachable,
            format!(
                "unreachable: the models cannot meet {} inside the bounds; the nearest reachable point is {}",
                missed.join(", "),
                fmt_point()
            ),
        )
    };

    let level = target_models
        .first()
        .and_then(|m| m.bootstrap.as_ref())
        .map_or(0.95, |b| b.level);
    let (uncertainty, uncertainty_note) = match bootstrap_inversion(
        &problem,
        &target_models,
        &all_models,
        &chosen_coded,
        DEFAULT_BOOTSTRAP_MODELS,
        quiet,
    ) {
        Ok(u) => (Some(u), None),
        Err(why) => (None, Some(why)),
    };
    let responses: Vec<ResponseAtPoint> = all_models
        .iter()
        .map(|m| {
            let p = m.predict_with_intervals(&x, level);
            ResponseAtPoint {
                response: m.response.clone(),
                unit: m.unit.clone(),
                predicted: p.value,
                ci: p.ci,
                pi: p.pi,
                bootstrap_ci: p.bootstrap_ci,
                calibrated_interval: uncertainty.as_ref().and_then(|u| {
                    u.responses
                        .iter()
                        .find(|r| r.response == m.response)
                        .map(|r| (r.low, r.high))
                }),
            }
        })
        .collect();
    let confirmation = match simulator {
        Some(sim) => confirm::confirm(study, sim, &x, &target_models, level, out)?,
        None => Confirmation::not_run("no simulator was given (--no-confirm)"),
    };
    let report = CalibrationReport {
        schema: CALIBRATION_SCHEMA.into(),
        study: study.name.clone(),
        objective: kind,
        objective_description: kind.describe(),
        bounds: "each free factor within its design range, coded u = sin(v) with v unbounded for argmin's Nelder-Mead".into(),
        free: free
            .iter()
            .map(|&i| FreeFactor {
                name: factors[i].name.clone(),
                unit: factors[i].unit.clone(),
                low: factors[i].low,
                high: factors[i].high,
            })
            .collect(),
        fixed: cal
            .fixed
            .iter()
            .map(|&(i, v)| NamedValue {
                name: factors[i].name.clone(),
                value: v,
            })
            .collect(),
        targets: problem.targets.clone(),
        starts: cal.starts,
        seed: study.seed,
        status,
        message,
        minima_found: clusters.len(),
        solutions,
        level,
        responses,
        uncertainty,
        uncertainty_note,
        confirmation,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    report.write(out)?;
    Ok(report)
}
