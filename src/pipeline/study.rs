//! `run_study`: the one chain of a study's stages, design → simulate → fit
//! → charts → calibrate (and confirm) → uncertainty → report. Each stage
//! reads and writes the output folder, so a chain run again (or continued
//! on another machine) resumes where the last stopped; the observer hears
//! of every stage, and nothing is printed here.

use super::Result;

use super::{FitOverrides, SimulateOptions};
use crate::calibrate::CalibrationReport;
use crate::fit::FittedModel;
use crate::layout::OutputLayout;
use crate::observe::{Event, Observer};
use crate::report::markdown::Section;
use crate::store::{RunRecord, Store};
use crate::study::Study;

/// How far a study's chain goes.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Run failed points again.
    pub retry_failed: bool,
    /// Stop after the simulate stage (results.csv written, nothing fitted).
    pub simulate_only: bool,
}

/// What the chain produced.
pub struct StudyOutcome {
    pub records: Vec<Option<RunRecord>>,
    pub fits: Vec<(String, std::result::Result<FittedModel, String>)>,
    /// The calibration, or why it could not be made.
    pub calibration: Option<std::result::Result<CalibrationReport, String>>,
    /// The refinement's rounds, when the calibration refines.
    pub refinement: Option<super::Refinement>,
    /// Why the uncertainty stage could not run, if it could not.
    pub uncertainty_error: Option<String>,
    /// The report, when the chain went that far.
    pub report: Option<std::path::PathBuf>,
}

/// Whether the chain did what the study asked of it; `repose run` turns a
/// shortfall into its exit code (the book's list of exit codes).
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Every stage did its job.
    Done,
    /// No response could be fitted.
    NothingFitted,
    /// The calibration could not be made.
    NotCalibrated(String),
    /// The confirming runs missed the prediction, or none gave values.
    NotConfirmed(String),
}

impl Verdict {
    /// The process exit code of this verdict (1 is an error of input or
    /// I/O, 2 a wrong command line).
    pub fn exit_code(&self) -> i32 {
        match self {
            Verdict::Done => 0,
            Verdict::NothingFitted => 3,
            Verdict::NotCalibrated(_) => 4,
            Verdict::NotConfirmed(_) => 5,
        }
    }
}

impl StudyOutcome {
    /// What the chain achieved, judged stage by stage.
    pub fn verdict(&self) -> Verdict {
        use crate::calibrate::confirm::ConfirmStatus;
        if self.report.is_none() {
            return Verdict::Done; // simulate only: nothing else was asked
        }
        if !self.fits.is_empty() && self.fits.iter().all(|(_, f)| f.is_err()) {
            return Verdict::NothingFitted;
        }
        match &self.calibration {
            None => Verdict::Done,
            Some(Err(e)) => Verdict::NotCalibrated(e.clone()),
            // Targets out of the models' reach are an answer, not a failure
            // of the stage: the nearest point is calibrated, confirmed and
            // reported as unreachable (a warning, and the status in
            // calibration.json).
            Some(Ok(c)) => match c.confirmation.status {
                // Consistent but off target is an answer too: the models
                // describe the simulator at the point, which cannot do
                // better there; the grade is in the console, the report
                // and calibration.json.
                ConfirmStatus::Met | ConfirmStatus::OffTarget | ConfirmStatus::NotRun => {
                    Verdict::Done
                }
                ConfirmStatus::NotConfirmed => Verdict::NotConfirmed(
                    c.confirmation
                        .headline()
                        .trim_start_matches("not confirmed: ")
                        .to_string(),
                ),
                ConfirmStatus::CannotConfirm => Verdict::NotConfirmed(
                    c.confirmation
                        .reason
                        .clone()
                        .unwrap_or_else(|| "no confirming run gave values".into()),
                ),
            },
        }
    }
}

/// Carry `study` through every stage it has, into `layout`, with the
/// simulator the study names.
pub fn run_study(
    study: &Study,
    layout: &OutputLayout,
    opts: &RunOptions,
    obs: &dyn Observer,
) -> Result<StudyOutcome> {
    let sim = super::build_simulator(study)?;
    run_study_with(study, layout, sim.as_ref(), opts, obs)
}

/// [`run_study`] with a given simulator (a test's, or one built elsewhere).
pub fn run_study_with(
    study: &Study,
    layout: &OutputLayout,
    sim: &dyn crate::sim::Simulator,
    opts: &RunOptions,
    obs: &dyn Observer,
) -> Result<StudyOutcome> {
    let out = layout.root();
    let points = super::design_points(study)?;
    // A stage's settings refused before any run, not after hours of them.
    super::uncertainty::check(study)?;
    let store = Store::open(out)?;
    let design = super::write_design_files(study, out, &points)?;
    obs.event(Event::StageFinished {
        stage: "design".into(),
        summary: crate::design::summary_line(&design),
    });
    let sim_opts = SimulateOptions {
        retry_failed: opts.retry_failed,
    };
    let records = super::simulate(study, sim, &points, &store, &sim_opts, obs)?;
    let names = study.factor_names();
    let responses: Vec<String> = study.responses.iter().map(|r| r.name.clone()).collect();
    store.write_table(&names, &responses, &points, &records)?;
    let failed = super::failures(&records);
    obs.event(Event::StageFinished {
        stage: "simulated".into(),
        summary: format!(
            "{} points ({} failed) with {}",
            points.len(),
            failed.len(),
            sim.describe()
        ),
    });
    for (run, why) in &failed {
        obs.event(Event::Warning(format!("run {run} failed: {why}")));
    }
    if opts.simulate_only {
        obs.message(format!("results: {}", layout.results_csv().display()));
        return Ok(StudyOutcome {
            records,
            fits: Vec::new(),
            calibration: None,
            refinement: None,
            uncertainty_error: None,
            report: None,
        });
    }
    match crate::report::figures::write_time_series_chart(out, &points, &names, 8) {
        Ok(Some(p)) => obs.message(format!("time series: {}", p.display())),
        Ok(None) => {}
        Err(e) => obs.event(Event::Warning(format!("time series chart not drawn: {e}"))),
    }
    let fits = super::fit_all(study, out, &points, &records, &FitOverrides::default(), obs)?;
    obs.message(super::fits_table(&fits));
    let models: Vec<FittedModel> = fits
        .iter()
        .filter_map(|(_, f)| f.as_ref().ok())
        .cloned()
        .collect();
    let mut sections = Vec::new();
    let mut calibration = None;
    let mut refinement = None;
    let mut all_records = records.clone();
    if study.calibration.is_some() {
        // A calibration that cannot be made is reported, not allowed to
        // lose the report.
        let first = super::calibrate(study, &models, Some(sim), out, obs);
        let refined = match (
            first,
            study.calibration.as_ref().and_then(|c| c.refine.as_ref()),
        ) {
            (Ok(c), Some(spec)) => {
                let chain = super::refine::Chain {
                    study,
                    sim,
                    store: &store,
                    out,
                    obs,
                };
                super::refine_calibration(
                    &chain,
                    spec,
                    points.clone(),
                    records.clone(),
                    models.clone(),
                    c,
                )
                .map(|r| {
                    sections.push(super::refine::section(&r.history));
                    refinement = Some(r.history);
                    all_records = r.records;
                    r.calibration
                })
            }
            (other, _) => other,
        };
        match refined {
            Ok(c) => {
                obs.message(c.summary());
                sections.push(c.section());
                sections.extend(super::heap::section(study, &c, out, obs));
                if let Some(r) = study
                    .calibration
                    .as_ref()
                    .and_then(|s| s.reference.as_ref())
                {
                    let spent = crate::calibrate::reference::Spent::of(&all_records, &c);
                    sections.push(crate::calibrate::reference::section(r, &c, &spent));
                }
                calibration = Some(Ok(c));
            }
            Err(e) => {
                obs.event(Event::Warning(format!("calibration not done: {e:#}")));
                sections.push(Section {
                    title: "Calibration".into(),
                    body: format!("Not done: {e:#}"),
                });
                calibration = Some(Err(format!("{e:#}")));
            }
        }
    }
    let mut uncertainty_error = None;
    if study.uncertainty.is_some() {
        match super::uncertainty::run(study, &models, out) {
            Ok(Some((_, section))) => sections.push(section),
            Ok(None) => {}
            Err(e) => {
                obs.event(Event::Warning(format!("uncertainty not done: {e:#}")));
                sections.push(Section {
                    title: "Uncertainty".into(),
                    body: format!("Not done: {e:#}"),
                });
                uncertainty_error = Some(format!("{e:#}"));
            }
        }
    }
    let report = crate::report::markdown::write_report(
        &super::report_header(study),
        out,
        &sim.describe(),
        &all_records,
        &fits,
        &sections,
    )?;
    Ok(StudyOutcome {
        records: all_records,
        fits,
        calibration,
        refinement,
        uncertainty_error,
        report: Some(report),
    })
}
