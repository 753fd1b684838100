//! Claims on design points: what keeps two processes on one results store
//! (two `repose run` on one `--out`, Slurm array tasks, or both) from ever
//! running a point twice.
//!
//! A claim is a marker file per point, `runs/claims/point-NNNN`, holding an
//! exclusive lock of the operating system (`flock(2)` on Unix, through the
//! standard library's `File::try_lock`) for as long as its run lasts. The
//! file says who holds it (host, pid, Slurm job), for `repose status`; the
//! lock is what decides. A process killed with `kill -9` loses its lock the
//! moment it dies, so its claim is stale without any guessing from pids and
//! the next process takes it over.
//!
//! A marker is removed when its holder lets go. Removal and taking race
//! (another process may have opened the file just before it was removed),
//! so a taker checks, once it holds the lock, that the file it locked is
//! still the one at the marker's path, and starts again if not.
//!
//! A marker's name is fixed and known, so on a store several users share
//! one of them could plant a link there. A marker is therefore created
//! exclusively or opened as it is, never through a symbolic link, and
//! rewritten only when it is a plain file with one name.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

use crate::util::process::{hostname, pid_alive};

/// What a marker says about its holder.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    pub host: String,
    pub pid: u32,
    pub job: String,
    pub attempt: u32,
    pub started: u64,
}

impl Marker {
    /// This process, as a marker would name it.
    pub fn me(attempt: u32) -> Marker {
        Marker {
            host: hostname(),
            pid: std::process::id(),
            job: slurm_job(),
            attempt,
            started: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }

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

    /// Is the process that wrote it gone? Known only on the same host; a
    /// marker from another host is trusted (its host may still be working).
    /// `status` uses this; claiming itself asks the lock.
    pub fn is_stale(&self) -> bool {
        self.host == hostname() && !pid_alive(self.pid)
    }

    /// "host (pid N, job J)" for messages.
    pub fn who(&self) -> String {
        let job = if self.job.is_empty() {
            String::new()
        } else {
            format!(", job {}", self.job)
        };
        format!("{} (pid {}{job})", self.host, self.pid)
    }
}

/// Where the markers of a store live.
pub fn claims_dir(store_dir: &Path) -> PathBuf {
    crate::layout::OutputLayout::new(store_dir).claims_dir()
}

/// The marker of a point (0-based index).
pub fn marker_path(store_dir: &Path, index: usize) -> PathBuf {
    claims_dir(store_dir).join(format!("point-{:04}", index + 1))
}

/// Read the marker of a point, if there is one.
pub fn read(store_dir: &Path, index: usize) -> Option<Marker> {
    std::fs::read_to_string(marker_path(store_dir, index))
        .ok()
        .and_then(|t| Marker::parse(&t))
}

/// A held claim. Dropping it removes the marker and lets go of the lock.
#[derive(Debug)]
pub struct Claim {
    file: File,
    path: PathBuf,
}

impl Drop for Claim {
    fn drop(&mut self) {
        // Remove first, unlock after: a process that opened the old file
        // meanwhile finds, once it holds the lock, that the path names
        // another file (or none) and starts again.
        let _ = std::fs::remove_file(&self.path);
        // Unlock explicitly rather than by closing: a child forked by
        // another thread may still hold a copy of the descriptor until it
        // execs, and with it the lock.
        let _ = self.file.unlock();
    }
}

/// The outcome of trying to claim.
#[derive(Debug)]
pub enum Taken {
    /// Ours until dropped.
    Mine(Claim),
    /// Another live process holds it (what its marker says, if readable).
    Busy(Option<Marker>),
}

/// Claim the marker at `path` without waiting.
pub fn try_claim(path: &Path, attempt: u32) -> std::io::Result<Taken> {
    claim(path, attempt, false)
}

/// Claim the marker at `path`, waiting for its holder to let go (or die).
pub fn wait_claim(path: &Path, attempt: u32) -> std::io::Result<Claim> {
    match claim(path, attempt, true)? {
        Taken::Mine(c) => Ok(c),
        Taken::Busy(_) => unreachable!("a blocking lock waits instead of reporting busy"),
    }
}

fn claim(path: &Path, attempt: u32, wait: bool) -> std::io::Result<Taken> {
    let named =
        |e: std::io::Error| std::io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(named)?;
    }
    loop {
        let Some(mut file) = open_marker(path).map_err(named)? else {
            // Its holder removed it between our two opens: try again.
            continue;
        };
        if wait {
            file.lock().map_err(named)?;
        } else {
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => {
                    let holder = std::fs::read_to_string(path)
                        .ok()
                        .and_then(|t| Marker::parse(&t));
                    return Ok(Taken::Busy(holder));
                }
                Err(TryLockError::Error(e)) => return Err(named(e)),
            }
        }
        if !same_file(&file, path) {
            // Its holder removed it while we waited: the lock is on a file
            // nobody else will look at. Start again on the path's file.
            let _ = file.unlock();
            continue;
        }
        if let Err(e) = plain_file(&file) {
            let _ = file.unlock();
            return Err(named(e));
        }
        file.set_len(0).map_err(named)?;
        file.rewind().map_err(named)?;
        file.write_all(Marker::me(attempt).text().as_bytes())
            .map_err(named)?;
        file.flush().map_err(named)?;
        return Ok(Taken::Mine(Claim {
            file,
            path: path.to_path_buf(),
        }));
    }
}

/// Open the marker at `path`: created new if there is none, else the one
/// there, never through a symbolic link (a link planted at the fixed,
/// known name of a claim would have the marker's text written into any
/// file its planter chose). `None` when the marker vanished between the
/// exclusive create and the open of the existing one.
fn open_marker(path: &Path) -> std::io::Result<Option<File>> {
    let mut fresh = OpenOptions::new();
    fresh.read(true).write(true).create_new(true);
    crate::util::atomic::no_follow(&mut fresh);
    match fresh.open(path) {
        Ok(f) => return Ok(Some(f)),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(e),
    }
    let mut existing = OpenOptions::new();
    existing.read(true).write(true);
    crate::util::atomic::no_follow(&mut existing);
    match existing.open(path) {
        Ok(f) => Ok(Some(f)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) if crate::util::atomic::is_link_refused(&e) => Err(std::io::Error::new(
            e.kind(),
            "a symbolic link, not a claim repose made: nothing was written through it; remove the link to run the point",
        )),
        Err(e) => Err(e),
    }
}

/// A marker is ours to rewrite only if it is a plain file with one name: a
/// hard link planted at the claim's name would otherwise have another
/// file's contents truncated.
fn plain_file(file: &File) -> std::io::Result<()> {
    let meta = file.metadata()?;
    #[cfg(unix)]
    let links = {
        use std::os::unix::fs::MetadataExt;
        meta.nlink()
    };
    #[cfg(not(unix))]
    let links = 1;
    if meta.is_file() && links == 1 {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not a claim repose made (a {} with {links} names): nothing was written to it; remove it to run the point",
                if meta.is_file() {
                    "file"
                } else {
                    "special file"
                }
            ),
        ))
    }
}

/// Is the open `file` the one `path` names now?
#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_claim_keeps_a_second_taker_off_and_is_free_once_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let path = marker_path(dir.path(), 2);
        let first = match try_claim(&path, 1).unwrap() {
            Taken::Mine(c) => c,
            Taken::Busy(_) => panic!("a fresh marker is free"),
        };
        assert_eq!(read(dir.path(), 2).unwrap().pid, std::process::id());
        // A second open file description is a second taker, even in this
        // process: flock locks belong to the description.
        match try_claim(&path, 1).unwrap() {
            Taken::Busy(Some(m)) => assert_eq!(m.pid, std::process::id()),
            other => panic!("a held marker must be busy, got {other:?}"),
        }
        drop(first);
        assert!(!path.exists(), "a dropped claim removes its marker");
        assert!(matches!(try_claim(&path, 2).unwrap(), Taken::Mine(_)));
    }

    #[test]
    fn a_marker_left_by_a_dead_process_is_taken_over() {
        // A killed holder leaves its marker behind but not its lock.
        let dir = tempfile::tempdir().unwrap();
        let path = marker_path(dir.path(), 0);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, "host=elsewhere\npid=1\njob=\nattempt=1\nstarted=0\n").unwrap();
        let Taken::Mine(c) = try_claim(&path, 3).unwrap() else {
            panic!("an unlocked marker is stale, whatever it says");
        };
        let m = read(dir.path(), 0).unwrap();
        assert_eq!((m.pid, m.attempt), (std::process::id(), 3));
        drop(c);
    }

    #[test]
    fn a_waiting_taker_gets_the_claim_when_the_holder_lets_go() {
        let dir = tempfile::tempdir().unwrap();
        let path = marker_path(dir.path(), 5);
        let Taken::Mine(held) = try_claim(&path, 1).unwrap() else {
            panic!("free");
        };
        let p2 = path.clone();
        let waiter = std::thread::spawn(move || wait_claim(&p2, 1).map(|_c| ()));
        std::thread::sleep(std::time::Duration::from_millis(50));
        drop(held);
        waiter.join().unwrap().unwrap();
    }

    #[test]
    fn markers_round_trip() {
        let m = Marker::me(4);
        assert_eq!(Marker::parse(&m.text()), Some(m));
        assert_eq!(Marker::parse("pid=3\n"), None);
    }

    #[cfg(unix)]
    #[test]
    fn a_link_planted_at_a_claim_is_refused_and_its_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, "theirs").unwrap();
        let path = marker_path(&dir.path().join("store"), 0);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::os::unix::fs::symlink(&victim, &path).unwrap();
        let e = try_claim(&path, 1).unwrap_err().to_string();
        assert!(
            e.contains("point-0001") && e.contains("symbolic link"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "theirs");
        // A hard link is a second name of the victim: refused too.
        std::fs::remove_file(&path).unwrap();
        std::fs::hard_link(&victim, &path).unwrap();
        let e = wait_claim(&path, 1).unwrap_err().to_string();
        assert!(e.contains("2 names"), "{e}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "theirs");
    }
}
