//! `repose bench`: the funnel scenes run whole, at 1 and 2 threads, reach
//! the same end state bit for bit; a scene or thread count it does not
//! know is refused with the list of scenes.

use std::process::Command;

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .arg("bench")
        .args(args)
        .output()
        .expect("repose runs")
}

#[test]
fn unknown_scene_and_zero_threads_are_refused() {
    let o = bench(&["--scene", "funnel_huge"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("unknown bench scene") && err.contains("funnel_quick"),
        "{err}"
    );
    let o = bench(&["--scene", "funnel_quick", "--scene", "heap_hm"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("two commands"));
    let o = bench(&["--scene", "funnel_quick", "--threads", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads 0"));
}

#[test]
fn quick_funnel_scene_is_the_same_on_one_and_two_threads() {
    let o = bench(&[
        "--scene",
        "funnel_quick",
        "--threads",
        "1",
        "--threads",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let scene = &v[0];
    assert_eq!(scene["scene"], "funnel_quick");
    assert_eq!(scene["same_end_state_for_every_thread_count"], true);
    let runs = scene["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for r in runs {
        assert_eq!(r["grains"], 3000);
        // The centre point builds a heap on the quick scene (about 23°).
        let aor = r["end_state"]["aor_deg"].as_f64().unwrap();
        assert!((15.0..35.0).contains(&aor), "{aor}");
        let stages: Vec<&str> = r["stage_seconds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s[0].as_str().unwrap())
            .collect();
        assert_eq!(stages.first(), Some(&"fill"), "{stages:?}");
    }
}
