//! Who this process is: the host and pid that claims and temporary files
//! carry, so that what a dead process left behind can be told apart from
//! what a live one is still writing.

use std::path::Path;

/// This machine's short host name.
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

/// Is process `pid` alive on this host? (Linux's /proc; elsewhere a pid is
/// never known dead, so nothing of a live process is ever swept.)
pub fn pid_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}
