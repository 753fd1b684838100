//! One file per subcommand: its clap arguments and a `run` that calls the
//! library. `main.rs` only dispatches.

pub mod bench;
pub mod calibrate;
pub mod check;
pub mod common;
pub mod compare;
pub mod design;
pub mod fit;
pub mod learning;
pub mod measure;
pub mod observer;
pub mod picture;
pub mod plot;
pub mod predict;
pub mod run;
pub mod run_point;
pub mod say;
pub mod sim;
pub mod status;
pub mod submit;
pub mod tradeoff;
pub mod uncertainty;
