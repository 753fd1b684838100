//! Slurm job arrays over a study's design points, and the bookkeeping that
//! lets many tasks share one results store.
//!
//! `repose submit` writes `OUT/slurm/array.sh` (one array task per pending
//! design point; the task id is the point's 1-based number, as in
//! `runs/point-NNNN.json`) and submits it with `sbatch`. Each task runs
//! `repose run-point STUDY --out OUT --index I` up to `1 + retries` times
//! until it succeeds. `run-point` holds the point's claim in
//! the store (`OUT/runs/claims/point-NNNN`, locked, naming host, pid, job
//! and attempt) while it works, the same claim a `repose run` on the same
//! store takes, so no point runs twice and `repose status` can tell running
//! points even without `squeue`. Each task writes only its own point file,
//! atomically.

pub mod point;
pub mod script;
pub mod status;

use std::path::{Path, PathBuf};

use crate::store::StoreError;

/// Why a Slurm task could not run its point.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// The task's index is not a design point.
    #[error("--index {index} is outside the design: it has points 1 to {points}")]
    OutsideDesign { index: usize, points: usize },
    /// The store holds a run at other factor values than the point.
    #[error(
        "{path} holds a run at other factor values than design point {point}: the design has changed; use another --out folder"
    )]
    DesignChanged { path: String, point: usize },
    /// Another process holds the point's claim.
    #[error("point {point} is already running on {holder}; its claim is {claim}")]
    Busy {
        point: usize,
        holder: String,
        claim: String,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// The folder of the Slurm files of an output folder.
pub fn slurm_dir(out: &Path) -> PathBuf {
    crate::layout::OutputLayout::new(out).slurm_dir()
}

/// Job ids submitted for this output folder, one per line.
pub fn jobs_file(out: &Path) -> PathBuf {
    slurm_dir(out).join("jobs.txt")
}

/// Is a program on PATH?
pub fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            let p = d.join(program);
            p.is_file()
                && std::fs::metadata(&p)
                    .map(|m| {
                        use std::os::unix::fs::PermissionsExt;
                        m.permissions().mode() & 0o111 != 0
                    })
                    .unwrap_or(false)
        })
    })
}
