//! The learning curve of a calibration, on a study whose simulator answers
//! at once (a replay of a published table): how many runs does a one-shot
//! design need before the calibrated point lies within a distance of the
//! answer from the whole table, and how many does adaptive refinement need
//! from a small start?
//!
//! The table is the pool of possible runs. A one-shot design of n runs is
//! the D-optimal n-subset of the pool for the model; adaptive refinement
//! starts from the D-optimal `start`-subset and, each round, adds `add`
//! pool runs chosen by D-optimal augmentation among those inside the trust
//! region around the solution regions (`calibrate::refine`), the pool
//! outside it only when too few lie inside. Each design is fitted (the same
//! model, no bootstrap) and inverted; its distance is the largest absolute
//! difference, over the calibrated factors, from the full table's answer.
//! Repeats differ in the exchange's seed.

use std::path::Path;

use super::{PipelineError, Result};
use serde::{Deserialize, Serialize};

use super::{FitOverrides, Point};
use crate::calibrate::refine::{RefineSpec, trust_region};
use crate::calibrate::{CalibrationInput, CalibrationReport};
use crate::design::d_optimal::Exchange;
use crate::fit::terms::{Term, model_row};
use crate::fit::{FittedModel, ResponseData, fit_response};
use crate::observe::Silent;
use crate::study::Study;

pub const LEARNING_SCHEMA: &str = "repose.learning_curve/1";

/// The curve's settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CurveSpec {
    /// Smallest one-shot design, and the adaptive start.
    pub start: usize,
    /// Largest design (and the adaptive run budget).
    pub max: usize,
    /// Runs added per adaptive round.
    pub add: usize,
    pub repeats: usize,
    /// The distance that counts as "there", natural units.
    pub within: f64,
    /// The model, as a formula (None: the study's).
    pub formula: Option<String>,
    /// The calibrated factors the distance is measured on (empty: all).
    #[serde(default)]
    pub on: Vec<String>,
    /// Move the targets to the full table's predictions at this point of
    /// the calibrated factors (empty: the study's targets).
    #[serde(default)]
    pub targets_at: Vec<(String, f64)>,
}

/// One design's answer.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CurvePoint {
    pub runs: usize,
    pub repeat: usize,
    /// The calibrated factors' values.
    pub point: Vec<(String, f64)>,
    pub distance: f64,
    /// Every target met by the models at the point.
    pub reached: bool,
    pub regions: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LearningCurve {
    pub schema: String,
    pub study: String,
    pub spec: CurveSpec,
    pub terms: Vec<String>,
    pub pool: usize,
    /// The targets, when moved (`targets_at`).
    pub targets_moved_to: Vec<(String, f64)>,
    /// The answer from the whole table.
    pub full: Vec<(String, f64)>,
    pub one_shot: Vec<CurvePoint>,
    /// One trace per repeat, a point per round.
    pub adaptive: Vec<Vec<CurvePoint>>,
    /// (runs, median distance over the repeats) of the one-shot designs.
    #[serde(default)]
    pub one_shot_median: Vec<(usize, f64)>,
    /// Smallest n from which the one-shot median distance stays within.
    pub one_shot_runs_needed: Option<usize>,
    /// Per repeat: the runs from which the adaptive distance stays within.
    pub adaptive_runs_needed: Vec<Option<usize>>,
    /// The same at looser distances: (distance, one-shot, adaptive per
    /// repeat).
    pub looser: Vec<Looser>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Looser {
    pub within: f64,
    pub one_shot: Option<usize>,
    pub adaptive: Vec<Option<usize>>,
}

/// Runs from which `trace` (runs, distance) stays within `within`.
pub fn runs_needed(trace: &[(usize, f64)], within: f64) -> Option<usize> {
    let mut needed = None;
    for &(runs, d) in trace.iter().rev() {
        if d <= within {
            needed = Some(runs);
        } else {
            break;
        }
    }
    needed
}

struct Pool<'a> {
    study: &'a Study,
    points: Vec<Point>,
    values: Vec<Vec<Result<f64, String>>>,
    coded: Vec<Vec<f64>>,
    rows: Vec<Vec<f64>>,
    terms: Vec<Term>,
    targets: Vec<String>,
    free: Vec<usize>,
    on: Vec<String>,
    /// The calibration (targets possibly moved to a reachable point).
    spec: crate::calibrate::CalibrationSpec,
}

impl Pool<'_> {
    /// Fit the target responses on `subset`.
    fn models(&self, subset: &[usize]) -> Result<Vec<FittedModel>> {
        let formula = self
            .terms
            .iter()
            .filter(|t| !t.is_intercept())
            .map(|t| t.name(&self.study.factor_names()))
            .collect::<Vec<_>>()
            .join(" + ");
        let mut models: Vec<FittedModel> = Vec::new();
        for (r, name) in self.targets.iter().enumerate() {
            let data = ResponseData {
                response: name.clone(),
                unit: String::new(),
                factors: self.study.factors.clone(),
                runs: subset.iter().map(|&i| self.points[i].0.clone()).collect(),
                x: subset.iter().map(|&i| self.points[i].1.clone()).collect(),
                y: subset.iter().map(|&i| self.values[i][r].clone()).collect(),
            };
            let mut opts = super::fit_options(
                self.study,
                name,
                &FitOverrides {
                    terms: Some(formula.clone()),
                    ..Default::default()
                },
            )?;
            opts.bootstrap = None;
            opts.select = false;
            models.push(fit_response(&data, &opts).map_err(|e| PipelineError::Fit {
                response: name.clone(),
                message: e.to_string(),
            })?);
        }
        Ok(models)
    }

    /// Fit the target responses on `subset` and invert.
    fn answer(&self, subset: &[usize], scratch: &Path) -> Result<CalibrationReport> {
        let models = self.models(subset)?;
        let spec = &self.spec;
        let responses = self.targets.clone();
        let input = CalibrationInput {
            study: &self.study.name,
            seed: self.study.seed,
            factors: &self.study.factors,
            responses: &responses,
            spec,
        };
        Ok(crate::calibrate::calibrate(
            &input, &models, None, scratch, &Silent,
        )?)
    }

    fn curve_point(
        &self,
        cal: &CalibrationReport,
        full: &[(String, f64)],
        runs: usize,
        repeat: usize,
    ) -> CurvePoint {
        let point: Vec<(String, f64)> = self
            .free
            .iter()
            .map(|&i| {
                let name = &self.study.factors[i].name;
                let v = cal.chosen().value(name).unwrap_or(f64::NAN);
                (name.clone(), v)
            })
            .collect();
        let distance = point
            .iter()
            .zip(full)
            .filter(|(a, _)| self.on.is_empty() || self.on.contains(&a.0))
            .map(|(a, b)| (a.1 - b.1).abs())
            .fold(0.0, f64::max);
        CurvePoint {
            runs,
            repeat,
            point,
            distance,
            reached: cal.chosen().meets_targets,
            regions: cal.regions.len(),
        }
    }

    /// The D-optimal `n`-subset of the pool, given `fixed` runs.
    fn choose(&self, from: &[usize], fixed: &[usize], n: usize, seed: u64) -> Option<Vec<usize>> {
        let rows: Vec<Vec<f64>> = from.iter().map(|&i| self.rows[i].clone()).collect();
        let kept: Vec<Vec<f64>> = fixed.iter().map(|&i| self.rows[i].clone()).collect();
        let ex = Exchange::new(&rows, &kept, self.terms.len(), n.min(from.len()));
        ex.best_of(20, seed)
            .map(|b| b.chosen.iter().map(|&j| from[j]).collect())
    }
}

/// The learning curve of `study`'s calibration on its replay table.
pub fn learning_curve(study: &Study, spec: &CurveSpec, scratch: &Path) -> Result<LearningCurve> {
    let mut pool = Pool::build(study, spec, scratch)?;
    let n = pool.points.len();
    let all: Vec<usize> = (0..n).collect();
    let targets_at = pool.move_targets(&spec.targets_at, &all)?;
    let pool = pool;
    let full_cal = pool.answer(&all, scratch)?;
    let full: Vec<(String, f64)> = pool.curve_point(&full_cal, &[], n, 0).point;
    let seed = |rep: usize, k: usize| {
        crate::util::seed::derive(study.seed, ((rep as u64) << 16) + k as u64)
    };
    let mut one_shot = Vec::new();
    for size in spec.start..=spec.max.min(n) {
        for rep in 0..spec.repeats {
            let Some(subset) = pool.choose(&all, &[], size, seed(rep, size)) else {
                continue;
            };
            if let Ok(cal) = pool.answer(&subset, scratch) {
                one_shot.push(pool.curve_point(&cal, &full, size, rep));
            }
        }
    }
    let refine = pool.spec.refine.clone().unwrap_or_else(RefineSpec::default);
    let mut adaptive = Vec::new();
    for rep in 0..spec.repeats {
        let Some(start) = pool.choose(&all, &[], spec.start, seed(rep, spec.start)) else {
            continue;
        };
        adaptive.push(pool.adaptive_trace(spec, &refine, &full, start, scratch, rep, &seed)?);
    }
    let medians = median_by_size(&one_shot, spec.start..=spec.max.min(n));
    let adaptive_needed = |within: f64| -> Vec<Option<usize>> {
        adaptive
            .iter()
            .map(|t| {
                let tr: Vec<(usize, f64)> = t.iter().map(|p| (p.runs, p.distance)).collect();
                runs_needed(&tr, within)
            })
            .collect()
    };
    let adaptive_runs_needed = adaptive_needed(spec.within);
    let looser = [2.5, 5.0]
        .iter()
        .map(|k| {
            let within = k * spec.within;
            Looser {
                within,
                one_shot: runs_needed(&medians, within),
                adaptive: adaptive_needed(within),
            }
        })
        .collect();
    Ok(LearningCurve {
        schema: LEARNING_SCHEMA.into(),
        study: study.name.clone(),
        spec: spec.clone(),
        terms: pool
            .terms
            .iter()
            .map(|t| t.name(&study.factor_names()))
            .collect(),
        pool: n,
        targets_moved_to: targets_at,
        full,
        one_shot_runs_needed: runs_needed(&medians, spec.within),
        one_shot_median: medians,
        one_shot,
        adaptive,
        adaptive_runs_needed,
        looser,
    })
}

/// The median distance of the one-shot designs at each size, over the
/// repeats.
fn median_by_size(
    one_shot: &[CurvePoint],
    sizes: std::ops::RangeInclusive<usize>,
) -> Vec<(usize, f64)> {
    let mut medians = Vec::new();
    for size in sizes {
        let mut d: Vec<f64> = one_shot
            .iter()
            .filter(|p| p.runs == size)
            .map(|p| p.distance)
            .collect();
        if d.is_empty() {
            continue;
        }
        d.sort_by(f64::total_cmp);
        medians.push((size, crate::util::stats::quantile_sorted(&d, 0.5)));
    }
    medians
}

impl<'a> Pool<'a> {
    /// Run every point of the study's table once (the replay answers at
    /// once) and check the curve's settings against the study.
    fn build(study: &'a Study, spec: &CurveSpec, scratch: &Path) -> Result<Pool<'a>> {
        let cal_spec = super::calibration_of(study)?;
        let points = super::design_points(study)?;
        let sim = super::build_simulator(study)?;
        let names = study.factor_names();
        let targets: Vec<String> = cal_spec
            .targets
            .iter()
            .map(|t| t.response.clone())
            .collect();
        let requests = super::PointRequests::new(study);
        let values: Vec<Vec<Result<f64, String>>> = points
            .iter()
            .enumerate()
            .map(|(i, point)| {
                let work = scratch.join(format!("run-{i}"));
                let req = requests.request(i, point, &work);
                let rec = crate::store::run_point(sim.as_ref(), &req);
                targets.iter().map(|t| rec.result.value(t)).collect()
            })
            .collect();
        let terms = match &spec.formula {
            Some(f) => {
                crate::fit::terms::parse_formula(f, &names).map_err(|e| super::terms_error(f, e))?
            }
            None => study.design_terms(),
        };
        let coded: Vec<Vec<f64>> = points
            .iter()
            .map(|(_, x)| crate::factor::coded_point(&study.factors, x))
            .collect();
        let rows = coded.iter().map(|c| model_row(&terms, c)).collect();
        let free: Vec<usize> = (0..names.len())
            .filter(|i| !cal_spec.fixed.iter().any(|(j, _)| j == i))
            .collect();
        for name in &spec.on {
            if !free.iter().any(|&i| &study.factors[i].name == name) {
                return Err(PipelineError::Option {
                    option: format!("--on {name}"),
                    message: format!("not a calibrated (free) factor of {}", study.display_name()),
                });
            }
        }
        if spec.start < terms.len() {
            return Err(PipelineError::Option {
                option: format!("--start {}", spec.start),
                message: format!(
                    "smaller than the model's {} terms: no design that small can be fitted",
                    terms.len()
                ),
            });
        }
        Ok(Pool {
            study,
            points,
            values,
            coded,
            rows,
            terms,
            targets,
            free,
            on: spec.on.clone(),
            spec: {
                let mut c = cal_spec.clone();
                c.starts = c.starts.min(32);
                c
            },
        })
    }

    /// Targets at a given point: the full table's predictions there, so
    /// the targets are reachable and the full table's answer is that
    /// point. Returns the moved targets (none when `at` is empty).
    fn move_targets(&mut self, at: &[(String, f64)], all: &[usize]) -> Result<Vec<(String, f64)>> {
        let mut moved = Vec::new();
        if at.is_empty() {
            return Ok(moved);
        }
        let study = self.study;
        let models = self.models(all)?;
        let mut x: Vec<f64> = study.factors.iter().map(|f| f.from_coded(0.0)).collect();
        for &(i, v) in &self.spec.fixed {
            x[i] = v;
        }
        for (name, v) in at {
            let i = self
                .free
                .iter()
                .copied()
                .find(|&i| &study.factors[i].name == name)
                .ok_or_else(|| PipelineError::Option {
                    option: format!("--targets-at {name}"),
                    message: "not a calibrated (free) factor".into(),
                })?;
            x[i] = *v;
        }
        for (t, m) in self.spec.targets.iter_mut().zip(&models) {
            t.value = m.predict(&x);
            moved.push((t.response.clone(), t.value));
        }
        Ok(moved)
    }

    /// One adaptive refinement from `subset`: answer, then add the
    /// D-optimal runs inside the trust region around the answer, round by
    /// round, until the budget is spent or no run can be added.
    #[allow(clippy::too_many_arguments)]
    fn adaptive_trace(
        &self,
        spec: &CurveSpec,
        refine: &RefineSpec,
        full: &[(String, f64)],
        mut subset: Vec<usize>,
        scratch: &Path,
        rep: usize,
        seed: &dyn Fn(usize, usize) -> u64,
    ) -> Result<Vec<CurvePoint>> {
        let n = self.points.len();
        let mut trace = Vec::new();
        let mut round = 0;
        loop {
            let cal = match self.answer(&subset, scratch) {
                Ok(c) => c,
                Err(e) if trace.is_empty() => {
                    return Err(PipelineError::Start {
                        runs: subset.len(),
                        inner: Box::new(e),
                    });
                }
                Err(_) => break,
            };
            trace.push(self.curve_point(&cal, full, subset.len(), rep));
            if subset.len() >= spec.max.min(n) {
                break;
            }
            round += 1;
            let add = spec.add.min(spec.max.min(n) - subset.len());
            let from = self.trust_candidates(&cal, refine, &subset, add);
            let Some(more) = self.choose(&from, &subset, add, seed(rep, 1000 + round)) else {
                break;
            };
            if more.is_empty() {
                break;
            }
            subset.extend(more);
        }
        Ok(trace)
    }

    /// The unused runs inside the trust region around `cal`'s regions and
    /// answer, or every unused run when fewer than `add` lie inside.
    fn trust_candidates(
        &self,
        cal: &CalibrationReport,
        refine: &RefineSpec,
        subset: &[usize],
        add: usize,
    ) -> Vec<usize> {
        let study = self.study;
        let regions = super::refine::coded_regions(study, cal);
        let nearest: Vec<f64> = self
            .free
            .iter()
            .map(|&i| {
                let name = &study.factors[i].name;
                let v = cal.chosen().value(name).unwrap_or(0.0);
                study.factors[i].to_coded(v)
            })
            .collect();
        let trust = trust_region(
            &regions,
            &nearest,
            2.0 * refine.margin,
            2.0 * refine.min_width,
        );
        let unused: Vec<usize> = (0..self.points.len())
            .filter(|i| !subset.contains(i))
            .collect();
        let inside: Vec<usize> = unused
            .iter()
            .copied()
            .filter(|&i| {
                self.free.iter().zip(&trust).all(|(&f, (a, b))| {
                    let u = self.coded[i][f];
                    u >= a - 1e-9 && u <= b + 1e-9
                })
            })
            .collect();
        if inside.len() >= add { inside } else { unused }
    }
}

#[cfg(test)]
mod tests {
    use super::runs_needed;

    #[test]
    fn runs_needed_is_where_the_trace_stays_within() {
        let t = [(10, 0.1), (12, 0.01), (14, 0.03), (16, 0.015), (18, 0.01)];
        assert_eq!(runs_needed(&t, 0.02), Some(16));
        assert_eq!(runs_needed(&t[..3], 0.02), None);
        assert_eq!(runs_needed(&[], 0.02), None);
    }
}
