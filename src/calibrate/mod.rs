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
mod error;
pub mod intervals;
pub mod invert;
pub mod narrowing;
pub mod objective;
pub mod reference;
pub mod refine;
pub mod regions;
pub mod report;

use std::path::Path;
use std::time::Instant;

pub use error::CalibrateError;

/// What the calibration stage returns.
pub type Result<T, E = CalibrateError> = std::result::Result<T, E>;

use crate::factor::Factor;
use crate::fit::FittedModel;
use crate::sim::Simulator;
use confirm::Confirmation;
use intervals::{DEFAULT_BOOTSTRAP_MODELS, bootstrap_inversion};
use invert::multistart;
pub use objective::Target;
use objective::{Objective, ObjectiveKind, Problem, ScaledTarget, Surrogate};
use report::{
    CALIBRATION_SCHEMA, FreeFactor, MAX_SOLUTIONS, NamedValue, ResponseAtPoint, TargetResult,
};
pub use report::{CalibrationReport, Reach, Solution};

/// A response's prediction at a coded point of the free factors.
type BoxedPredictor<'a> = Box<dyn Fn(&[f64]) -> f64 + 'a>;

/// A study's `[calibration]`.
#[derive(Clone, Debug)]
pub struct CalibrationSpec {
    /// (factor index, value) held fixed.
    pub fixed: Vec<(usize, f64)>,
    pub targets: Vec<Target>,
    pub starts: usize,
    pub confirm_runs: Option<usize>,
    pub desirability: bool,
    /// Adaptive refinement, when asked for (`[calibration] refine`).
    pub refine: Option<refine::RefineSpec>,
    /// A calibration the report compares with (`[calibration.reference]`).
    pub reference: Option<reference::Reference>,
}

/// What the calibration stage needs of a study.
#[derive(Clone, Copy)]
pub struct CalibrationInput<'a> {
    /// The study's name (recorded in the report).
    pub study: &'a str,
    pub seed: u64,
    pub factors: &'a [Factor],
    /// Every response the runs measure, in the study's order.
    pub responses: &'a [String],
    pub spec: &'a CalibrationSpec,
}

impl CalibrationInput<'_> {
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }
}

/// Check that a model was fitted on the study's factors, in its order.
fn check_factors(input: &CalibrationInput<'_>, m: &FittedModel) -> Result<()> {
    let want = input.factor_names();
    let have = m.factor_names();
    if want != have {
        return Err(CalibrateError::ModelFactors {
            response: m.response.clone(),
            have: have.join(", "),
            want: want.join(", "),
        });
    }
    Ok(())
}

/// Calibrate `study` against its `[calibration]` targets with the fitted
/// `models` (one per response; every target response needs one, the others
/// are reported at the chosen point). With a `simulator` the chosen point is
/// confirmed by running it; with `None` the confirmation is marked not run.
/// Writes `out/calibration/…` and returns the report; `obs` is told how
/// the bootstrap inversions progress.
pub fn calibrate(
    input: &CalibrationInput<'_>,
    models: &[FittedModel],
    simulator: Option<&dyn Simulator>,
    out: &Path,
    obs: &dyn crate::observe::Observer,
) -> Result<CalibrationReport> {
    let t0 = Instant::now();
    let cal = input.spec;
    let (target_models, all_models) = models_of(input, models)?;
    let problem = problem_of(input, &target_models);
    let fitted = Objective {
        problem: &problem,
        surrogates: target_models.iter().map(|m| Surrogate::fitted(m)).collect(),
    };
    let f = |u: &[f64]| fitted.at_coded(u);
    let clusters = multistart(&f, problem.free.len(), cal.starts, input.seed)
        .map_err(|e| CalibrateError::Inversion(e.to_string()))?;
    if clusters.is_empty() {
        return Err(CalibrateError::NoMinimum);
    }
    let solutions: Vec<Solution> = clusters
        .iter()
        .take(MAX_SOLUTIONS)
        .enumerate()
        .map(|(k, c)| solution(&fitted, k + 1, c))
        .collect();
    let chosen_coded = clusters[0].coded.clone();
    let x = problem.point(&chosen_coded);
    let (status, message) = verdict(&problem, &solutions, &x);
    let level = target_models
        .first()
        .and_then(|m| m.bootstrap.as_ref())
        .map_or(0.95, |b| b.level);
    let (solution_regions, separation) =
        regions_of(input, &fitted, &clusters, &target_models, &all_models);
    let narrowing = narrowing_of(&fitted);
    let (uncertainty, uncertainty_note) = match bootstrap_inversion(
        &problem,
        &target_models,
        &all_models,
        &chosen_coded,
        DEFAULT_BOOTSTRAP_MODELS,
        obs,
    ) {
        Ok(u) => (Some(u), None),
        Err(why) => (None, Some(why)),
    };
    let responses = responses_at(&all_models, &x, level, uncertainty.as_ref());
    let confirmation = match simulator {
        Some(sim) if !sim.runs_new_points() => Confirmation::not_run(
            "the simulator replays recorded runs and cannot run the answer; confirm it with the program that made them",
        ),
        Some(sim) => {
            confirm::confirm(input, sim, &x, &target_models, &problem.targets, level, out)?
        }
        None => Confirmation::not_run("no simulator was given (--no-confirm)"),
    };
    let factors = &problem.factors;
    let report = CalibrationReport {
        schema: CALIBRATION_SCHEMA.into(),
        study: input.study.to_string(),
        objective: problem.kind,
        objective_description: problem.kind.describe(),
        bounds: "each free factor within its design range, coded u = sin(v) with v unbounded for argmin's Nelder-Mead".into(),
        free: problem
            .free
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
            .map(|&(i, v)| named(&factors[i], v))
            .collect(),
        targets: problem.targets.clone(),
        starts: cal.starts,
        seed: input.seed,
        status,
        message,
        minima_found: clusters.len(),
        solutions,
        regions: solution_regions,
        separation,
        narrowing,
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

/// The models of the target responses, in target order, and of every
/// study response that has one (reported at the chosen point), in study
/// order.
fn models_of<'m>(
    input: &CalibrationInput<'_>,
    models: &'m [FittedModel],
) -> Result<(Vec<&'m FittedModel>, Vec<&'m FittedModel>)> {
    for m in models {
        check_factors(input, m)?;
    }
    let targets = input
        .spec
        .targets
        .iter()
        .map(|t| {
            models
                .iter()
                .find(|m| m.response == t.response)
                .ok_or_else(|| CalibrateError::NoModel {
                    response: t.response.clone(),
                })
        })
        .collect::<Result<_>>()?;
    let all = input
        .responses
        .iter()
        .filter_map(|r| models.iter().find(|m| &m.response == r))
        .collect();
    Ok((targets, all))
}

/// The inversion's problem: the fixed factors at their values (the others
/// at the centre until freed), the free ones within the design's bounds,
/// each target scaled.
fn problem_of(input: &CalibrationInput<'_>, target_models: &[&FittedModel]) -> Problem {
    let cal = input.spec;
    let factors = input.factors.to_vec();
    let mut base: Vec<f64> = factors.iter().map(|f| f.from_coded(0.0)).collect();
    for &(i, v) in &cal.fixed {
        base[i] = v;
    }
    let free: Vec<usize> = (0..factors.len())
        .filter(|i| !cal.fixed.iter().any(|(j, _)| j == i))
        .collect();
    Problem {
        factors,
        base,
        free,
        targets: cal
            .targets
            .iter()
            .zip(target_models)
            .map(|(t, m)| ScaledTarget::new(t, m))
            .collect(),
        kind: if cal.desirability {
            ObjectiveKind::Desirability
        } else {
            ObjectiveKind::LeastSquares
        },
    }
}

fn named(f: &Factor, value: f64) -> NamedValue {
    NamedValue {
        name: f.name.clone(),
        value,
    }
}

/// A distinct minimum as a ranked solution: its point and each target's
/// prediction and residual there.
fn solution(fitted: &Objective<'_, '_>, rank: usize, c: &invert::Cluster) -> Solution {
    let problem = fitted.problem;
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
        point: problem
            .factors
            .iter()
            .zip(&x)
            .map(|(f, &v)| named(f, v))
            .collect(),
        targets,
    }
}

/// Reached or unreachable, and the sentence that says so, for the chosen
/// (first) solution at `x`.
fn verdict(problem: &Problem, solutions: &[Solution], x: &[f64]) -> (Reach, String) {
    let chosen = &solutions[0];
    let point = problem
        .free
        .iter()
        .map(|&i| format!("{} = {:.4}", problem.factors[i].name, x[i]))
        .collect::<Vec<_>>()
        .join(", ");
    if chosen.meets_targets {
        let others = solutions.iter().filter(|s| s.meets_targets).count() - 1;
        let also = if others > 0 {
            format!("; {others} other distinct solution(s) meet them too (see the solutions table)")
        } else {
            String::new()
        };
        (
            Reach::Reached,
            format!("every target met within its scale at {point}{also}"),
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
                "unreachable: the models cannot meet {} inside the bounds; the nearest reachable point is {point}",
                missed.join(", "),
            ),
        )
    }
}

/// The feasible set as connected regions (one region is one answer with
/// its spread, two are two answers), and, for the first, which other
/// response or fixed factor would separate what the targets cannot.
fn regions_of(
    input: &CalibrationInput<'_>,
    fitted: &Objective<'_, '_>,
    clusters: &[invert::Cluster],
    target_models: &[&FittedModel],
    all_models: &[&FittedModel],
) -> (Vec<regions::SolutionRegion>, Option<regions::Separation>) {
    let problem = fitted.problem;
    let (factors, free) = (&problem.factors, &problem.free);
    let f = |u: &[f64]| fitted.at_coded(u);
    let feasible_at = |u: &[f64]| {
        let pred = fitted.predictions(&problem.point(u));
        problem.targets.iter().zip(&pred).all(|(t, &p)| t.met(p))
    };
    let grid = regions::find_regions(free.len(), &feasible_at, &f);
    let free_names: Vec<String> = free.iter().map(|&i| factors[i].name.clone()).collect();
    let minima: Vec<Vec<f64>> = clusters.iter().map(|c| c.coded.clone()).collect();
    let described = regions::describe(
        &grid,
        &free_names,
        &|d, u| factors[free[d]].from_coded(u),
        &minima,
    );
    let separation = grid.regions.first().and_then(|r| {
        let cells: Vec<Vec<f64>> = grid
            .feasible
            .iter()
            .filter(|c| c.1 == 0)
            .map(|c| c.0.clone())
            .collect();
        let target_terms: Vec<(String, Vec<usize>)> = target_models
            .iter()
            .map(|m| {
                let mut fs: Vec<usize> = m
                    .term_list()
                    .iter()
                    .flat_map(|t| t.factors().collect::<Vec<_>>())
                    .collect();
                fs.sort_unstable();
                fs.dedup();
                (m.response.clone(), fs)
            })
            .collect();
        let other_models: Vec<&FittedModel> = all_models
            .iter()
            .copied()
            .filter(|m| !input.spec.targets.iter().any(|t| t.response == m.response))
            .collect();
        let predictors: Vec<BoxedPredictor<'_>> = other_models
            .iter()
            .map(|m| Box::new(move |u: &[f64]| m.predict(&problem.point(u))) as BoxedPredictor<'_>)
            .collect();
        let others: Vec<regions::OtherResponse<'_>> = other_models
            .iter()
            .zip(&predictors)
            .map(|(m, f)| regions::OtherResponse {
                name: m.response.clone(),
                predict: f.as_ref(),
                rmse: report::rmse_natural(m, &problem.point(&r.best_coded)),
            })
            .collect();
        regions::separation(
            r,
            &cells,
            free,
            &input.factor_names(),
            &|i| factors[i].high - factors[i].low,
            &target_terms,
            &others,
        )
    });
    (described, separation)
}

/// How much each target narrows the feasible set (two targets or more).
fn narrowing_of(fitted: &Objective<'_, '_>) -> Option<narrowing::Narrowing> {
    let problem = fitted.problem;
    if problem.targets.len() < 2 {
        return None;
    }
    let (factors, free) = (&problem.factors, &problem.free);
    let met = |u: &[f64]| {
        let pred = fitted.predictions(&problem.point(u));
        problem
            .targets
            .iter()
            .zip(&pred)
            .map(|(t, &p)| t.met(p))
            .collect()
    };
    let targets: Vec<String> = problem.targets.iter().map(|t| t.response.clone()).collect();
    let names: Vec<String> = free.iter().map(|&i| factors[i].name.clone()).collect();
    Some(narrowing::narrowing(&targets, &names, &met, &|d, u| {
        factors[free[d]].from_coded(u)
    }))
}

/// Every modelled response at the chosen point `x`, with the fitted
/// models' intervals and the calibrated interval when the bootstrap
/// inversion gave one.
fn responses_at(
    all_models: &[&FittedModel],
    x: &[f64],
    level: f64,
    uncertainty: Option<&intervals::BootstrapInversion>,
) -> Vec<ResponseAtPoint> {
    all_models
        .iter()
        .map(|m| {
            let p = m.predict_with_intervals(x, level);
            ResponseAtPoint {
                response: m.response.clone(),
                unit: m.unit.clone(),
                predicted: p.value,
                ci: p.ci,
                pi: p.pi,
                bootstrap_ci: p.bootstrap_ci,
                calibrated_interval: uncertainty.and_then(|u| {
                    u.responses
                        .iter()
                        .find(|r| r.response == m.response)
                        .map(|r| (r.low, r.high))
                }),
            }
        })
        .collect()
}
