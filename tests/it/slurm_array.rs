//! A real Slurm job array (Debian's slurm-wlm with munge, one node on
//! localhost, started by `.ci/slurm/start.sh`) runs a small study to the
//! end, including a task that fails on its first attempt and is retried;
//! resubmitting finds nothing to do; `repose run` then fits from the store
//! without running anything again.
//!
//! Skips with a message when `sbatch` is missing and `CI` is not set; with
//! `CI` set a missing Slurm is a failure.

use std::path::Path;
use std::process::Command;

fn have(tool: &str) -> bool {
    let found = Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var_os("CI").is_some() {
            panic!("CI is set but `{tool}` is not installed: run .ci/install-slurm.sh");
        }
        eprintln!(
            "SKIPPED slurm_array: `{tool}` is not installed (run .ci/install-slurm.sh; with CI set this test fails instead)"
        );
    }
    found
}

fn repose(args: &[&str]) -> String {
    let o = Command::new("timeout")
        .arg("300")
        .arg(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "repose {args:?} failed:\n{text}");
    text
}

fn write_study(dir: &Path) -> String {
    // y = 2 + 3 mu_s; point 2 fails on its first attempt (the marker file
    // does not exist yet), as a node dying mid-run would.
    std::fs::write(
        dir.join("sim.sh"),
        "if [ \"$2\" = 2 ] && [ ! -f \"$3\" ]; then touch \"$3\"; echo 'first attempt of point 2 fails'; exit 1; fi\n\
         awk -v m=\"$1\" 'BEGIN{print \"y = \" 2 + 3*m}' > r.txt\n",
    )
    .unwrap();
    let text = format!(
        r#"[study]
name = "slurm-array-test"

[simulator]
kind = "external"
command = ["sh", "{sh}", "{{{{mu_s}}}}", "{{{{index}}}}", "{mark}"]
stochastic = false
[simulator.output]
kind = "key_value"
file = "r.txt"

[[factors]]
name = "mu_s"
low = 0.1
high = 0.9

[design]
kind = "table"
points = [[0.1], [0.3], [0.5], [0.7], [0.9]]

[[responses]]
name = "y"

[fit]
model = "linear"
bootstrap = false
"#,
        sh = dir.join("sim.sh").display(),
        mark = dir.join("failed-once").display()
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn job_array_runs_retries_and_resumes() {
    if !have("sbatch") {
        return;
    }
    let start = concat!(env!("CARGO_MANIFEST_DIR"), "/.ci/slurm/start.sh");
    let o = Command::new("bash").arg(start).output().unwrap();
    assert!(
        o.status.success(),
        "{start} failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    // The job's tasks run on the node: the folder must not vanish before
    // they end, so the temporary directory lives until the test's end.
    let d = tempfile::tempdir().unwrap();
    let study = write_study(d.path());
    let out = d.path().join("out");
    let out_s = out.display().to_string();

    let t = repose(&[
        "submit",
        &study,
        "--out",
        &out_s,
        "--max-parallel",
        "2",
        "--retries",
        "1",
        "--wait",
    ]);
    assert!(t.contains("5 pending of 5 points"), "{t}");
    assert!(
        t.contains("job") && t.contains("ended: 5 of 5 points done"),
        "{t}"
    );
    let script = std::fs::read_to_string(out.join("slurm/array.sh")).unwrap();
    assert!(script.contains("#SBATCH --array=1-5%2\n"), "{script}");

    // Every point holds y = 2 + 3 mu_s; point 2 needed a second attempt.
    for (i, mu) in [0.1, 0.3, 0.5, 0.7, 0.9].iter().enumerate() {
        let rec: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("runs/point-{:04}.json", i + 1))).unwrap(),
        )
        .unwrap();
        assert_eq!(rec["result"]["status"], "done", "{rec}");
        let y = rec["result"]["responses"]["y"].as_f64().unwrap();
        approx::assert_abs_diff_eq!(y, 2.0 + 3.0 * mu, epsilon = 1e-9);
        let notes = rec["result"]["notes"].to_string();
        assert_eq!(
            notes.contains("attempt 2"),
            i == 1,
            "point {}: {notes}",
            i + 1
        );
    }
    let logs: String = std::fs::read_dir(out.join("slurm/logs"))
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    assert!(logs.contains("attempt 1 of point 2 failed"), "{logs}");
    assert!(!out.join("runs/claims/point-0002").exists());

    let t = repose(&["status", &study, "--out", &out_s]);
    assert!(
        t.contains("5 points: 5 done, 0 running, 0 queued, 0 failed, 0 pending"),
        "{t}"
    );
    let t = repose(&["submit", &study, "--out", &out_s]);
    assert!(t.contains("nothing to submit: 5 of 5 points done"), "{t}");

    // `repose run` fits what is there and runs nothing again.
    let before = std::fs::read_to_string(out.join("runs/point-0003.json")).unwrap();
    let t = repose(&["run", &study, "--out", &out_s, "--quiet"]);
    assert!(t.contains("simulated: 5 points (0 failed)"), "{t}");
    assert_eq!(
        before,
        std::fs::read_to_string(out.join("runs/point-0003.json")).unwrap()
    );
    assert!(out.join("models/y.json").exists(), "{t}");
}
