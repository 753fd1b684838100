//! The cost model against runs that were made: the prior particle-steps of
//! the scene (scene::cost) for every finished run of the committed 5 g
//! scene trade (figures/tradeoff-5g: every setting, mass, grain size,
//! stiffness and step), and the campaign estimate calibrated by them.

use std::path::Path;

use repose::pipeline;
use repose::store::Store;
use repose::study::Study;

#[test]
fn the_prior_predicts_the_committed_runs_particle_steps() {
    let study = Study::load(Path::new("studies/tradeoff-5g.toml")).unwrap();
    let points = pipeline::design_points(&study).unwrap();
    let store = Store::open(Path::new("figures/tradeoff-5g")).unwrap();
    let records = pipeline::load_records(&study, &points, &store, None).unwrap();
    let sim = pipeline::build_simulator(&study).unwrap();
    let c = pipeline::cost::estimate(&study, sim.as_ref(), &points, &records).unwrap();
    assert!(c.done_runs >= 40, "{} runs measured", c.done_runs);
    // Over all the finished runs together, and run by run (the scale is
    // the median of measured / prior).
    let total = c.done_particle_steps / c.done_prior;
    assert!((total - 1.0).abs() < 0.2, "measured / prior = {total}");
    assert!((c.scale - 1.0).abs() < 0.2, "median ratio {}", c.scale);
    println!(
        "{} runs: measured {:.3e}, prior {:.3e} ({:+.1} %), median ratio {:.3}",
        c.done_runs,
        c.done_particle_steps,
        c.done_prior,
        100.0 * (total - 1.0),
        c.scale
    );
}

#[test]
fn check_prints_the_cost_and_names_a_missing_scene() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("s.toml");
    std::fs::write(
        &p,
        "[study]\nname = \"noscene\"\n[simulator]\nkind = \"dem\"\nthreads = 1\n[[factors]]\nname = \"mu_r\"\nlow = 0.1\nhigh = 0.7\n[design]\nkind = \"full_factorial\"\n[[responses]]\nname = \"aor_deg\"\n[fit]\nmodel = \"linear\"\n",
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["check", &p.display().to_string()])
        .output()
        .unwrap();
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("has no [scene]"), "{t}");
    assert!(
        t.contains("estimated cost of the 3 runs to go") && t.contains("CPU-hours"),
        "{t}"
    );
}
