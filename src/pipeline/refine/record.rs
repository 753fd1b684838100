//! What a refinement keeps on disk: the points it added
//! (`refine/points.csv`, read back when the chain runs again), each round
//! with its verdict (`refine/round-K.json`) and the whole history
//! (`refine/refine.json`, with the regions chart beside it).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::super::{PipelineError, Point, Result};
use super::report::regions_chart;
use super::verdict::{chosen_free, verdict};
use super::{Chain, RoundRuns};
use crate::calibrate::CalibrationReport;
use crate::calibrate::refine::{RefineSpec, RoundVerdict, StopReason};
use crate::observe::Event;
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

pub(super) fn dir(out: &Path) -> PathBuf {
    crate::layout::OutputLayout::new(out).refine_dir()
}

/// Points added by earlier runs of the chain, in order.
pub(super) fn load_added(out: &Path, n_factors: usize) -> Result<Vec<(usize, Point)>> {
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

pub(super) fn save_added(out: &Path, names: &[String], added: &[(usize, Point)]) -> Result<()> {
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

/// Record round `round` (`refine/round-K.json`) with its verdict.
pub(super) fn record_round(
    out: &Path,
    spec: &RefineSpec,
    round: usize,
    cal: &CalibrationReport,
    runs: RoundRuns,
    wall_s: f64,
) -> Result<Round> {
    let v = verdict(spec, cal, runs.met_by_run);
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
pub(super) fn write_refinement(chain: &Chain<'_>, refinement: &Refinement) -> Result<()> {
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
