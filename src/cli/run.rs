//! `repose run [STUDY]`: carry a study through every stage it has.

use std::path::PathBuf;

use anyhow::Result;

use crate::pipeline::{self, FitOverrides, SimulateOptions};
use crate::store::Store;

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
    let out = super::common::out_dir(&study, args.out.as_deref());
    let t0 = std::time::Instant::now();
    println!("study {} -> {}", study.name, out.display());
    let points = pipeline::design_points(&study)?;
    let store = Store::open(&out)?;
    let design_report = pipeline::write_design_files(&study, &out, &points)?;
    println!("design: {}", super::design::summary(&design_report));
    let sim = pipeline::build_simulator(&study)?;
    let opts = SimulateOptions {
        retry_failed: args.retry_failed,
        quiet: args.quiet,
    };
    let records = pipeline::simulate(&study, sim.as_ref(), &points, &store, &opts)?;
    let names = study.factor_names();
    let responses: Vec<String> = study.responses.iter().map(|r| r.name.clone()).collect();
    store.write_table(&names, &responses, &points, &records)?;
    let failed = pipeline::failures(&records);
    println!(
        "simulated: {} points ({} failed) with {}",
        points.len(),
        failed.len(),
        sim.describe()
    );
    for (run, why) in &failed {
        println!("  run {run} failed: {why}");
    }
    if args.simulate_only {
        println!(
            "results: {} ({:.1} s)",
            out.join("results.csv").display(),
            t0.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    match crate::report::figures::write_time_series_chart(&out, &points, &names, 8) {
        Ok(Some(p)) => println!("time series: {}", p.display()),
        Ok(None) => {}
        Err(e) => println!("time series chart not drawn: {e}"),
    }
    let fits = pipeline::fit_all(&study, &out, &points, &records, &FitOverrides::default())?;
    pipeline::print_fits(&fits);
    let mut sections = Vec::new();
    if study.calibration.is_some() {
        let models: Vec<_> = fits
            .iter()
            .filter_map(|(_, f)| f.as_ref().ok())
            .cloned()
            .collect();
        // A calibration that cannot be made is reported, not allowed to lose the report.
        sections.push(
            match crate::calibrate::calibrate(&study, &models, Some(sim.as_ref()), &out, args.quiet)
            {
                Ok(c) => {
                    c.print();
                    c.section()
                }
                Err(e) => {
                    println!("calibration not done: {e:#}");
                    crate::report::markdown::Section {
                        title: "Calibration".into(),
                        body: format!("Not done: {e:#}"),
                    }
                }
            },
        );
    }
    if study.uncertainty.is_some() {
        let models: Vec<_> = fits
            .iter()
            .filter_map(|(_, f)| f.as_ref().ok())
            .cloned()
            .collect();
        match crate::pipeline::uncertainty::run(&study, &models, &out) {
            Ok(Some((_, section))) => sections.push(section),
            Ok(None) => {}
            Err(e) => {
                println!("uncertainty not done: {e:#}");
                sections.push(crate::report::markdown::Section {
                    title: "Uncertainty".into(),
                    body: format!("Not done: {e:#}"),
                });
            }
        }
    }
    let report = crate::report::markdown::write_report(
        &study,
        &out,
        &sim.describe(),
        &records,
        &fits,
        &sections,
    )?;
    println!(
        "report: {} ({:.1} s)",
        report.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
