//! Where each design point stands: done, failed, running or pending.
//! Running comes from `squeue` for this output folder's jobs when Slurm is
//! there, else from the claims that `run-point` and `run` hold in the store.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use crate::sim::Status;
use crate::store::RunRecord;

#[derive(Clone, Debug, PartialEq)]
pub enum PointState {
    Done,
    Failed(String),
    /// Where: a Slurm job/task or a marker's host and pid.
    Running(String),
    /// Queued in Slurm (array task waiting).
    Queued(String),
    Pending,
}

/// Array tasks of the given jobs by point number (1-based) and Slurm state
/// (`RUNNING`, `PENDING`, ...). `None` when `squeue` is not available.
pub fn squeue_tasks(jobs: &[String]) -> Option<BTreeMap<usize, (String, String)>> {
    if jobs.is_empty() || !super::on_path("squeue") {
        return None;
    }
    let o = Command::new("squeue")
        .args(["-h", "-r", "-o", "%F %K %T", "-j", &jobs.join(",")])
        .output()
        .ok()?;
    // squeue exits non-zero when every listed job has left its memory.
    let text = String::from_utf8_lossy(&o.stdout);
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if let [job, tasks, state] = f[..] {
            for t in task_ids(tasks) {
                out.insert(t, (format!("{job}_{t}"), state.to_string()));
            }
        }
    }
    Some(out)
}

/// Task ids of squeue's `%K`: one id, or for tasks not yet started a
/// spec such as `3-5,8%2` (ranges, optional `:step`, the `%` cap).
pub fn task_ids(spec: &str) -> Vec<usize> {
    let spec = spec.split('%').next().unwrap_or("");
    let mut out = Vec::new();
    for part in spec.split(',') {
        let (range, step) = match part.split_once(':') {
            Some((r, s)) => (r, s.parse::<usize>().unwrap_or(1).max(1)),
            None => (part, 1),
        };
        match range.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                    out.extend((a..=b).step_by(step));
                }
            }
            None => out.extend(range.parse::<usize>().ok()),
        }
    }
    out
}

/// The jobs `repose submit` recorded for an output folder.
pub fn recorded_jobs(out: &Path) -> Vec<String> {
    std::fs::read_to_string(super::jobs_file(out))
        .map(|t| {
            t.lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .map(String::from)
                .collect()
        })
        .unwrap_or_default()
}

/// The state of every point.
pub fn states(out: &Path, records: &[Option<RunRecord>]) -> Vec<PointState> {
    let queue = squeue_tasks(&recorded_jobs(out));
    records
        .iter()
        .enumerate()
        .map(|(i, rec)| {
            let n = i + 1;
            // A point being (re)run counts as running even if an older
            // failed record exists.
            if let Some(q) = &queue
                && let Some((id, st)) = q.get(&n)
                && !matches!(rec, Some(r) if r.result.status == Status::Done)
            {
                return match st.as_str() {
                    "RUNNING" | "COMPLETING" | "CONFIGURING" => {
                        PointState::Running(format!("job {id}"))
                    }
                    "PENDING" | "REQUEUED" | "SUSPENDED" => {
                        PointState::Queued(format!("job {id} {}", st.to_lowercase()))
                    }
                    _ => state_of(out, i, rec),
                };
            }
            state_of(out, i, rec)
        })
        .collect()
}

fn state_of(out: &Path, i: usize, rec: &Option<RunRecord>) -> PointState {
    if !matches!(rec, Some(r) if r.result.status == Status::Done)
        && let Some(m) = crate::store::claim::read(out, i)
        && !m.is_stale()
    {
        return PointState::Running(format!(
            "{} pid {}{} attempt {}",
            m.host,
            m.pid,
            if m.job.is_empty() {
                String::new()
            } else {
                format!(" job {}", m.job)
            },
            m.attempt
        ));
    }
    match rec {
        Some(r) if r.result.status == Status::Done => PointState::Done,
        Some(r) => PointState::Failed(r.result.failure.clone().unwrap_or_else(|| "failed".into())),
        None => PointState::Pending,
    }
}

/// Block until job `id` has left the queue (all its tasks ended), polling
/// `squeue` every second.
pub fn wait_for(id: &str) {
    loop {
        let Some(q) = squeue_tasks(&[id.to_string()]) else {
            return;
        };
        if q.is_empty() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_secs(1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_task_specs() {
        assert_eq!(task_ids("4"), vec![4]);
        assert_eq!(task_ids("1-3,7%2"), vec![1, 2, 3, 7]);
        assert_eq!(task_ids("2-8:3"), vec![2, 5, 8]);
        assert!(task_ids("N/A").is_empty());
    }
}
