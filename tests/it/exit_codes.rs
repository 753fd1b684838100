//! `repose run` says by its exit code how far a study got (the book's
//! troubleshooting chapter lists them): 0 done, 3 nothing fitted, 4 not
//! calibrated, and the report is written in every case.

use std::path::Path;
use std::process::Command;

fn run(dir: &Path, study: &str) -> (i32, String) {
    let path = dir.join("study.toml");
    std::fs::write(&path, study).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", &path.display().to_string(), "--out"])
        .arg(dir.join("out"))
        .arg("--quiet")
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

/// The shared replay study of a line, named for these tests.
fn study(dir: &Path, y: &str, extra: &str) -> String {
    crate::common::replay_line_study(dir, "exit-codes", y, extra)
}

#[test]
fn run_exit_codes_follow_what_the_stages_achieved() {
    let d = tempfile::tempdir().unwrap();
    let calib = |v: f64| {
        format!(
            "[calibration]\ntargets = [{{ response = \"y\", value = {v}, tolerance = 0.2 }}]\nconfirm_runs = 1\n"
        )
    };
    let (code, t) = run(d.path(), &study(d.path(), "line", &calib(25.0)));
    assert_eq!(code, 0, "{t}");

    // Out of reach: an answer (the nearest point), reported, exit 0.
    let d = tempfile::tempdir().unwrap();
    let (code, t) = run(d.path(), &study(d.path(), "line", &calib(45.0)));
    assert_eq!(code, 0, "{t}");
    assert!(t.to_lowercase().contains("unreachable"), "{t}");

    // A target on a response that could not be fitted: no calibration.
    let d = tempfile::tempdir().unwrap();
    let text = study(d.path(), "line", &calib(25.0))
        .replace(
            "name = \"y\"\n[fit]",
            "name = \"y\"\n[[responses]]\nname = \"z\"\n[fit]",
        )
        .replace("response = \"y\"", "response = \"z\"");
    let csv = std::fs::read_to_string(d.path().join("runs.csv")).unwrap();
    let csv: String = csv
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("{l},z\n")
            } else {
                format!("{l},blocked\n")
            }
        })
        .collect();
    std::fs::write(d.path().join("runs.csv"), csv).unwrap();
    let (code, t) = run(d.path(), &text);
    assert_eq!(code, 4, "{t}");
    assert!(
        t.contains("not calibrated") && t.contains("exit code 4"),
        "{t}"
    );
    assert!(
        d.path().join("out/report.md").exists(),
        "the report is kept"
    );

    let d = tempfile::tempdir().unwrap();
    let (code, t) = run(d.path(), &study(d.path(), "blocked", ""));
    assert_eq!(code, 3, "{t}");
    assert!(t.contains("no response could be fitted"), "{t}");

    let d = tempfile::tempdir().unwrap();
    let (code, t) = run(d.path(), "[study]\nname = \"x\"\n");
    assert_eq!(code, 1, "{t}");
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", "--no-such-flag"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// `repose check` and `repose run` with a standard output that cannot be
/// written: a full device (`/dev/full`, as a full disk) is an error said
/// on standard error with exit code 1, after every record and the report
/// are saved; a reader that went away (a closed pipe, `| head`) is no
/// error: the command ends with its own code and says nothing of it.
/// Neither panics (`println!` did on a full device).
#[cfg(unix)]
#[test]
fn standard_output_that_cannot_be_written_never_panics() {
    let d = tempfile::tempdir().unwrap();
    let calib = "[calibration]\ntargets = [{ response = \"y\", value = 25.0, tolerance = 0.2 }]\nconfirm_runs = 1\n";
    let path = d.path().join("study.toml");
    std::fs::write(&path, study(d.path(), "line", calib)).unwrap();
    let repose = |args: &[&str], out: std::process::Stdio| {
        let o = Command::new(env!("CARGO_BIN_EXE_repose"))
            .args(args)
            .arg(&path)
            .stdout(out)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let full = || std::process::Stdio::from(std::fs::File::create("/dev/full").unwrap());
    let closed = || {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        std::process::Stdio::from(writer)
    };
    let out_full = d.path().join("out-full").display().to_string();
    let out_closed = d.path().join("out-closed").display().to_string();
    for (args, out) in [
        (vec!["check"], None),
        (vec!["run", "--quiet", "--out", &out_full], Some(&out_full)),
    ] {
        let (code, err) = repose(&args, full());
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        if let Some(out) = out {
            let out = Path::new(out);
            assert!(out.join("runs/point-0006.json").exists(), "{err}");
            assert!(out.join("report.md").exists(), "{err}");
        }
    }
    for args in [vec!["check"], vec!["run", "--quiet", "--out", &out_closed]] {
        let (code, err) = repose(&args, closed());
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(
            !err.contains("standard output") && !err.contains("error") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    assert!(Path::new(&out_closed).join("report.md").exists());
}
