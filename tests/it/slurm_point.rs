//! `repose run-point`, `status` and `submit --dry-run` without Slurm: one
//! point at a time into the shared store, a finished point left alone, a
//! failed one rerun only when asked, the array script over pending points.

use std::path::Path;
use std::process::Command;

fn repose(args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .env("PATH", "/usr/bin:/bin") // no squeue: markers and records only
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.success(), text)
}

/// Point 2 fails while `fail-2` exists; responses are 10 * mu_s.
fn write_study(dir: &Path) -> String {
    std::fs::write(
        dir.join("sim.sh"),
        "if [ \"$2\" = 2 ] && [ -f \"$3\" ]; then echo 'point 2 fails'; exit 4; fi\n\
         awk -v m=\"$1\" 'BEGIN{print \"y = \" 10*m}' > r.txt\n",
    )
    .unwrap();
    let text = format!(
        r#"[study]
name = "slurm-point-test"

[simulator]
kind = "external"
command = ["sh", "{sh}", "{{{{mu_s}}}}", "{{{{index}}}}", "{flag}"]
[simulator.output]
kind = "key_value"
file = "r.txt"

[[factors]]
name = "mu_s"
low = 0.1
high = 0.9

[design]
kind = "table"
points = [[0.1], [0.5], [0.9]]

[[responses]]
name = "y"
"#,
        sh = dir.join("sim.sh").display(),
        flag = dir.join("fail-2").display()
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn run_point_status_and_dry_run() {
    let d = tempfile::tempdir().unwrap();
    let study = write_study(d.path());
    let out = d.path().join("out");
    let out_s = out.display().to_string();
    std::fs::write(d.path().join("fail-2"), "").unwrap();

    let (ok, t) = repose(&["run-point", &study, "--out", &out_s, "--index", "1"]);
    assert!(ok, "{t}");
    assert!(t.contains("y = 1"), "{t}");
    let first = std::fs::read_to_string(out.join("runs/point-0001.json")).unwrap();
    // Again: nothing is done, the record is untouched.
    let (ok, t) = repose(&["run-point", &study, "--out", &out_s, "--index", "1"]);
    assert!(ok && t.contains("already done"), "{t}");
    assert_eq!(
        first,
        std::fs::read_to_string(out.join("runs/point-0001.json")).unwrap()
    );

    // A failing run: recorded, non-zero exit (so the array task retries).
    let (ok, t) = repose(&["run-point", &study, "--out", &out_s, "--index", "2"]);
    assert!(
        !ok && t.contains("exited with code 4") && t.contains("point 2 fails"),
        "{t}"
    );
    let (ok, t) = repose(&["run-point", &study, "--out", &out_s, "--index", "2"]);
    assert!(ok && t.contains("failed earlier"), "{t}");
    assert!(!repose(&["run-point", &study, "--out", &out_s, "--index", "4"]).0);
    assert!(!repose(&["run-point", &study, "--out", &out_s, "--index", "0"]).0);

    // A held claim (this test holds the lock, under its own pid on this
    // host) shows as running...
    let claim = out.join("runs/claims/point-0003");
    std::fs::create_dir_all(claim.parent().unwrap()).unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let held = std::fs::File::create(&claim).unwrap();
    held.lock().unwrap();
    std::fs::write(
        &claim,
        format!(
            "host={}\npid={}\njob=\nattempt=1\nstarted=0\n",
            host.trim(),
            std::process::id()
        ),
    )
    .unwrap();
    let (ok, t) = repose(&["status", &study, "--out", &out_s]);
    assert!(ok, "{t}");
    assert!(
        t.contains("1 done, 1 running, 0 queued, 1 failed, 0 pending"),
        "{t}"
    );
    // ...and keeps a second task off the point.
    let (ok, t) = repose(&["run-point", &study, "--out", &out_s, "--index", "3"]);
    assert!(!ok && t.contains("already running"), "{t}");
    // A claim its holder lost by dying (the lock gone, the marker left,
    // naming a dead pid) is stale: the point is pending again.
    drop(held);
    std::fs::write(
        &claim,
        format!(
            "host={}\npid=999999999\njob=\nattempt=1\nstarted=0\n",
            host.trim()
        ),
    )
    .unwrap();
    let (_, t) = repose(&["status", &study, "--out", &out_s]);
    assert!(
        t.contains("1 done, 0 running, 0 queued, 1 failed, 1 pending"),
        "{t}"
    );

    // The dry-run script holds the pending point only; with --retry-failed
    // the failed one too.
    let (ok, t) = repose(&[
        "submit",
        &study,
        "--out",
        &out_s,
        "--dry-run",
        "--max-parallel",
        "2",
    ]);
    assert!(ok, "{t}");
    let script = std::fs::read_to_string(out.join("slurm/array.sh")).unwrap();
    assert!(script.contains("#SBATCH --array=3%2\n"), "{script}");
    let (ok, t) = repose(&[
        "submit",
        &study,
        "--out",
        &out_s,
        "--dry-run",
        "--retry-failed",
        "--retries",
        "2",
        "--time",
        "10:00",
        "--cpus",
        "2",
        "--partition",
        "debug",
    ]);
    assert!(ok, "{t}");
    let script = std::fs::read_to_string(out.join("slurm/array.sh")).unwrap();
    for line in [
        "#SBATCH --array=2-3\n",
        "#SBATCH --time=10:00\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --partition=debug\n",
        "ATTEMPTS=3\n",
    ] {
        assert!(script.contains(line), "{line} not in\n{script}");
    }
    // The script run by hand as Slurm would run task 2, after the cause of
    // the failure is gone: its first attempt reruns the failed point
    // (`--retry-failed`) and succeeds.
    std::fs::remove_file(d.path().join("fail-2")).unwrap();
    let o = Command::new("bash")
        .arg(out.join("slurm/array.sh"))
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("PATH", "/usr/bin:/bin")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, t) = repose(&["status", &study, "--out", &out_s]);
    assert!(t.contains("2 done"), "{t}");
}
