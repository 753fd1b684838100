//! Small helpers shared across stages.

pub mod serde_nan;
