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

/// Runs every point of a study file of the repository and returns their
/// records, each asserted done.
fn run_study(file: &str) -> Vec<repose::store::RunRecord> {
    let path = format!("{}/studies/{file}", env!("CARGO_MANIFEST_DIR"));
    let study = Study::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    let sim = pipeline::build_simulator(&study).unwrap_or_else(|e| panic!("{e:#}"));
    let points = pipeline::design_points(&study).unwrap();
    let d = tempfile::tempdir().unwrap();
    let store = Store::open(d.path()).unwrap();
    let opts = SimulateOptions {
        retry_failed: false,
    };
    pipeline::simulate(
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
    .inspect(|r| {
        eprintln!(
            "run {} {:?}: {:?} missing {:?} in {:.1} s ({:?})",
            r.run, r.values, r.result.responses, r.result.missing, r.result.wall_s, r.result.notes
        );
        assert_eq!(r.result.status, Status::Done, "{:?}", r.result.failure);
    })
    .collect()
}

/// The published protocol (templates/liggghts/in.aor-published) on 0.3 g
/// of the fast published scene (studies/liggghts-published-small.toml):
/// LIGGGHTS runs it through and repose measures the published responses
/// from its dumps. Bounds, not recorded numbers: the bed in the outlet pipe
/// lies between the densest packing of spheres in a narrow pipe and a loose
/// one (the clip of whole grains in 3 mm of a 7 mm pipe: 30–70 %); the flow
/// over the whole discharge is at most the 0.3 g inserted per 25 ms; the
/// grains fall 60 mm, so their kinetic energy is positive and below that
/// of the whole powder falling the whole way each 25 ms; the angle of the
/// small heap lies between 0° (no heap) and 60°.
#[test]
fn liggghts_runs_the_published_protocol() {
    if !have("liggghts") {
        return;
    }
    let recs = run_study("liggghts-published-small.toml");
    let r = &recs[0].result;
    let phi = r.responses["porosity_funnel_pct"];
    assert!((30.0..=70.0).contains(&phi), "porosity {phi} %");
    let mdot = r.responses["mdot_total_g_per_25ms"];
    assert!(mdot > 0.0 && mdot <= 0.3 + 1e-9, "mass flow {mdot} g/25 ms");
    // 0.3 g falling 60 mm: 0.18 mJ; NA-TKE is a mean energy over the
    // discharge time, in mJ/s.
    let na = r.responses["na_tke_total_mj_per_s"];
    assert!(na > 0.0 && na < 0.18 / 0.025, "NA-TKE {na} mJ/s");
    let a = r.responses["aor_side_deg"];
    assert!((0.0..=60.0).contains(&a), "side-view angle {a}°");
}

/// The first template runs the first protocol only: the published scene
/// through it is refused where the study is loaded, naming the setting and
/// the template that runs it. (No LIGGGHTS needed.)
#[test]
fn the_first_template_refuses_the_published_protocol() {
    let root = env!("CARGO_MANIFEST_DIR");
    let d = tempfile::tempdir().unwrap();
    let study = d.path().join("study.toml");
    std::fs::write(
        &study,
        format!(
            "[study]\nname = \"refused\"\n\n[simulator]\nkind = \"external\"\ncommand = [\"liggghts\", \"-in\", \"{{{{input}}}}\"]\ntemplate = \"{root}/templates/liggghts/in.aor\"\n[simulator.output]\nkind = \"liggghts_dump\"\n\n[scene]\npreset = \"{root}/studies/scene-published-fast.toml\"\n\n[[factors]]\nname = \"mu_s\"\nlow = 0.1\nhigh = 0.85\n\n[design]\nkind = \"table\"\npoints = [[0.5]]\n\n[[responses]]\nname = \"aor_side_deg\"\n"
        ),
    )
    .unwrap();
    let study = Study::load(&study).unwrap_or_else(|e| panic!("{e}"));
    let e = match pipeline::build_simulator(&study) {
        Ok(_) => panic!("the published scene through in.aor was accepted"),
        Err(e) => format!("{e:#}"),
    };
    assert!(e.contains("insertion_s"), "{e}");
    assert!(e.contains("in.aor-published"), "{e}");
    assert!(e.contains("study.toml"), "{e}");
}

#[test]
fn liggghts_runs_a_small_design() {
    if !have("liggghts") {
        return;
    }
    // Each record printed and asserted done.
    let recs = run_study("liggghts-small.toml");
    let mut aor = Vec::new();
    let mut porosity = Vec::new();
    for r in &recs {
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

/// LIGGGHTS' count of a pour's particle-steps, from its log, against
/// repose's own count of the same run: the published protocol pours the
/// grains over 1 s in both programs, at the same step, for the same
/// simulated time (the committed cross-check runs at L, Table 3's run 24;
/// `figures/crosscheck_published_liggghts.md`). Counting every grain from
/// the pour's first step, as the loops' last atom counts do, gave 29 % more.
#[test]
fn liggghts_counts_a_pour_as_repose_does() {
    let runs = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("figures/crosscheck_published_liggghts_runs");
    let log = std::fs::read_to_string(runs.join("liggghts/point-0001/log.liggghts")).unwrap();
    let liggghts = repose::sim::external::liggghts::log_particle_steps(&log).unwrap();
    let record: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(runs.join("repose/point-0001.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(record["run"], "L/1");
    let repose = record["result"]["particle_steps"].as_f64().unwrap();
    let ratio = liggghts / repose;
    assert!(
        (0.98..1.03).contains(&ratio),
        "LIGGGHTS {liggghts:e} against repose {repose:e} particle-steps"
    );
}
