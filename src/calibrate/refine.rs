//! Adaptive refinement: the decisions between the rounds of a calibration
//! that is not yet one confirmed answer. The round itself (simulate, fit,
//! invert, confirm) is the pipeline's; this module says, from a round's
//! result, whether to stop and where to add runs.
//!
//! # When a round stops the refinement
//! - **converged**: the solutions form one region, every calibrated
//!   factor's bootstrap interval is narrower than its tolerance, and the
//!   confirming runs hit every target within its tolerance;
//! - **budget spent**: the next round's runs would exceed the run budget;
//! - **rounds done**: the round limit is reached.
//!
//! # Where the next runs go
//! A trust region in the free factors: the box around every solution region
//! (or, when the models meet no target set, around the stored run that
//! does, else around the nearest point), widened by a
//! margin and never narrower than a minimum width, inside the design's
//! bounds; the fixed factors at their fixed values. New points are chosen
//! from a grid of candidates in that box by D-optimal augmentation of the
//! runs made so far (the existing runs stay in the information matrix), for
//! the study's model. Where the fit's noise dominates (a target model's
//! residual scatter is larger than the target's tolerance), replicates at
//! the chosen point are added too, so pure error can be separated from lack
//! of fit. The confirming runs of a round stay in the data of the next.

use serde::{Deserialize, Serialize};

use super::objective::ScaledTarget;
use super::regions::Region;
use crate::fit::terms::{Term, model_row};
use crate::store::RunRecord;

/// `[calibration] refine = { ... }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineSpec {
    /// At most this many simulator runs in all: the design, the added
    /// points and every confirming run.
    pub budget: usize,
    /// At most this many rounds after the first design.
    pub rounds: usize,
    /// Points added per round (0: as many as the model has terms in the
    /// free factors, at least 4).
    pub add: usize,
    /// Width of the bootstrap interval each free factor must come under, in
    /// its natural units, by name; a factor not named gets 5 % of its range.
    pub tolerance: std::collections::BTreeMap<String, f64>,
    /// Margin around the solution regions, as a fraction of each factor's
    /// range.
    pub margin: f64,
    /// Narrowest trust region, as a fraction of each factor's range.
    pub min_width: f64,
    /// Candidate levels per free factor inside the trust region.
    pub levels: usize,
    /// Replicates added at the chosen point when noise dominates.
    pub replicates: usize,
    /// Refit on the runs inside the trust region when they are enough (the
    /// model's terms plus three); otherwise on all runs.
    pub local: bool,
}

impl Default for RefineSpec {
    fn default() -> Self {
        RefineSpec {
            budget: 60,
            rounds: 4,
            add: 0,
            tolerance: Default::default(),
            margin: 0.1,
            min_width: 0.3,
            levels: 7,
            replicates: 2,
            local: true,
        }
    }
}

/// Why the refinement stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// One region, intervals inside tolerance, confirmation within tolerance.
    Converged,
    /// The next round would exceed the run budget.
    BudgetSpent,
    /// The round limit was reached.
    RoundsDone,
    /// No point meets the targets, and the simulator misses them at the
    /// nearest point as the models do (same side, beyond the tolerance):
    /// the targets lie outside what the simulator gives in the bounds (more runs cannot help; a
    /// wider range, another scene or another free factor might).
    Unreachable,
    /// A round could not be made (no new candidate in the trust region, a
    /// target that could not be fitted); the last round that calibrated is
    /// the answer, and the reason is recorded.
    RoundFailed,
}

impl StopReason {
    pub fn describe(&self) -> &'static str {
        match self {
            StopReason::Converged => {
                "converged: one solution region, every interval inside its tolerance, and the confirmation met (every confirming mean within its target's tolerance)"
            }
            StopReason::BudgetSpent => "the run budget is spent",
            StopReason::RoundsDone => "the round limit is reached",
            StopReason::RoundFailed => {
                "a round could not be made; the last calibrated round is the answer"
            }
            StopReason::Unreachable => {
                "unreachable: no point in the bounds meets every target, and the confirming runs at the nearest point miss the same targets on the same side by more than their tolerance, so the simulator itself cannot reach them in these bounds"
            }
        }
    }
}

/// What one round found, as the stopping rule needs it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoundVerdict {
    pub regions: usize,
    /// Per free factor: (name, interval width, tolerance).
    pub intervals: Vec<(String, f64, f64)>,
    /// The confirming runs' means lie within every target's tolerance.
    pub confirmed: bool,
    /// The simulator itself misses the targets at the nearest point: the
    /// confirming runs lie inside the models' prediction intervals, and
    /// every target the models miss there the runs miss too, on the same
    /// side and by more than its tolerance.
    #[serde(default)]
    pub simulator_out_of_reach: bool,
    /// A stored run whose values meet every target (the best such run, by
    /// label). The simulator reached the targets there, so they are not
    /// out of its reach, whatever the models say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub met_by_run: Option<String>,
}

impl RoundVerdict {
    pub fn converged(&self) -> bool {
        self.regions == 1
            && self.confirmed
            && self
                .intervals
                .iter()
                .all(|(_, w, tol)| w.is_finite() && w <= tol)
    }

    /// What is still missing, in words (empty when converged).
    pub fn missing(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.regions != 1 {
            out.push(format!("{} solution regions", self.regions));
        }
        for (name, w, tol) in &self.intervals {
            if !(w.is_finite() && w <= tol) {
                out.push(format!("{name} interval {w:.4} wider than {tol:.4}"));
            }
        }
        if !self.confirmed {
            out.push(
                "confirmation not met (a confirming mean outside its target's tolerance)".into(),
            );
        }
        out
    }
}

/// Stop now? `runs_used` so far, `next` runs the next round would add.
pub fn stop(
    verdict: &RoundVerdict,
    round: usize,
    spec: &RefineSpec,
    runs_used: usize,
    next: usize,
) -> Option<StopReason> {
    if verdict.converged() {
        Some(StopReason::Converged)
    } else if verdict.regions == 0 && verdict.simulator_out_of_reach && verdict.met_by_run.is_none()
    {
        Some(StopReason::Unreachable)
    } else if round >= spec.rounds {
        Some(StopReason::RoundsDone)
    } else if runs_used + next > spec.budget {
        Some(StopReason::BudgetSpent)
    } else {
        None
    }
}

/// The stored run that meets every target best: each target's response
/// within its scale of the target, the least sum of squared scaled misses
/// among such runs (the first on a tie). Runs that failed or lack one of
/// the targets' responses do not count. When the models call the targets
/// unreachable and such a run exists, the models are wrong near it: the
/// simulator reached the targets there.
pub fn best_meeting_run<'r>(
    targets: &[ScaledTarget],
    records: impl IntoIterator<Item = &'r RunRecord>,
) -> Option<&'r RunRecord> {
    let miss = |r: &RunRecord| -> Option<f64> {
        if r.result.failure.is_some() {
            return None;
        }
        let mut sum = 0.0;
        for t in targets {
            let v = *r.result.responses.get(&t.response)?;
            if !(v.is_finite() && t.met(v)) {
                return None;
            }
            sum += ((v - t.value) / t.scale).powi(2);
        }
        Some(sum)
    };
    if targets.is_empty() {
        return None;
    }
    records
        .into_iter()
        .filter_map(|r| miss(r).map(|m| (r, m)))
        // min_by keeps the first of equal minima.
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, _)| r)
}

/// The trust region in the free factors, coded: the box around every
/// region (around `nearest` when there is none), widened by `margin` and to
/// at least `min_width` (both in coded units, 2 = the whole range), inside
/// [−1, 1].
pub fn trust_region(
    regions: &[Region],
    nearest: &[f64],
    margin: f64,
    min_width: f64,
) -> Vec<(f64, f64)> {
    let dim = nearest.len();
    (0..dim)
        .map(|d| {
            let (lo, hi) = if regions.is_empty() {
                (nearest[d], nearest[d])
            } else {
                regions
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |a, r| {
                        (a.0.min(r.extent_coded[d].0), a.1.max(r.extent_coded[d].1))
                    })
            };
            let (mut lo, mut hi) = (lo - margin, hi + margin);
            if hi - lo < min_width {
                let c = 0.5 * (lo + hi);
                lo = c - 0.5 * min_width;
                hi = c + 0.5 * min_width;
            }
            // Shift a box that leaves the bounds back inside, keeping its width.
            if lo < -1.0 {
                hi = (hi + (-1.0 - lo)).min(1.0);
                lo = -1.0;
            }
            if hi > 1.0 {
                lo = (lo - (hi - 1.0)).max(-1.0);
                hi = 1.0;
            }
            (lo, hi)
        })
        .collect()
}

/// Candidate points (coded, every factor): a grid of `levels` per free
/// factor over the trust region, the fixed factors at `base` (coded).
pub fn candidates(
    trust: &[(f64, f64)],
    free: &[usize],
    base: &[f64],
    levels: usize,
) -> Vec<Vec<f64>> {
    let levels = levels.max(2);
    let total = levels.pow(free.len() as u32);
    (0..total)
        .map(|mut k| {
            let mut x = base.to_vec();
            for (d, &i) in free.iter().enumerate() {
                let l = k % levels;
                k /= levels;
                let (a, b) = trust[d];
                x[i] = a + (b - a) * l as f64 / (levels - 1) as f64;
            }
            x
        })
        .collect()
}

/// The model's terms that involve only free factors (the part of the model
/// the new points can inform): how many points a round adds by default.
pub fn free_terms(terms: &[Term], free: &[usize]) -> usize {
    terms
        .iter()
        .filter(|t| t.factors().all(|f| free.contains(&f)))
        .count()
}

/// Choose `add` of `candidates` (coded) that, with the `existing` runs
/// (coded), maximise det(X'X) for `terms`: D-optimal augmentation.
/// Candidates already run are skipped (replicates are added on purpose,
/// not by the exchange).
pub fn augment(
    existing: &[Vec<f64>],
    candidates: &[Vec<f64>],
    terms: &[Term],
    add: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, String> {
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    let fresh: Vec<&Vec<f64>> = candidates
        .iter()
        .filter(|c| !existing.iter().any(|e| near(e, c)))
        .collect();
    if fresh.len() < add {
        return Err(format!(
            "the trust region offers {} new candidates, fewer than the {add} points to add",
            fresh.len()
        ));
    }
    let p = terms.len();
    let rows: Vec<Vec<f64>> = fresh.iter().map(|c| model_row(terms, c)).collect();
    let fixed: Vec<Vec<f64>> = existing.iter().map(|e| model_row(terms, e)).collect();
    let ex = crate::design::d_optimal::Exchange::new(&rows, &fixed, p, add);
    let best = ex
        .best_of(20, seed)
        .ok_or("no non-singular augmented design in the trust region")?;
    Ok(best.chosen.iter().map(|&j| fresh[j].clone()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::terms::full_quadratic;

    fn region(ext: Vec<(f64, f64)>) -> Region {
        Region {
            cells: 1,
            best_coded: ext.iter().map(|(a, b)| 0.5 * (a + b)).collect(),
            extent_coded: ext,
            best_objective: 0.0,
        }
    }

    #[test]
    fn trust_region_by_hand() {
        // One small region: widened to the minimum width around its centre.
        let t = trust_region(
            &[region(vec![(0.1, 0.2), (-0.5, 0.5)])],
            &[0.0, 0.0],
            0.1,
            0.6,
        );
        assert!(
            (t[0].0 + 0.15).abs() < 1e-12 && (t[0].1 - 0.45).abs() < 1e-12,
            "{t:?}"
        );
        assert!((t[1].0 + 0.6).abs() < 1e-12 && (t[1].1 - 0.6).abs() < 1e-12);
        // Two regions: their union; near a bound the box is shifted inside.
        let t = trust_region(
            &[region(vec![(0.9, 1.0)]), region(vec![(0.6, 0.7)])],
            &[0.0],
            0.1,
            0.6,
        );
        assert!(
            (t[0].0 - 0.4).abs() < 1e-12 && (t[0].1 - 1.0).abs() < 1e-12,
            "{t:?}"
        );
        // No region: around the nearest point.
        let t = trust_region(&[], &[-1.0], 0.1, 0.6);
        assert!(
            (t[0].0 + 1.0).abs() < 1e-12 && (t[0].1 + 0.4).abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn candidates_hold_fixed_factors_and_augmentation_spreads() {
        let free = [1, 2];
        let base = [0.3, 0.0, 0.0];
        let c = candidates(&[(-0.5, 0.5), (0.0, 1.0)], &free, &base, 5);
        assert_eq!(c.len(), 25);
        assert!(c.iter().all(|x| x[0] == 0.3));
        assert!(c.iter().any(|x| x[1] == -0.5 && x[2] == 1.0));
        // Augment a 2-factor quadratic (6 terms) from nothing: the chosen
        // 6 points span the box (corners are D-optimal for a quadratic).
        let terms = full_quadratic(2);
        let cand2: Vec<Vec<f64>> = c.iter().map(|x| vec![x[1], x[2]]).collect();
        let pts = augment(&[], &cand2, &terms, 6, 1).unwrap();
        assert_eq!(pts.len(), 6);
        let corners = pts
            .iter()
            .filter(|p| p[0].abs() == 0.5 && (p[1] == 0.0 || p[1] == 1.0))
            .count();
        assert!(corners >= 3, "{pts:?}");
        // Already-run candidates are not chosen again.
        let more = augment(&pts, &cand2, &terms, 4, 1).unwrap();
        assert!(more.iter().all(|m| !pts.contains(m)));
        assert!(augment(&[], &cand2[..3], &terms, 6, 1).is_err());
        assert_eq!(free_terms(&full_quadratic(3), &[1, 2]), 6);
    }

    #[test]
    fn stopping_rule() {
        let spec = RefineSpec::default();
        let v = |regions, w, confirmed| RoundVerdict {
            regions,
            intervals: vec![("mu_r".into(), w, 0.05)],
            confirmed,
            simulator_out_of_reach: false,
            met_by_run: None,
        };
        assert_eq!(
            stop(&v(1, 0.04, true), 1, &spec, 30, 8),
            Some(StopReason::Converged)
        );
        assert_eq!(stop(&v(2, 0.04, true), 1, &spec, 30, 8), None);
        assert_eq!(
            stop(&v(1, 0.06, true), 1, &spec, 55, 8),
            Some(StopReason::BudgetSpent)
        );
        assert_eq!(
            stop(&v(1, 0.04, false), 4, &spec, 30, 8),
            Some(StopReason::RoundsDone)
        );
        assert_eq!(v(2, 0.06, false).missing().len(), 3);
        // Nothing feasible, and the simulator agrees with the models at the
        // nearest point: unreachable, whatever the budget left.
        let mut out_of_reach = v(0, 0.01, false);
        out_of_reach.simulator_out_of_reach = true;
        assert_eq!(
            stop(&out_of_reach, 1, &spec, 10, 8),
            Some(StopReason::Unreachable)
        );
        // A stored run met every target: the models are wrong near it, and
        // the targets are not out of the simulator's reach.
        out_of_reach.met_by_run = Some("9".into());
        assert_eq!(stop(&out_of_reach, 1, &spec, 10, 8), None);
        out_of_reach.met_by_run = None;
        out_of_reach.simulator_out_of_reach = false;
        assert_eq!(stop(&out_of_reach, 1, &spec, 10, 8), None);
    }

    fn target(response: &str, value: f64, scale: f64) -> ScaledTarget {
        ScaledTarget {
            response: response.into(),
            value,
            weight: 1.0,
            scale,
            scale_source: "tolerance".into(),
        }
    }

    fn run(label: &str, responses: &[(&str, f64)], failed: bool) -> RunRecord {
        RunRecord {
            schema: crate::store::RUN_SCHEMA.into(),
            index: 0,
            run: label.into(),
            values: Default::default(),
            seed: 1,
            simulator: "test".into(),
            setup: None,
            result: crate::sim::RunResult {
                status: if failed {
                    crate::sim::Status::Failed
                } else {
                    crate::sim::Status::Done
                },
                failure: failed.then(|| "blocked".to_string()),
                responses: responses.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
                missing: Default::default(),
                wall_s: 1.0,
                particle_steps: None,
                notes: Vec::new(),
            },
        }
    }

    #[test]
    fn the_run_that_meets_every_target_best_is_found() {
        // SpheroLac 100 on the published scene: 33 ± 1° and 50.65 ± 1 %.
        let targets = [target("aor", 33.0, 1.0), target("phi", 50.65, 1.0)];
        let runs = [
            // The angle in, the porosity 1.27 points short.
            run("r1.2", &[("aor", 32.95), ("phi", 49.38)], false),
            // Both in (the corner mu_r 0.75, e 0.6).
            run("9", &[("aor", 33.64), ("phi", 50.40)], false),
            // Both in and nearer: but it failed.
            run("x", &[("aor", 33.0), ("phi", 50.65)], true),
            // Both in, farther than run 9 (0.9^2 + 0.9^2 > 0.64^2 + 0.25^2).
            run("y", &[("aor", 33.9), ("phi", 49.75)], false),
            // No porosity.
            run("z", &[("aor", 33.0)], false),
        ];
        let best = best_meeting_run(&targets, &runs).map(|r| r.run.as_str());
        assert_eq!(best, Some("9"));
        // Without run 9 the farther one is the best; without either, none.
        assert_eq!(
            best_meeting_run(&targets, runs.iter().filter(|r| r.run != "9"))
                .map(|r| r.run.as_str()),
            Some("y")
        );
        assert!(best_meeting_run(&targets, runs.iter().take(1)).is_none());
        assert!(best_meeting_run(&[], &runs).is_none());
    }
}
