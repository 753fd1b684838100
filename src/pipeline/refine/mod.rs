//! The refinement loop of a calibration (`[calibration] refine`): after
//! the first design's calibration, while the answer is not one confirmed
//! region with narrow intervals, add D-optimal runs in a trust region
//! around the solutions, run them, refit and calibrate again
//! (`calibrate::refine` makes the decisions; this file runs the rounds).
//!
//! Every round is kept: its added points in `refine/points.csv` (read back
//! when the chain runs again, so a resumed refinement adds nothing twice),
//! its models and calibration under `refine/round-K/`, its verdict in
//! `refine/round-K.json`, and the whole history in `refine/refine.json`.
//! The runs themselves go to the study's store after the design's, so the
//! results table holds every run the calibration took.
//!
//! This file runs the rounds; `record` keeps them on disk, `verdict` judges
//! a round's calibration for the stopping rule, and `report` writes the
//! report's section and the regions chart.

mod record;
mod report;
mod verdict;

pub use record::{REFINE_SCHEMA, Refinement, Round};
pub use report::section;
pub(crate) use verdict::coded_regions;

use record::{dir, load_added, record_round, save_added, write_refinement};

use std::path::Path;

use super::Result;

use super::{FitOverrides, Point, SimulateOptions};
use crate::calibrate::CalibrationReport;
use crate::calibrate::refine::{self, RefineSpec, StopReason};
use crate::calibrate::report::rmse_natural;
use crate::fit::FittedModel;
use crate::observe::{Event, Observer};
use crate::sim::Simulator;
use crate::store::{RunRecord, Store};
use crate::study::Study;

/// Label of a confirming run kept as data in the store (`rK.confirmJ`).
fn confirm_copy_label(round: usize, k: usize) -> String {
    format!("r{round}.confirm{k}")
}

/// Runs the calibration has used: every stored design or added point that
/// ran, and each round's confirming runs, each once (a confirming run kept
/// as data is in the store too, and is not counted again).
fn runs_used(records: &[Option<RunRecord>], confirm_runs: usize) -> usize {
    records
        .iter()
        .flatten()
        .filter(|r| !r.run.contains(".confirm"))
        .count()
        + confirm_runs
}

/// What a refinement gives back: the final calibration, the points and
/// records of every run (design, added, confirming) and the history.
pub struct Refined {
    pub calibration: CalibrationReport,
    pub points: Vec<Point>,
    pub records: Vec<Option<RunRecord>>,
    pub history: Refinement,
}

/// Everything a refinement round needs from the chain.
pub struct Chain<'a> {
    pub study: &'a Study,
    pub sim: &'a dyn Simulator,
    pub store: &'a Store,
    pub out: &'a Path,
    pub obs: &'a dyn Observer,
}

/// Refine from the first design's `points`, `records` and calibration
/// `first` until the stopping rule says stop. Returns the final
/// calibration, the points and records of every run, and the history.
pub fn refine_calibration(
    chain: &Chain<'_>,
    spec: &RefineSpec,
    points: Vec<Point>,
    records: Vec<Option<RunRecord>>,
    models: Vec<FittedModel>,
    first: CalibrationReport,
) -> Result<Refined> {
    let study = chain.study;
    let mut st = State {
        added: load_added(chain.out, study.factors.len())?,
        confirm_total: first.confirmation.runs.len(),
        cal: first,
        points,
        records,
        models,
    };
    let ctx = Ctx {
        chain,
        spec,
        terms: study.design_terms(),
        free: st
            .cal
            .free
            .iter()
            .filter_map(|f| study.factor_index(&f.name))
            .collect(),
    };
    let fitted_on = done_runs(&st.records);
    let mut rounds = vec![record_round(
        chain.out,
        spec,
        0,
        &st.cal,
        RoundRuns {
            used: runs_used(&st.records, st.confirm_total),
            fitted_on,
            added: Vec::new(),
            trust: Vec::new(),
            met_by_run: meeting_run(&st.cal, &st.records).map(|r| r.run.clone()),
        },
        st.cal.wall_s,
    )?];
    let mut failure = None;
    let stop_reason = loop {
        // The verdict the last round recorded (each round is recorded first).
        let v = rounds
            .last()
            .map(|r: &Round| r.verdict.clone())
            .expect("round 0 is recorded");
        let size = round_size(&ctx, &st);
        let used = runs_used(&st.records, st.confirm_total);
        let confirm_next = st.cal.confirmation.runs.len().max(1);
        let round = rounds.len();
        if let Some(reason) = refine::stop(&v, round - 1, spec, used, size.runs() + confirm_next) {
            break reason;
        }
        match run_round(&ctx, round, &size, &mut st)? {
            Ok(r) => rounds.push(r),
            Err(why) => {
                // The last round that calibrated stays the answer.
                failure = Some(format!("round {round}: {why}"));
                break StopReason::RoundFailed;
            }
        }
    };
    let refinement = Refinement {
        schema: REFINE_SCHEMA.into(),
        spec: spec.clone(),
        rounds,
        stop: stop_reason,
        stop_description: match &failure {
            Some(why) => format!("{}: {why}", stop_reason.describe()),
            None => stop_reason.describe().into(),
        },
    };
    write_refinement(chain, &refinement)?;
    // The final answer is also the study's calibration.
    st.cal.write(chain.out)?;
    Ok(Refined {
        calibration: st.cal,
        points: st.points,
        records: st.records,
        history: refinement,
    })
}

/// What every round works with: the chain, the refinement's settings, the
/// model's terms and the free factors.
struct Ctx<'a> {
    chain: &'a Chain<'a>,
    spec: &'a RefineSpec,
    terms: Vec<crate::fit::Term>,
    free: Vec<usize>,
}

/// The trust region of a round.
struct Trust {
    /// The chosen point, coded.
    coded_base: Vec<f64>,
    /// Coded bounds of each free factor.
    bounds: Vec<(f64, f64)>,
}

/// Where the refinement stands between rounds.
struct State {
    /// The points added by earlier rounds, by round (read back on resume).
    added: Vec<(usize, Point)>,
    /// Confirming runs made so far, every round's.
    confirm_total: usize,
    cal: CalibrationReport,
    points: Vec<Point>,
    records: Vec<Option<RunRecord>>,
    models: Vec<FittedModel>,
}

/// How many runs a round adds, and at which point its replicates go.
struct RoundSize {
    add: usize,
    replicates: usize,
    /// The chosen point (natural units), where replicates go.
    best: Vec<f64>,
}

impl RoundSize {
    fn runs(&self) -> usize {
        self.add + self.replicates
    }
}

/// The runs behind a round's answer, as its record lists them.
struct RoundRuns {
    used: usize,
    fitted_on: usize,
    added: Vec<String>,
    trust: Vec<(String, f64, f64)>,
    /// The stored run that meets every target best, if one does.
    met_by_run: Option<String>,
}

/// The stored run that meets every target of `cal` best, if any.
fn meeting_run<'r>(
    cal: &CalibrationReport,
    records: &'r [Option<RunRecord>],
) -> Option<&'r RunRecord> {
    refine::best_meeting_run(&cal.targets, records.iter().flatten())
}

/// Runs that gave values.
fn done_runs(records: &[Option<RunRecord>]) -> usize {
    records
        .iter()
        .flatten()
        .filter(|r| r.result.failure.is_none())
        .count()
}

/// The D-optimal points a round adds (enough for the free factors' terms,
/// at least 4, unless the study says), and the replicates. Noise dominates
/// when a target's fit scatters by more than the target's tolerance:
/// replicates then tell pure error from lack of fit.
fn round_size(ctx: &Ctx<'_>, st: &State) -> RoundSize {
    let spec = ctx.spec;
    let add = if spec.add > 0 {
        spec.add
    } else {
        refine::free_terms(&ctx.terms, &ctx.free).max(4)
    };
    let best: Vec<f64> = st.cal.chosen().point.iter().map(|p| p.value).collect();
    let noisy = st.cal.targets.iter().any(|t| {
        st.models
            .iter()
            .find(|m| m.response == t.response)
            .is_some_and(|m| rmse_natural(m, &best) > t.scale)
    });
    RoundSize {
        add,
        replicates: if noisy && ctx.chain.sim.stochastic() {
            spec.replicates
        } else {
            0
        },
        best,
    }
}

/// One round: the trust region, its new points, the runs, the refit and
/// the calibration. `Ok(Err(why))`: the round could not add points or
/// calibrate (the refinement stops, the last answer stands).
fn run_round(
    ctx: &Ctx<'_>,
    round: usize,
    size: &RoundSize,
    st: &mut State,
) -> Result<std::result::Result<Round, String>> {
    let Chain {
        study,
        sim,
        store,
        out,
        obs,
    } = *ctx.chain;
    let t_round = std::time::Instant::now();
    obs.event(Event::StageStarted {
        stage: format!("refine round {round}"),
        total: None,
    });
    let trust = trust_region_of(ctx, &st.cal, meeting_run(&st.cal, &st.records));
    let trust_natural: Vec<(String, f64, f64)> = ctx
        .free
        .iter()
        .zip(&trust.bounds)
        .map(|(&i, (a, b))| {
            let f = &study.factors[i];
            (f.name.clone(), f.from_coded(*a), f.from_coded(*b))
        })
        .collect();
    let new_pts = match round_points(ctx, round, size, &trust, st)? {
        Ok(p) => p,
        Err(why) => return Ok(Err(why)),
    };
    let confirm_pts =
        carry_confirmations(ctx.chain, round, st.points.len() + new_pts.len(), &st.cal)?;
    st.points.extend(new_pts.iter().cloned());
    st.points.extend(confirm_pts);
    st.records = super::simulate(
        study,
        sim,
        &st.points,
        store,
        &SimulateOptions::default(),
        obs,
    )?;
    let names = study.factor_names();
    let responses: Vec<String> = study.responses.iter().map(|r| r.name.clone()).collect();
    store.write_table(&names, &responses, &st.points, &st.records)?;
    let (fit_pts, fit_recs) = fit_set(ctx, &trust, st);
    let round_out = dir(out).join(format!("round-{round}"));
    let fits = super::fit_all(
        study,
        &round_out,
        &fit_pts,
        &fit_recs,
        &FitOverrides::default(),
        obs,
    )?;
    st.models = fits
        .iter()
        .filter_map(|(_, f)| f.as_ref().ok())
        .cloned()
        .collect();
    st.cal = match super::calibrate(study, &st.models, Some(sim), &round_out, obs) {
        Ok(c) => c,
        Err(e) => return Ok(Err(format!("{e:#}"))),
    };
    st.confirm_total += st.cal.confirmation.runs.len();
    let r = record_round(
        out,
        ctx.spec,
        round,
        &st.cal,
        RoundRuns {
            used: runs_used(&st.records, st.confirm_total),
            fitted_on: done_runs(&fit_recs),
            added: new_pts.iter().map(|p| p.0.clone()).collect(),
            trust: trust_natural,
            met_by_run: meeting_run(&st.cal, &st.records).map(|r| r.run.clone()),
        },
        t_round.elapsed().as_secs_f64(),
    )?;
    obs.event(Event::StageFinished {
        stage: format!("refine round {round}"),
        summary: format!(
            "{} runs in all; {}",
            r.runs_used,
            if r.missing.is_empty() {
                "converged".to_string()
            } else {
                r.missing.join(", ")
            }
        ),
    });
    Ok(Ok(r))
}

/// The chosen point in coded units, and the trust region in the free
/// factors: around the solution regions; where the models meet no target
/// set, around the stored run `met` that does (the models are wrong near
/// it), else around the chosen point.
fn trust_region_of(ctx: &Ctx<'_>, cal: &CalibrationReport, met: Option<&RunRecord>) -> Trust {
    let (study, spec) = (ctx.chain.study, ctx.spec);
    let coded_base: Vec<f64> = study
        .factors
        .iter()
        .zip(cal.chosen().point.iter())
        .map(|(f, p)| f.to_coded(p.value))
        .collect();
    let regions = coded_regions(study, cal);
    let centre: Vec<f64> = ctx
        .free
        .iter()
        .map(|&i| {
            let f = &study.factors[i];
            match met.and_then(|r| r.values.get(&f.name)) {
                Some(&v) if regions.is_empty() => f.to_coded(v),
                _ => coded_base[i],
            }
        })
        .collect();
    let bounds = refine::trust_region(&regions, &centre, 2.0 * spec.margin, 2.0 * spec.min_width);
    Trust { coded_base, bounds }
}

/// The points round `round` adds: read back if an earlier run of the
/// chain chose them already, else D-optimal points augmenting the design
/// inside the trust region, and the replicates (saved before they run).
fn round_points(
    ctx: &Ctx<'_>,
    round: usize,
    size: &RoundSize,
    trust: &Trust,
    st: &mut State,
) -> Result<std::result::Result<Vec<Point>, String>> {
    let study = ctx.chain.study;
    let mut new_pts: Vec<Point> = st
        .added
        .iter()
        .filter(|(r, _)| *r == round)
        .map(|(_, p)| p.clone())
        .collect();
    if !new_pts.is_empty() {
        return Ok(Ok(new_pts));
    }
    let existing: Vec<Vec<f64>> = st
        .points
        .iter()
        .map(|(_, x)| crate::factor::coded_point(&study.factors, x))
        .collect();
    let cands = refine::candidates(&trust.bounds, &ctx.free, &trust.coded_base, ctx.spec.levels);
    let seed = crate::util::seed::derive(study.seed, (1 << 24) + round as u64);
    let chosen = match refine::augment(&existing, &cands, &ctx.terms, size.add, seed) {
        Ok(c) => c,
        Err(e) => return Ok(Err(e.to_string())),
    };
    for (j, u) in chosen.iter().enumerate() {
        new_pts.push((
            format!("r{round}.{}", j + 1),
            crate::factor::natural_point(&study.factors, u),
        ));
    }
    for j in 0..size.replicates {
        new_pts.push((format!("r{round}.rep{}", j + 1), size.best.clone()));
    }
    st.added.extend(new_pts.iter().map(|p| (round, p.clone())));
    save_added(ctx.chain.out, &study.factor_names(), &st.added)?;
    Ok(Ok(new_pts))
}

/// The last round's confirming runs join the data: they are runs at a
/// point of interest, already paid for. Each is copied into the store at
/// the next free index (once), and its point returned.
fn carry_confirmations(
    chain: &Chain<'_>,
    round: usize,
    first_index: usize,
    cal: &CalibrationReport,
) -> Result<Vec<Point>> {
    let (names, store) = (chain.study.factor_names(), chain.store);
    let mut confirm_pts = Vec::new();
    for (k, rec) in cal.confirmation.runs.iter().enumerate() {
        if rec.result.failure.is_some() {
            continue;
        }
        let index = first_index + confirm_pts.len();
        let run = confirm_copy_label(round - 1, k + 1);
        let x: Vec<f64> = names
            .iter()
            .map(|n| rec.values.get(n).copied().unwrap_or(f64::NAN))
            .collect();
        if store.load(index)?.is_none() {
            let mut stored = rec.clone();
            stored.index = index;
            stored.run = run.clone();
            store.save(&stored)?;
        }
        confirm_pts.push((run, x));
    }
    Ok(confirm_pts)
}

/// The runs the round refits on: locally those inside the trust region
/// when they are enough for the model, every run otherwise. Only runs
/// with values count: a blocked or failed run informs no fit.
fn fit_set(ctx: &Ctx<'_>, trust: &Trust, st: &State) -> (Vec<Point>, Vec<Option<RunRecord>>) {
    let study = ctx.chain.study;
    let inside: Vec<usize> = (0..st.points.len())
        .filter(|&k| {
            ctx.free.iter().zip(&trust.bounds).all(|(&i, (a, b))| {
                let u = study.factors[i].to_coded(st.points[k].1[i]);
                u >= a - 1e-9 && u <= b + 1e-9
            })
        })
        .collect();
    // The coded points of the runs inside with values. Enough of them is
    // not enough: a round's points may leave a factor at two levels inside
    // the region, where its square is aliased with the intercept and the
    // factor (the local model then cannot be fitted).
    let inside_rows: Vec<Vec<f64>> = inside
        .iter()
        .filter(|&&k| {
            st.records[k]
                .as_ref()
                .is_some_and(|r| r.result.failure.is_none())
        })
        .map(|&k| {
            let x = &st.points[k].1;
            (0..x.len())
                .map(|i| study.factors[i].to_coded(x[i]))
                .collect()
        })
        .collect();
    if ctx.spec.local
        && inside_rows.len() >= ctx.terms.len() + 3
        && estimable(&ctx.terms, &inside_rows)
    {
        inside
            .iter()
            .map(|&k| (st.points[k].clone(), st.records[k].clone()))
            .unzip()
    } else {
        (st.points.clone(), st.records.clone())
    }
}

/// Whether `terms` can be fitted on runs at `rows` (coded values): the model
/// matrix has a column for each term and full column rank.
fn estimable(terms: &[crate::fit::Term], rows: &[Vec<f64>]) -> bool {
    rows.len() >= terms.len()
        && crate::fit::ols::LeastSquares::new(crate::fit::terms::model_matrix(terms, rows).as_ref())
            .is_ok()
}

#[cfg(test)]
mod tests {
    use super::estimable;
    use crate::fit::Term;

    /// The full quadratic in two factors: 1, a, b, ab, a^2, b^2.
    fn quadratic() -> Vec<Term> {
        crate::fit::terms::full_quadratic(2)
    }

    #[test]
    fn a_region_with_a_factor_at_two_levels_cannot_hold_the_quadratic() {
        // A round's six points and three confirming runs, as refinement
        // placed them for SpheroLac 100 on the published scene: enough runs
        // (9 for 6 terms) but e at two levels only.
        let mut rows: Vec<Vec<f64>> = [
            (-0.9, -1.0),
            (-0.7, -1.0),
            (0.3, -1.0),
            (-0.9, -0.4),
            (0.2, -0.4),
            (0.3, -0.4),
        ]
        .iter()
        .map(|&(a, b)| vec![a, b])
        .collect();
        rows.extend(std::iter::repeat_n(vec![-0.4, -1.0], 3));
        assert_eq!(quadratic().len(), 6);
        assert!(!estimable(&quadratic(), &rows));
        // One run at a third level of e separates e^2 from 1 and e.
        rows.push(vec![-0.4, 0.2]);
        assert!(estimable(&quadratic(), &rows));
        // Fewer runs than terms is never estimable.
        assert!(!estimable(&quadratic(), &rows[..5]));
    }
}
