//! `repose status STUDY`: done, running, failed and pending design points.

use std::path::PathBuf;

use anyhow::Result;

use crate::pipeline;
use crate::slurm::status::{PointState, states};
use crate::store::Store;

#[derive(clap::Args)]
pub struct StatusArgs {
    /// The study file (TOML).
    pub study: PathBuf,
    /// Output folder (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// List every point, not only the unfinished ones.
    #[arg(long)]
    pub all: bool,
}

pub fn run(args: StatusArgs) -> Result<()> {
    let study = super::common::load_study(Some(&args.study))?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    let points = pipeline::design_points(&study)?;
    let store = Store::open(&out)?;
    // Built once: its fingerprint checks the records, and it prices the
    // rest (a simulator that cannot be built here checks and prices nothing).
    let sim = pipeline::build_simulator(&study).ok();
    let setup = sim.as_ref().and_then(|s| s.setup_fingerprint());
    let records = pipeline::load_records(&study, &points, &store, setup.as_deref())?;
    let st = states(&out, &records);
    let count = |f: fn(&PointState) -> bool| st.iter().filter(|s| f(s)).count();
    crate::say!(
        "{}: {} points: {} done, {} running, {} queued, {} failed, {} pending",
        study.name,
        points.len(),
        count(|s| matches!(s, PointState::Done)),
        count(|s| matches!(s, PointState::Running(_))),
        count(|s| matches!(s, PointState::Queued(_))),
        count(|s| matches!(s, PointState::Failed(_))),
        count(|s| matches!(s, PointState::Pending)),
    );
    for (i, s) in st.iter().enumerate() {
        let run = &points[i].0;
        let line = match s {
            PointState::Done if args.all => "done".to_string(),
            PointState::Done => continue,
            PointState::Running(w) => format!("running ({w})"),
            PointState::Queued(w) => format!("queued ({w})"),
            PointState::Failed(w) => {
                format!("failed: {}", w.lines().next().unwrap_or(""))
            }
            PointState::Pending => "pending".into(),
        };
        crate::say!("  point {:>4} (run {run}): {line}", i + 1);
    }
    if let Some(sim) = &sim
        && let Some(c) = pipeline::cost::estimate(&study, sim.as_ref(), &points, &records)
    {
        for l in c.lines() {
            crate::say!("{l}");
        }
    }
    Ok(())
}
