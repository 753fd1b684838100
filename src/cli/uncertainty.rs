//! `repose uncertainty [STUDY]`: propagate input uncertainty through the
//! saved models and rank the factors (Sobol indices).

use std::path::PathBuf;

use anyhow::{Result, bail};

#[derive(clap::Args)]
pub struct UncertaintyArgs {
    /// The study file (TOML); the embedded default study if omitted.
    pub study: Option<PathBuf>,
    /// Output folder holding models/ (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(args: UncertaintyArgs) -> Result<()> {
    let study = super::common::load_study(args.study.as_deref())?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    if study.uncertainty.is_none() {
        bail!(
            "{} has no [uncertainty] section; add one, e.g.\n[uncertainty]\ninputs = {{ {} = {{ kind = \"normal\", mean = ..., sd = ... }} }}",
            study.display_name(),
            study.factors[0].name
        );
    }
    let models = super::common::load_models(&study, &out)?;
    let t0 = std::time::Instant::now();
    if let Some((_, section)) = crate::pipeline::uncertainty::run(&study, &models, &out)? {
        crate::say!("{}", section.body);
    }
    crate::say!(
        "uncertainty written under {} ({:.1} s)",
        crate::layout::OutputLayout::new(&out)
            .uncertainty_dir()
            .display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
