//! Run exactly one design point into the shared store (what one array task
//! does). A point with a stored success is left alone; a stored failure is
//! run again only when asked.

use super::SlurmError;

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
) -> Result<Outcome, SlurmError> {
    let requests = pipeline::PointRequests::new(study);
    let names = requests.factor_names();
    let Some((_, x)) = points.get(index) else {
        return Err(SlurmError::OutsideDesign {
            index: index + 1,
            points: points.len(),
        });
    };
    let setup = sim.setup_fingerprint();
    let check = |rec: Option<RunRecord>| -> Result<Option<RunRecord>, SlurmError> {
        if let Some(r) = &rec
            && !Store::matches(r, names, x)
        {
            return Err(SlurmError::DesignChanged {
                path: store.point_path(index).display().to_string(),
                point: index + 1,
            });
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
        crate::store::claim::Taken::Busy(who) => {
            return Err(SlurmError::Busy {
                point: index + 1,
                holder: who.map_or("another process".into(), |m| m.who()),
                claim: store.claim_path(index).display().to_string(),
            });
        }
    };
    // Another task may have finished it between the check and the marker.
    if let Some(r) = check(store.load(index)?)?
        && r.result.status == Status::Done
    {
        return Ok(Outcome::AlreadyDone);
    }
    let work = store.run_dir(index);
    let req = requests.request(index, &points[index], &work);
    let mut rec = crate::store::run_point(sim, &req);
    if attempt > 1 {
        rec.result.notes.push(format!("attempt {attempt}"));
    }
    store.save(&rec)?;
    Ok(Outcome::Ran(Box::new(rec)))
}
