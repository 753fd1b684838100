//! A study whose factors are scene settings and whose targets are a
//! recorded campaign's runs at several conditions (`[match]`), on a
//! replayed "simulator" whose answer is known: the responses are exact
//! functions of the setting and the condition, and the recorded runs were
//! made at a setting the match must find.

use repose::layout::OutputLayout;
use repose::pipeline::{RunOptions, run_study};
use repose::study::Study;

/// The replayed program: y = 2 s + 3 c + s c and z = s² - c (s the
/// setting, c the condition), at s = 1 .. 3 in steps of 0.5 and c = 0.1,
/// 0.5, 0.9.
fn campaign() -> String {
    let mut t = String::from("run,s,c,y,z\n");
    let mut k = 0;
    for i in 0..5 {
        let s = 1.0 + 0.5 * i as f64;
        for c in [0.1, 0.5, 0.9] {
            k += 1;
            t.push_str(&format!(
                "p{k},{s},{c},{},{}\n",
                2.0 * s + 3.0 * c + s * c,
                s * s - c
            ));
        }
    }
    t
}

/// The recorded runs: the program at s = 2.2, three conditions, run 2's
/// z not recorded (blocked), and one row the match leaves out.
fn recorded() -> String {
    let s = 2.2f64;
    let mut t = String::from("run,c,y_rec,z_rec\n");
    for (run, c) in [("24", 0.1), ("25", 0.5), ("26", 0.9)] {
        let z = if run == "25" {
            "blocked".to_string()
        } else {
            format!("{}", s * s - c)
        };
        t.push_str(&format!("{run},{c},{},{z}\n", 2.0 * s + 3.0 * c + s * c));
    }
    t.push_str("99,0.3,1000,1000\n");
    t
}

const STUDY: &str = r#"
[study]
name = "match"
seed = 5
[simulator]
kind = "replay"
table = "campaign.csv"
[[factors]]
name = "s"
low = 1.0
high = 3.0
levels = 5
[design]
kind = "full_factorial"
[match]
table = "recorded.csv"
runs = ["24", "25", "26"]
conditions = ["c"]
[[match.responses]]
response = "y"
column = "y_rec"
tolerance = 0.05
[[match.responses]]
response = "z"
column = "z_rec"
relative_tolerance = 0.02
"#;

fn write(dir: &std::path::Path, study: &str) -> std::path::PathBuf {
    std::fs::write(dir.join("campaign.csv"), campaign()).unwrap();
    std::fs::write(dir.join("recorded.csv"), recorded()).unwrap();
    let p = dir.join("match.toml");
    std::fs::write(&p, study).unwrap();
    p
}

#[test]
fn the_match_finds_the_setting_the_recorded_runs_were_made_at() {
    let dir = tempfile::tempdir().unwrap();
    let study = Study::load(&write(dir.path(), STUDY)).unwrap();
    // Derived responses and targets: two responses at three runs, less
    // the blocked run's z.
    let names: Vec<&str> = study.responses.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["y@24", "z@24", "y@25", "z@25", "y@26", "z@26"]);
    let cal = study.calibration.as_ref().unwrap();
    assert_eq!(cal.targets.len(), 5);
    let z24 = cal.targets.iter().find(|t| t.response == "z@24").unwrap();
    assert!((z24.tolerance.unwrap() - 0.02 * (2.2f64 * 2.2 - 0.1)).abs() < 1e-12);

    let out = dir.path().join("out");
    let got = run_study(
        &study,
        &OutputLayout::new(&out),
        &RunOptions::default(),
        &repose::observe::Silent,
    )
    .unwrap();
    // Five settings, each run at the three conditions into its own folder.
    assert_eq!(got.records.len(), 5);
    let rec = got.records[2].as_ref().unwrap();
    assert_eq!(rec.values["s"], 2.0);
    assert!((rec.result.responses["y@26"] - (4.0 + 2.7 + 1.8)).abs() < 1e-9);
    for run in ["24", "25", "26"] {
        assert!(
            out.join("runs/point-0003")
                .join(format!("run-{run}/result.json"))
                .exists()
        );
    }
    let report = got.calibration.unwrap().unwrap();
    let best = &report.solutions[0];
    let s = best.value("s").unwrap();
    assert!((s - 2.2).abs() < 1e-3, "matched s = {s}: {report:?}");
    assert!(best.meets_targets);
}

#[test]
fn a_match_is_refused_where_it_cannot_be_made() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            STUDY.replace("conditions = [\"c\"]", "conditions = [\"s\"]"),
            "both a factor and a condition",
        ),
        (
            STUDY.replace("column = \"y_rec\"", "column = \"nope\""),
            "no column `nope`",
        ),
        (
            STUDY.replace("runs = [\"24\", \"25\", \"26\"]", "runs = [\"24\", \"7\"]"),
            "no run `7`",
        ),
        (STUDY.replace("tolerance = 0.05\n", ""), "has no tolerance"),
        (
            format!("{STUDY}\n[[responses]]\nname = \"y\"\n"),
            "derives its responses",
        ),
        (
            format!("{STUDY}\n[calibration]\ntargets = [{{ response = \"y@24\", value = 1.0 }}]\n"),
            "takes its targets from the recorded runs",
        ),
    ];
    for (text, want) in cases {
        let p = write(dir.path(), &text);
        let e = Study::load(&p).unwrap_err().to_string();
        assert!(e.contains(want), "{want}: {e}");
        // Located: the file and a line.
        assert!(e.contains("match.toml:"), "{e}");
    }
    // A recorded table with a column named twice: which one is the record
    // would be a guess.
    let p = write(dir.path(), STUDY);
    // (the header is read, and refused, before any row)
    let twice = recorded().replacen("y_rec", "y_rec,y_rec", 1);
    std::fs::write(dir.path().join("recorded.csv"), twice).unwrap();
    let e = Study::load(&p).unwrap_err().to_string();
    assert!(e.contains("`y_rec` appears twice"), "{e}");
    assert!(e.contains("match.toml:"), "{e}");
}
