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
