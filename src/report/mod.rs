//! What a study shows: tables (CSV and JSON), charts (SVG), `report.md` and the same as one page, `report.html`.

pub mod charts;
pub mod compare;
pub mod figures;
pub mod heap_figure;
pub mod html;
pub mod markdown;
pub mod tables;
