//! Property tests over the three parsers a user feeds by hand: the study
//! loader, the model loader and `predict --at`. Random edits of a good
//! input (bytes cut, TOML and JSON tokens and extreme numbers put in) must
//! give a value or an error, never a panic, and an accepted study must
//! also get through its simulator's and its stages' checks without one.
//!
//! The test suite runs 256 cases of each from a fixed seed, so every run
//! of the suite tries the same inputs; a longer or another search runs the
//! same code, e.g. `PROPTEST_CASES=200000 PROPTEST_RNG_SEED=7 cargo test
//! --release --test it fuzz_inputs` (the book's troubleshooting chapter).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use proptest::prelude::*;
use repose::fit::FittedModel;
use repose::study::{Origin, Study};

const TOKENS: &[&str] = &[
    "[",
    "]",
    "[[",
    "]]",
    "=",
    "\"",
    "{",
    "}",
    ",",
    "\n",
    "#",
    ".",
    "-",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1",
    "0",
    "1e-320",
    "18446744073709551616",
    "9999999999",
    "\"\"",
    "true",
    "[factors]",
    "[[factors]]",
    "[scene.powder]",
    "name = \"x\"",
    "low = ",
    "high = ",
    "\u{7}",
    "é",
    "null",
    "[]",
    "{}",
];

/// Edits of `base`: each (position, cut length, token) cuts bytes at a
/// character boundary and inserts a token there.
fn edited(base: &str, edits: &[(usize, usize, usize)]) -> String {
    let mut s = base.to_string();
    for &(pos, cut, tok) in edits {
        let mut at = pos % (s.len() + 1);
        while !s.is_char_boundary(at) {
            at -= 1;
        }
        let mut end = (at + cut % 12).min(s.len());
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s.replace_range(at..end, TOKENS[tok % TOKENS.len()]);
    }
    s
}

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// The seed of the suite's search, unless `PROPTEST_RNG_SEED` names another.
const FUZZ_SEED: u64 = 20_200_736;

/// proptest's configuration from the environment (`PROPTEST_CASES`,
/// default 256; `PROPTEST_RNG_SEED`), seeded by [`FUZZ_SEED`] when no seed
/// is given, with no failure files written into the tree.
fn config() -> ProptestConfig {
    let base = ProptestConfig::default();
    let rng_seed = match base.rng_seed {
        proptest::test_runner::RngSeed::Random => proptest::test_runner::RngSeed::Fixed(FUZZ_SEED),
        given => given,
    };
    ProptestConfig {
        rng_seed,
        failure_persistence: None,
        ..base
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_study_loader_never_panics(edits in prop::collection::vec((0usize..4000, 0usize..12, 0usize..64), 1..6)) {
        let base = std::fs::read_to_string(fixtures().join("malformed/base.toml")).unwrap();
        let text = edited(&base, &edits);
        let origin = Origin::File(fixtures().join("malformed/fuzzed.toml"));
        let r = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(study) = Study::from_text(&text, origin) {
                // Past the loader: what `check` does next, without running.
                let _ = repose::pipeline::build_simulator(&study);
                let _ = repose::pipeline::uncertainty::check(&study);
            }
        }));
        prop_assert!(r.is_ok(), "panicked on:\n{text}");
    }

    #[test]
    fn the_model_loader_never_panics(edits in prop::collection::vec((0usize..20000, 0usize..12, 0usize..64), 1..6)) {
        let base = std::fs::read_to_string(fixtures().join("fit/model_porosity_quickstart.json")).unwrap();
        let text = edited(&base, &edits);
        let r = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(m) = serde_json::from_str::<FittedModel>(&text)
                && m.validate().is_ok()
            {
                let x: Vec<f64> = m.factors.iter().map(|f| 0.5 * (f.low + f.high)).collect();
                let _ = m.predict_with_intervals(&x, 0.95);
                let _ = m.extrapolation(&x);
            }
        }));
        prop_assert!(r.is_ok(), "panicked on:\n{text}");
    }

    #[test]
    fn the_at_parser_never_panics(text in "[a-z_=,.0-9eE+\\-naifNI ]{0,40}") {
        let r = catch_unwind(|| repose::cli::predict::parse_assignments(&text).map(|_| ()));
        prop_assert!(r.is_ok(), "panicked on {text:?}");
    }
}
