//! The simulate stage: run every design point that has no stored record,
//! save each the moment it finishes, and share the work point by point with
//! any other process on the same store.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use super::{PipelineError, Result};

use super::{Point, PointRequests, SimulateOptions};
use crate::observe::{Event, Observer};
use crate::sim::Simulator;
use crate::store::claim::{self, Taken};
use crate::store::{RunRecord, Store};
use crate::study::Study;

/// Stored records of the points, in design order (None: not run yet).
/// A stored record for a different point is an error: the design changed
/// under a half-finished campaign. So is one made under another simulator
/// set-up than `setup` (the scene or the program changed).
pub fn load_records(
    study: &Study,
    points: &[Point],
    store: &Store,
    setup: Option<&str>,
) -> Result<Vec<Option<RunRecord>>> {
    let names = study.factor_names();
    points
        .iter()
        .enumerate()
        .map(|(i, (_, x))| {
            let rec = store.load(i)?;
            if let Some(r) = &rec
                && !Store::matches(r, &names, x)
            {
                return Err(PipelineError::DesignChanged {
                    path: store.point_path(i).display().to_string(),
                    point: i + 1,
                    values: x.clone(),
                });
            }
            if let Some(r) = &rec {
                store.check_setup(i, r, setup)?;
            }
            Ok(rec)
        })
        .collect()
}

/// Confirming runs a study may have: a refinement round keeps its
/// confirming runs as data, at design indices but with their own seeds.
const MAX_CONFIRMING_SEEDS: usize = 256;

/// Each stored run of a stochastic simulator was made with a seed of this
/// study: its point's, or a confirming run's that a refinement round kept
/// (the seed is part of what a record stands for: a study whose seed
/// changed would otherwise report the new seed over the old runs).
/// Deterministic simulators (a replay) ignore the seed.
fn check_seeds(study: &Study, records: &[Option<RunRecord>], store: &Store) -> Result<()> {
    let confirming = |seed: u64| {
        (0..MAX_CONFIRMING_SEEDS).any(|k| {
            seed == super::run_seed(study.seed, crate::calibrate::confirm::CONFIRM_INDEX + k)
        })
    };
    for (i, rec) in records.iter().enumerate() {
        if let Some(r) = rec {
            let expected = super::run_seed(study.seed, i);
            if r.seed != expected && !confirming(r.seed) {
                return Err(PipelineError::SeedChanged {
                    path: store.point_path(i).display().to_string(),
                    point: i + 1,
                    stored: r.seed,
                    expected,
                });
            }
        }
    }
    Ok(())
}

/// What became of one pending point.
enum Outcome {
    /// Its record, run here or by another process while this one waited.
    Record(Box<RunRecord>),
    /// Another process holds its claim (first pass only).
    Busy,
}

/// Run every point that has no stored result; each is saved the moment it
/// finishes. Returns the records of all points.
///
/// Each point is claimed in the store before it runs ([`claim`]), so two
/// processes on one store split the points between them and none runs
/// twice. A point another process holds is waited for after this process's
/// own: once its holder lets go, its record is read from the store, or, if
/// the holder died without one, the point is run here.
pub fn simulate(
    study: &Study,
    sim: &dyn Simulator,
    points: &[Point],
    store: &Store,
    opts: &SimulateOptions,
    obs: &dyn Observer,
) -> Result<Vec<Option<RunRecord>>> {
    let setup = sim.setup_fingerprint();
    let mut records = load_records(study, points, store, setup.as_deref())?;
    if sim.stochastic() {
        check_seeds(study, &records, store)?;
    }
    let pending: Vec<usize> = (0..points.len())
        .filter(|&i| match &records[i] {
            None => true,
            Some(r) => opts.retry_failed && r.result.failure.is_some(),
        })
        .collect();
    if pending.is_empty() {
        return Ok(records);
    }
    let requests = PointRequests::new(study);
    let names = requests.factor_names();
    obs.event(Event::StageStarted {
        stage: "simulate".into(),
        total: Some(pending.len() as u64),
    });
    let finished = AtomicU64::new(0);
    let errors = Mutex::new(Vec::new());
    let error = |msg: String| errors.lock().expect("no poisoned lock").push(msg);
    let at_start = &records;
    let attempt = |i: usize, wait: bool| -> Option<Outcome> {
        let (run, x) = &points[i];
        let path = store.claim_path(i);
        let taken = if wait {
            claim::wait_claim(&path, 1).map(Taken::Mine)
        } else {
            claim::try_claim(&path, 1)
        };
        let _claim = match taken {
            Ok(Taken::Mine(c)) => c,
            Ok(Taken::Busy(_)) => return Some(Outcome::Busy),
            Err(e) => {
                error(format!("point {}: cannot claim: {e}", i + 1));
                return None;
            }
        };
        // Another process may have run it since the store was read.
        let now = match store.load(i) {
            Ok(r) => r,
            Err(e) => {
                error(e.to_string());
                return None;
            }
        };
        let (rec, by) = match now {
            Some(r)
                if !same_record(&r, at_start[i].as_ref())
                    && Store::matches(&r, names, x)
                    && Store::same_setup(&r, setup.as_deref()) =>
            {
                (r, " by another process")
            }
            _ => {
                let work = store.run_dir(i);
                let req = requests.request(i, &points[i], &work);
                let rec = crate::store::run_point(sim, &req);
                if let Err(e) = store.save(&rec) {
                    error(format!("point {}: cannot save: {e}", i + 1));
                }
                (rec, "")
            }
        };
        let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
        obs.event(Event::Progress {
            stage: "simulate".into(),
            done,
            note: match &rec.result.failure {
                None => format!("run {run} done{by} in {:.1} s", rec.result.wall_s),
                Some(f) => format!("run {run} failed{by}: {f}"),
            },
        });
        Some(Outcome::Record(Box::new(rec)))
    };
    let workers = if sim.parallel_runs() {
        rayon::current_num_threads().clamp(1, pending.len())
    } else {
        1
    };
    let mut done = run_all(&pending, workers, |i| attempt(i, false));
    let busy: Vec<usize> = done
        .iter()
        .filter(|(_, o)| matches!(o, Some(Outcome::Busy)))
        .map(|(i, _)| *i)
        .collect();
    if !busy.is_empty() {
        obs.message(format!(
            "{} point(s) are being run by another process on this store; waiting for them",
            busy.len()
        ));
        done.extend(run_all(&busy, workers, |i| attempt(i, true)));
    }
    obs.event(Event::StageFinished {
        stage: "simulate".into(),
        summary: format!("{} runs made", pending.len()),
    });
    let errors = errors.into_inner().expect("no poisoned lock");
    if !errors.is_empty() {
        return Err(PipelineError::Unsaved(errors));
    }
    for (i, o) in done {
        if let Some(Outcome::Record(r)) = o {
            records[i] = Some(*r);
        }
    }
    Ok(records)
}

/// Is `now` the record `before` was? Compared as stored text: a NaN inside
/// a record is not equal to itself as a number.
fn same_record(now: &RunRecord, before: Option<&RunRecord>) -> bool {
    before.is_some_and(|b| serde_json::to_string(now).ok() == serde_json::to_string(b).ok())
}

/// `f` on every index, `workers` at a time, in any order.
///
/// Parallel runs go on plain threads pulling from a shared counter, one run
/// per thread at a time: a simulator that uses a rayon pool of its own
/// inside a run must not be called from a rayon worker, which would start
/// further runs while it waits and interleave them all.
fn run_all<T: Send>(
    indices: &[usize],
    workers: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<(usize, T)> {
    let next = AtomicUsize::new(0);
    let out = Mutex::new(Vec::with_capacity(indices.len()));
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                while let Some(&i) = indices.get(next.fetch_add(1, Ordering::SeqCst)) {
                    let r = f(i);
                    out.lock().expect("no poisoned lock").push((i, r));
                }
            });
        }
    });
    out.into_inner().expect("no poisoned lock")
}

#[cfg(test)]
mod tests {
    use super::run_all;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::Duration;

    #[test]
    fn no_more_than_the_workers_run_at_once_and_every_index_runs_once() {
        let (now, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let indices: Vec<usize> = (0..7).collect();
        let mut out = run_all(&indices, 2, |i| {
            let n = now.fetch_add(1, Ordering::SeqCst) + 1;
            most.fetch_max(n, Ordering::SeqCst);
            std::thread::sleep(Duration::from_millis(20));
            now.fetch_sub(1, Ordering::SeqCst);
            i * 10
        });
        out.sort();
        assert_eq!(out, (0..7).map(|i| (i, i * 10)).collect::<Vec<_>>());
        let most = most.load(Ordering::SeqCst);
        assert!(
            (1..=2).contains(&most),
            "{most} runs at once on two workers"
        );
    }
}
