//! The angle-of-repose scene on top of the DEM solver.

pub mod measure;
pub mod params;
pub mod settings;
