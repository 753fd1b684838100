//! `repose fit STUDY`: refit the responses from stored results.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use crate::pipeline::{self, FitOverrides};
use crate::store::Store;

#[derive(clap::Args)]
pub struct FitArgs {
    /// The study file (TOML); the embedded default study if omitted.
    pub study: Option<PathBuf>,
    /// Output folder holding the runs (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fit only this response.
    #[arg(long)]
    pub response: Option<String>,
    /// Model terms, e.g. "mu_s + mu_r + mu_r:mu_s + mu_s^2".
    #[arg(long)]
    pub terms: Option<String>,
    /// Keep every term (no backward elimination).
    #[arg(long)]
    pub no_select: bool,
}

pub fn run(args: FitArgs) -> Result<()> {
    let study = super::common::load_study(args.study.as_deref())?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    let points = pipeline::design_points(&study)?;
    let store = Store::open(&out)?;
    let records = pipeline::stored_records(&study, &points, &store)?;
    if records.iter().all(Option::is_none) {
        bail!(
            "{} holds no finished runs of this study; run `repose run` first",
            out.display()
        );
    }
    let overrides = FitOverrides {
        response: args.response,
        terms: args.terms,
        no_select: args.no_select,
    };
    let obs = super::observer::Console::new(false);
    let fits = pipeline::fit_all(&study, &out, &points, &records, &overrides, &obs)?;
    crate::say_raw!("{}", pipeline::fits_table(&fits));
    crate::say!("models and tables written under {}", out.display());
    // The page embeds the charts: written again from report.md as it is.
    if let Some(page) = crate::report::html::refresh(&out)
        .with_context(|| format!("writing report.html under {}", out.display()))?
    {
        crate::say!("report written again as {}", page.display());
    }
    Ok(())
}
