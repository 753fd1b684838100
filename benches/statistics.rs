//! Benchmarks of the statistics layer (`cargo bench --bench statistics`).
//! Prints figures; asserts nothing about time.
//!
//! fit: the cohesive published table (53 runs, 2 blocked, 6 factors), full
//! quadratic (28 terms) fit, hierarchical backward elimination and a
//! 2000-resample residual bootstrap of the selected model — the pipeline
//! that tests/fit_statsmodels.rs checks against statsmodels + numpy (about
//! 0.3 s there).

use std::path::PathBuf;
use std::time::Instant;

use repose::pipeline::{self, FitOverrides};
use repose::study::Study;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let study = Study::load(&PathBuf::from("studies/inhalac251-paper.toml")).expect("study");
    let points = pipeline::design_points(&study).expect("design");
    let dir = std::env::temp_dir().join("repose-bench-fit");
    let store = repose::store::Store::open(&dir).expect("store");
    let sim = pipeline::build_simulator(&study).expect("replay");
    let opts = pipeline::SimulateOptions {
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
    .expect("replay");
    let data = pipeline::response_data(&study, "aor_deg", &points, &records);
    let fit_opts =
        pipeline::fit_options(&study, "aor_deg", &FitOverrides::default()).expect("options");
    let threads = rayon::current_num_threads();
    let mut times = Vec::new();
    for _ in 0..21 {
        let t0 = Instant::now();
        let m = repose::fit::fit_response(&data, &fit_opts).expect("fit");
        times.push(t0.elapsed().as_secs_f64());
        assert_eq!(m.bootstrap.as_ref().map(|b| b.draws.len()), Some(2000));
    }
    println!(
        "fit+select+bootstrap(2000) cohesive aor_deg 51x28: median {:.4} s, min {:.4} s over 21 runs, {threads} threads",
        median(times.clone()),
        times.iter().cloned().fold(f64::INFINITY, f64::min)
    );
    let mut all = Vec::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        pipeline::fit_all(
            &study,
            &dir,
            &points,
            &records,
            &FitOverrides::default(),
            &repose::observe::Silent,
        )
        .expect("fit all");
        all.push(t0.elapsed().as_secs_f64());
    }
    println!(
        "all five responses with tables written: median {:.4} s",
        median(all)
    );
}
