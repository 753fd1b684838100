//! Atomic file writes: write a temporary file beside the target, flush it to
//! disk, then rename it over the target. A reader (or a resumed campaign)
//! sees the old file or the new one, never half of one.
//!
//! The temporary file is named `.NAME.tmp-HOST-PID-RANDOM`. Host and pid let
//! one left by a killed process be swept ([`sweep_stale`]) without touching
//! one that a live process, here or on another host of a shared file
//! system, is still writing. The random part makes the name unguessable,
//! and the file is created exclusively (`O_CREAT|O_EXCL`, which never opens
//! an existing name, link or not, plus `O_NOFOLLOW`): on a store shared by
//! several users nobody can plant a link at the name beforehand and have
//! the write land in a file of theirs. The rename replaces whatever is at
//! the target's name, a planted link included, without following it.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::process::{hostname, pid_alive};

/// A temporary file older than this is stale whoever wrote it: a write
/// takes milliseconds, and another host's pids cannot be asked.
pub const STALE_AFTER: Duration = Duration::from_secs(3600);

/// Fresh names tried before giving up: a clash of 64 random bits happens
/// only when someone plants files at the names on purpose.
const NAME_TRIES: usize = 8;

pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, bytes, random_suffix)
}

/// [`write_atomic`] with the temporary names' random part drawn by
/// `suffix` (the tests give it names they planted links at).
fn write_atomic_with(
    path: &Path,
    bytes: &[u8],
    mut suffix: impl FnMut() -> String,
) -> std::io::Result<()> {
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
    let prefix = format!(
        ".{}.tmp-{}-{}-",
        name.to_string_lossy(),
        hostname(),
        std::process::id()
    );
    // A stop signal waits for this write to end (util::interrupt).
    let _whole = super::interrupt::writing();
    let (tmp, mut f) = create_exclusive(path, &prefix, &mut suffix)?;
    let written = (|| {
        f.write_all(bytes).map_err(|e| named(&tmp, e))?;
        f.sync_all().map_err(|e| named(&tmp, e))?;
        drop(f);
        fs::rename(&tmp, path).map_err(|e| named(path, e))
    })();
    if written.is_err() {
        // Best effort: the error worth reporting is the write's. The name
        // is ours (created exclusively), so removing it removes our file.
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// Create a new temporary file beside `path`, named `prefix` + a suffix,
/// never opening a name that already exists (a planted link, a file).
fn create_exclusive(
    path: &Path,
    prefix: &str,
    suffix: &mut impl FnMut() -> String,
) -> std::io::Result<(PathBuf, File)> {
    let mut last = None;
    for _ in 0..NAME_TRIES {
        let tmp = path.with_file_name(format!("{prefix}{}", suffix()));
        match open_new(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(tmp),
            Err(e) => {
                return Err(std::io::Error::new(
                    e.kind(),
                    format!("{}: {e}", tmp.display()),
                ));
            }
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        format!(
            "{}: {NAME_TRIES} fresh temporary names beside it were all taken (the last {}); something is planting files in this folder",
            path.display(),
            last.map_or_else(String::new, |p| p.display().to_string())
        ),
    ))
}

/// A new file at `path`, created exclusively and not through a link.
fn open_new(path: &Path) -> std::io::Result<File> {
    let mut o = OpenOptions::new();
    o.write(true).create_new(true);
    no_follow(&mut o);
    o.open(path)
}

/// The text of the file at `path`, not read through a symbolic link at its
/// name: the store never makes one, and a record or model read through a
/// planted one would quote another user's file in its error or take it
/// for a result. `NotFound` as `read_to_string` gives it.
pub fn read_plain(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut o = OpenOptions::new();
    o.read(true);
    no_follow(&mut o);
    let mut text = String::new();
    match o.open(path) {
        Ok(mut f) => f.read_to_string(&mut text).map(|_| text),
        Err(e) if is_link_refused(&e) => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "a symbolic link, not a file repose wrote: nothing was read through it; remove the link (repose writes the file anew)",
        )),
        Err(e) => Err(e),
    }
}

/// The error `open` gives for a link at an `O_NOFOLLOW` name.
pub fn is_link_refused(e: &std::io::Error) -> bool {
    #[cfg(unix)]
    {
        e.raw_os_error() == Some(libc::ELOOP)
    }
    #[cfg(not(unix))]
    {
        let _ = e;
        false
    }
}

/// Refuse a symbolic link at the last component of the name opened.
#[cfg(unix)]
pub fn no_follow(o: &mut OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    o.custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC);
}

#[cfg(not(unix))]
pub fn no_follow(_o: &mut OpenOptions) {}

/// 64 bits from the operating system's generator, as hex: not a seeded
/// draw, since its whole point is that nobody can know it beforehand.
fn random_suffix() -> String {
    use rand::RngExt;
    format!("{:016x}", rand::rng().random::<u64>())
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
        let dead_here = writer(tail).is_some_and(|(host, pid)| host == me && !pid_alive(pid));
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

/// The host and pid of a temporary file's tail: `HOST-PID-RANDOM`, or
/// `HOST-PID` as repose wrote them before the random part.
fn writer(tail: &str) -> Option<(&str, u32)> {
    fn host_pid(t: &str) -> Option<(&str, u32)> {
        let (host, pid) = t.rsplit_once('-')?;
        Some((host, pid.parse::<u32>().ok()?))
    }
    match tail.rsplit_once('-') {
        Some((front, random))
            if random.len() == 16 && random.bytes().all(|b| b.is_ascii_hexdigit()) =>
        {
            host_pid(front).or_else(|| host_pid(tail))
        }
        _ => host_pid(tail),
    }
}

/// "HOST-PID-RANDOM" of a temporary file's name `.NAME.tmp-HOST-PID-RANDOM`.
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
        let dead_random = dir.path().join(format!(
            ".point-0005.json.tmp-{host}-999999999-0123456789abcdef"
        ));
        for p in [&dead, &live, &other_host, &record, &dead_random] {
            std::fs::write(p, "x").unwrap();
        }
        let mut removed = super::sweep_stale(dir.path());
        removed.sort();
        assert_eq!(removed, vec![dead.clone(), dead_random.clone()]);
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

    #[cfg(unix)]
    #[test]
    fn a_link_planted_at_a_temporary_name_is_never_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, "theirs").unwrap();
        let store = dir.path().join("store");
        std::fs::create_dir(&store).unwrap();
        let target = store.join("point-0001.json");
        let me = format!(
            ".point-0001.json.tmp-{}-{}",
            super::hostname(),
            std::process::id()
        );
        // The name the writer used before it drew a random part, and one
        // whose random part an attacker happened to guess.
        let guessed = store.join(&me);
        let lucky = store.join(format!("{me}-planted"));
        for l in [&guessed, &lucky] {
            std::os::unix::fs::symlink(&victim, l).unwrap();
        }
        let mut names = vec!["fresh".to_string(), "planted".to_string()];
        super::write_atomic_with(&target, b"ours", || names.pop().unwrap()).unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "theirs");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "ours");
        assert!(
            guessed.is_symlink() && lucky.is_symlink(),
            "the links are left as found"
        );
        super::write_atomic(&target, b"again").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "theirs");
        // A link at the target itself is replaced, not followed.
        let linked = store.join("results.csv");
        std::os::unix::fs::symlink(&victim, &linked).unwrap();
        super::write_atomic(&linked, b"table").unwrap();
        assert!(!linked.is_symlink());
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "theirs");
    }

    #[test]
    fn temporary_names_are_unpredictable_and_every_name_taken_is_an_error() {
        assert_ne!(super::random_suffix(), super::random_suffix());
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.json");
        let prefix = format!(".a.json.tmp-{}-{}-", super::hostname(), std::process::id());
        std::fs::write(dir.path().join(format!("{prefix}same")), "x").unwrap();
        let e = super::write_atomic_with(&target, b"y", || "same".into()).unwrap_err();
        assert!(e.to_string().contains("were all taken"), "{e}");
        assert!(!target.exists());
    }

    #[test]
    fn the_writer_is_read_from_new_and_old_temporary_names() {
        assert_eq!(
            super::writer("node-7-42-0123456789abcdef"),
            Some(("node-7", 42))
        );
        assert_eq!(super::writer("node-7-42"), Some(("node-7", 42)));
        assert_eq!(super::writer("node"), None);
    }
}
