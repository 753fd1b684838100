//! The angle-of-repose scene on top of the DEM solver.

pub mod measure;
