//! `repose submit STUDY`: a Slurm job array over the pending design points.

use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::pipeline;
use crate::slurm::script::{ArrayOptions, array_script, submit, write_script};
use crate::slurm::status::{PointState, states};
use crate::store::Store;

#[derive(clap::Args)]
pub struct SubmitArgs {
    /// The study file (TOML).
    pub study: PathBuf,
    /// Output folder, on a file system every node sees (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// At most this many tasks at once (`--array=…%N`).
    #[arg(long)]
    pub max_parallel: Option<usize>,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit of one task (Slurm format, e.g. 30:00 or 2-00:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per task.
    #[arg(long)]
    pub cpus: Option<usize>,
    /// Attempts after the first when a task fails.
    #[arg(long, default_value_t = 1)]
    pub retries: u32,
    /// Include points whose stored result is a failure.
    #[arg(long)]
    pub retry_failed: bool,
    /// Write array.sh and show the command, submit nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Wait until every task has ended (`sbatch --wait`).
    #[arg(long)]
    pub wait: bool,
}

pub fn run(args: SubmitArgs) -> Result<()> {
    let study = super::common::load_study(Some(&args.study))?;
    let out = super::common::out_dir(&study, args.out.as_deref());
    let points = pipeline::design_points(&study)?;
    // Fail here, not in every task, if the simulator is misconfigured; its
    // set-up fingerprint checks the stored records.
    let setup = pipeline::build_simulator(&study)?.setup_fingerprint();
    let store = Store::open(&out)?;
    pipeline::write_design_files(&study, &out, &points)?;
    let records = pipeline::load_records(&study, &points, &store, setup.as_deref())?;
    let st = states(&out, &records);
    let todo: Vec<usize> = st
        .iter()
        .enumerate()
        .filter(|(_, s)| match s {
            PointState::Pending => true,
            PointState::Failed(_) => args.retry_failed,
            _ => false,
        })
        .map(|(i, _)| i)
        .collect();
    let busy = st
        .iter()
        .filter(|s| matches!(s, PointState::Running(_) | PointState::Queued(_)))
        .count();
    let done = st.iter().filter(|s| **s == PointState::Done).count();
    if todo.is_empty() {
        crate::say!(
            "nothing to submit: {done} of {} points done, {busy} running or queued{}",
            points.len(),
            if args.retry_failed {
                ""
            } else {
                " (failed points are resubmitted with --retry-failed)"
            }
        );
        return Ok(());
    }
    let abs = |p: &std::path::Path| -> Result<PathBuf> {
        p.canonicalize()
            .with_context(|| format!("cannot resolve {}", p.display()))
    };
    let study_path = abs(&args.study)?;
    let out_abs = abs(&out)?;
    let exe = std::env::current_exe().context("cannot find the repose executable")?;
    // Without --time, each task's limit comes from the cost model: the
    // longest run to go, with a margin, for every attempt.
    let time = match &args.time {
        Some(t) => Some(t.clone()),
        None => {
            let sim = pipeline::build_simulator(&study)?;
            pipeline::cost::estimate(&study, sim.as_ref(), &points, &records).map(|c| {
                let t = pipeline::cost::slurm_time_limit(c.longest_pending_s, args.retries + 1);
                crate::say!(
                    "time limit per task: {t} ({}× the longest run expected, {}, for each of {} attempt(s); --time overrides)",
                    pipeline::cost::TIME_MARGIN,
                    pipeline::cost::duration(c.longest_pending_s),
                    args.retries + 1
                );
                t
            })
        }
    };
    let opts = ArrayOptions {
        max_parallel: args.max_parallel,
        partition: args.partition.clone(),
        time,
        cpus: args.cpus,
        retries: args.retries,
    };
    let text = array_script(
        &exe,
        &study_path,
        &out_abs,
        &format!("repose-{}", study.name),
        &todo,
        &opts,
    );
    let script = write_script(&out_abs, &text).map_err(anyhow::Error::msg)?;
    crate::say!(
        "{} pending of {} points ({done} done, {busy} running or queued); script {}",
        todo.len(),
        points.len(),
        script.display()
    );
    if args.dry_run {
        crate::say!("dry run: submit with `sbatch {}`", script.display());
        return Ok(());
    }
    let id = submit(&out_abs, &script).map_err(anyhow::Error::msg)?;
    crate::say!(
        "submitted job array {id}; `repose status {}` shows progress",
        args.study.display()
    );
    if args.wait {
        // `scontrol wait_job`-like: poll squeue until the job leaves it.
        crate::slurm::status::wait_for(&id);
        let records = pipeline::load_records(&study, &points, &store, setup.as_deref())?;
        let st = states(&out, &records);
        let done = st.iter().filter(|s| **s == PointState::Done).count();
        crate::say!("job {id} ended: {done} of {} points done", points.len());
    }
    Ok(())
}
