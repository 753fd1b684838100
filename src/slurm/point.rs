//! Run exactly one design point into the shared store (what one array task
//! does). A point with a stored success is left alone; a stored failure is
//! run again only when asked.

use anyhow::{Result, bail};

use crate::pipeline::{self, Point};
use crate::sim::{Simulator, Status};
use crate::store::{RunRecord, Store};
use crate::study::Study;

/// What `run_point` did.
#[derive(Debug)]
pub enum Outcome {
    /// Stored before: nothing done.
    AlreadyDone,
    /// Stored as failed before and not asked to retry: nothing done.
    FailedBefore(String),
    /// Ran now.
    Ran(Box<RunRecord>),
}

/// Run point `index` (0-based) unless it is stored; hold its marker while
/// running. `attempt` is recorded in the marker and the record's notes.
pub fn run_point(
    study: &Study,
    sim: &dyn Simulator,
    points: &[Point],
    store: &Store,
    index: usize,
    attempt: u32,
    retry_failed: bool,
) -> Result<Outcome> {
    let requests = pipeline::PointRequests::new(study);
    let names = requests.factor_names();
    let Some((_, x)) = points.get(index) else {
        bail!(
            "--index {} is outside the design: it has points 1 to {}",
            index + 1,
            points.len()
        );
    };
    let setup = sim.setup_fingerprint();
    let check = |rec: Option<RunRecord>| -> Result<Option<RunRecord>> {
        if let Some(r) = &rec
            && !Store::matches(r, names, x)
        {
            bail!(
                "{} holds a run at other factor values than design point {}: the design has changed; use another --out folder",
                store.point_path(index).display(),
                index + 1
            );
        }
        if let Some(r) = &rec {
            store.check_setup(index, r, setup.as_deref())?;
        }
        Ok(rec)
    };
    let stored = check(store.load(index)?)?;
    match &stored {
        Some(r) if r.result.status == Status::Done => return Ok(Outcome::AlreadyDone),
        Some(r) if !retry_failed => {
            return Ok(Outcome::FailedBefore(
                r.result.failure.clone().unwrap_or_default(),
            ));
        }
        _ => {}
    }
    let _held = match crate::store::claim::try_claim(&store.claim_path(index), attempt)? {
        crate::store::claim::Taken::Mine(c) => c,
        crate::store::claim::Taken::Busy(who) => bail!(
            "point {} is already running on {}; its claim is {}",
            index + 1,
            who.map_or("another process".into(), |m| m.who()),
            store.claim_path(index).display()
        ),
    };
    // Another task may have finished it between the check and the marker.
    if let Some(r) = check(store.load(index)?)?
        && r.result.status == Status::Done
    {
        return Ok(Outcome::AlreadyDone);
    }
    let work = store.work_dir(index);
    let req = requests.request(index, &points[index], &work);
    let mut rec = crate::store::run_point(sim, &req);
    if attempt > 1 {
        rec.result.notes.push(format!("attempt {attempt}"));
    }
    store.save(&rec)?;
    Ok(Outcome::Ran(Box::new(rec)))
}
