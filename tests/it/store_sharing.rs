//! Processes sharing one results store: two `repose run` on one `--out`
//! split the points between them and run none twice; a campaign killed
//! with SIGKILL loses no finished record, leaves no claim that blocks, and
//! the next run sweeps its temporary files and finishes the table an
//! uninterrupted run would have written. The confirming runs of a
//! calibration are claimed as design points are: two `run`s confirm the
//! same point once.

use crate::common::{
    assert_unchanged, finish_campaign as finish, kill_mid_campaign, start_campaign as start,
    table_without_wall,
};
use std::path::Path;

/// A slow external program: logs its point index to `calls.log`, sleeps,
/// answers y = 10 * mu_s.
fn write_study(dir: &Path, points: usize, sleep_s: f64) -> String {
    write_study_with(dir, points, sleep_s, "")
}

/// [`write_study`] with `extra` appended to the study file.
fn write_study_with(dir: &Path, points: usize, sleep_s: f64, extra: &str) -> String {
    std::fs::write(
        dir.join("sim.sh"),
        format!(
            "echo \"$2\" >> \"$3\"\nsleep {sleep_s}\nawk -v m=\"$1\" 'BEGIN{{print \"y = \" 10*m}}' > r.txt\n"
        ),
    )
    .unwrap();
    let rows: Vec<String> = (0..points)
        .map(|i| format!("[{}]", 0.1 + 0.8 * i as f64 / points as f64))
        .collect();
    let text = format!(
        r#"[study]
name = "sharing-test"

[simulator]
kind = "external"
command = ["sh", "{sh}", "{{{{mu_s}}}}", "{{{{index}}}}", "{log}"]
[simulator.output]
kind = "key_value"
file = "r.txt"

[[factors]]
name = "mu_s"
low = 0.1
high = 0.9

[design]
kind = "table"
points = [{rows}]

[[responses]]
name = "y"
{extra}"#,
        sh = dir.join("sim.sh").display(),
        log = dir.join("calls.log").display(),
        rows = rows.join(", ")
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// The program's calls, as sorted point indices.
fn calls(dir: &Path) -> Vec<usize> {
    let mut v: Vec<usize> = std::fs::read_to_string(dir.join("calls.log"))
        .unwrap_or_default()
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn two_runs_on_one_store_share_the_points_and_run_none_twice() {
    let d = tempfile::tempdir().unwrap();
    let study = write_study(d.path(), 8, 0.3);
    let out = d.path().join("out");
    let a = start(&study, &out);
    let b = start(&study, &out);
    let (ok_a, ta) = finish(a);
    let (ok_b, tb) = finish(b);
    assert!(ok_a && ok_b, "{ta}\n---\n{tb}");
    assert_eq!(
        calls(d.path()),
        (1..=8).collect::<Vec<_>>(),
        "{ta}\n---\n{tb}"
    );
    let table = table_without_wall(&out);
    assert_eq!(table.len(), 9);
    assert!(table[1..].iter().all(|r| r.contains(",done,")), "{table:?}");
    let claims = std::fs::read_dir(out.join("runs/claims")).unwrap().count();
    assert_eq!(claims, 0, "every claim is let go");
}

/// Both `run`s reach the confirmation at about the same moment (they wait
/// for each other's design points); without a claim each ran both
/// confirming runs into the same folders. Confirming run k is the program's
/// index CONFIRM_INDEX + k + 1, above every design point's.
#[test]
fn two_runs_on_one_store_confirm_the_answer_once() {
    let d = tempfile::tempdir().unwrap();
    let calibration = r#"
[fit]
model = "linear"

[calibration]
targets = [{ response = "y", value = 5.0, tolerance = 0.5 }]
confirm_runs = 2
"#;
    let study = write_study_with(d.path(), 6, 0.3, calibration);
    let out = d.path().join("out");
    let whole_run = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_repose"))
            .args(["run", &study, "--out", &out.display().to_string()])
            .env("RAYON_NUM_THREADS", "2")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let a = whole_run();
    let b = whole_run();
    let (ok_a, ta) = finish(a);
    let (ok_b, tb) = finish(b);
    assert!(ok_a && ok_b, "{ta}\n---\n{tb}");
    let confirm_base = repose::calibrate::confirm::CONFIRM_INDEX + 1;
    assert_eq!(
        calls(d.path()),
        (1..=6)
            .chain([confirm_base, confirm_base + 1])
            .collect::<Vec<_>>(),
        "each design point and each confirming run once\n{ta}\n---\n{tb}"
    );
    let cal: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("calibration/calibration.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(cal["confirmation"]["status"], "met", "{cal:#}");
    let claims = std::fs::read_dir(out.join("runs/claims")).unwrap().count();
    assert_eq!(claims, 0, "every claim is let go");
}

/// The seed is part of what a stored run stands for: after the study's
/// seed changes, its old runs are refused with the fix, not reused under
/// the new seed's name. Put back, the seed finds them again.
#[test]
fn a_changed_study_seed_is_refused_not_reused() {
    let d = tempfile::tempdir().unwrap();
    let study = write_study(d.path(), 3, 0.0);
    let out = d.path().join("out");
    let (ok, text) = finish(start(&study, &out));
    assert!(ok, "{text}");
    let original = std::fs::read_to_string(&study).unwrap();
    let reseeded = original.replace(
        "name = \"sharing-test\"",
        "name = \"sharing-test\"\nseed = 12345",
    );
    assert_ne!(original, reseeded);
    std::fs::write(&study, &reseeded).unwrap();
    let (ok, text) = finish(start(&study, &out));
    assert!(!ok, "a changed seed must not reuse the runs: {text}");
    assert!(
        text.contains("point-0001.json")
            && text.contains("seed has changed")
            && text.contains("another --out"),
        "{text}"
    );
    assert_eq!(calls(d.path()), vec![1, 2, 3], "nothing was run again");
    std::fs::write(&study, &original).unwrap();
    let (ok, text) = finish(start(&study, &out));
    assert!(ok, "{text}");
    assert_eq!(calls(d.path()), vec![1, 2, 3]);
}

#[test]
fn a_killed_campaign_loses_nothing_and_the_next_run_takes_over() {
    let d = tempfile::tempdir().unwrap();
    let study = write_study(d.path(), 6, 0.4);
    let out = d.path().join("out");
    let c = start(&study, &out);
    // Two workers at 0.4 s a point: a few points are done after 1.1 s.
    std::thread::sleep(std::time::Duration::from_millis(1100));
    let finished = kill_mid_campaign(c, &out, 6);
    // What a writer killed mid-write leaves: a temporary file of a dead pid.
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let tmp = out
        .join("runs")
        .join(format!(".point-0006.json.tmp-{}-999999999", host.trim()));
    std::fs::write(&tmp, "{ half a rec").unwrap();

    let (ok, t) = finish(start(&study, &out));
    assert!(ok, "{t}");
    assert_unchanged(&finished);
    assert!(!tmp.exists(), "the stale temporary file is swept");
    // Each point called once, but those in flight at the kill (their
    // program kept going, orphaned) at most twice.
    let n = calls(d.path());
    for i in 1..=6 {
        let k = n.iter().filter(|&&j| j == i).count();
        assert!((1..=2).contains(&k), "point {i} called {k} times: {n:?}");
    }

    // The table equals an uninterrupted run's, apart from wall time.
    let d2 = tempfile::tempdir().unwrap();
    let study2 = write_study(d2.path(), 6, 0.0);
    let out2 = d2.path().join("out");
    let (ok, t) = finish(start(&study2, &out2));
    assert!(ok, "{t}");
    assert_eq!(table_without_wall(&out), table_without_wall(&out2));
}

/// Every file under `root`, relative to it, in order.
#[cfg(unix)]
fn files_under(root: &Path) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    let mut dirs = vec![root.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if e.file_type().unwrap().is_dir() {
                dirs.push(p);
            } else {
                found.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    found.sort();
    found
}

/// `repose run STUDY --out OUT --quiet`: its exit code and what it said.
#[cfg(unix)]
fn run_to_end(study: &Path, out: &Path) -> (i32, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_repose"))
        .arg("run")
        .arg(study)
        .arg("--out")
        .arg(out)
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

/// On a store several users share, one of them may plant a symbolic link
/// at a name repose is about to write (a record, a model, a chart, the
/// report, a claim, a folder) to have it overwrite a file of theirs
/// choosing. A first run of a replayed study shows every name the store
/// writes; a second, into a store with a link planted at each of those
/// names, must replace the links and leave every target as it was. A link
/// at a record's or a claim's name, or a folder of the store that is a
/// link, is refused, naming it, and nothing goes through it.
#[cfg(unix)]
#[test]
fn links_planted_at_every_name_the_store_writes_are_never_written_through() {
    use std::os::unix::fs::symlink;
    let d = tempfile::tempdir().unwrap();
    let study = d.path().join("study.toml");
    let text = crate::common::replay_line_study(
        d.path(),
        "planted-links",
        "line",
        "[calibration]\ntargets = [{ response = \"y\", value = 25.0, tolerance = 0.2 }]\nconfirm_runs = 1\n",
    );
    std::fs::write(&study, text).unwrap();
    let (code, t) = run_to_end(&study, &d.path().join("first"));
    let names = files_under(&d.path().join("first"));
    assert!(
        names.len() >= 10
            && names.iter().any(|n| n.starts_with("runs"))
            && names.iter().any(|n| n.starts_with("models"))
            && names.iter().any(|n| n.starts_with("charts"))
            && names.iter().any(|n| n.starts_with("calibration")),
        "the first run wrote the whole store ({code}): {names:?}\n{t}"
    );

    // Every name but the records' (refused below) is a link to a victim.
    let victims = d.path().join("victims");
    std::fs::create_dir(&victims).unwrap();
    let theirs = |k: usize| format!("theirs {k}\n");
    let out = d.path().join("out");
    let mut planted = Vec::new();
    for (k, n) in names.iter().enumerate() {
        let record = n.starts_with("runs") && n.extension().is_some_and(|x| x == "json");
        if record {
            continue;
        }
        let v = victims.join(format!("v{k}"));
        std::fs::write(&v, theirs(k)).unwrap();
        std::fs::create_dir_all(out.join(n).parent().unwrap()).unwrap();
        symlink(&v, out.join(n)).unwrap();
        planted.push((k, n.clone()));
    }
    assert!(planted.len() >= 8, "{planted:?}");
    let (again, t) = run_to_end(&study, &out);
    assert_eq!(again, code, "{t}");
    for (k, n) in &planted {
        assert_eq!(
            std::fs::read_to_string(victims.join(format!("v{k}"))).unwrap(),
            theirs(*k),
            "written through the link at {}",
            n.display()
        );
        let m = std::fs::symlink_metadata(out.join(n)).unwrap();
        assert!(m.is_file(), "{} is repose's own file now", n.display());
    }
    assert_eq!(files_under(&out), names, "the same names, nothing more");

    let victim = victims.join("record");
    std::fs::write(&victim, "theirs\n").unwrap();
    let refused = |out: &Path, name: &str| {
        let (code, t) = run_to_end(&study, out);
        assert_eq!(code, 1, "{t}");
        assert!(t.contains(name) && t.contains("symbolic link"), "{t}");
        assert!(!t.contains("panicked"), "{t}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "theirs\n");
    };
    // At a record's name: refused, not read (its text is not quoted).
    let at_record = d.path().join("at-record");
    std::fs::create_dir_all(at_record.join("runs")).unwrap();
    symlink(&victim, at_record.join("runs/point-0001.json")).unwrap();
    refused(&at_record, "point-0001.json");
    // At a claim's name.
    let at_claim = d.path().join("at-claim");
    std::fs::create_dir_all(at_claim.join("runs/claims")).unwrap();
    symlink(&victim, at_claim.join("runs/claims/point-0002")).unwrap();
    refused(&at_claim, "point-0002");
    // A folder of the store.
    let at_folder = d.path().join("at-folder");
    std::fs::create_dir_all(&at_folder).unwrap();
    let elsewhere = d.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    symlink(&elsewhere, at_folder.join("runs")).unwrap();
    refused(&at_folder, "runs");
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
}

/// SIGTERM (as `kill` or a batch system's time limit sends it) mid-campaign
/// ends the external programs' process groups, keeps every finished
/// record, says so in one line and exits 143; the next run goes on.
#[cfg(unix)]
#[test]
fn sigterm_ends_the_programs_keeps_the_records_and_exits_143() {
    stop_mid_campaign(libc::SIGTERM, "SIGTERM", 143);
}

/// Ctrl-C (SIGINT) does the same and exits 130, as a shell reports it.
#[cfg(unix)]
#[test]
fn sigint_ends_the_programs_keeps_the_records_and_exits_130() {
    stop_mid_campaign(libc::SIGINT, "SIGINT", 130);
}

#[cfg(unix)]
fn stop_mid_campaign(signal: i32, name: &str, code: i32) {
    let d = tempfile::tempdir().unwrap();
    // Each call notes its process group (the shell's pid: repose starts
    // every program as the leader of a group of its own), then sleeps
    // long in a child, as a program's own workers would.
    let study = write_study(d.path(), 4, 0.0);
    let slow = "echo \"$2\" >> \"$3\"\necho $$ >> \"$3.groups\"\nif [ \"$2\" -gt 1 ]; then sleep 300; fi\nawk -v m=\"$1\" 'BEGIN{print \"y = \" 10*m}' > r.txt\n";
    std::fs::write(d.path().join("sim.sh"), slow).unwrap();
    let out = d.path().join("out");
    let c = start(&study, &out);
    let groups = d.path().join("calls.log.groups");
    // Wait (without a deadline: a hung run shows as the test's own time
    // limit) until point 1 is saved and a slow point has started.
    let started = || {
        std::fs::read_to_string(&groups).is_ok_and(|g| g.lines().count() >= 2)
            && out.join("runs/point-0001.json").exists()
    };
    while !started() {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let pid = i32::try_from(c.id()).unwrap();
    // SAFETY: kill(2) on the child this test started.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let o = c.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{err}");
    let said: Vec<&str> = err.lines().filter(|l| l.contains(name)).collect();
    assert_eq!(said.len(), 1, "{err}");
    assert!(said[0].contains("every finished run is saved"), "{err}");
    assert!(out.join("runs/point-0001.json").exists());
    assert!(!out.join("runs/point-0004.json").exists());
    // No program of the campaign is left: no live process is in any of
    // their groups (the members were sent SIGKILL; a zombie not yet reaped
    // is no program left running).
    let groups: Vec<i32> = std::fs::read_to_string(&groups)
        .unwrap()
        .lines()
        .map(|g| g.trim().parse().unwrap())
        .collect();
    let mut waited = 0;
    while !live_in_groups(&groups).is_empty() && waited < 100 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        waited += 1;
    }
    assert_eq!(live_in_groups(&groups), Vec::<String>::new());
    // The next run keeps the finished record and makes the rest.
    let kept = std::fs::read_to_string(out.join("runs/point-0001.json")).unwrap();
    std::fs::write(
        d.path().join("sim.sh"),
        "echo \"$2\" >> \"$3\"\nawk -v m=\"$1\" 'BEGIN{print \"y = \" 10*m}' > r.txt\n",
    )
    .unwrap();
    let (ok, t) = finish(start(&study, &out));
    assert!(ok, "{t}");
    assert_eq!(
        std::fs::read_to_string(out.join("runs/point-0001.json")).unwrap(),
        kept
    );
    assert!(out.join("runs/point-0004.json").exists());
}

/// The live (not zombie) processes whose process group is one of `groups`,
/// as their /proc/PID/stat lines.
#[cfg(unix)]
fn live_in_groups(groups: &[i32]) -> Vec<String> {
    let mut live = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid pgrp ...: comm may hold spaces.
        let Some((_, rest)) = stat.rsplit_once(')') else {
            continue;
        };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.len() > 2 && f[0] != "Z" && f[2].parse().is_ok_and(|g: i32| groups.contains(&g)) {
            live.push(stat.trim().to_string());
        }
    }
    live
}
