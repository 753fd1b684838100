//! The corpus of malformed studies (tests/fixtures/malformed, written by
//! make.py there from base.toml, one file per kind of mistake): each is
//! refused by `repose check` with an error at the expected line that names
//! the problem and says the fix, and none panics.

use std::path::PathBuf;
use std::process::Command;

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/malformed")
}

#[test]
fn the_good_base_study_is_accepted() {
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["check", "base.toml"])
        .current_dir(corpus())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn every_malformed_study_gets_a_located_error_with_a_fix_and_no_panic() {
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(corpus().join("manifest.json")).unwrap())
            .unwrap();
    let cases = manifest.as_array().unwrap();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let mut wrong = Vec::new();
    for c in cases {
        let file = c["file"].as_str().unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_repose"))
            .args(["check", file])
            .current_dir(corpus())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let mut why = Vec::new();
        if o.status.code() != Some(1) {
            why.push(format!("exit {:?}", o.status.code()));
        }
        if err.contains("panicked") || err.contains("memory allocation") {
            why.push("panic".to_string());
        }
        if let Some(line) = c["line"].as_u64()
            && !err.contains(&format!("{file}:{line}:"))
        {
            why.push(format!("not at line {line}"));
        }
        if err.contains("#!/usr/bin/env python3") {
            why.push("echoes a foreign file".to_string());
        }
        if !err.contains("\n  fix: ") {
            why.push("no fix".to_string());
        }
        let piece = c["message"].as_str().unwrap();
        if !err.contains(piece) {
            why.push(format!("no `{piece}`"));
        }
        if !why.is_empty() {
            wrong.push(format!("{file}: {}\n{err}", why.join(", ")));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {} cases wrong:\n{}",
        wrong.len(),
        cases.len(),
        wrong.join("\n")
    );
}

/// `repose check` on `args` in `dir`, with a deadline: a read that waits
/// (a FIFO nobody writes) or never ends (`/dev/zero`) fails the test
/// instead of hanging it.
fn check_within(dir: &std::path::Path, file: &str, secs: u64) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["check", file])
        .current_dir(dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(secs);
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            panic!("`repose check {file}` did not return within {secs} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn mkfifo(path: &std::path::Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

#[test]
fn only_regular_files_are_read_and_a_byte_that_is_not_utf8_is_located() {
    let d = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(corpus().join("base.toml")).unwrap();
    std::fs::copy(
        corpus().join("quickstart-scene.toml"),
        d.path().join("quickstart-scene.toml"),
    )
    .unwrap();
    mkfifo(&d.path().join("fifo.toml"));
    mkfifo(&d.path().join("pipe.csv"));
    std::fs::create_dir(d.path().join("folder.toml")).unwrap();
    // The study itself a FIFO, a device, a directory.
    for (file, what) in [
        ("fifo.toml", "a FIFO, not a regular file"),
        ("/dev/zero", "a device, not a regular file"),
        ("folder.toml", "a directory, not a regular file"),
    ] {
        let (code, err) = check_within(d.path(), file, 20);
        assert_eq!(code, Some(1), "{file}: {err}");
        assert!(
            err.contains(&format!("{file}: cannot read the study file: it is {what}")),
            "{err}"
        );
        assert!(err.contains("\n  fix: name a regular text file"), "{err}");
    }
    // A design table and a scene preset that are FIFOs: refused where the
    // study names them.
    let table = base.replace(
        "kind = \"full_factorial\"\ncenter_points = 1",
        "kind = \"table\"\ntable = \"pipe.csv\"",
    );
    std::fs::write(d.path().join("table.toml"), &table).unwrap();
    let (code, err) = check_within(d.path(), "table.toml", 20);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("pipe.csv") && err.contains("a FIFO, not a regular file"),
        "{err}"
    );
    let preset = base.replace(
        "preset = \"quickstart-scene.toml\"",
        "preset = \"fifo.toml\"",
    );
    std::fs::write(d.path().join("preset.toml"), &preset).unwrap();
    let (code, err) = check_within(d.path(), "preset.toml", 20);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("fifo.toml") && err.contains("a FIFO, not a regular file"),
        "{err}"
    );
    // A Latin-1 byte in the title on line 4: its line and column.
    let latin1 = base.replace("title = \"A study\"", "title = \"A \u{1}tude\"");
    let bytes: Vec<u8> = latin1
        .bytes()
        .map(|b| if b == 1 { 0xe9 } else { b })
        .collect();
    std::fs::write(d.path().join("latin1.toml"), bytes).unwrap();
    let (code, err) = check_within(d.path(), "latin1.toml", 20);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("latin1.toml:4:12: cannot read the study file: byte 0xe9 at line 4, column 12 is not UTF-8 text"),
        "{err}"
    );
    assert!(err.contains("fix: save the file as UTF-8"), "{err}");
}

#[test]
fn a_replay_table_that_is_missing_or_lacks_a_column_is_refused_where_the_study_names_it() {
    let d = tempfile::tempdir().unwrap();
    let study = |table: &str, response: &str| {
        format!(
            "[study]\nname = \"p\"\n[simulator]\nkind = \"replay\"\ntable = \"{table}\"\n\
             [[factors]]\nname = \"a\"\nlow = 0.0\nhigh = 1.0\n[design]\nkind = \"table\"\n\
             points = [[0.0], [0.5], [1.0]]\n[[responses]]\nname = \"{response}\"\n\
             [fit]\nmodel = \"linear\"\nbootstrap = false\n"
        )
    };
    std::fs::write(d.path().join("runs.csv"), "a,y\n0,1\n0.5,2\n1,3\n").unwrap();
    std::fs::write(d.path().join("nocol.csv"), "b,y\n0,1\n0.5,2\n1,3\n").unwrap();
    // (file, table, response, the place, what the message and fix say)
    for (file, table, response, at, says) in [
        (
            "missing.toml",
            "none.csv",
            "y",
            ":5:1:",
            ["cannot read `none.csv`", "fix: name the recorded table"],
        ),
        (
            "nocol.toml",
            "nocol.csv",
            "y",
            ":5:1:",
            [
                "nocol.csv has no column `a` for the factor `a`; its columns are: b, y",
                "fix: add a column `a`",
            ],
        ),
        (
            "noresp.toml",
            "runs.csv",
            "z",
            ":14:8:",
            [
                "runs.csv has no column `z` for the response `z`; its columns are: a, y",
                "fix: add a column `z` to runs.csv",
            ],
        ),
    ] {
        std::fs::write(d.path().join(file), study(table, response)).unwrap();
        let (code, err) = check_within(d.path(), file, 20);
        assert_eq!(code, Some(1), "{file}: {err}");
        assert!(
            err.contains(&format!("{file}{at}")),
            "{file}: not at {at}: {err}"
        );
        for s in says {
            assert!(err.contains(s), "{file}: no `{s}`: {err}");
        }
    }
}
