//! Slurm job arrays over a study's design points, and the bookkeeping that
//! lets many tasks share one results store.
//!
//! `repose submit` writes `OUT/slurm/array.sh` (one array task per pending
//! design point; the task id is the point's 1-based number, as in
//! `runs/point-NNNN.json`) and submits it with `sbatch`. Each task runs
//! `repose run-point STUDY --out OUT --index I` up to `1 + retries` times
//! until it succeeds. `run-point` holds a marker file
//! `OUT/slurm/running/point-NNNN` while it works (host, pid, job, attempt),
//! so `repose status` can tell running points even without `squeue`.
//! The store's atomic writes make concurrent tasks safe: each writes only
//! its own point file.

pub mod lock;
pub mod point;
pub mod script;
pub mod status;

use std::path::{Path, PathBuf};

/// The folder of the Slurm files of an output folder.
pub fn slurm_dir(out: &Path) -> PathBuf {
    out.join("slurm")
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
