//! The `repose` command line: parse arguments, call the library, print.

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "repose",
    version,
    about = "Calibrate DEM simulations of powders against angle-of-repose tests"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one DEM simulation from a set-up file.
    Sim(repose::cli::sim::SimArgs),
    /// Time the DEM solver on the benchmark scenes.
    Bench(repose::cli::bench::BenchArgs),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Sim(a) => repose::cli::sim::run(a),
        Command::Bench(a) => repose::cli::bench::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
