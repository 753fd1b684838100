//! One file per subcommand: its clap arguments and a `run` that calls the
//! library. `main.rs` only dispatches.

pub mod bench;
pub mod sim;
