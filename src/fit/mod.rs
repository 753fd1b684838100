//! Response-surface fitting: terms, least squares, ANOVA, term selection,
//! bootstrap, diagnostics and transforms.

pub mod terms;

pub use terms::Term;
