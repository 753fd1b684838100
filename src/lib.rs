//! repose: calibrate discrete element (DEM) simulations of powders.
//!
//! The modules follow a study's data flow:
//! `study` (the file a user writes) → `design` (which runs) → `sim` (run them,
//! through `dem` + `scene` or a recorded table) → `store` (one file per run) →
//! `fit` (response surfaces) → `report` (tables and charts) → `calibrate`
//! (invert the surrogate and confirm) → `uncertainty` (propagate and rank).
//! `dem` knows nothing of studies; `fit` knows nothing of DEM.

pub mod calibrate;
pub mod cli;
pub mod dem;
pub mod design;
pub mod factor;
pub mod fit;
pub mod layout;
pub mod observe;
pub mod pipeline;
pub mod report;
pub mod scene;
pub mod sim;
pub mod slurm;
pub mod store;
pub mod study;
pub mod tradeoff;
pub mod uncertainty;
pub mod util;
