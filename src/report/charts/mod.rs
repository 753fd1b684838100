//! SVG charts of a study: Pareto graph of effects, adjusted response graph,
//! model diagnostics and simulation time series.
//!
//! Every chart takes a plain input struct defined here (the fitting layer
//! adapts its models into them), returns the SVG document as a `String` and
//! never touches the file system; [`write_svg`] stores one atomically. The
//! output depends only on the input (no clock, no hash-map order) and needs no
//! system fonts: text is written as SVG `<text>` elements for the viewer to
//! set in its own sans-serif face.

pub mod adjusted;
pub mod diagnostics;
pub mod heap;
pub mod learning;
pub mod pareto;
pub mod regions;
pub mod series;
pub mod style;
pub mod svg;

pub use adjusted::{
    AdjustedInput, AdjustedPanel, adjusted_response_graph, partial_residual_points,
};
pub use diagnostics::{
    DiagnosticsInput, FittedRun, OmittedRun, diagnostics_graph, normal_quantile_graph,
    normal_scores, predicted_vs_observed_graph, residuals_vs_fitted_graph,
};
pub use learning::{LearningInput, learning_graph};
pub use pareto::{EffectKind, ParetoInput, ParetoOrder, pareto_graph};
pub use regions::{RegionsInput, RoundRegions, regions_graph};
pub use series::{RunSeries, SeriesInput, mass_flow_per_window, time_series_graph};
pub use svg::write_svg;

use plotters::drawing::DrawingAreaErrorKind;

/// Why a chart could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// The input holds nothing to draw.
    #[error("{chart}: nothing to draw ({what})")]
    Empty { chart: &'static str, what: String },
    /// The input is inconsistent or holds a non-finite number where one is needed.
    #[error("{chart}: {what}")]
    Invalid { chart: &'static str, what: String },
    /// plotters refused to draw (should not happen with the SVG string backend).
    #[error("drawing the chart failed: {0}")]
    Draw(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for ChartError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        ChartError::Draw(e.to_string())
    }
}
