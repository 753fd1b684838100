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

use anyhow::{Context, Result};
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
        let row = row.with_context(|| format!("{} line {}", path.display(), line + 2))?;
        let bad = || {
            anyhow::anyhow!(
                "{} line {}: expected round, run and {n_factors} factor values; delete the file to choose the points again",
                path.display(),
                line + 2
            )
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
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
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
            let v = cal
                .chosen()
                .point
                .iter()
                .find(|p| p.name == f.name)
                .map_or(f64::NAN, |p| p.value);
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
    mut points: Vec<Point>,
    mut records: Vec<Option<RunRecord>>,
    mut models: Vec<FittedModel>,
    first: CalibrationReport,
) -> Result<Refined> {
    let Chain {
        study,
        sim,
        store,
        out,
        obs,
    } = *chain;
    let names = study.factor_names();
    let mut added = load_added(out, names.len())?;
    let mut cal = first;
    let mut confirm_total = cal.confirmation.runs.len();
    let mut rounds = Vec::new();
    let terms = study.design_terms();
    let free: Vec<usize> = cal
        .free
        .iter()
        .filter_map(|f| study.factor_index(&f.name))
        .collect();
    let mut round = 0;
    let record_round = |round: usize,
                        cal: &CalibrationReport,
                        used: usize,
                        fitted_on: usize,
                        added_runs: Vec<String>,
                        trust: Vec<(String, f64, f64)>,
                        wall_s: f64|
     -> Result<Round> {
        let v = verdict(spec, cal);
        let r = Round {
            round,
            runs_used: used,
            fitted_on,
            added: added_runs,
            trust_region: trust,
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
    };
    rounds.push(record_round(
        0,
        &cal,
        runs_used(&records, confirm_total),
        records
            .iter()
            .flatten()
            .filter(|r| r.result.failure.is_none())
            .count(),
        Vec::new(),
        Vec::new(),
        cal.wall_s,
    )?);
    let mut failure = None;
    let stop_reason = loop {
        // The verdict the last round recorded (each round is recorded first).
        let v = rounds
            .last()
            .map(|r: &Round| r.verdict.clone())
            .expect("round 0 is recorded");
        let add = if spec.add > 0 {
            spec.add
        } else {
            refine::free_terms(&terms, &free).max(4)
        };
        // Noise dominates when a target's fit scatters by more than the
        // target's tolerance: replicates then tell pure error from lack of
        // fit.
        let best: Vec<f64> = cal.chosen().point.iter().map(|p| p.value).collect();
        let noisy = cal.targets.iter().any(|t| {
            models
                .iter()
                .find(|m| m.response == t.response)
                .is_some_and(|m| rmse_natural(m, &best) > t.scale)
        });
        let replicates = if noisy && sim.stochastic() {
            spec.replicates
        } else {
            0
        };
        let used = runs_used(&records, confirm_total);
        let confirm_next = cal.confirmation.runs.len().max(1);
        if let Some(reason) = refine::stop(&v, round, spec, used, add + replicates + confirm_next) {
            break reason;
        }
        round += 1;
        let t_round = std::time::Instant::now();
        obs.event(Event::StageStarted {
            stage: format!("refine round {round}"),
            total: None,
        });
        // The trust region and the points it adds (read back if an earlier
        // run of the chain chose them already).
        let coded_base: Vec<f64> = study
            .factors
            .iter()
            .zip(cal.chosen().point.iter())
            .map(|(f, p)| f.to_coded(p.value))
            .collect();
        let nearest: Vec<f64> = free.iter().map(|&i| coded_base[i]).collect();
        let trust = refine::trust_region(
            &coded_regions(study, &cal),
            &nearest,
            2.0 * spec.margin,
            2.0 * spec.min_width,
        );
        let trust_natural: Vec<(String, f64, f64)> = free
            .iter()
            .zip(&trust)
            .map(|(&i, (a, b))| {
                let f = &study.factors[i];
                (f.name.clone(), f.from_coded(*a), f.from_coded(*b))
            })
            .collect();
        let mut new_pts: Vec<Point> = added
            .iter()
            .filter(|(r, _)| *r == round)
            .map(|(_, p)| p.clone())
            .collect();
        if new_pts.is_empty() {
            let existing: Vec<Vec<f64>> = points
                .iter()
                .map(|(_, x)| crate::factor::coded_point(&study.factors, x))
                .collect();
            let cands = refine::candidates(&trust, &free, &coded_base, spec.levels);
            let seed = crate::util::seed::derive(study.seed, (1 << 24) + round as u64);
            let chosen = refine::augment(&existing, &cands, &terms, add, seed);
            let chosen = match chosen {
                Ok(c) => c,
                Err(e) => {
                    failure = Some(format!("round {round}: {e}"));
                    break StopReason::RoundFailed;
                }
            };
            let to_natural = |u: &[f64]| crate::factor::natural_point(&study.factors, u);
            for (j, u) in chosen.iter().enumerate() {
                new_pts.push((format!("r{round}.{}", j + 1), to_natural(u)));
            }
            for j in 0..replicates {
                new_pts.push((format!("r{round}.rep{}", j + 1), best.clone()));
            }
            added.extend(new_pts.iter().map(|p| (round, p.clone())));
            save_added(out, &names, &added)?;
        }
        // The last round's confirming runs join the data too: they are
        // runs at a point of interest, already paid for.
        let mut confirm_pts = Vec::new();
        for (k, rec) in cal.confirmation.runs.iter().enumerate() {
            if rec.result.failure.is_some() {
                continue;
            }
            let index = points.len() + new_pts.len() + confirm_pts.len();
            let run = confirm_copy_label(round - 1, k + 1);
            let x: Vec<f64> = names
                .iter()
                .map(|n| rec.values.get(n).copied().unwrap_or(f64::NAN))
                .collect();
            if store.load(index).map_err(anyhow::Error::msg)?.is_none() {
                let mut stored = rec.clone();
                stored.index = index;
                stored.run = run.clone();
                store.save(&stored)?;
            }
            confirm_pts.push((run, x));
        }
        points.extend(new_pts.iter().cloned());
        points.extend(confirm_pts);
        records = super::simulate(study, sim, &points, store, &SimulateOptions::default(), obs)?;
        let responses: Vec<String> = study.responses.iter().map(|r| r.name.clone()).collect();
        store.write_table(&names, &responses, &points, &records)?;
        // Refit: locally on the runs inside the trust region when they are
        // enough for the model, on every run otherwise.
        let round_out = dir(out).join(format!("round-{round}"));
        let inside: Vec<usize> = (0..points.len())
            .filter(|&k| {
                free.iter().zip(&trust).all(|(&i, (a, b))| {
                    let u = study.factors[i].to_coded(points[k].1[i]);
                    u >= a - 1e-9 && u <= b + 1e-9
                })
            })
            .collect();
        // Only runs with values count: a blocked or failed run inside the
        // trust region informs no fit.
        let inside_done = inside
            .iter()
            .filter(|&&k| {
                records[k]
                    .as_ref()
                    .is_some_and(|r| r.result.failure.is_none())
            })
            .count();
        let (fit_pts, fit_recs): (Vec<Point>, Vec<Option<RunRecord>>) =
            if spec.local && inside_done >= terms.len() + 3 {
                inside
                    .iter()
                    .map(|&k| (points[k].clone(), records[k].clone()))
                    .unzip()
            } else {
                (points.clone(), records.clone())
            };
        let fits = super::fit_all(
            study,
            &round_out,
            &fit_pts,
            &fit_recs,
            &FitOverrides::default(),
            obs,
        )?;
        models = fits
            .iter()
            .filter_map(|(_, f)| f.as_ref().ok())
            .cloned()
            .collect();
        cal = match super::calibrate(study, &models, Some(sim), &round_out, obs) {
            Ok(c) => c,
            Err(e) => {
                // The last round that calibrated stays the answer.
                failure = Some(format!("round {round}: {e:#}"));
                break StopReason::RoundFailed;
            }
        };
        confirm_total += cal.confirmation.runs.len();
        let used = runs_used(&records, confirm_total);
        let fitted_on = fit_recs
            .iter()
            .flatten()
            .filter(|r| r.result.failure.is_none())
            .count();
        let r = record_round(
            round,
            &cal,
            used,
            fitted_on,
            new_pts.iter().map(|p| p.0.clone()).collect(),
            trust_natural,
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
        rounds.push(r);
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
    write_atomic(
        &dir(out).join("refine.json"),
        serde_json::to_string_pretty(&refinement)?.as_bytes(),
    )?;
    if let Some(input) = regions_chart(&refinement, study) {
        match crate::report::charts::regions_graph(&input) {
            Ok(svg) => crate::report::charts::write_svg(&dir(out).join("regions.svg"), &svg)?,
            Err(e) => obs.event(Event::Warning(format!("regions chart not drawn: {e}"))),
        }
    }
    // The final answer is also the study's calibration.
    cal.write(out)?;
    Ok(Refined {
        calibration: cal,
        points,
        records,
        history: refinement,
    })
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
    let _ = writeln!(b, "\n![solution regions by round](refine/regions.svg)");
    crate::report::markdown::Section {
        title: "Adaptive refinement".into(),
        body: b,
    }
}

/// The regions chart's input from the history (None with more than two
/// free factors).
pub fn regions_chart(h: &Refinement, study: &Study) -> Option<crate::report::charts::RegionsInput> {
    use crate::report::charts::{RegionsInput, RoundRegions};
    let first = h.rounds.first()?;
    let names: Vec<String> = first.chosen.iter().map(|(n, _)| n.clone()).collect();
    if !(1..=2).contains(&names.len()) {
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
