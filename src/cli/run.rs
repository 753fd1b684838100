//! `repose run [STUDY]`: carry a study through every stage it has.

use std::path::PathBuf;

use anyhow::Result;

use crate::layout::OutputLayout;
use crate::pipeline::{self, RunOptions};

#[derive(clap::Args)]
pub struct RunArgs {
    /// The study file (TOML); the embedded default study if omitted.
    pub study: Option<PathBuf>,
    /// Output folder (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run failed points again.
    #[arg(long)]
    pub retry_failed: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Design and simulate only: store every run and write results.csv,
    /// without fitting (a campaign of reference runs, a trade-off table).
    #[arg(long)]
    pub simulate_only: bool,
}

pub fn run(args: RunArgs) -> Result<()> {
    let study = super::common::load_study(args.study.as_deref())?;
    let layout = OutputLayout::new(super::common::out_dir(&study, args.out.as_deref()));
    let t0 = std::time::Instant::now();
    crate::say!("study {} -> {}", study.name, layout.root().display());
    let opts = RunOptions {
        retry_failed: args.retry_failed,
        simulate_only: args.simulate_only,
    };
    let obs = super::observer::Console::new(args.quiet);
    let outcome = pipeline::run_study(&study, &layout, &opts, &obs)?;
    if let Some(report) = &outcome.report {
        crate::say!(
            "report: {} ({:.1} s)",
            report.display(),
            t0.elapsed().as_secs_f64()
        );
    }
    let verdict = outcome.verdict();
    let why = match &verdict {
        pipeline::Verdict::Done => return Ok(()),
        pipeline::Verdict::NothingFitted => "no response could be fitted".to_string(),
        pipeline::Verdict::NotCalibrated(e) => format!("not calibrated: {e}"),
        pipeline::Verdict::NotConfirmed(e) => format!("not confirmed: {e}"),
    };
    // Everything computed is saved; the code says which stage fell short.
    crate::say_err!(
        "repose run: {why} (exit code {}; the report says more)",
        verdict.exit_code()
    );
    crate::cli::say::exit(verdict.exit_code());
}
