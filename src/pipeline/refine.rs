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

use std::path::{Path, PathBuf};

use super::{PipelineError, Result};
use serde::{Deserialize, Serialize};

use super::{FitOverrides, Point, SimulateOptions};
use crate::calibrate::CalibrationReport;
use crate::calibrate::confirm::ConfirmStatus;
use crate::calibrate::refine::{self, RefineSpec, RoundVerdict, StopReason};
use crate::calibrate::regions::Region;
use crate::calibrate::report::rmse_natural;
use crate::fit::FittedModel;
use crate::observe::{Event, Observer};
use crate::sim::Simulator;
use crate::store::{RunRecord, Store};
use crate::study::Study;
use crate::util::atomic::write_atomic;

pub const REFINE_SCHEMA: &str = "repose.refine/1";

/// One round as recorded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Round {
    /// 0 = the first design.
    pub round: usize,
    /// Simulator runs so far (design, added points, confirming runs).
    pub runs_used: usize,
    /// Points (with their data) the round's models were fitted on.
    pub fitted_on: usize,
    /// Points this round added (run labels), none for round 0.
    pub added: Vec<String>,
    /// The trust region the added points were chosen in, natural units.
    pub trust_region: Vec<(String, f64, f64)>,
    /// The chosen point (free factors) and its bootstrap intervals.
    pub chosen: Vec<(String, f64)>,
    pub intervals: Vec<(String, f64, f64)>,
    /// Solution regions: count and each one's extent (natural units).
    pub regions: Vec<Vec<(String, f64, f64)>>,
    pub confirmation: String,
    pub verdict: RoundVerdict,
    pub missing: Vec<String>,
    pub wall_s: f64,
}

/// The whole refinement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    pub schema: String,
    pub spec: RefineSpec,
    pub rounds: Vec<Round>,
    pub stop: StopReason,
    pub stop_description: String,
}

fn dir(out: &Path) -> PathBuf {
    crate::layout::OutputLayout::new(out).refine_dir()
}

/// Points added by earlier runs of the chain, in order.
fn load_added(out: &Path, n_factors: usize) -> Result<Vec<(usize, Point)>> {
    let path = dir(out).join("points.csv");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(Vec::new());
    };
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let mut out_pts = Vec::new();
    for (line, row) in rd.records().enumerate() {
        let at = |message: String| PipelineError::Row {
            path: path.display().to_string(),
            line: line + 2,
            message,
        };
        let row = row.map_err(|e| at(e.to_string()))?;
        let bad = || {
            at(format!(
                "expected round, run and {n_factors} factor values; delete the file to choose the points again"
            ))
        };
        if row.len() != n_factors + 2 {
            return Err(bad());
        }
        let round: usize = row[0].parse().map_err(|_| bad())?;
        let x: Vec<f64> = (2..row.len())
            .map(|k| row[k].parse::<f64>().map_err(|_| bad()))
            .collect::<Result<_>>()?;
        out_pts.push((round, (row[1].to_string(), x)));
    }
    Ok(out_pts)
}

fn save_added(out: &Path, names: &[String], added: &[(usize, Point)]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["round".to_string(), "run".to_string()];
    header.extend(names.iter().cloned());
    w.write_record(&header)?;
    for (round, (run, x)) in added {
        let mut row = vec![round.to_string(), run.clone()];
        row.extend(x.iter().map(|v| format!("{v}")));
        w.write_record(&row)?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    write_atomic(&dir(out).join("points.csv"), &bytes)?;
    Ok(())
}

/// The verdict of a calibration under `spec`.
pub fn verdict(spec: &RefineSpec, cal: &CalibrationReport) -> RoundVerdict {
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
    // its tolerance (the scale of the objective) of the target.
    let confirmed = matches!(
        cal.confirmation.status,
        ConfirmStatus::Confirmed | ConfirmStatus::NotConfirmed
    ) && cal.targets.iter().all(|t| {
        cal.confirmation
            .rows
            .iter()
            .find(|r| r.response == t.response)
            .and_then(|r| r.simulated)
            .is_some_and(|m| t.met(m))
    });
    RoundVerdict {
        regions: cal.regions.len(),
        intervals,
        confirmed,
        simulator_out_of_reach: simulator_out_of_reach(cal),
    }
}

/// Does the simulator itself miss the targets where the models say they
/// cannot be met? Only then is "unreachable" the simulator's verdict and
/// not a poor model's: the confirming runs lie inside the prediction
/// intervals, and each target the models miss at the nearest point the
/// runs' mean misses on the same side by more than its tolerance.
fn simulator_out_of_reach(cal: &CalibrationReport) -> bool {
    if cal.confirmation.status != ConfirmStatus::Confirmed {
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

fn chosen_free(cal: &CalibrationReport) -> Vec<(String, f64)> {
    cal.free
        .iter()
        .map(|f| {
            let v = cal.chosen().value(&f.name).unwrap_or(f64::NAN);
            (f.name.clone(), v)
        })
        .collect()
}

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
    let trust = trust_region_of(ctx, &st.cal);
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

/// The chosen point in coded units, and the trust region around the
/// solution regions (or the chosen point) in the free factors.
fn trust_region_of(ctx: &Ctx<'_>, cal: &CalibrationReport) -> Trust {
    let (study, spec) = (ctx.chain.study, ctx.spec);
    let coded_base: Vec<f64> = study
        .factors
        .iter()
        .zip(cal.chosen().point.iter())
        .map(|(f, p)| f.to_coded(p.value))
        .collect();
    let nearest: Vec<f64> = ctx.free.iter().map(|&i| coded_base[i]).collect();
    let bounds = refine::trust_region(
        &coded_regions(study, cal),
        &nearest,
        2.0 * spec.margin,
        2.0 * spec.min_width,
    );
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
    let inside_done = inside
        .iter()
        .filter(|&&k| {
            st.records[k]
                .as_ref()
                .is_some_and(|r| r.result.failure.is_none())
        })
        .count();
    if ctx.spec.local && inside_done >= ctx.terms.len() + 3 {
        inside
            .iter()
            .map(|&k| (st.points[k].clone(), st.records[k].clone()))
            .unzip()
    } else {
        (st.points.clone(), st.records.clone())
    }
}

/// Record round `round` (`refine/round-K.json`) with its verdict.
fn record_round(
    out: &Path,
    spec: &RefineSpec,
    round: usize,
    cal: &CalibrationReport,
    runs: RoundRuns,
    wall_s: f64,
) -> Result<Round> {
    let v = verdict(spec, cal);
    let r = Round {
        round,
        runs_used: runs.used,
        fitted_on: runs.fitted_on,
        added: runs.added,
        trust_region: runs.trust,
        chosen: chosen_free(cal),
        intervals: cal
            .uncertainty
            .as_ref()
            .map(|u| {
                u.parameters
                    .iter()
                    .map(|p| (p.factor.clone(), p.low, p.high))
                    .collect()
            })
            .unwrap_or_default(),
        regions: cal.regions.iter().map(|r| r.extent.clone()).collect(),
        confirmation: cal.confirmation.headline(),
        missing: v.missing(),
        verdict: v,
        wall_s,
    };
    let text = serde_json::to_string_pretty(&r)?;
    write_atomic(
        &dir(out).join(format!("round-{round}.json")),
        text.as_bytes(),
    )?;
    Ok(r)
}

/// `refine/refine.json` and the chart of the regions round by round.
fn write_refinement(chain: &Chain<'_>, refinement: &Refinement) -> Result<()> {
    let out = chain.out;
    write_atomic(
        &dir(out).join("refine.json"),
        serde_json::to_string_pretty(refinement)?.as_bytes(),
    )?;
    if let Some(input) = regions_chart(refinement, chain.study) {
        match crate::report::charts::regions_graph(&input) {
            Ok(svg) => crate::report::charts::write_svg(&dir(out).join("regions.svg"), &svg)?,
            Err(e) => chain
                .obs
                .event(Event::Warning(format!("regions chart not drawn: {e}"))),
        }
    }
    Ok(())
}

/// The refinement's section of the report: the rounds side by side and
/// the regions chart (written beside `refine.json`).
pub fn section(h: &Refinement) -> crate::report::markdown::Section {
    use std::fmt::Write as _;
    let mut b = String::new();
    let _ = writeln!(
        b,
        "Stopped after {} round(s): {}.\n",
        h.rounds.len() - 1,
        h.stop_description
    );
    let _ = writeln!(
        b,
        "| round | runs in all | fitted on | added | regions | chosen point | intervals | confirmation | still missing |"
    );
    let _ = writeln!(b, "|---|---|---|---|---|---|---|---|---|");
    for r in &h.rounds {
        let chosen: Vec<String> = r
            .chosen
            .iter()
            .map(|(n, v)| format!("{n} {v:.4}"))
            .collect();
        let iv: Vec<String> = r
            .intervals
            .iter()
            .map(|(n, a, b)| format!("{n} [{a:.4}, {b:.4}]"))
            .collect();
        let _ = writeln!(
            b,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.round,
            r.runs_used,
            r.fitted_on,
            r.added.len(),
            r.regions.len(),
            chosen.join(", "),
            if iv.is_empty() {
                "–".into()
            } else {
                iv.join(", ")
            },
            r.confirmation,
            if r.missing.is_empty() {
                "–".into()
            } else {
                r.missing.join("; ")
            }
        );
    }
    match h.rounds.first().map(|r| r.chosen.len()) {
        Some(n) if charted(n) => {
            let _ = writeln!(b, "\n![solution regions by round](refine/regions.svg)");
        }
        Some(n) => {
            let _ = writeln!(
                b,
                "\nNo chart of the regions: it draws one or two calibrated factors, and this study calibrates {n}; the table gives each round's intervals."
            );
        }
        None => {}
    }
    crate::report::markdown::Section {
        title: "Adaptive refinement".into(),
        body: b,
    }
}

/// Whether the regions chart draws a study with `free` calibrated factors
/// (one axis or a plane).
fn charted(free: usize) -> bool {
    (1..=2).contains(&free)
}

/// The regions chart's input from the history (None with more than two
/// free factors).
pub fn regions_chart(h: &Refinement, study: &Study) -> Option<crate::report::charts::RegionsInput> {
    use crate::report::charts::{RegionsInput, RoundRegions};
    let first = h.rounds.first()?;
    let names: Vec<String> = first.chosen.iter().map(|(n, _)| n.clone()).collect();
    if !charted(names.len()) {
        return None;
    }
    let axes = names
        .iter()
        .filter_map(|n| study.factor_index(n).map(|i| &study.factors[i]))
        .map(|f| (f.axis_label(), f.low, f.high))
        .collect();
    let rounds = h
        .rounds
        .iter()
        .map(|r| RoundRegions {
            label: format!("round {} ({} runs)", r.round, r.runs_used),
            regions: r
                .regions
                .iter()
                .map(|reg| reg.iter().map(|(_, a, b)| (*a, *b)).collect())
                .collect(),
            trust: r.trust_region.iter().map(|(_, a, b)| (*a, *b)).collect(),
            chosen: r.chosen.iter().map(|(_, v)| *v).collect(),
        })
        .collect();
    Some(RegionsInput {
        title: format!("{}: solution regions by round", study.name),
        axes,
        rounds,
    })
}

#[cfg(test)]
mod tests {
    use super::{Refinement, section};

    /// The report links the regions chart only where one is drawn: a study
    /// that calibrates three factors (InhaLac 251's) has none.
    #[test]
    fn the_section_links_the_regions_chart_only_when_one_is_drawn() {
        let three: Refinement = serde_json::from_str(include_str!(
            "../../figures/inhalac251-calibrate-wide/refine/refine.json"
        ))
        .unwrap();
        assert_eq!(three.rounds[0].chosen.len(), 3);
        let body = section(&three).body;
        assert!(!body.contains("regions.svg"), "{body}");
        assert!(body.contains("No chart of the regions"), "{body}");
        let mut two = three.clone();
        for r in &mut two.rounds {
            r.chosen.truncate(2);
        }
        assert!(section(&two).body.contains("](refine/regions.svg)"));
    }
}
