//! The calibration of the published free-flowing campaign (El-Kassem et al.
//! 2020, SpheroLac 100, Table 3), replayed: mu_s fixed at 0.61, log10 Y at
//! 7.41 and d at 690 µm; targets AoR 33° and porosity 50.65 % (the study
//! file) or 50 % (a rounder target). Run with `-- --nocapture` to see the
//! calibrated mu_r and e with their intervals.

use std::path::Path;

use repose::calibrate::confirm::ConfirmStatus;
use repose::calibrate::{CalibrationReport, Reach};
use repose::pipeline::calibrate;
use repose::pipeline::{self, FitOverrides, SimulateOptions};
use repose::store::Store;
use repose::study::Study;

fn study_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/spherolac100-paper.toml")
}

fn describe(label: &str, r: &CalibrationReport) {
    println!("== {label}: {}", r.message);
    if let Some(u) = &r.uncertainty {
        for p in &u.parameters {
            println!(
                "   {} = {:.4}  ({:.0} % interval {:.4} to {:.4}, {} bootstrap models, {} unmet)",
                p.factor,
                p.value,
                u.level * 100.0,
                p.low,
                p.high,
                u.models,
                u.unmet
            );
        }
    }
    for t in &r.chosen().targets {
        println!(
            "   {}: target {}, predicted {:.4}, residual {:+.4}",
            t.response, t.target, t.predicted, t.residual
        );
    }
    for s in r.solutions.iter().take(5) {
        println!(
            "   solution #{} objective {:.3e} meets {} starts {}: mu_r {:.4}, e {:.4}",
            s.rank,
            s.objective,
            s.meets_targets,
            s.starts,
            s.value("mu_r").unwrap(),
            s.value("e").unwrap()
        );
    }
    println!("   confirmation: {}", r.confirmation.headline());
    println!("   wall {:.3} s", r.wall_s);
}

fn check(study: &Study, r: &CalibrationReport) {
    let chosen = r.chosen();
    // Fixed factors stay exactly where the study puts them.
    assert_eq!(chosen.value("mu_s"), Some(0.61));
    assert_eq!(chosen.value("log_y"), Some(7.41));
    assert_eq!(chosen.value("d_um"), Some(690.0));
    for s in &r.solutions {
        for (f, p) in study.factors.iter().zip(&s.point) {
            assert!(p.value >= f.low && p.value <= f.high, "{p:?}");
        }
    }
    if r.status == Reach::Reached {
        for t in &chosen.targets {
            assert!(t.met, "{t:?}");
        }
    }
    let u = r.uncertainty.as_ref().expect("the study bootstraps");
    for p in &u.parameters {
        assert!(p.low <= p.value && p.value <= p.high, "{p:?}");
    }
    // A replay cannot run the answer: no invented value, and no claim to
    // have confirmed it.
    assert_eq!(r.confirmation.status, ConfirmStatus::NotRun);
    assert!(
        r.confirmation
            .reason
            .as_deref()
            .is_some_and(|w| w.contains("replays recorded runs")),
        "{:?}",
        r.confirmation.reason
    );
}

#[test]
fn spherolac100_replay_calibration() {
    let mut study = Study::load(&study_path()).expect("study");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let points = pipeline::design_points(&study).unwrap();
    let store = Store::open(out).unwrap();
    let sim = pipeline::build_simulator(&study).unwrap();
    let opts = SimulateOptions {
        retry_failed: false,
    };
    let records = pipeline::simulate(
        &study,
        sim.as_ref(),
        &points,
        &store,
        &opts,
        &repose::observe::Silent,
    )
    .unwrap();
    let fits = pipeline::fit_all(
        &study,
        out,
        &points,
        &records,
        &FitOverrides::default(),
        &repose::observe::Silent,
    )
    .unwrap();
    let models: Vec<_> = fits.into_iter().filter_map(|(_, f)| f.ok()).collect();
    assert_eq!(models.len(), 5);

    let file = calibrate(
        &study,
        &models,
        Some(sim.as_ref()),
        out,
        &repose::observe::Silent,
    )
    .unwrap();
    describe("porosity 50.65 % (study file)", &file);
    check(&study, &file);

    let cal = study.calibration.as_mut().unwrap();
    let por = cal
        .targets
        .iter_mut()
        .find(|t| t.response == "porosity_pct")
        .unwrap();
    por.value = 50.0;
    let issue = calibrate(
        &study,
        &models,
        Some(sim.as_ref()),
        out,
        &repose::observe::Silent,
    )
    .unwrap();
    describe("porosity 50 %", &issue);
    check(&study, &issue);
}
