//! `repose plot [STUDY]`: redraw the charts from stored models and runs.

use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::fit::FittedModel;
use crate::pipeline;

#[derive(clap::Args)]
pub struct PlotArgs {
    /// The study file (TOML); the embedded default study if omitted.
    pub study: Option<PathBuf>,
    /// Output folder holding models/ (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: PlotArgs) -> Result<()> {
    let study = super::common::load_study(args.study.as_deref())?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    let points = pipeline::design_points(&study)?;
    let labels: Vec<String> = study.factors.iter().map(|f| f.axis_label()).collect();
    let layout = crate::layout::OutputLayout::new(&out);
    let mut n = 0;
    for r in &study.responses {
        let path = layout.model(&r.name);
        if !path.exists() {
            crate::say!(
                "{}: no model at {} (run `repose fit` first)",
                r.name,
                path.display()
            );
            continue;
        }
        let m = FittedModel::load(&path).map_err(anyhow::Error::msg)?;
        let files = crate::report::figures::write_model_charts(
            &out,
            &m,
            &r.axis_label(),
            &labels,
            &points,
            study.fit.alpha,
        )
        .with_context(|| format!("drawing the charts of {}", r.name))?;
        for (chart, why) in &files.not_drawn {
            crate::say!("{}: {chart} not drawn: {why}", r.name);
        }
        n += files.written.len();
    }
    if let Ok(Some(_)) =
        crate::report::figures::write_time_series_chart(&out, &points, &study.factor_names(), 8)
    {
        n += 1;
    }
    crate::say!("{n} charts written under {}", layout.charts_dir().display());
    // The page embeds the charts: written again from report.md as it is.
    if let Some(page) = crate::report::html::refresh(&out)
        .with_context(|| format!("writing report.html under {}", out.display()))?
    {
        crate::say!("report written again as {}", page.display());
    }
    Ok(())
}
