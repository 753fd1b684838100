//! The results store: each point saved the moment it finishes; a study run
//! again redoes nothing that is done and loses nothing already computed.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use repose::pipeline::{self, SimulateOptions};
use repose::sim::{RunRequest, RunResult, Simulator, Status};
use repose::store::Store;
use repose::study::{Origin, Study};

/// Counts its runs; fails the point at index `fail_at`.
struct Counting {
    calls: AtomicUsize,
    fail_at: usize,
    setup: Option<&'static str>,
}

impl Simulator for Counting {
    fn describe(&self) -> String {
        "counting test simulator".into()
    }
    fn setup_fingerprint(&self) -> Option<String> {
        self.setup.map(String::from)
    }
    fn stochastic(&self) -> bool {
        false
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        self.calls.fetch_add(1, Ordering::SeqCst);
        if req.index == self.fail_at {
            return RunResult::failed(
                "blocked: no mass left the funnel for 0.5 s",
                req.responses,
                0.0,
            );
        }
        RunResult {
            status: Status::Done,
            failure: None,
            responses: req
                .responses
                .iter()
                .map(|r| {
                    (
                        r.clone(),
                        req.values[0] * 2.0 + 0.1 * (req.index as f64).sin(),
                    )
                })
                .collect(),
            missing: Default::default(),
            wall_s: 0.0,
            particle_steps: Some(10.0),
            notes: vec![],
        }
    }
}

fn study() -> Study {
    let text = r#"
[study]
name = "resume"
[simulator]
kind = "replay"
table = "unused.csv"
[[factors]]
name = "a"
low = 0.0
high = 4.0
[design]
kind = "table"
points = [[0.0], [1.0], [2.0], [3.0], [4.0]]
[[responses]]
name = "y"
[fit]
model = "linear"
bootstrap = false
"#;
    Study::from_text(text, Origin::File(PathBuf::from("resume.toml"))).unwrap()
}

#[test]
fn a_second_run_redoes_nothing_and_keeps_failures() {
    let dir = tempfile::tempdir().unwrap();
    let s = study();
    let points = pipeline::design_points(&s).unwrap();
    let store = Store::open(dir.path()).unwrap();
    let sim = Counting {
        calls: AtomicUsize::new(0),
        fail_at: 2,
        setup: Some("scene-a"),
    };
    let opts = SimulateOptions {
        retry_failed: false,
    };

    // A campaign interrupted after two points: only their files exist.
    let first = pipeline::simulate(
        &s,
        &sim,
        &points[..2],
        &store,
        &opts,
        &repose::observe::Silent,
    )
    .unwrap();
    assert_eq!(sim.calls.load(Ordering::SeqCst), 2);
    assert!(first.iter().all(Option::is_some));
    assert!(store.point_path(0).exists() && store.point_path(1).exists());
    assert!(!store.point_path(2).exists());

    // Resumed: the three missing points run, the two done ones do not.
    let all =
        pipeline::simulate(&s, &sim, &points, &store, &opts, &repose::observe::Silent).unwrap();
    assert_eq!(sim.calls.load(Ordering::SeqCst), 5);
    assert_eq!(all[2].as_ref().unwrap().result.status, Status::Failed);

    // Run again: nothing to do, the failure is kept with its reason.
    let again =
        pipeline::simulate(&s, &sim, &points, &store, &opts, &repose::observe::Silent).unwrap();
    assert_eq!(sim.calls.load(Ordering::SeqCst), 5);
    assert_eq!(again, all);
    let why = again[2].as_ref().unwrap().result.failure.clone().unwrap();
    assert!(why.contains("blocked"));

    // Asked to, failed points run again (and only they).
    let retry = SimulateOptions { retry_failed: true };
    pipeline::simulate(&s, &sim, &points, &store, &retry, &repose::observe::Silent).unwrap();
    assert_eq!(sim.calls.load(Ordering::SeqCst), 6);

    // The combined table lists every point with its status and reason.
    let names = s.factor_names();
    let path = store
        .write_table(&names, &["y".into()], &points, &again)
        .unwrap();
    let table = std::fs::read_to_string(path).unwrap();
    assert!(table.lines().nth(3).unwrap().contains("failed"), "{table}");
    assert!(table.contains("blocked: no mass left"), "{table}");

    // The fit drops the failed point, never a zero.
    let fits = pipeline::fit_all(
        &s,
        dir.path(),
        &points,
        &again,
        &Default::default(),
        &repose::observe::Silent,
    )
    .unwrap();
    let m = fits[0].1.as_ref().unwrap();
    assert_eq!(m.n_runs, 4);
    assert!(m.dropped[0].reason.contains("blocked"));
    let saved = repose::fit::FittedModel::load(&dir.path().join("models/y.json")).unwrap();
    assert_eq!(&saved, m, "a saved model loads back identical");
    assert!((saved.predict(&[2.5]) - 5.0).abs() < 0.2);
}

#[test]
fn a_changed_design_under_stored_results_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let s = study();
    let points = pipeline::design_points(&s).unwrap();
    let store = Store::open(dir.path()).unwrap();
    let sim = Counting {
        calls: AtomicUsize::new(0),
        fail_at: 99,
        setup: None,
    };
    let opts = SimulateOptions {
        retry_failed: false,
    };
    pipeline::simulate(&s, &sim, &points, &store, &opts, &repose::observe::Silent).unwrap();
    let mut moved = points.clone();
    moved[1].1[0] = 1.5;
    let e = pipeline::simulate(&s, &sim, &moved, &store, &opts, &repose::observe::Silent)
        .unwrap_err()
        .to_string();
    assert!(e.contains("design has changed"), "{e}");
    // A damaged record is named, not silently redone.
    std::fs::write(store.point_path(3), "{ not json").unwrap();
    let e = pipeline::simulate(&s, &sim, &points, &store, &opts, &repose::observe::Silent)
        .unwrap_err()
        .to_string();
    assert!(e.contains("point-0004.json"), "{e}");
}

#[test]
fn runs_made_under_another_set_up_are_refused_not_reused() {
    let dir = tempfile::tempdir().unwrap();
    let s = study();
    let points = pipeline::design_points(&s).unwrap();
    let store = Store::open(dir.path()).unwrap();
    let opts = SimulateOptions {
        retry_failed: false,
    };
    let quiet = &repose::observe::Silent;
    let sim = |setup| Counting {
        calls: AtomicUsize::new(0),
        fail_at: usize::MAX,
        setup,
    };
    // Two points made before repose kept fingerprints: taken as they are.
    let legacy = sim(None);
    pipeline::simulate(&s, &legacy, &points[..2], &store, &opts, quiet).unwrap();
    assert!(store.load(0).unwrap().unwrap().setup.is_none());
    let a = sim(Some("scene-a"));
    pipeline::simulate(&s, &a, &points, &store, &opts, quiet).unwrap();
    assert_eq!(a.calls.load(Ordering::SeqCst), 3);
    assert_eq!(
        store.load(4).unwrap().unwrap().setup.as_deref(),
        Some("scene-a")
    );
    let before: Vec<String> = (0..5)
        .map(|i| std::fs::read_to_string(store.point_path(i)).unwrap())
        .collect();

    // The scene changed: the campaign stops before running anything, names
    // the first record it cannot use and says what to do.
    let b = sim(Some("scene-b"));
    let err = pipeline::simulate(&s, &b, &points, &store, &opts, quiet)
        .unwrap_err()
        .to_string();
    assert!(err.contains("point-0003.json"), "{err}");
    assert!(err.contains("another simulator set-up"), "{err}");
    assert!(err.contains("scene-a") && err.contains("scene-b"), "{err}");
    assert!(err.contains("another --out folder"), "{err}");
    assert_eq!(b.calls.load(Ordering::SeqCst), 0);
    let after: Vec<String> = (0..5)
        .map(|i| std::fs::read_to_string(store.point_path(i)).unwrap())
        .collect();
    assert_eq!(before, after, "no record may change");
    // The reading commands refuse the same way.
    let read = pipeline::load_records(&s, &points, &store, Some("scene-b"));
    assert!(read.unwrap_err().to_string().contains("point-0003.json"));
}

#[test]
fn the_dem_fingerprint_follows_the_scene_not_the_threads() {
    let dem = |extra: &str| {
        let text = format!(
            r#"
[study]
name = "fp"
[simulator]
kind = "dem"
{extra}
[scene.powder]
grains = 200
[[factors]]
name = "mu_r"
low = 0.1
high = 0.5
[design]
kind = "table"
points = [[0.1], [0.5]]
[[responses]]
name = "porosity_pct"
[fit]
model = "linear"
bootstrap = false
"#
        );
        let s = Study::from_text(&text, Origin::File(PathBuf::from("fp.toml"))).unwrap();
        pipeline::setup_fingerprint(&s).unwrap()
    };
    let base = dem("");
    assert_eq!(base, dem("threads = 2"), "threads do not change a run");
    let scene = |t: &str| dem(&format!("[scene.time]\n{t}"));
    assert_ne!(base, scene("step_fraction = 0.1"));
    assert_ne!(scene("step_fraction = 0.1"), scene("step_fraction = 0.11"));
}
