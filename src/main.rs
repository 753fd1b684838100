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
    /// Make the study's design and report its efficiency.
    Design(cli::design::DesignArgs),
    /// Validate a study file without running anything.
    Check(cli::check::CheckArgs),
    /// Refit the responses from stored results.
    Fit(cli::fit::FitArgs),
    /// Predict a response from a saved model.
    Predict(cli::predict::PredictArgs),
    /// Redraw the charts from stored results.
    Plot(cli::plot::PlotArgs),
    /// Propagate input uncertainty through the saved models; Sobol indices.
    Uncertainty(cli::uncertainty::UncertaintyArgs),
    /// Invert the saved models against the study's targets and confirm.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Run one DEM simulation from a set-up file.
    Sim(cli::sim::SimArgs),
    /// Time the DEM solver on the benchmark scenes.
    Bench(cli::bench::BenchArgs),
    /// Submit the pending design points as a Slurm job array.
    Submit(cli::submit::SubmitArgs),
    /// Show done, running, failed and pending design points.
    Status(cli::status::StatusArgs),
    /// Run one design point into the results store (a Slurm array task).
    RunPoint(cli::run_point::RunPointArgs),
    /// Measure the speed-accuracy trade of the scene and of the surrogate.
    Tradeoff(cli::tradeoff::TradeoffArgs),
    /// Compare two campaigns of the same points (e.g. repose and LIGGGHTS).
    Compare(cli::compare::CompareArgs),
    /// Measure a DEM study's stored runs again from the end states they kept.
    Measure(cli::measure::MeasureArgs),
    /// Draw a stored run's settled heap as SVG (side and top views).
    Picture(cli::picture::PictureArgs),
    /// Runs to a calibrated answer: one-shot designs against adaptive
    /// refinement, on a replay study's table.
    LearningCurve(cli::learning::LearningArgs),
}

fn main() {
    // SIGPIPE stays ignored (Rust's default): a write into a closed pipe
    // (`repose run | head -1`) is an error that cli::say notes and the
    // command outlives, so a campaign is not killed halfway by its reader.
    // SIGINT and SIGTERM end the running programs and keep every record.
    repose::util::interrupt::install(repose::sim::external::process::kill_group, |line| {
        repose::cli::say::err(format_args!("{line}"))
    });
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => cli::run::run(a),
        Command::Check(a) => cli::check::run(a),
        Command::Design(a) => cli::design::run(a),
        Command::Fit(a) => cli::fit::run(a),
        Command::Predict(a) => cli::predict::run(a),
        Command::Plot(a) => cli::plot::run(a),
        Command::Calibrate(a) => cli::calibrate::run(a),
        Command::Uncertainty(a) => cli::uncertainty::run(a),
        Command::Sim(a) => cli::sim::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Submit(a) => cli::submit::run(a),
        Command::Status(a) => cli::status::run(a),
        Command::RunPoint(a) => cli::run_point::run(a),
        Command::Tradeoff(a) => cli::tradeoff::run(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::Measure(a) => cli::measure::run(a),
        Command::Picture(a) => cli::picture::run(a),
        Command::LearningCurve(a) => cli::learning::run(a),
    };
    let code = match result {
        Ok(()) => 0,
        Err(e) => {
            repose::say_err!("error: {e:#}");
            1
        }
    };
    repose::cli::say::exit(code);
}
