//! What stops a calibration: the models it is given do not fit the study,
//! the inversion cannot run, or its files cannot be written.

/// Why [`super::calibrate`] could not give a report.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// A model was fitted on other factors than the study's.
    #[error(
        "the model of `{response}` was fitted on factors {have} but the study has {want}; refit with `repose fit`"
    )]
    ModelFactors {
        response: String,
        have: String,
        want: String,
    },
    /// A target response has no fitted model.
    #[error(
        "no fitted model of target response `{response}`; fit it first (`repose fit`), its fit may have failed"
    )]
    NoModel { response: String },
    /// The optimiser stopped with an error.
    #[error("the inversion failed: {0}")]
    Inversion(String),
    /// Every start of the inversion ended nowhere.
    #[error("the inversion found no minimum")]
    NoMinimum,
    /// A confirming run's record or the calibration's files could not be
    /// written (the message names the file).
    #[error(transparent)]
    Io(#[from] std::io::Error),
}
