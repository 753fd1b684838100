//! `repose check STUDY`: validate a study file without running anything.

use std::path::PathBuf;

use anyhow::Result;

#[derive(clap::Args)]
pub struct CheckArgs {
    /// The study file (TOML).
    pub study: PathBuf,
}

pub fn run(args: CheckArgs) -> Result<()> {
    let study = super::common::load_study(Some(&args.study))?;
    let points = crate::pipeline::design_points(&study)?;
    let sim = crate::pipeline::build_simulator(&study)?;
    crate::pipeline::uncertainty::check(&study)?;
    println!(
        "{}: ok — {} factors, {} design points, {} responses; simulator: {}",
        study.display_name(),
        study.factors.len(),
        points.len(),
        study.responses.len(),
        sim.describe()
    );
    Ok(())
}
