//! `repose run-point STUDY --index I`: run one design point into the
//! results store (what each Slurm array task does). Exits non-zero when the
//! run fails, so the array script's retry loop tries again.

use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::pipeline;
use crate::slurm::point::{Outcome, run_point};
use crate::store::Store;

#[derive(clap::Args)]
pub struct RunPointArgs {
    /// The study file (TOML).
    pub study: PathBuf,
    /// Output folder (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The design point, 1-based (as in runs/point-NNNN.json).
    #[arg(long)]
    pub index: usize,
    /// Which attempt this is (recorded; set by the array script).
    #[arg(long, default_value_t = 1)]
    pub attempt: u32,
    /// Run the point again if its stored result is a failure.
    #[arg(long)]
    pub retry_failed: bool,
}

pub fn run(args: RunPointArgs) -> Result<()> {
    let study = super::common::load_study(Some(&args.study))?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    if args.index == 0 {
        bail!("--index counts from 1 (the point's number in runs/point-NNNN.json)");
    }
    let points = pipeline::design_points(&study)?;
    let store = Store::open(&out)?;
    let sim = pipeline::build_simulator(&study)?;
    let n = args.index;
    match run_point(
        &study,
        sim.as_ref(),
        &points,
        &store,
        n - 1,
        args.attempt,
        args.retry_failed,
    )? {
        Outcome::AlreadyDone => crate::say!(
            "point {n}: already done ({})",
            store.point_path(n - 1).display()
        ),
        Outcome::FailedBefore(why) => {
            crate::say!("point {n}: failed earlier ({why}); --retry-failed runs it again")
        }
        Outcome::Ran(rec) => match &rec.result.failure {
            None => crate::say!(
                "point {n} (run {}): done in {:.2} s: {}",
                rec.run,
                rec.result.wall_s,
                rec.result
                    .responses
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Some(why) => bail!("point {n} (run {}) failed: {why}", rec.run),
        },
    }
    Ok(())
}
