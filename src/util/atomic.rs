//! Atomic file writes: write a temporary file beside the target, flush it to
//! disk, then rename it over the target. A reader (or a resumed campaign)
//! sees the old file or the new one, never half of one.
//!
//! The temporary file is named `.NAME.tmp-HOST-PID`, so that one left by a
//! killed process can be swept ([`sweep_stale`]) without touching one that
//! a live process, here or on another host of a shared file system, is
//! still writing.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::process::{hostname, pid_alive};

/// A temporary file older than this is stale whoever wrote it: a write
/// takes milliseconds, and another host's pids cannot be asked.
pub const STALE_AFTER: Duration = Duration::from_secs(3600);

pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    // Every error names the file it is about.
    let named = |p: &Path, e: std::io::Error| {
        std::io::Error::new(e.kind(), format!("{}: {e}", p.display()))
    };
    let Some(name) = path.file_name() else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} does not name a file", path.display()),
        ));
    };
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        fs::create_dir_all(dir).map_err(|e| named(dir, e))?;
    }
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        hostname(),
        std::process::id()
    ));
    let written = (|| {
        let mut f = File::create(&tmp).map_err(|e| named(&tmp, e))?;
        f.write_all(bytes).map_err(|e| named(&tmp, e))?;
        f.sync_all().map_err(|e| named(&tmp, e))?;
        fs::rename(&tmp, path).map_err(|e| named(path, e))
    })();
    if written.is_err() {
        // Best effort: the error worth reporting is the write's.
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// Remove the temporary files a killed writer left in `dir` (not its
/// subfolders): those of a dead process on this host, and any older than
/// [`STALE_AFTER`]. Returns what was removed.
pub fn sweep_stale(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let me = hostname();
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(tail) = temp_tail(&name) else {
            continue;
        };
        let dead_here = tail
            .rsplit_once('-')
            .and_then(|(host, pid)| Some((host, pid.parse::<u32>().ok()?)))
            .is_some_and(|(host, pid)| host == me && !pid_alive(pid));
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > STALE_AFTER);
        if (dead_here || old) && e.file_type().is_ok_and(|t| t.is_file()) {
            let p = e.path();
            if fs::remove_file(&p).is_ok() {
                removed.push(p);
            }
        }
    }
    removed
}

/// "HOST-PID" of a temporary file's name `.NAME.tmp-HOST-PID`.
fn temp_tail(name: &str) -> Option<&str> {
    let rest = name.strip_prefix('.')?;
    let (_, tail) = rest.rsplit_once(".tmp-")?;
    (!tail.is_empty()).then_some(tail)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_path_without_a_file_name_or_a_failed_rename_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let e = super::write_atomic(&dir.path().join(".."), b"x").unwrap_err();
        assert!(e.to_string().contains("does not name a file"), "{e}");
        // The target is a folder: the rename fails, and its temporary file
        // is removed.
        let target = dir.path().join("taken");
        std::fs::create_dir(&target).unwrap();
        let e = super::write_atomic(&target, b"x").unwrap_err();
        assert!(e.to_string().contains("taken"), "{e}");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "only the folder is left: {left:?}");
    }

    #[test]
    fn replaces_the_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a/b.json");
        super::write_atomic(&p, b"first").unwrap();
        super::write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "second");
        let leftovers = std::fs::read_dir(p.parent().unwrap()).unwrap().count();
        assert_eq!(leftovers, 1, "no temporary file left behind");
    }

    #[test]
    fn sweeps_what_a_dead_writer_left_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let host = super::hostname();
        let dead = dir
            .path()
            .join(format!(".point-0001.json.tmp-{host}-999999999"));
        let live = dir.path().join(format!(
            ".point-0002.json.tmp-{host}-{}",
            std::process::id()
        ));
        let other_host = dir.path().join(".point-0003.json.tmp-elsewhere-12");
        let record = dir.path().join("point-0004.json");
        for p in [&dead, &live, &other_host, &record] {
            std::fs::write(p, "x").unwrap();
        }
        let removed = super::sweep_stale(dir.path());
        assert_eq!(removed, vec![dead.clone()]);
        assert!(live.exists() && other_host.exists() && record.exists());
        // Another host's file goes once it is old.
        let f = std::fs::File::options()
            .write(true)
            .open(&other_host)
            .unwrap();
        f.set_modified(std::time::SystemTime::now() - 2 * super::STALE_AFTER)
            .unwrap();
        assert_eq!(super::sweep_stale(dir.path()), vec![other_host]);
    }
}
