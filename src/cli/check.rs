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
    crate::say!(
        "{}: ok — {} factors, {} design points, {} responses; simulator: {}",
        study.display_name(),
        study.factors.len(),
        points.len(),
        study.responses.len(),
        sim.describe()
    );
    if study.scene.is_none()
        && matches!(&study.simulator, crate::study::SimulatorSpec::Other { kind, .. } if kind == "dem")
    {
        crate::say!(
            "note: the study has no [scene]: it runs the built-in default scene (5 g of powder at 690 µm); give [scene] preset = \"...\" to choose one"
        );
    }
    let nothing_stored = vec![None; points.len()];
    if let Some(c) = crate::pipeline::cost::estimate(&study, sim.as_ref(), &points, &nothing_stored)
    {
        for l in c.lines() {
            crate::say!("{l}");
        }
    }
    Ok(())
}
