//! What stops a stage of the pipeline. The layers below keep their own
//! error types and are carried whole; what the pipeline itself finds wrong
//! (a study that lacks what a stage needs, an option that does not fit the
//! study, a design that changed under a store) says so and how to fix it.

use crate::calibrate::CalibrateError;
use crate::design::DesignError;
use crate::report::charts::ChartError;
use crate::store::StoreError;
use crate::study::StudyError;
use crate::uncertainty::UncertaintyError;

/// Why a stage of the pipeline stopped.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The study file itself is wrong (names the file, the line and the fix).
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A section of the study that only a stage can check (the design, the
    /// simulator) cannot be used as written.
    #[error("{study}: [{section}] {message}")]
    Section {
        study: String,
        section: &'static str,
        message: String,
    },
    /// A file the study refers to cannot be read (the message names it).
    #[error("{0}")]
    Referenced(String),
    /// The study has no `[calibration]`, and the stage needs one.
    #[error("{study} has no [calibration] section: add targets (and fixed factors) to calibrate")]
    NoCalibration { study: String },
    /// A response is asked for that the study does not have.
    #[error("the study has no response `{response}`; its responses are {known}")]
    NoResponse { response: String, known: String },
    /// A command-line option does not fit the study.
    #[error("{option}: {message}")]
    Option { option: String, message: String },
    /// A stored run was made at other factor values than its design point.
    #[error(
        "{path} holds a run at other factor values than design point {point} ({values:?}): the design has changed since it was run; use another --out folder or move the old results aside"
    )]
    DesignChanged {
        path: String,
        point: usize,
        values: Vec<f64>,
    },
    /// A stored run was made under another study seed than this study gives
    /// its point: reusing it would mix two seeds' runs under the new one.
    #[error(
        "{path} holds point {point} run with seed {stored}, but this study gives it seed {expected}: the study's [study] seed has changed since it was run; put the seed back, or use another --out folder to run the design under the new seed"
    )]
    SeedChanged {
        path: String,
        point: usize,
        stored: u64,
        expected: u64,
    },
    /// A row of a file the pipeline wrote earlier cannot be read back.
    #[error("{path} line {line}: {message}")]
    Row {
        path: String,
        line: usize,
        message: String,
    },
    /// A response could not be fitted where the stage needs its model.
    #[error("{response}: {message}")]
    Fit { response: String, message: String },
    /// Runs finished but their records could not be written (one line each).
    #[error("results could not be saved:\n{}", .0.join("\n"))]
    Unsaved(Vec<String>),
    /// The uncertainty stage's settings or inputs are wrong (the inner
    /// errors are in the message, not chained as a source, so that the
    /// command line does not print them twice).
    #[error("{study}: [uncertainty] {inner}")]
    Uncertainty {
        study: String,
        inner: UncertaintyError,
    },
    /// The adaptive learning curve's start cannot be fitted and inverted.
    #[error(
        "the adaptive start of {runs} runs cannot be fitted and inverted; raise --start: {inner}"
    )]
    Start {
        runs: usize,
        inner: Box<PipelineError>,
    },
    #[error(transparent)]
    Design(#[from] DesignError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Calibrate(#[from] CalibrateError),
    #[error(transparent)]
    Chart(#[from] ChartError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error(transparent)]
    Csv(#[from] csv::Error),
}

/// What a stage of the pipeline returns.
pub type Result<T, E = PipelineError> = std::result::Result<T, E>;
