//! Processes sharing one results store: two `repose run` on one `--out`
//! split the points between them and run none twice; a campaign killed
//! with SIGKILL loses no finished record, leaves no claim that blocks, and
//! the next run sweeps its temporary files and finishes the table an
//! uninterrupted run would have written.

use crate::common::{
    assert_unchanged, finish_campaign as finish, kill_mid_campaign, start_campaign as start,
    table_without_wall,
};
use std::path::Path;

/// A slow external program: logs its point index to `calls.log`, sleeps,
/// answers y = 10 * mu_s.
fn write_study(dir: &Path, points: usize, sleep_s: f64) -> String {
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
"#,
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
