//! A study from its file to its report: design → simulate → fit → report.
//! Each stage can run alone (the CLI's subcommands); `run_study` chains
//! them. Stages read and write the output folder, so a stage run later (or
//! on another machine) continues from what is there.

pub mod cost;
mod error;
mod heap;
pub mod learning;
mod refine;
mod scene_ranges;
mod simulate;
mod study;
pub mod uncertainty;

pub use refine::{Refinement, Round, refine_calibration};
pub use simulate::{load_records, simulate};
pub use study::{RunOptions, StudyOutcome, Verdict, run_study, run_study_with};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::observe::{Event, Observer};
pub use error::{PipelineError, Result};

use crate::fit::terms::Term;
use crate::fit::{FitOptions, FittedModel, ResponseData, fit_response};
use crate::report::tables::{FitSummaryRow, write_fit_summary, write_model_tables};
use crate::sim::Simulator;
use crate::sim::replay::Replay;
use crate::store::RunRecord;
use crate::study::{DesignSpec, SimulatorSpec, Study};

/// A design point: its run label and factor values (natural units).
pub type Point = (String, Vec<f64>);

/// Options of the simulate stage.
#[derive(Clone, Debug, Default)]
pub struct SimulateOptions {
    /// Run failed points again (a failure is kept otherwise: a blocked
    /// funnel stays blocked).
    pub retry_failed: bool,
}

/// Overrides of the fit stage from the command line.
#[derive(Clone, Debug, Default)]
pub struct FitOverrides {
    pub response: Option<String>,
    pub terms: Option<String>,
    pub no_select: bool,
}

/// The default output folder of a study: `out/<name>`.
pub fn default_out(study: &Study) -> PathBuf {
    PathBuf::from("out").join(&study.name)
}

/// The seed of run `index` of a study: distinct, reproducible streams.
pub fn run_seed(study_seed: u64, index: usize) -> u64 {
    crate::util::seed::derive(study_seed, index as u64)
}

/// What every run of a study's design shares (its factor names, the
/// responses it asks for, its seed), so that each stage that runs or costs
/// a design point asks the simulator in the same words.
pub struct PointRequests {
    seed: u64,
    names: Vec<String>,
    responses: Vec<String>,
}

impl PointRequests {
    pub fn new(study: &Study) -> Self {
        Self {
            seed: study.seed,
            names: study.factor_names(),
            responses: study.responses.iter().map(|r| r.name.clone()).collect(),
        }
    }

    /// The study's factor names, in its order (what a stored record's values
    /// are matched against).
    pub fn factor_names(&self) -> &[String] {
        &self.names
    }

    /// The request for design point `index` (`point` is its label and
    /// values), working in `work_dir`.
    pub fn request<'a>(
        &'a self,
        index: usize,
        point: &'a Point,
        work_dir: &'a Path,
    ) -> crate::sim::RunRequest<'a> {
        crate::sim::RunRequest {
            index,
            run: &point.0,
            values: &point.1,
            factor_names: &self.names,
            seed: run_seed(self.seed, index),
            work_dir,
            responses: &self.responses,
        }
    }
}

/// Calibrate a study against its `[calibration]` with the fitted models
/// (the calibration stage given what it needs of the study).
pub fn calibrate(
    study: &Study,
    models: &[FittedModel],
    simulator: Option<&dyn Simulator>,
    out: &Path,
    obs: &dyn Observer,
) -> Result<crate::calibrate::CalibrationReport> {
    let spec = calibration_of(study)?;
    let responses: Vec<String> = study.responses.iter().map(|r| r.name.clone()).collect();
    let input = crate::calibrate::CalibrationInput {
        study: &study.name,
        seed: study.seed,
        factors: &study.factors,
        responses: &responses,
        spec,
    };
    Ok(crate::calibrate::calibrate(
        &input, models, simulator, out, obs,
    )?)
}

/// The study's `[calibration]`, for a stage that needs one.
pub(crate) fn calibration_of(study: &Study) -> Result<&crate::calibrate::CalibrationSpec> {
    study
        .calibration
        .as_ref()
        .ok_or_else(|| PipelineError::NoCalibration {
            study: study.display_name().to_string(),
        })
}

/// What the report says of a study.
pub fn report_header(study: &Study) -> crate::report::markdown::ReportHeader<'_> {
    crate::report::markdown::ReportHeader {
        name: &study.name,
        title: &study.title,
        description: &study.description,
        source: study.display_name(),
        seed: study.seed,
        factors: &study.factors,
        alpha: study.fit.alpha,
    }
}

/// The design's points.
pub fn design_points(study: &Study) -> Result<Vec<Point>> {
    let points: Vec<Point> = match &study.design {
        DesignSpec::Table { runs, points } => {
            runs.iter().cloned().zip(points.iter().cloned()).collect()
        }
        DesignSpec::Sampler(spec) => {
            let d = make_design(study, spec)?;
            d.natural
                .iter()
                .enumerate()
                .map(|(i, x)| ((i + 1).to_string(), x.clone()))
                .collect()
        }
    };
    let runs: Vec<&str> = points.iter().map(|(r, _)| r.as_str()).collect();
    study.check_exclusions(&runs)?;
    Ok(points)
}

/// Build a sampler's design for the study's model.
pub fn make_design(
    study: &Study,
    spec: &crate::design::SamplerSpec,
) -> Result<crate::design::Design> {
    let base = study.resolve(".");
    crate::design::generate(
        spec,
        &study.factors,
        &study.design_terms(),
        study.seed,
        &base,
    )
    .map_err(|e| PipelineError::Section {
        study: study.display_name().to_string(),
        section: "design",
        message: e.to_string(),
    })
}

/// Write `design.csv` and `design_report.json` (the efficiency report, in
/// coded units, for the study's model) for any design, sampled or tabled.
pub fn write_design_files(
    study: &Study,
    out: &Path,
    points: &[Point],
) -> Result<crate::design::DesignReport> {
    let coded: Vec<Vec<f64>> = points
        .iter()
        .map(|(_, x)| crate::factor::coded_point(&study.factors, x))
        .collect();
    let origin = match &study.design {
        DesignSpec::Table { .. } => "table given in the study".to_string(),
        DesignSpec::Sampler(spec) => format!("{spec:?}"),
    };
    let design = crate::design::Design {
        coded: coded.clone(),
        natural: points.iter().map(|p| p.1.clone()).collect(),
        origin,
    };
    let report = crate::design::report(&coded, &study.design_terms());
    crate::design::write_design(out, &study.factors, &design, &report)?;
    Ok(report)
}

/// The set-up fingerprint of the simulator a study names, for the commands
/// that read a store without running anything; `None` when the simulator
/// cannot be built here (its records are then taken as they are).
pub fn setup_fingerprint(study: &Study) -> Option<String> {
    build_simulator(study).ok()?.setup_fingerprint()
}

/// The stored records of a study's points, checked against the set-up the
/// study names now ([`setup_fingerprint`]): what the commands that read a
/// store without running anything (`fit`, `compare`, `tradeoff`) load.
pub fn stored_records(
    study: &Study,
    points: &[Point],
    store: &crate::store::Store,
) -> Result<Vec<Option<crate::store::RunRecord>>> {
    load_records(study, points, store, setup_fingerprint(study).as_deref())
}

/// The simulator a study names; a study with `[match]` gets it run at
/// each recorded run's conditions (`sim::matched`).
pub fn build_simulator(study: &Study) -> Result<Box<dyn Simulator>> {
    let inner = build_inner_simulator(study)?;
    Ok(match &study.matching {
        Some(m) => Box::new(crate::sim::matched::Matched::new(inner, m.conditions())),
        None => inner,
    })
}

/// The simulator of one run: in a match, one condition's, which sees the
/// condition columns as factors and measures the matched responses.
fn build_inner_simulator(study: &Study) -> Result<Box<dyn Simulator>> {
    let (factors, responses): (Vec<crate::factor::Factor>, Vec<String>) = match &study.matching {
        Some(m) => (
            study
                .factors
                .iter()
                .cloned()
                .chain(m.condition_factors())
                .collect(),
            m.base_responses(),
        ),
        None => (
            study.factors.clone(),
            study.responses.iter().map(|r| r.name.clone()).collect(),
        ),
    };
    let setup = |table| crate::sim::Setup {
        source: study,
        table,
        scene: study.scene.as_ref(),
        factors: &factors,
        responses: &responses,
    };
    match &study.simulator {
        SimulatorSpec::Replay {
            table,
            run_column,
            tolerance,
        } => {
            let text = study.read_referenced(table).map_err(|e| {
                replay_table_error(
                    study,
                    e,
                    "name the recorded table by its path from the study file's folder",
                )
            })?;
            let r = Replay::from_csv(
                table,
                &text,
                &factors,
                &responses,
                run_column.as_deref(),
                *tolerance,
            )
            .map_err(|e| replay_error(study, e))?;
            Ok(Box::new(r))
        }
        SimulatorSpec::Other { kind, table } if kind == "dem" => {
            let sim = crate::sim::dem::DemSimulator::from_setup(&setup(table))
                .map_err(|e| simulator_error(study, e.to_string()))?;
            scene_ranges::check(study, &factors).map_err(|e| simulator_error(study, e))?;
            Ok(Box::new(sim))
        }
        SimulatorSpec::Other { kind, table } if kind == "external" => {
            let sim = crate::sim::external::External::from_setup(&setup(table))
                .map_err(|e| simulator_error(study, e.to_string()))?;
            if study.scene.is_some() {
                scene_ranges::check(study, &factors).map_err(|e| simulator_error(study, e))?;
            }
            Ok(Box::new(sim))
        }
        SimulatorSpec::Other { kind, .. } => Err(simulator_error(
            study,
            format!(
                "kind = \"{kind}\" is not available in this build; use kind = \"replay\", \"dem\" or \"external\""
            ),
        )),
    }
}

/// A problem with the replay table, at `[simulator] table` in the study.
fn replay_table_error(study: &Study, message: String, fix: &str) -> PipelineError {
    use crate::util::source::Source;
    // The message may already begin with the study's name.
    let prefix = format!("{}: ", study.display_name());
    let message = message.strip_prefix(&prefix).unwrap_or(&message);
    PipelineError::Referenced(study.located(&["simulator", "table"], &message, fix))
}

/// A replay table that does not fit the study, located: a missing
/// factor's column at `[simulator] table`, a missing response's at the
/// response's entry (in a match a response is `<response>@<run>`, and its
/// base has no entry), anything else at the table.
fn replay_error(study: &Study, e: crate::sim::SimError) -> PipelineError {
    use crate::util::source::Source;
    let crate::sim::SimError::NoColumn {
        table, column, of, ..
    } = &e
    else {
        return replay_table_error(
            study,
            e.to_string(),
            "correct the table: a header line, then one row per recorded run",
        );
    };
    let message = e.to_string();
    if *of == "factor" {
        let fix = format!(
            "add a column `{column}` with each run's value to {table}, or name the table that records it"
        );
        return replay_table_error(study, message, &fix);
    }
    let fix = format!("add a column `{column}` to {table}, or leave the response out of the study");
    PipelineError::Referenced(
        match study.responses.iter().position(|s| &s.name == column) {
            Some(i) => study.located_entry("responses", i, "name", &message, &fix),
            None => study.located(&["simulator", "table"], &message, &fix),
        },
    )
}

fn simulator_error(study: &Study, message: String) -> PipelineError {
    // A message already located in the study file (`file:line:col: …`)
    // names the file and line itself; a second prefix would say it twice.
    if message.starts_with(&format!("{}:", study.display_name())) {
        return PipelineError::Referenced(message);
    }
    PipelineError::Section {
        study: study.display_name().to_string(),
        section: "simulator",
        message,
    }
}

fn no_response(study: &Study, response: &str) -> PipelineError {
    PipelineError::NoResponse {
        response: response.to_string(),
        known: study
            .responses
            .iter()
            .map(|r| r.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A `--terms` formula that does not parse.
pub(crate) fn terms_error(formula: &str, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Option {
        option: format!("--terms \"{formula}\""),
        message: e.to_string(),
    }
}

/// The data of one response from the records.
pub fn response_data(
    study: &Study,
    response: &str,
    points: &[Point],
    records: &[Option<RunRecord>],
) -> ResponseData {
    let spec = study.response(response);
    ResponseData {
        response: response.to_string(),
        unit: spec.map_or(String::new(), |r| r.unit.clone()),
        factors: study.factors.clone(),
        runs: points.iter().map(|p| p.0.clone()).collect(),
        x: points.iter().map(|p| p.1.clone()).collect(),
        y: records
            .iter()
            .map(|r| match r {
                None => Err("not run yet".to_string()),
                Some(r) => r.result.value(response),
            })
            .collect(),
    }
}

/// The fit options of a response.
pub fn fit_options(study: &Study, response: &str, overrides: &FitOverrides) -> Result<FitOptions> {
    let spec = study
        .response(response)
        .ok_or_else(|| no_response(study, response))?;
    let terms: Vec<Term> = match &overrides.terms {
        Some(f) => crate::fit::terms::parse_formula(f, &study.factor_names())
            .map_err(|e| terms_error(f, e))?,
        None => spec.terms.clone(),
    };
    Ok(FitOptions {
        terms,
        select: study.fit.select && !overrides.no_select,
        alpha: study.fit.alpha,
        transform: spec.transform,
        bootstrap: study.fit.bootstrap.clone(),
        seed: study.seed,
        exclude: study
            .fit
            .exclude
            .iter()
            .filter(|e| e.response == response)
            .map(|e| (e.run.clone(), e.reason.clone()))
            .collect(),
    })
}

/// Fit every response (or the one asked for) and write models and tables.
pub fn fit_all(
    study: &Study,
    out: &Path,
    points: &[Point],
    records: &[Option<RunRecord>],
    overrides: &FitOverrides,
    obs: &dyn Observer,
) -> Result<Vec<(String, std::result::Result<FittedModel, String>)>> {
    let names: Vec<String> = match &overrides.response {
        Some(r) => {
            if study.response(r).is_none() {
                return Err(no_response(study, r));
            }
            vec![r.clone()]
        }
        None => study.responses.iter().map(|r| r.name.clone()).collect(),
    };
    let layout = crate::layout::OutputLayout::new(out);
    let mut out_rows = Vec::new();
    let mut results = Vec::new();
    for name in names {
        let data = response_data(study, &name, points, records);
        let opts = fit_options(study, &name, overrides)?;
        // A fit whose numbers are not finite is said, never written: the
        // commands that read a model would call it damaged.
        let fitted = fit_response(&data, &opts)
            .map_err(|e| e.to_string())
            .and_then(|m| {
                m.validate().map(|()| m).map_err(|(key, why)| {
                    format!("the fit gave an unusable model ({key}: {why}); no model is written")
                })
            });
        match fitted {
            Ok(m) => {
                m.save(&layout.model(&name)).map_err(|e| {
                    std::io::Error::new(e.kind(), format!("saving the model of {name}: {e}"))
                })?;
                write_model_tables(out, &m)?;
                let spec = study.response(&name).expect("response checked above");
                let labels: Vec<String> = study.factors.iter().map(|f| f.axis_label()).collect();
                // A chart that cannot be drawn is said, never allowed to
                // lose the fit (an intercept-only model has no Pareto bars).
                match crate::report::figures::write_model_charts(
                    out,
                    &m,
                    &spec.axis_label(),
                    &labels,
                    points,
                    study.fit.alpha,
                ) {
                    Ok(charts) => {
                        for (chart, why) in charts.not_drawn {
                            obs.event(Event::Warning(format!("{name}: {chart} not drawn: {why}")));
                        }
                    }
                    Err(e) => obs.event(Event::Warning(format!("{name}: charts not drawn: {e}"))),
                }
                out_rows.push(FitSummaryRow::from_model(&m));
                results.push((name, Ok(m)));
            }
            Err(e) => {
                out_rows.push(FitSummaryRow::failed(&name, &e));
                results.push((name, Err(e)));
            }
        }
    }
    write_fit_summary(out, &out_rows)?;
    Ok(results)
}

/// A short table of the fits, one line per response.
pub fn fits_table(fits: &[(String, std::result::Result<FittedModel, String>)]) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>5} {:>6} {:>8} {:>8} {:>8} {:>10}  dropped",
        "response", "runs", "terms", "R2", "R2 adj", "R2 pred", "RMSE"
    );
    for (name, r) in fits {
        let _ = match r {
            Ok(m) => writeln!(
                out,
                "{:<18} {:>5} {:>6} {:>8.4} {:>8.4} {:>8.4} {:>10.4e}  {}",
                name,
                m.n_runs,
                m.terms.len(),
                m.r2,
                m.r2_adj,
                m.r2_pred,
                m.rmse,
                m.dropped.len()
            ),
            Err(e) => writeln!(out, "{name:<18} not fitted: {e}"),
        };
    }
    out
}

/// Runs that failed, with their reasons (for the report).
pub fn failures(records: &[Option<RunRecord>]) -> BTreeMap<String, String> {
    records
        .iter()
        .flatten()
        .filter_map(|r| {
            r.result
                .failure
                .as_ref()
                .map(|f| (r.run.clone(), f.clone()))
        })
        .collect()
}
