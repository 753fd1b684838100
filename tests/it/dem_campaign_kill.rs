//! A DEM campaign killed with SIGKILL mid-way loses no finished record,
//! and the run that takes over ends with the same results table as an
//! uninterrupted campaign, apart from wall time (the solver is
//! deterministic, so a point run again gives the same numbers).

use crate::common::{
    assert_unchanged, finish_campaign, kill_mid_campaign, start_campaign as start,
    stored_records as records, table_without_wall,
};
use std::path::Path;

/// Nine fill-only points (porosity alone stops the scene after the fill) of
/// 500 grains: about a second each.
fn write_study(dir: &Path) -> String {
    let preset = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/quickstart-scene.toml");
    let text = format!(
        r#"[study]
name = "kill-dem"
seed = 5
[simulator]
kind = "dem"
threads = 1
[scene]
preset = "{}"
[scene.powder]
grains = 500
[[factors]]
name = "mu_r"
low = 0.1
high = 0.5
[[factors]]
name = "e"
low = 0.2
high = 0.6
[design]
kind = "full_factorial"
[[responses]]
name = "porosity_pct"
"#,
        preset.display()
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn a_killed_dem_campaign_loses_nothing_and_ends_as_an_uninterrupted_one() {
    let d = tempfile::tempdir().unwrap();
    let study = write_study(d.path());
    let out = d.path().join("out");
    let c = start(&study, &out);
    // Kill as soon as the first point is recorded (others are in flight).
    let t0 = std::time::Instant::now();
    while records(&out).is_empty() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let finished = kill_mid_campaign(c, &out, 9);

    let (ok, t) = finish_campaign(start(&study, &out));
    assert!(ok, "{t}");
    assert_unchanged(&finished);
    assert_eq!(records(&out).len(), 9);
    let claims = std::fs::read_dir(out.join("runs/claims")).unwrap().count();
    assert_eq!(claims, 0, "every claim is let go");

    let d2 = tempfile::tempdir().unwrap();
    let study2 = write_study(d2.path());
    let out2 = d2.path().join("out");
    let (ok, t) = finish_campaign(start(&study2, &out2));
    assert!(ok, "{t}");
    let (a, b) = (table_without_wall(&out), table_without_wall(&out2));
    assert_eq!(a.len(), 10);
    assert_eq!(a, b);
}
