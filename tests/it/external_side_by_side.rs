//! The same small scene (studies/liggghts-small.toml, its middle point) in
//! repose's own DEM (`scene::run_scene`) and in LIGGGHTS (the external
//! simulator), measured by the same code: angle of repose, porosity, mass
//! flow and wall time side by side. A measurement, not a regression test:
//! run it by hand with
//! `cargo test --release --test it external_side_by_side:: -- --ignored --nocapture`.
//! It fails only if either simulator fails to give the three responses.

use std::path::Path;

use repose::pipeline;
use repose::scene::{SceneParams, SceneSettings, run_scene};
use repose::sim::{RunRequest, Status};
use repose::study::Study;

#[test]
#[ignore = "a measurement for the report: minutes of two DEM codes"]
fn same_scene_in_repose_and_liggghts() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/liggghts-small.toml"
    ));
    let study = Study::load(path).unwrap_or_else(|e| panic!("{e}"));
    let points = pipeline::design_points(&study).unwrap();
    let index = 1;
    let (run, x) = &points[index];
    let names = study.factor_names();
    let wanted: Vec<String> = ["aor_deg", "porosity_pct", "mdot_g_per_25ms"]
        .map(String::from)
        .to_vec();
    let seed = pipeline::run_seed(study.seed, index);

    let settings =
        SceneSettings::from_table(study.scene.as_ref().unwrap(), path.parent().unwrap()).unwrap();
    let mut params = SceneParams::new();
    for (n, v) in names.iter().zip(x) {
        params.set(n, *v).unwrap();
    }
    let own = run_scene(&settings, &params, &wanted, seed, None).unwrap_or_else(|e| panic!("{e}"));
    assert!(own.blocked.is_none(), "repose: {:?}", own.blocked);

    let sim = pipeline::build_simulator(&study).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let lig = sim.run(&RunRequest {
        index,
        run,
        values: x,
        factor_names: &names,
        seed,
        work_dir: dir.path(),
        responses: &wanted,
    });
    assert_eq!(lig.status, Status::Done, "{:?}", lig.failure);

    println!("point {run}: {names:?} = {x:?}, {} grains", own.grains);
    println!("| | repose DEM | LIGGGHTS 3.8 |\n|---|---|---|");
    for w in &wanted {
        let a = own
            .responses
            .get(w)
            .map_or("—".into(), |v| format!("{v:.3}"));
        let b = lig
            .responses
            .get(w)
            .map_or("—".into(), |v| format!("{v:.3}"));
        println!("| {w} | {a} | {b} |");
    }
    println!(
        "| wall time, s | {:.1} | {:.1} |\n| particle-steps | {:.3e} | {:.3e} |\n| dt, s | {:.4e} | (same rule) |",
        own.wall_seconds,
        lig.wall_s,
        own.particle_steps as f64,
        lig.particle_steps.unwrap_or(f64::NAN),
        own.dt_s
    );
    println!(
        "repose warnings: {:?}\nrepose stages: {:?}\nLIGGGHTS notes: {:?}",
        own.warnings, own.stages, lig.notes
    );
    for w in &wanted {
        assert!(
            own.responses.contains_key(w),
            "repose gave no {w}: {:?}",
            own.warnings
        );
        assert!(
            lig.responses.contains_key(w),
            "LIGGGHTS gave no {w}: {:?}",
            lig.missing
        );
    }
}
