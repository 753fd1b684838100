//! Run a program in its own process group with a time limit.
//!
//! The program (and anything it starts: `mpirun`, a shell's children) is in
//! a new process group, so a time-out kills the whole group, not only the
//! first process. Its standard output and error go to one log file.

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How the program ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Exit {
    /// Exit code 0.
    Success,
    /// A non-zero exit code, or killed by a signal (code `None`).
    Failed(Option<i32>),
    /// Killed after the time limit.
    TimedOut,
}

/// Run `program args…` in `dir`, writing its output to `log`, killing its
/// process group after `limit`. Returns how it ended and the wall time.
pub fn run(
    program: &str,
    args: &[String],
    env: &[(String, String)],
    dir: &Path,
    log: &Path,
    limit: Duration,
) -> Result<(Exit, f64), String> {
    let out = File::create(log).map_err(|e| format!("cannot create {}: {e}", log.display()))?;
    let err = out
        .try_clone()
        .map_err(|e| format!("cannot share {}: {e}", log.display()))?;
    let t0 = Instant::now();
    // Started and noted under one guard: a stop signal either comes first
    // (nothing starts) or waits until the group is noted, so no program
    // outlives a stopped campaign.
    let start = crate::util::interrupt::starting()
        .ok_or_else(|| format!("`{program}` not started: repose is stopping (a signal)"))?;
    let mut child = Command::new(program)
        .args(args)
        .envs(env.iter().map(|(k, v)| (k, v)))
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .process_group(0)
        .spawn()
        .map_err(|e| format!("cannot start `{program}`: {e}"))?;
    let pgid = child.id();
    // A stop signal ends the group (util::interrupt); one that came while
    // the program was starting is ended here.
    if !crate::util::interrupt::Children::add(pgid) {
        kill_group(pgid);
    }
    drop(start);
    let ended = |pgid: u32| {
        kill_group(pgid);
        crate::util::interrupt::Children::remove(pgid);
    };
    // Poll: short sleeps at first (quick programs finish quickly), longer
    // later (a DEM run takes minutes; polling costs nothing then).
    let mut nap = Duration::from_millis(5);
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                let wall = t0.elapsed().as_secs_f64();
                // Children left behind in the group (a background job of a
                // script) must not outlive the run.
                ended(pgid);
                let exit = if status.success() {
                    Exit::Success
                } else {
                    Exit::Failed(status.code())
                };
                return Ok((exit, wall));
            }
            Ok(None) => {}
            Err(e) => {
                ended(pgid);
                return Err(format!("cannot wait for `{program}`: {e}"));
            }
        }
        if t0.elapsed() >= limit {
            ended(pgid);
            let _ = child.wait();
            return Ok((Exit::TimedOut, t0.elapsed().as_secs_f64()));
        }
        std::thread::sleep(nap);
        nap = (nap * 2).min(Duration::from_millis(200));
    }
}

/// SIGKILL to a process group. The `kill` program (procps, always present
/// on a Linux system) does this without an unsafe call into libc; a group
/// that is already gone is not an error.
pub fn kill_group(pgid: u32) {
    let _ = Command::new("kill")
        .args(["-s", "KILL", "--", &format!("-{pgid}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
}

/// The last `n` lines of a text file (empty if it cannot be read).
pub fn tail(path: &Path, n: usize) -> String {
    let Ok(bytes) = std::fs::read(path) else {
        return String::new();
    };
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}
