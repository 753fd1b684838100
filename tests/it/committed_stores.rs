//! The run stores committed under figures/ still belong to their studies:
//! every stored record was made under the set-up the study's simulator
//! prints now. A change to how a scene is written (a new setting, a
//! renamed key) changes every fingerprint and would orphan hours of
//! committed runs, which a user's `repose run` would then refuse. (Records
//! made before runs carried a fingerprint cannot tell, and pass.)

use std::path::Path;

use repose::pipeline;
use repose::store::Store;
use repose::study::Study;

/// (study, its committed store) for the studies on repose's own solver.
const STORES: &[(&str, &str)] = &[
    ("studies/quickstart.toml", "figures/quickstart"),
    ("studies/tradeoff-5g.toml", "figures/tradeoff-5g"),
    ("studies/stability-corner.toml", "figures/stability-corner"),
    (
        "studies/spherolac100-calibrate.toml",
        "figures/spherolac100-calibrate",
    ),
    (
        "studies/inhalac251-calibrate.toml",
        "figures/inhalac251-calibrate",
    ),
    (
        "studies/inhalac251-calibrate-wide.toml",
        "figures/inhalac251-calibrate-wide",
    ),
    (
        "studies/published-table3-fast.toml",
        "figures/published-scene/published-table3-fast",
    ),
    (
        "studies/published-validation-fast.toml",
        "figures/published-scene/published-validation-fast",
    ),
    (
        "studies/spherolac100-published-fast.toml",
        "figures/published-scene/spherolac100-published-fast",
    ),
];

#[test]
fn every_committed_run_was_made_under_its_studys_set_up() {
    for (study_path, dir) in STORES {
        let study = Study::load(Path::new(study_path)).unwrap();
        let sim = pipeline::build_simulator(&study).unwrap();
        let setup = sim
            .setup_fingerprint()
            .expect("the DEM scene prints its set-up");
        let points = pipeline::design_points(&study).unwrap();
        let store = Store::open(Path::new(dir)).unwrap();
        let records = pipeline::load_records(&study, &points, &store, Some(&setup))
            .unwrap_or_else(|e| panic!("{study_path} against {dir}: {e}"));
        let stored = records.iter().flatten().count();
        assert!(stored > 0, "{dir} holds no run of {study_path}");
    }
}
