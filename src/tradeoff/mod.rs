//! The speed–accuracy trade (issue 8): how much each cheapening of the
//! angle-of-repose scene (coarser grains, softer particles, a larger step,
//! less powder, a looser rest criterion) costs in accuracy, measured against
//! a reference setting with several packing seeds; and the surrogate's own
//! trade (prediction error against the number of runs, by design method).
//!
//! - [`study`]: the settings and their runs;
//! - [`summary`]: errors, noise floor, cost, frontier and the presets;
//! - [`output`]: table files, the frontier chart and preset files;
//! - [`surrogate`]: the design-size trade on the published data;
//! - [`dem_surrogate`]: the same trade on real designs run through the DEM
//!   scene, judged on an independent test set;
//! - [`surrogate_chart`]: their chart and table.
//!
//! `repose tradeoff` (src/cli/tradeoff.rs) drives it.

pub mod dem_surrogate;
pub mod output;
pub mod study;
pub mod summary;
pub mod surrogate;
pub mod surrogate_chart;
