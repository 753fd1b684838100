//! The `repose` command line: parse arguments, call the library, print.

use clap::{Parser, Subcommand};
use repose::cli;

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
    /// Carry a study through every stage (the embedded default without STUDY).
    Run(cli::run::RunArgs),
    /// Validate a study file without running anything.
    Check(cli::check::CheckArgs),
    /// Refit the responses from stored results.
    Fit(cli::fit::FitArgs),
    /// Predict a response from a saved model.
    Predict(cli::predict::PredictArgs),
    /// Redraw the charts from stored results.
    Plot(cli::plot::PlotArgs),
    /// Invert the saved models against the study's targets and confirm.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Time the DEM solver on the benchmark scenes.
    Bench(repose::cli::bench::BenchArgs),
    /// Measure the speed-accuracy trade of the scene and of the surrogate.
    Tradeoff(repose::cli::tradeoff::TradeoffArgs),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Run(a) => cli::run::run(a),
        Command::Check(a) => cli::check::run(a),
        Command::Fit(a) => cli::fit::run(a),
        Command::Predict(a) => cli::predict::run(a),
        Command::Plot(a) => cli::plot::run(a),
        Command::Calibrate(a) => cli::calibrate::run(a),
        Command::Bench(a) => repose::cli::bench::run(a),
        Command::Tradeoff(a) => repose::cli::tradeoff::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
