//! Latin hypercubes: the stratification property, the criteria against
//! scipy on the same points, and the optimised criterion against scipy's
//! best setting (`tests/fixtures/design/lhs_scipy.json`, made by
//! `make_lhs_fixture.py` beside it).

use proptest::prelude::*;
use repose::design::spacefill::{centered_l2_discrepancy, coded_to_unit, min_distance};
use repose::design::{self, LhsCriterion, SamplerSpec, report};
use repose::fit::terms::full_quadratic;
use repose::study::Factor;
use std::path::Path;

fn factors(d: usize) -> Vec<Factor> {
    (0..d)
        .map(|i| Factor::new(&format!("x{i}"), 0.0, 1.0 + i as f64))
        .collect()
}

fn lhs(n: usize, criterion: LhsCriterion, iterations: Option<usize>) -> SamplerSpec {
    SamplerSpec::LatinHypercube {
        n,
        criterion: Some(criterion),
        iterations,
        starts: None,
        center_points: None,
    }
}

fn scipy() -> serde_json::Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/design/lhs_scipy.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn every_column_is_a_permutation_of_the_strata(
        seed in any::<u64>(),
        n in 1usize..30,
        d in 1usize..6,
        maximin in any::<bool>(),
    ) {
        let crit = if maximin { LhsCriterion::Maximin } else { LhsCriterion::Cd };
        let f = factors(d);
        let des = design::generate(&lhs(n, crit, Some(3)), &f, &[], seed, Path::new(".")).unwrap();
        prop_assert_eq!(des.coded.len(), n);
        let unit = coded_to_unit(&des.coded);
        for k in 0..d {
            let mut strata: Vec<usize> = unit
                .iter()
                .map(|r| {
                    let s = r[k] * n as f64 - 0.5;
                    prop_assert!((s - s.round()).abs() < 1e-9, "not a stratum centre: {}", r[k]);
                    Ok(s.round() as usize)
                })
                .collect::<Result<_, _>>()?;
            strata.sort_unstable();
            prop_assert_eq!(strata, (0..n).collect::<Vec<_>>());
        }
        // Natural values follow the coding.
        for (nat, cod) in des.natural.iter().zip(&des.coded) {
            for (fk, (x, c)) in f.iter().zip(nat.iter().zip(cod)) {
                prop_assert!((fk.to_coded(*x) - c).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn our_criteria_agree_with_scipy_on_its_own_points() {
    for case in scipy()["cases"].as_array().unwrap() {
        let pts: Vec<Vec<f64>> = case["sample_seed0"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect()
            })
            .collect();
        let cd = case["cd"][0].as_f64().unwrap();
        let md = case["min_distance"][0].as_f64().unwrap();
        assert!((centered_l2_discrepancy(&pts) - cd).abs() < 1e-12 * cd.max(1.0));
        assert!((min_distance(&pts).unwrap() - md).abs() < 1e-12);
    }
}

#[test]
fn at_least_as_good_as_scipy_random_cd_on_the_discrepancy() {
    for case in scipy()["cases"].as_array().unwrap() {
        let n = case["n"].as_u64().unwrap() as usize;
        let d = case["d"].as_u64().unwrap() as usize;
        let best = case["cd_best"].as_f64().unwrap();
        let median_time = case["seconds_median"].as_f64().unwrap();
        for seed in 0..3 {
            let t0 = std::time::Instant::now();
            let des = design::generate(
                &lhs(n, LhsCriterion::Cd, None),
                &factors(d),
                &[],
                seed,
                Path::new("."),
            )
            .unwrap();
            let secs = t0.elapsed().as_secs_f64();
            let r = report(&des.coded, &full_quadratic(d));
            println!(
                "cd  n {n} d {d} seed {seed}: CD {:.5} (scipy best of 10 {best:.5}), min distance {:.3} (scipy median {:.3}), {secs:.3} s (scipy median {median_time:.3} s)",
                r.centered_l2_discrepancy,
                r.min_distance.unwrap(),
                case["min_distance_median"].as_f64().unwrap()
            );
            assert!(
                r.centered_l2_discrepancy <= best,
                "{} > {best}",
                r.centered_l2_discrepancy
            );
        }
    }
}

#[test]
fn maximin_spreads_the_closest_pair_further_than_scipy() {
    for case in scipy()["cases"].as_array().unwrap() {
        let n = case["n"].as_u64().unwrap() as usize;
        let d = case["d"].as_u64().unwrap() as usize;
        let best = case["min_distance_best"].as_f64().unwrap();
        for seed in 0..3 {
            let t0 = std::time::Instant::now();
            let des = design::generate(
                &lhs(n, LhsCriterion::Maximin, None),
                &factors(d),
                &[],
                seed,
                Path::new("."),
            )
            .unwrap();
            let secs = t0.elapsed().as_secs_f64();
            let r = report(&des.coded, &full_quadratic(d));
            let md = r.min_distance.unwrap();
            println!(
                "mm  n {n} d {d} seed {seed}: min distance {md:.4} (scipy best of 10 {best:.4}), CD {:.5}, {secs:.3} s",
                r.centered_l2_discrepancy
            );
            assert!(md >= best, "{md} < {best}");
        }
    }
}

#[test]
fn centre_points_are_appended_and_counted() {
    let spec = SamplerSpec::LatinHypercube {
        n: 10,
        criterion: None,
        iterations: Some(5),
        starts: Some(1),
        center_points: Some(2),
    };
    let des = design::generate(&spec, &factors(3), &[], 1, Path::new(".")).unwrap();
    let r = report(&des.coded, &full_quadratic(3));
    assert_eq!((r.n, r.centre_points), (12, 2));
    // Midpoint LHS with even n never hits the centre itself.
    assert!(
        des.coded[..10]
            .iter()
            .all(|row| row.iter().any(|c| c.abs() > 1e-9))
    );
}

#[test]
fn identical_for_any_thread_count() {
    let spec = SamplerSpec::LatinHypercube {
        n: 20,
        criterion: None,
        iterations: Some(20),
        starts: Some(4),
        center_points: None,
    };
    let f = factors(3);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| design::generate(&spec, &f, &[], 5, Path::new(".")).unwrap())
    };
    assert_eq!(run(1), run(3));
}
