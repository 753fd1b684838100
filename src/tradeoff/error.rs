//! What stops a step of the speed–accuracy trade.

/// Why a trade's table, chart or preset could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TradeoffError {
    /// A file could not be read or written (names it).
    #[error("{path}: {message}")]
    File { path: String, message: String },
    /// A chart could not be drawn.
    #[error("{chart} chart: {message}")]
    Chart {
        chart: &'static str,
        message: String,
    },
    /// A setting's knobs do not make a valid scene (the scene's message).
    #[error("scene: {0}")]
    Scene(String),
    /// The plan's table changed other than by appending rows, or lacks
    /// what a summary needs.
    #[error("{0}")]
    Plan(String),
    /// A design of the surrogate trade could not be made.
    #[error(transparent)]
    Design(#[from] crate::design::DesignError),
}
