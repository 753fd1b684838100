//! `repose design STUDY`: make the study's design and rate it.

use std::path::PathBuf;

use anyhow::Result;

use crate::design::DesignReport;
use crate::pipeline;

#[derive(clap::Args)]
pub struct DesignArgs {
    /// The study file (TOML); the embedded default study if omitted.
    pub study: Option<PathBuf>,
    /// Output folder (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One line: n, p, log det, D-efficiency, VIF, condition, space filling.
pub fn summary(r: &DesignReport) -> String {
    crate::design::summary_line(r)
}

pub fn run(args: DesignArgs) -> Result<()> {
    let study = super::common::load_study(args.study.as_deref())?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    let t0 = std::time::Instant::now();
    let points = pipeline::design_points(&study)?;
    let report = pipeline::write_design_files(&study, &out, &points)?;
    crate::say!("{}", summary(&report));
    let layout = crate::layout::OutputLayout::new(&out);
    crate::say!(
        "wrote {} and {} ({:.2} s)",
        layout.design_csv().display(),
        layout.design_report().display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
