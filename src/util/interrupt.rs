//! Ctrl-C and `kill` (SIGINT, SIGTERM): stop at once, keep what is done.
//!
//! Without this the signal's default action ends the process at whatever
//! instruction it is on: a record half renamed, and the external programs,
//! each in a process group of its own (`sim::external::process`), left
//! running with nobody to read their answers. With [`install`] the signal
//! only wakes a watcher thread, which
//! 1. waits for the file writes under way to end and lets no new one begin
//!    ([`writing`]: every atomic write holds it), so every record finished
//!    before the signal is on disk and none is made of a run the stop cut
//!    short (such a run is pending, and runs again next time);
//! 2. ends the process group of every program still running
//!    ([`Children`]);
//! 3. says so in one line and exits with 128 + the signal (130, 143).
//!
//! A DEM run in repose's own process ends with the process: it had not
//! finished, so nothing of it was a result yet.

use std::collections::BTreeSet;
use std::sync::{Mutex, RwLock, RwLockReadGuard};

/// Held (shared) by every file write; the watcher takes it alone before it
/// ends the process.
static WRITES: RwLock<()> = RwLock::new(());

/// Held (shared) from a program's start until its group is noted; the
/// watcher takes it alone before it ends the groups, so a program that is
/// starting when the signal comes is noted (and ended) first, and none
/// starts after it.
static STARTS: RwLock<()> = RwLock::new(());

/// Process groups of the programs running now.
static GROUPS: Mutex<Option<BTreeSet<u32>>> = Mutex::new(None);

/// Has a stop been asked for? Set before the groups are ended, so a
/// program started after it is ended by its starter.
static STOPPING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Hold this while writing a file: the process does not end under it.
pub fn writing() -> RwLockReadGuard<'static, ()> {
    WRITES.read().unwrap_or_else(|p| p.into_inner())
}

/// Hold this from starting a program until [`Children::add`] has noted its
/// group; `None` once a stop is under way: start nothing then.
pub fn starting() -> Option<RwLockReadGuard<'static, ()>> {
    let guard = STARTS.read().unwrap_or_else(|p| p.into_inner());
    (!stopping()).then_some(guard)
}

/// Is the process being stopped?
pub fn stopping() -> bool {
    STOPPING.load(std::sync::atomic::Ordering::SeqCst)
}

/// The running programs' process groups, ended on a stop.
pub struct Children;

impl Children {
    /// Note a started program's group. `false` when a stop is under way:
    /// the caller ends the group itself (the watcher may have passed it).
    pub fn add(pgid: u32) -> bool {
        GROUPS
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_or_insert_with(BTreeSet::new)
            .insert(pgid);
        !stopping()
    }

    /// The group's program has ended (its group killed by its runner).
    pub fn remove(pgid: u32) {
        if let Some(g) = GROUPS.lock().unwrap_or_else(|p| p.into_inner()).as_mut() {
            g.remove(&pgid);
        }
    }

    fn take_all() -> Vec<u32> {
        GROUPS
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
            .map_or_else(Vec::new, |g| g.into_iter().collect())
    }
}

/// Catch SIGINT and SIGTERM for the rest of the process: `kill_group` ends
/// one program's process group, `say` prints the one line.
#[cfg(unix)]
pub fn install(kill_group: fn(u32), say: fn(&str)) {
    use std::sync::atomic::{AtomicI32, Ordering};
    static PIPE_WRITE: AtomicI32 = AtomicI32::new(-1);

    extern "C" fn on_signal(sig: libc::c_int) {
        let fd = PIPE_WRITE.load(Ordering::SeqCst);
        let byte = sig as u8;
        // SAFETY: write(2) is async-signal-safe; the buffer is one byte on
        // this handler's stack.
        unsafe {
            libc::write(fd, (&raw const byte).cast(), 1);
        }
    }

    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: pipe(2) fills the two descriptors of a local array.
    if unsafe { libc::pipe(fds.as_mut_ptr()) } != 0 {
        return;
    }
    PIPE_WRITE.store(fds[1], Ordering::SeqCst);
    let read_fd = fds[0];
    std::thread::spawn(move || {
        let mut byte = 0u8;
        // SAFETY: a blocking read of one byte into a local; the descriptor
        // is this thread's for the life of the process.
        let n = unsafe { libc::read(read_fd, (&raw mut byte).cast(), 1) };
        if n != 1 {
            return;
        }
        let sig = libc::c_int::from(byte);
        STOPPING.store(true, Ordering::SeqCst);
        // No program half started: each one started is in the groups.
        let _no_starts = STARTS.write().unwrap_or_else(|p| p.into_inner());
        // No write under way, none to come: what is on disk is whole.
        let _quiet = WRITES.write().unwrap_or_else(|p| p.into_inner());
        let groups = Children::take_all();
        for g in &groups {
            kill_group(*g);
        }
        let name = if sig == libc::SIGINT {
            "SIGINT"
        } else {
            "SIGTERM"
        };
        say(&format!(
            "repose: stopped by {name}: {} running program(s) ended; every finished run is saved, and the same command goes on from there",
            groups.len()
        ));
        std::process::exit(128 + sig);
    });
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only loads an atomic and calls write(2),
        // both async-signal-safe.
        unsafe {
            libc::signal(sig, on_signal as *const () as libc::sighandler_t);
        }
    }
}

#[cfg(not(unix))]
pub fn install(_kill_group: fn(u32), _say: fn(&str)) {}
