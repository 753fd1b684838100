//! The study file: schema, loading, validation with located errors.

pub mod factor;

pub use factor::{Factor, Scale};
