//! The marker a running `repose run-point` holds: it keeps two tasks off the
//! same point and tells `repose status` which points run where.
//!
//! The marker is created with `create_new` (atomic on a local or NFSv3+
//! file system). A marker left by a process that died on this host (its
//! pid is gone) is stale and taken over; one from another host is trusted
//! (its host may still be working).

use std::io::Write;
use std::path::{Path, PathBuf};

/// Where the markers live.
pub fn running_dir(out: &Path) -> PathBuf {
    super::slurm_dir(out).join("running")
}

/// The marker of a point (0-based index).
pub fn marker_path(out: &Path, index: usize) -> PathBuf {
    running_dir(out).join(format!("point-{:04}", index + 1))
}

/// What a marker says.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    pub host: String,
    pub pid: u32,
    pub job: String,
    pub attempt: u32,
    pub started: u64,
}

impl Marker {
    fn text(&self) -> String {
        format!(
            "host={}\npid={}\njob={}\nattempt={}\nstarted={}\n",
            self.host, self.pid, self.job, self.attempt, self.started
        )
    }

    pub fn parse(text: &str) -> Option<Marker> {
        let get = |k: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(k).and_then(|r| r.strip_prefix('=')))
                .map(str::to_string)
        };
        Some(Marker {
            host: get("host")?,
            pid: get("pid")?.parse().ok()?,
            job: get("job").unwrap_or_default(),
            attempt: get("attempt").and_then(|a| a.parse().ok()).unwrap_or(1),
            started: get("started").and_then(|a| a.parse().ok()).unwrap_or(0),
        })
    }

    /// Is the process that wrote it gone (known only on the same host)?
    pub fn is_stale(&self) -> bool {
        self.host == hostname() && !Path::new(&format!("/proc/{}", self.pid)).exists()
    }
}

/// This machine's short host name.
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

/// The Slurm job and task of this process, if it is a Slurm task.
pub fn slurm_job() -> String {
    match (
        std::env::var("SLURM_ARRAY_JOB_ID"),
        std::env::var("SLURM_ARRAY_TASK_ID"),
    ) {
        (Ok(j), Ok(t)) => format!("{j}_{t}"),
        _ => std::env::var("SLURM_JOB_ID").unwrap_or_default(),
    }
}

/// A held marker; removed when dropped.
pub struct Held {
    path: PathBuf,
}

impl Drop for Held {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Read the marker of a point, if any.
pub fn read(out: &Path, index: usize) -> Option<Marker> {
    std::fs::read_to_string(marker_path(out, index))
        .ok()
        .and_then(|t| Marker::parse(&t))
}

/// Take the marker of a point, or say who holds it.
pub fn acquire(out: &Path, index: usize, attempt: u32) -> Result<Held, String> {
    let dir = running_dir(out);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = marker_path(out, index);
    let me = Marker {
        host: hostname(),
        pid: std::process::id(),
        job: slurm_job(),
        attempt,
        started: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    };
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                f.write_all(me.text().as_bytes())
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                return Ok(Held { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                match read(out, index) {
                    Some(m) if !m.is_stale() => {
                        return Err(format!(
                            "point {} is already running on {} (pid {}{}); marker {}",
                            index + 1,
                            m.host,
                            m.pid,
                            if m.job.is_empty() {
                                String::new()
                            } else {
                                format!(", job {}", m.job)
                            },
                            path.display()
                        ));
                    }
                    // Stale or unreadable (a writer died mid-write): remove
                    // and try once more.
                    _ => {
                        let _ = std::fs::remove_file(&path);
                    }
                }
            }
            Err(e) => return Err(format!("cannot create {}: {e}", path.display())),
        }
    }
    Err(format!("cannot take the marker {}", path.display()))
}
