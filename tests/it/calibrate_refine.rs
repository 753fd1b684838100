//! Adaptive refinement end to end, on a noisy simulator whose truth a
//! quadratic cannot follow over the whole box (a tanh step in `a`): the
//! first design's global fit misses the answer, the rounds add D-optimal
//! runs around the solutions, refit locally and converge to the point
//! where the simulator itself meets the targets. Run again, the chain
//! adds no run and gives the same answer.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;

use repose::calibrate::refine::StopReason;
use repose::layout::OutputLayout;
use repose::observe::Silent;
use repose::pipeline::{RunOptions, run_study_with};
use repose::sim::{RunRequest, RunResult, Simulator, Status};
use repose::study::{Origin, Study};

/// y rises steeply through a = 0.3 (tanh), z is quadratic; both noisy.
struct Step;

fn truth(a: f64, b: f64) -> (f64, f64) {
    (
        30.0 + 8.0 * (6.0 * (a - 0.3)).tanh() + 3.0 * b,
        48.0 + 4.0 * b * b - 2.0 * a + 1.5 * a * b,
    )
}

/// The true answer for the targets below.
const ANSWER: (f64, f64) = (0.22, 0.6);

impl Simulator for Step {
    fn describe(&self) -> String {
        "tanh step with noise".into()
    }
    fn stochastic(&self) -> bool {
        true
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        let (y, z) = truth(req.values[0], req.values[1]);
        let mut rng = Pcg64::seed_from_u64(req.seed);
        let noise = Normal::new(0.0, 0.1).unwrap();
        RunResult {
            status: Status::Done,
            failure: None,
            responses: [
                ("y".to_string(), y + noise.sample(&mut rng)),
                ("z".to_string(), z + noise.sample(&mut rng)),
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

fn study() -> Study {
    let (y, z) = truth(ANSWER.0, ANSWER.1);
    study_with_targets(y, z)
}

fn study_with_targets(y: f64, z: f64) -> Study {
    Study::from_text(&study_text(y, z), Origin::Embedded("refine")).expect("valid study")
}

fn study_text(y: f64, z: f64) -> String {
    format!(
        r#"
[study]
name = "refine"
seed = 5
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
points = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 0.5], [0.5, 0.5], [1.0, 0.5], [0.0, 1.0], [0.5, 1.0], [1.0, 1.0], [0.5, 0.5]]
[[responses]]
name = "y"
[[responses]]
name = "z"
[fit]
select = false
[calibration]
confirm_runs = 2
refine = {{ budget = 60, rounds = 5, tolerance = {{ a = 0.1, b = 0.1 }} }}
[[calibration.targets]]
response = "y"
value = {y}
tolerance = 0.3
[[calibration.targets]]
response = "z"
value = {z}
tolerance = 0.3
"#
    )
}

#[test]
fn refinement_converges_where_the_first_design_misses_and_resumes() {
    let study = study();
    let dir = tempfile::tempdir().unwrap();
    let layout = OutputLayout::new(dir.path());
    let run = || {
        run_study_with(&study, &layout, &Step, &RunOptions::default(), &Silent).expect("chain runs")
    };
    let first = run();
    let h = first.refinement.as_ref().expect("the calibration refines");
    let cal = first.calibration.as_ref().unwrap().as_ref().unwrap();
    let point = |c: &repose::calibrate::CalibrationReport| {
        let v = |n: &str| c.chosen().point.iter().find(|p| p.name == n).unwrap().value;
        (v("a"), v("b"))
    };
    let dist = |p: (f64, f64)| (p.0 - ANSWER.0).hypot(p.1 - ANSWER.1);
    for r in &h.rounds {
        eprintln!(
            "round {}: {} runs, chosen {:?}, missing {:?}",
            r.round, r.runs_used, r.chosen, r.missing
        );
    }
    let r0 = &h.rounds[0];
    let first_dist = dist((r0.chosen[0].1, r0.chosen[1].1));
    let last = point(cal);
    assert!(h.rounds.len() >= 2, "{h:#?}");
    assert_eq!(h.stop, StopReason::Converged, "{:#?}", h.rounds);
    assert!(dist(last) < 0.05, "final {last:?}, answer {ANSWER:?}");
    assert!(dist(last) < first_dist, "round 0 at {first_dist}");
    // Every round is on disk, and the runs it took are in the store.
    for r in &h.rounds {
        assert!(
            dir.path()
                .join(format!("refine/round-{}.json", r.round))
                .exists()
        );
    }
    assert!(dir.path().join("refine/points.csv").exists());
    assert!(dir.path().join("refine/regions.svg").exists());
    let runs_after = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "json")
        })
        .count();
    assert_eq!(runs_after, first.records.len());
    assert!(h.rounds.last().unwrap().runs_used <= 60);
    // Runs used: the design, the added points and each round's confirming
    // runs, each once (the confirming runs kept as data are not counted
    // twice).
    let added: usize = h.rounds.iter().map(|r| r.added.len()).sum();
    let confirming = 2 * h.rounds.len();
    assert_eq!(h.rounds.last().unwrap().runs_used, 10 + added + confirming);
    // Again: the same rounds, no new run.
    let again = run();
    let h2 = again.refinement.as_ref().unwrap();
    assert_eq!(h2.rounds.len(), h.rounds.len());
    assert_eq!(
        point(again.calibration.as_ref().unwrap().as_ref().unwrap()),
        last
    );
    let runs_again = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "json")
        })
        .count();
    assert_eq!(runs_again, runs_after);
}

#[test]
fn a_target_beyond_the_simulator_stops_as_unreachable_without_more_runs() {
    // y never exceeds 41 in the box: a target of 45 cannot be met, and the
    // confirming runs at the nearest point miss it as the models do.
    let study = study_with_targets(45.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let layout = OutputLayout::new(dir.path());
    let out = run_study_with(&study, &layout, &Step, &RunOptions::default(), &Silent).unwrap();
    let h = out.refinement.expect("refines");
    assert_eq!(h.stop, StopReason::Unreachable, "{:#?}", h.rounds);
    // It stops as soon as the simulator agrees (here after one round that
    // mended the global model at the corner), long before the budget.
    assert!(h.rounds.len() <= 2, "{:#?}", h.rounds);
    assert!(h.rounds.last().unwrap().runs_used < 30);
    // The nearest point lies where the tanh step has saturated.
    let a = h.rounds.last().unwrap().chosen[0].1;
    assert!(a > 0.6, "nearest point a = {a}");
}

/// A study with `[calibration.reference]` reports its answer beside the
/// reference's: the calibrated values with their intervals, the runs each
/// took (counted from the records: design, refinement and confirming) and
/// the hours.
#[test]
fn the_report_sets_the_answer_beside_the_reference() {
    let (y, z) = truth(ANSWER.0, ANSWER.1);
    let text = format!(
        "{}\n[calibration.reference]\nsource = \"the true answer\"\nvalues = {{ a = {}, b = {} }}\nruns = 40\nwall_hours = 320\ncpus = 32\n",
        study_text(y, z),
        ANSWER.0,
        ANSWER.1
    );
    let study = Study::from_text(&text, Origin::Embedded("refine")).expect("valid study");
    let dir = tempfile::tempdir().unwrap();
    let layout = OutputLayout::new(dir.path());
    let out = run_study_with(&study, &layout, &Step, &RunOptions::default(), &Silent).unwrap();
    let report = std::fs::read_to_string(out.report.unwrap()).unwrap();
    let at = report
        .find("## Against the reference")
        .expect("the section is there");
    let section = &report[at..];
    assert!(section.contains("Reference: the true answer."), "{section}");
    assert!(section.contains("| a | "), "{section}");
    assert!(
        section.contains("| 0.2200 |"),
        "the reference's a: {section}"
    );
    assert!(
        section.contains("| 0.6000 |"),
        "the reference's b: {section}"
    );
    let confirming = out
        .calibration
        .as_ref()
        .unwrap()
        .as_ref()
        .unwrap()
        .confirmation
        .runs
        .len();
    let runs = out.records.iter().flatten().count();
    assert!(confirming >= 2);
    assert!(
        section.contains(&format!(
            "| simulator runs | {} ({runs} design and refinement, {confirming} confirming) | 40 |",
            runs + confirming
        )),
        "{section}"
    );
    assert!(
        section.contains("320 h on 32 CPUs (10240 CPU-hours)"),
        "{section}"
    );
    assert!(
        section.contains("| particle-steps | not counted |"),
        "{section}"
    );
}

/// The step simulator, but at the design's corner a = 0, b = 1 the
/// simulator gives both targets of the unreachable study above (a narrow
/// peak the quadratics smooth away): a stored run meets every target
/// while the models, and the confirming runs at their nearest point, say
/// the targets are out of reach.
struct StepWithPeak;

impl Simulator for StepWithPeak {
    fn describe(&self) -> String {
        "tanh step with a peak at (0, 1)".into()
    }
    fn stochastic(&self) -> bool {
        true
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        let mut r = Step.run(req);
        let (a, b) = (req.values[0], req.values[1]);
        let peak = (-(a * a + (1.0 - b) * (1.0 - b)) / 0.002).exp();
        let (y, z) = truth(a, b);
        *r.responses.get_mut("y").unwrap() += peak * (45.0 - y);
        *r.responses.get_mut("z").unwrap() += peak * (50.0 - z);
        r
    }
}

#[test]
fn a_stored_run_that_meets_every_target_keeps_the_refinement_going_around_it() {
    let study = study_with_targets(45.0, 50.0);
    let dir = tempfile::tempdir().unwrap();
    let layout = OutputLayout::new(dir.path());
    let out = run_study_with(
        &study,
        &layout,
        &StepWithPeak,
        &RunOptions::default(),
        &Silent,
    )
    .unwrap();
    let h = out.refinement.expect("refines");
    let r0 = &h.rounds[0];
    // The design's seventh run, (0, 1), met both targets.
    assert!(r0.regions.is_empty(), "{r0:#?}");
    assert_eq!(r0.verdict.met_by_run.as_deref(), Some("7"), "{r0:#?}");
    // The confirming runs at the models' nearest point agree with the
    // models, which alone would stop the refinement as unreachable; the
    // stored run says otherwise, so the targets are not called out of
    // reach ...
    assert!(r0.verdict.simulator_out_of_reach, "{r0:#?}");
    assert_ne!(h.stop, StopReason::Unreachable, "{:#?}", h.rounds);
    assert!(h.rounds.len() >= 2, "{:#?}", h.rounds);
    // ... and the next round looks around that run, not around the models'
    // nearest point at high a.
    let r1 = &h.rounds[1];
    let span = |name: &str| {
        let &(_, lo, hi) = r1.trust_region.iter().find(|t| t.0 == name).unwrap();
        (lo, hi)
    };
    let (a_lo, a_hi) = span("a");
    let (b_lo, b_hi) = span("b");
    assert!(a_lo <= 0.0 && a_hi < 0.6, "a in [{a_lo}, {a_hi}]");
    assert!(b_lo > 0.4 && b_hi >= 1.0, "b in [{b_lo}, {b_hi}]");
    let report = std::fs::read_to_string(out.report.unwrap()).unwrap();
    assert!(
        report.contains("but run 7 met every target"),
        "the report says why the refinement went on"
    );
}
