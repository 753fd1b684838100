//! `repose calibrate [STUDY] [--out DIR] [--no-confirm]`: invert the saved
//! models against the study's targets and confirm with the simulator.

use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::pipeline;

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// The study file (TOML); the embedded default study if omitted.
    pub study: Option<PathBuf>,
    /// Output folder holding `models/` (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Do not run the simulator at the calibrated point.
    #[arg(long)]
    pub no_confirm: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    let study = super::common::load_study(args.study.as_deref())?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    if study.calibration.is_none() {
        bail!(
            "{} has no [calibration] section: add [[calibration.targets]] to calibrate",
            study.display_name()
        );
    }
    let models = super::common::load_models(&study, &out)?;
    // A simulator that cannot be built is a confirmation that cannot be
    // made, not a failed calibration.
    let sim = if args.no_confirm {
        None
    } else {
        match pipeline::build_simulator(&study) {
            Ok(s) => Some(s),
            Err(e) => {
                crate::say_err!("cannot confirm: {e:#}");
                None
            }
        }
    };
    let obs = super::observer::Console::new(args.quiet);
    let report = crate::pipeline::calibrate(&study, &models, sim.as_deref(), &out, &obs)?;
    crate::say_raw!("{}", report.summary());
    crate::say!(
        "calibration written under {} ({:.2} s)",
        crate::layout::OutputLayout::new(out)
            .calibration_dir()
            .display(),
        report.wall_s
    );
    Ok(())
}
