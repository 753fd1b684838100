//! What a study shows: tables (CSV and JSON), charts (SVG) and `report.md`.

pub mod charts;
pub mod compare;
pub mod figures;
pub mod markdown;
pub mod tables;
