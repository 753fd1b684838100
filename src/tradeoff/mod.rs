//! The speed–accuracy trade: how much each cheapening of the
//! angle-of-repose scene (less powder, coarser grains, softer particles, a
//! longer step, a looser rest criterion, a denser pour) costs in accuracy,
//! measured against the laboratory-scale reference at several points of
//! the factor space with several seeds; and the surrogate's own trade
//! (prediction error against the number of runs, by design method).
//!
//! - [`plan`]: the settings, points and seeds, as a study's design table;
//! - [`summary`]: errors per point, the reference's spread, cost, frontier
//!   and the two chosen scenes;
//! - [`output`]: table files, the frontier chart and preset files;
//! - [`surrogate`]: the design-size trade on the published data;
//! - [`dem_surrogate`]: the same trade on real designs run through the DEM
//!   scene, judged on an independent test set;
//! - [`surrogate_chart`]: their chart and table.
//!
//! `repose tradeoff` (src/cli/tradeoff.rs) drives it.

pub mod dem_surrogate;
mod error;
pub mod output;
pub mod plan;
pub mod summary;
pub mod surrogate;
pub mod surrogate_chart;

pub use error::TradeoffError;
