//! LIGGGHTS (Debian's `liggghts` 3.8) runs a three-point design of a very
//! small angle-of-repose scene (studies/liggghts-small.toml) through the
//! external simulator; repose measures the dumps. The checks are physical
//! bounds, not recorded numbers: monodisperse spheres pack between random
//! close packing (solid fraction 0.64, porosity 36 %; Scott & Kilgour 1969)
//! and random loose packing of very frictional spheres (0.555, porosity
//! 44.5 %; Onoda & Liniger 1990), and the control volume here comes within
//! one grain diameter of the 8 mm outlet pipe, whose wall layer is looser
//! still, so 36–55 %; friction loosens a packing, so porosity grows along
//! the design (which raises rolling and sliding friction together); the mass
//! flow is bounded by the mass inserted; the angle lies between 5° and 60°.
//!
//! Skips with a message when `liggghts` is missing and `CI` is not set; with
//! `CI` set a missing LIGGGHTS is a failure.

use std::process::Command;

use repose::pipeline::{self, SimulateOptions};
use repose::sim::Status;
use repose::store::Store;
use repose::study::Study;

fn have(tool: &str) -> bool {
    let found = Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var_os("CI").is_some() {
            panic!("CI is set but `{tool}` is not installed: run .ci/install-liggghts.sh");
        }
        eprintln!(
            "SKIPPED external_liggghts: `{tool}` is not installed (run .ci/install-liggghts.sh; with CI set this test fails instead)"
        );
    }
    found
}

#[test]
fn liggghts_runs_a_small_design() {
    if !have("liggghts") {
        return;
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/studies/liggghts-small.toml");
    let study = Study::load(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
    let sim = pipeline::build_simulator(&study).unwrap_or_else(|e| panic!("{e:#}"));
    let points = pipeline::design_points(&study).unwrap();
    let d = tempfile::tempdir().unwrap();
    let store = Store::open(d.path()).unwrap();
    let opts = SimulateOptions {
        retry_failed: false,
    };
    let recs: Vec<_> = pipeline::simulate(
        &study,
        sim.as_ref(),
        &points,
        &store,
        &opts,
        &repose::observe::Silent,
    )
    .unwrap()
    .into_iter()
    .map(Option::unwrap)
    .collect();
    let mut aor = Vec::new();
    let mut porosity = Vec::new();
    for r in &recs {
        eprintln!(
            "run {} {:?}: {:?} missing {:?} in {:.1} s ({:?})",
            r.run, r.values, r.result.responses, r.result.missing, r.result.wall_s, r.result.notes
        );
        assert_eq!(r.result.status, Status::Done, "{:?}", r.result.failure);
        let phi = r.result.responses["porosity_pct"];
        assert!((36.0..=55.0).contains(&phi), "porosity {phi} %");
        porosity.push(phi);
        let mdot = r.result.responses["mdot_g_per_25ms"];
        // 800 grains of 1 mm at 1536.1 kg/m³ = 0.643 g in all; through an
        // 8 mm outlet (Beverloo, C = 0.58, k = 1.5, bulk 900 kg/m³: about
        // 0.14 g per 25 ms) the discharge takes several 25 ms samples.
        assert!(mdot > 0.02 && mdot < 0.643, "mass flow {mdot} g/25 ms");
        let a = r.result.responses["aor_deg"];
        assert!((5.0..=60.0).contains(&a), "angle of repose {a}°");
        aor.push(a);
    }
    // The angle of a heap of 800 grains is not compared between points:
    // two LIGGGHTS runs of the same point with identical fills gave 19.3°
    // and 15.2° (the heap's last grains settle chaotically), as large as the
    // effect of friction over this design.
    eprintln!("angles of repose along the design: {aor:?}");
    assert!(
        porosity[2] > porosity[0],
        "porosity should grow with friction: {porosity:?}"
    );
}
