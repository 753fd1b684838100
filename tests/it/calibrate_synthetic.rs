//! The calibration stage on surrogates whose inverses are known in closed
//! form: two separate solutions, an unreachable target, bounds and fixed
//! factors, interval coverage over seeded replications, and independence of
//! the thread count.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;

use repose::calibrate::confirm::ConfirmStatus;
use repose::calibrate::{CalibrationReport, Reach};
use repose::fit::terms::{full_quadratic, linear_model};
use repose::fit::{
    BootstrapSpec, FitOptions, FittedModel, ResponseData, TransformChoice, fit_response,
};
use repose::pipeline::calibrate;
use repose::sim::{RunRequest, RunResult, Simulator, Status};
use repose::study::{Origin, Study};

/// A study on factors a, b in [0, 1] with the given [calibration] text.
fn study(calibration: &str) -> Study {
    let text = format!(
        r#"
[study]
name = "synthetic"
seed = 11
[simulator]
kind = "replay"
table = "unused.csv"
[[factors]]
name = "a"
low = 0.0
high = 1.0
[[factors]]
name = "b"
low = 0.0
high = 1.0
[design]
kind = "table"
points = [[0.0, 0.0], [1.0, 1.0], [0.5, 0.5]]
[[responses]]
name = "y"
[[responses]]
name = "z"
{calibration}
"#
    );
    Study::from_text(&text, Origin::Embedded("synthetic")).expect("valid study")
}

/// A grid design over a, b.
fn grid(na: usize, nb: usize) -> Vec<Vec<f64>> {
    let mut x = Vec::new();
    for i in 0..na {
        for j in 0..nb {
            x.push(vec![i as f64 / (na - 1) as f64, j as f64 / (nb - 1) as f64]);
        }
    }
    x
}

fn fit(
    study: &Study,
    name: &str,
    x: &[Vec<f64>],
    y: &[f64],
    quadratic: bool,
    resamples: usize,
    seed: u64,
) -> FittedModel {
    let data = ResponseData {
        response: name.into(),
        unit: "-".into(),
        factors: study.factors.clone(),
        runs: (1..=x.len()).map(|i| i.to_string()).collect(),
        x: x.to_vec(),
        y: y.iter().map(|v| Ok(*v)).collect(),
    };
    let opts = FitOptions {
        terms: if quadratic {
            full_quadratic(2)
        } else {
            linear_model(2)
        },
        select: false,
        alpha: 0.05,
        transform: TransformChoice::None,
        bootstrap: Some(BootstrapSpec {
            resamples,
            ..BootstrapSpec::default()
        }),
        seed,
        exclude: vec![],
    };
    fit_response(&data, &opts).expect("fit")
}

/// A simulator that evaluates known functions (deterministic).
struct Exact;
impl Simulator for Exact {
    fn describe(&self) -> String {
        "exact test functions".into()
    }
    fn stochastic(&self) -> bool {
        false
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        let (a, b) = (req.values[0], req.values[1]);
        RunResult {
            status: Status::Done,
            failure: None,
            responses: [
                ("y".to_string(), two_roots(a, b)),
                ("z".to_string(), 5.0 + 2.0 * a - b),
            ]
            .into_iter()
            .collect(),
            missing: Default::default(),
            wall_s: 0.0,
            particle_steps: None,
            notes: vec![],
        }
    }
}

/// y = 10 + 40 (a − 0.5)² + 2b: at b = 0.5, y = 12.6 when (a − 0.5)² = 0.04,
/// i.e. a = 0.3 and a = 0.7.
fn two_roots(a: f64, b: f64) -> f64 {
    10.0 + 40.0 * (a - 0.5).powi(2) + 2.0 * b
}

fn assert_in_bounds(study: &Study, r: &CalibrationReport) {
    for s in &r.solutions {
        for (f, p) in study.factors.iter().zip(&s.point) {
            assert!(
                p.value >= f.low && p.value <= f.high,
                "{} = {} outside {}..{}",
                f.name,
                p.value,
                f.low,
                f.high
            );
        }
    }
}

fn two_root_models(st: &Study) -> Vec<FittedModel> {
    let x = grid(5, 3);
    let y: Vec<f64> = x.iter().map(|p| two_roots(p[0], p[1])).collect();
    let z: Vec<f64> = x.iter().map(|p| 5.0 + 2.0 * p[0] - p[1]).collect();
    vec![
        fit(st, "y", &x, &y, true, 100, 1),
        fit(st, "z", &x, &z, true, 100, 1),
    ]
}

fn check_two_roots(objective: &str) {
    let st = study(&format!(
        r#"[calibration]
fixed = {{ b = 0.5 }}
objective = "{objective}"
starts = 16
targets = [ {{ response = "y", value = 12.6, tolerance = 0.05 }} ]
"#
    ));
    let models = two_root_models(&st);
    let dir = tempfile::tempdir().unwrap();
    let r = calibrate(
        &st,
        &models,
        Some(&Exact),
        dir.path(),
        &repose::observe::Silent,
    )
    .unwrap();
    assert_eq!(r.status, Reach::Reached, "{}", r.message);
    let found: Vec<f64> = r
        .solutions
        .iter()
        .filter(|s| s.meets_targets)
        .map(|s| s.value("a").unwrap())
        .collect();
    // Both analytical roots, and nothing else that meets the target.
    for root in [0.3, 0.7] {
        assert!(
            found.iter().any(|a| (a - root).abs() < 1e-4),
            "{objective}: root {root} not among {found:?}"
        );
    }
    assert_eq!(found.len(), 2, "{objective}: {found:?}");
    // The fixed factor stays exactly where the study put it.
    for s in &r.solutions {
        assert_eq!(s.value("b"), Some(0.5));
    }
    assert_in_bounds(&st, &r);
    // The exact simulator reproduces the (exact) surrogate.
    assert_eq!(r.confirmation.runs.len(), 1);
    let row = &r.confirmation.rows[0];
    assert!(row.deviation_pct.unwrap().abs() < 1e-6, "{row:?}");
    for f in ["calibration.json", "solutions.csv", "confirmation.csv"] {
        assert!(dir.path().join("calibration").join(f).exists(), "{f}");
    }
}

#[test]
fn two_separate_inverses_are_both_found() {
    check_two_roots("least_squares");
}

#[test]
fn desirability_finds_both_inverses_too() {
    check_two_roots("desirability");
}

#[test]
fn unreachable_target_gives_the_nearest_point_and_residuals() {
    // y = 20 + 10a + 5b reaches at most 35 in the box; z = 5 + 2a − b is 6 at
    // (1, 1). The scaled objective (y − 50)² + (z − 6)² has both partial
    // derivatives negative at (1, 1) (−300 and −150), so its minimum over
    // the box is the corner (1, 1): residuals −15 and 0.
    let st = study(
        r#"[calibration]
starts = 16
targets = [
  { response = "y", value = 50.0, tolerance = 1.0 },
  { response = "z", value = 6.0, tolerance = 1.0 },
]
"#,
    );
    let x = grid(3, 3);
    let y: Vec<f64> = x.iter().map(|p| 20.0 + 10.0 * p[0] + 5.0 * p[1]).collect();
    let z: Vec<f64> = x.iter().map(|p| 5.0 + 2.0 * p[0] - p[1]).collect();
    let models = vec![
        fit(&st, "y", &x, &y, false, 100, 1),
        fit(&st, "z", &x, &z, false, 100, 1),
    ];
    let dir = tempfile::tempdir().unwrap();
    let r = calibrate(&st, &models, None, dir.path(), &repose::observe::Silent).unwrap();
    assert_eq!(r.status, Reach::Unreachable);
    assert!(r.message.starts_with("unreachable"), "{}", r.message);
    let best = r.chosen();
    assert!((best.value("a").unwrap() - 1.0).abs() < 1e-6, "{best:?}");
    assert!((best.value("b").unwrap() - 1.0).abs() < 1e-6, "{best:?}");
    assert!((best.targets[0].residual + 15.0).abs() < 1e-5, "{best:?}");
    assert!(!best.targets[0].met);
    assert!(best.targets[1].residual.abs() < 1e-5, "{best:?}");
    assert!(best.targets[1].met);
    assert_in_bounds(&st, &r);
    assert_eq!(r.confirmation.status, ConfirmStatus::NotRun);
}

/// A simulator that holds no run anywhere (like a replay table off its
/// design points).
struct Empty;
impl Simulator for Empty {
    fn describe(&self) -> String {
        "empty".into()
    }
    fn stochastic(&self) -> bool {
        false
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        RunResult::failed("no recorded run at this point", req.responses, 0.0)
    }
}

#[test]
fn a_simulator_without_the_point_cannot_confirm() {
    let st = study(
        r#"[calibration]
fixed = { b = 0.5 }
targets = [ { response = "y", value = 12.6, tolerance = 0.05 } ]
"#,
    );
    let models = two_root_models(&st);
    let dir = tempfile::tempdir().unwrap();
    let r = calibrate(
        &st,
        &models,
        Some(&Empty),
        dir.path(),
        &repose::observe::Silent,
    )
    .unwrap();
    assert_eq!(r.confirmation.status, ConfirmStatus::CannotConfirm);
    assert!(
        r.confirmation.headline().contains("no recorded run"),
        "{}",
        r.confirmation.headline()
    );
    assert!(
        r.confirmation
            .rows
            .iter()
            .all(|row| row.simulated.is_none())
    );
}

/// y = 30 + 20a + 3b + N(0, 1) on a 12 × 2 grid; target 42 with b = 0.5
/// gives the true a* = (42 − 30 − 1.5)/20 = 0.525.
fn coverage_replication(st: &Study, rep: u64) -> (f64, f64) {
    let x = grid(12, 2);
    let mut rng = Pcg64::seed_from_u64(1000 + rep);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let y: Vec<f64> = x
        .iter()
        .map(|p| 30.0 + 20.0 * p[0] + 3.0 * p[1] + noise.sample(&mut rng))
        .collect();
    let z: Vec<f64> = x.iter().map(|p| p[0] + p[1]).collect();
    let models = vec![
        fit(st, "y", &x, &y, false, 400, rep),
        fit(st, "z", &x, &z, false, 50, rep),
    ];
    let dir = tempfile::tempdir().unwrap();
    let r = calibrate(st, &models, None, dir.path(), &repose::observe::Silent).unwrap();
    let u = r.uncertainty.as_ref().expect("bootstrap intervals");
    let p = u.parameters.iter().find(|p| p.factor == "a").unwrap();
    (p.low, p.high)
}

#[test]
fn parameter_intervals_cover_the_truth_at_about_the_stated_rate() {
    let st = study(
        r#"[calibration]
fixed = { b = 0.5 }
starts = 4
targets = [ { response = "y", value = 42.0, tolerance = 0.5 } ]
"#,
    );
    let truth = 0.525;
    let reps = 200;
    let mut covered = 0;
    let mut width = 0.0;
    for rep in 0..reps {
        let (lo, hi) = coverage_replication(&st, rep);
        if lo <= truth && truth <= hi {
            covered += 1;
        }
        width += hi - lo;
    }
    let rate = covered as f64 / reps as f64;
    println!(
        "coverage {rate} over {reps} replications, mean width {:.4}",
        width / reps as f64
    );
    // Stated rate 0.95. With 200 replications the binomial SD is 0.015; the
    // percentile bootstrap on 21 residual df also runs slightly short (it
    // uses normal rather than t quantiles: about 0.94 expected), so accept
    // 0.89 to 0.99 (about 4 SDs below, 2.5 above 0.95). Intervals that
    // ignored the coefficient uncertainty, or the CI of the mean response
    // mistaken for the parameter's, would fall far outside.
    assert!(
        (0.89..=0.99).contains(&rate),
        "coverage {rate} (mean width {})",
        width / reps as f64
    );
    // The interval width agrees with the delta method: sd(a*) ≈ se(mean
    // prediction at the solution)/20; with 24 runs that is about
    // sqrt(1/24 + (0.525 − 0.5)²/Σ(a − ā)²)/20 ≈ 0.0103, so the 95 % width is
    // about 3.92 × 0.0103 = 0.040.
    let mean_width = width / reps as f64;
    assert!((0.03..0.05).contains(&mean_width), "{mean_width}");
}

#[test]
fn the_same_answer_for_any_thread_count() {
    let st = study(
        r#"[calibration]
fixed = { b = 0.5 }
targets = [ { response = "y", value = 12.6, tolerance = 0.05 } ]
"#,
    );
    let x = grid(5, 3);
    let mut rng = Pcg64::seed_from_u64(5);
    let noise = Normal::new(0.0, 0.1).unwrap();
    let y: Vec<f64> = x
        .iter()
        .map(|p| two_roots(p[0], p[1]) + noise.sample(&mut rng))
        .collect();
    let models = vec![fit(&st, "y", &x, &y, true, 300, 3)];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let mut r = pool.install(|| {
            calibrate(&st, &models, None, dir.path(), &repose::observe::Silent).unwrap()
        });
        r.wall_s = 0.0;
        r
    };
    let one = run(1);
    let two = run(3);
    assert!(one.uncertainty.is_some());
    assert_eq!(one, two);
}

/// The exact functions plus noise drawn from the run's seed; counts how
/// many of its runs were under way at once.
#[derive(Default)]
struct Noisy {
    running: std::sync::atomic::AtomicUsize,
    most: std::sync::atomic::AtomicUsize,
}
impl Simulator for Noisy {
    fn describe(&self) -> String {
        "exact test functions with seeded noise".into()
    }
    fn stochastic(&self) -> bool {
        true
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        use std::sync::atomic::Ordering::SeqCst;
        let now = self.running.fetch_add(1, SeqCst) + 1;
        self.most.fetch_max(now, SeqCst);
        std::thread::sleep(std::time::Duration::from_millis(50));
        self.running.fetch_sub(1, SeqCst);
        let mut r = Exact.run(req);
        let mut rng = Pcg64::seed_from_u64(req.seed);
        let noise = Normal::new(0.0, 0.01).unwrap();
        for v in r.responses.values_mut() {
            *v += noise.sample(&mut rng);
        }
        r
    }
}

#[test]
fn confirming_runs_go_side_by_side_and_give_the_same_records_in_order() {
    let st = study(
        r#"[calibration]
fixed = { b = 0.5 }
confirm_runs = 5
targets = [ { response = "y", value = 12.6, tolerance = 0.05 } ]
"#,
    );
    let models = two_root_models(&st);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let sim = Noisy::default();
        let r = pool.install(|| {
            calibrate(
                &st,
                &models,
                Some(&sim),
                dir.path(),
                &repose::observe::Silent,
            )
            .unwrap()
        });
        (r.confirmation.runs, sim.most.into_inner())
    };
    let (one, alone) = run(1);
    let (three, together) = run(3);
    assert_eq!(alone, 1);
    assert!(
        together >= 2,
        "at most {together} confirming run(s) at once"
    );
    assert_eq!(one.len(), 5);
    let labels: Vec<&str> = one.iter().map(|r| r.run.as_str()).collect();
    assert_eq!(
        labels,
        [
            "confirm-1",
            "confirm-2",
            "confirm-3",
            "confirm-4",
            "confirm-5"
        ]
    );
    // Five seeds, five different draws; the same at any thread count.
    let mut seeds: Vec<u64> = one.iter().map(|r| r.seed).collect();
    seeds.dedup();
    assert_eq!(seeds.len(), 5);
    let strip = |rs: &[repose::store::RunRecord]| -> Vec<String> {
        rs.iter()
            .map(|r| format!("{} {} {:?}", r.run, r.seed, r.result.responses))
            .collect()
    };
    assert_eq!(strip(&one), strip(&three));
}
