//! What the command line prints, without ever panicking on it.
//!
//! `println!` panics when standard output cannot be written: a full disk,
//! `/dev/full`, a reader that went away (`repose run | head`). A campaign
//! must not die of that halfway, its runs lost. So every line goes through
//! [`say!`]: the first failed write is remembered and further output
//! dropped, the command carries on to its end (every record saved), and
//! [`exit`] then says what happened. A reader that went away (`EPIPE`) is
//! no error of the command: it ends quietly with its own code, as Unix
//! tools do. Any other failure (`ENOSPC`) is said on standard error and
//! the exit code is 1, for output was lost.

use std::io::Write;
use std::sync::Mutex;

/// The first failed write to standard output.
static FAILED: Mutex<Option<std::io::Error>> = Mutex::new(None);

/// Print `args` on standard output (no newline added); never panics.
pub fn out(args: std::fmt::Arguments<'_>) {
    let mut failed = FAILED.lock().unwrap_or_else(|p| p.into_inner());
    if failed.is_some() {
        return;
    }
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        *failed = Some(e);
    }
}

/// Print `args` on standard error; a failure there has nowhere to be said.
pub fn err(args: std::fmt::Arguments<'_>) {
    let mut stderr = std::io::stderr().lock();
    let _ = stderr.write_fmt(args);
    let _ = stderr.write_all(b"\n");
}

/// A line on standard output (`println!` that never panics).
#[macro_export]
macro_rules! say {
    () => { $crate::cli::say::out(format_args!("\n")) };
    ($($t:tt)*) => { $crate::cli::say::out(format_args!("{}\n", format_args!($($t)*))) };
}

/// Text on standard output without a newline (`print!` that never panics).
#[macro_export]
macro_rules! say_raw {
    ($($t:tt)*) => { $crate::cli::say::out(format_args!($($t)*)) };
}

/// A line on standard error (`eprintln!` that never panics).
#[macro_export]
macro_rules! say_err {
    ($($t:tt)*) => { $crate::cli::say::err(format_args!($($t)*)) };
}

/// The exit code once the command is done: `code`, unless standard output
/// failed other than by its reader going away; then the failure is said
/// and the code is 1.
pub fn final_code(code: i32) -> i32 {
    let failed = FAILED.lock().unwrap_or_else(|p| p.into_inner()).take();
    match failed {
        Some(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            err(format_args!(
                "error: cannot write to standard output: {e}; what the command computed is saved, but its printed output was lost"
            ));
            1
        }
        _ => code,
    }
}

/// End the process with [`final_code`] of `code`.
pub fn exit(code: i32) -> ! {
    std::process::exit(final_code(code))
}
