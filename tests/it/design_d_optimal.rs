//! D-optimal designs on the published configurations, and the extremes.
//!
//! Reference numbers: `tests/fixtures/design/published_designs.json`
//! (numpy, from the published tables, by `published_designs.py` beside it)
//! and two references of our own: a 2000-start Fedorov search reached 62.84
//! and 92.52, and the default search must reach 62.80 and 92.45.

use repose::design::{self, DesignError, SamplerSpec, read_points, report};
use repose::fit::terms::{Term, full_quadratic};
use repose::study::Factor;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/design")
}

fn published(name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(fixtures().join("published_designs.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v[name].clone()
}

/// SpheroLac 100: 5 factors at the published design's three levels.
fn spherolac() -> Vec<Factor> {
    vec![
        Factor::new("mu_r", 0.05, 0.75),
        Factor::new("mu_s", 0.1, 0.85),
        Factor::new("e", 0.051, 0.6),
        Factor::new("log_y", 7.41, 9.41),
        Factor::new("d_um", 460.0, 690.0),
    ]
}

/// InhaLac 251: 6 factors at the published design's three levels.
fn inhalac() -> Vec<Factor> {
    vec![
        Factor::new("mu_r", 0.1, 0.7),
        Factor::new("mu_s", 0.2, 0.8),
        Factor::new("e", 0.051, 0.5),
        Factor::new("log_y", 7.41, 9.41),
        Factor::new("d_um", 480.6, 694.2),
        Factor::new("c_j_per_m3", 30000.0, 70000.0),
    ]
}

fn d_opt(n: usize) -> SamplerSpec {
    SamplerSpec::DOptimal {
        n,
        starts: None,
        candidates: None,
        keep: None,
        center_points: None,
        exclude: None,
    }
}

fn coded_table(file: &str, factors: &[Factor]) -> Vec<Vec<f64>> {
    let nat = read_points(&fixtures().join(file), factors).unwrap();
    nat.iter()
        .map(|r| factors.iter().zip(r).map(|(f, &x)| f.to_coded(x)).collect())
        .collect()
}

#[test]
fn report_of_the_published_designs_matches_numpy() {
    for (name, file, factors) in [
        ("spherolac100", "spherolac100_table3.csv", spherolac()),
        ("inhalac251", "inhalac251_table4.csv", inhalac()),
    ] {
        let want = published(name);
        let coded = coded_table(file, &factors);
        let r = report(&coded, &full_quadratic(factors.len()));
        let close = |got: f64, key: &str| {
            let w = want[key].as_f64().unwrap();
            assert!(
                (got - w).abs() <= 1e-9 * w.abs().max(1.0),
                "{name} {key}: {got} vs {w}"
            );
        };
        assert_eq!(r.n, want["n"].as_u64().unwrap() as usize);
        assert_eq!(r.p, want["p"].as_u64().unwrap() as usize);
        assert!(!r.singular);
        close(r.log_det_xtx.unwrap(), "log_det_xtx");
        close(r.d_efficiency.unwrap(), "d_efficiency");
        close(r.max_vif.unwrap(), "max_vif");
        close(r.condition_number.unwrap(), "condition_number");
        close(r.min_distance.unwrap(), "min_distance");
        close(r.centered_l2_discrepancy, "centered_l2_discrepancy");
        println!(
            "published {name}: n {} p {} log det {:.4} D-eff {:.4}",
            r.n,
            r.p,
            r.log_det_xtx.unwrap(),
            r.d_efficiency.unwrap()
        );
    }
}

fn check_beats(factors: Vec<Factor>, n: usize, target: f64, published_value: f64) {
    let terms = full_quadratic(factors.len());
    let t0 = std::time::Instant::now();
    let d = design::generate(&d_opt(n), &factors, &terms, 20240607, Path::new(".")).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let r = report(&d.coded, &terms);
    let ld = r.log_det_xtx.unwrap();
    println!(
        "ours: k {} n {} log det {ld:.4} D-eff {:.4} in {secs:.2} s ({})",
        factors.len(),
        r.n,
        r.d_efficiency.unwrap(),
        d.origin
    );
    assert_eq!(r.n, n);
    assert!(
        ld >= published_value,
        "{ld} is below the published {published_value}"
    );
    assert!(ld >= target, "{ld} is below the target {target}");
    // The design's rows are candidates: every coded value a level.
    assert!(
        d.coded
            .iter()
            .flatten()
            .all(|c| [-1.0, 0.0, 1.0].contains(c))
    );
}

#[test]
fn five_factor_forty_runs_beats_the_published_design() {
    let published_value = published("spherolac100")["log_det_xtx"].as_f64().unwrap();
    check_beats(spherolac(), 40, 62.80, published_value);
}

#[test]
fn six_factor_fifty_three_runs_beats_the_published_design() {
    let published_value = published("inhalac251")["log_det_xtx"].as_f64().unwrap();
    check_beats(inhalac(), 53, 92.45, published_value);
}

#[test]
fn identical_for_any_thread_count() {
    let factors = spherolac();
    let terms = full_quadratic(5);
    let spec = SamplerSpec::DOptimal {
        n: 30,
        starts: Some(24),
        candidates: None,
        keep: None,
        center_points: None,
        exclude: None,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| design::generate(&spec, &factors, &terms, 7, Path::new(".")).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(5));
    // A different seed explores differently (the seed is used at all).
    let other = design::generate(&spec, &factors, &terms, 8, Path::new(".")).unwrap();
    assert_ne!(one.origin, other.origin);
}

#[test]
fn refuses_fewer_runs_than_terms() {
    let err = design::generate(
        &d_opt(20),
        &spherolac(),
        &full_quadratic(5),
        1,
        Path::new("."),
    )
    .unwrap_err();
    assert_eq!(err, DesignError::TooFewRuns { n: 20, p: 21 });
    assert_eq!(
        err.to_string(),
        "n = 20 is smaller than the 21 model terms; raise n to at least 21 or drop terms"
    );
}

#[test]
fn n_equal_to_p_gives_a_non_singular_saturated_design() {
    let terms = full_quadratic(5);
    let d = design::generate(&d_opt(21), &spherolac(), &terms, 3, Path::new(".")).unwrap();
    let r = report(&d.coded, &terms);
    assert_eq!(r.n, 21);
    assert!(!r.singular && r.log_det_xtx.unwrap().is_finite());
}

#[test]
fn a_one_level_factor_is_named() {
    let mut f = spherolac();
    f[2].levels = 1;
    let err = design::generate(&d_opt(40), &f, &full_quadratic(5), 1, Path::new(".")).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, DesignError::Aliased { .. }), "{msg}");
    assert!(msg.contains("`e`") && msg.contains("`e^2`"), "{msg}");
    assert!(msg.contains("Factor `e` takes 1 distinct value"), "{msg}");
}

#[test]
fn a_two_level_factor_cannot_carry_a_square() {
    let mut f = spherolac();
    f[0].levels = 2;
    let err = design::generate(&d_opt(40), &f, &full_quadratic(5), 1, Path::new(".")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("`mu_r^2` is a linear combination"), "{msg}");
    // Without the square the same factors work.
    let terms: Vec<Term> = full_quadratic(5)
        .into_iter()
        .filter(|t| *t != Term::square(5, 0))
        .collect();
    let d = design::generate(&d_opt(40), &f, &terms, 1, Path::new(".")).unwrap();
    assert!(!report(&d.coded, &terms).singular);
}

#[test]
fn candidates_of_low_rank_are_refused() {
    // Candidates on the line mu_r = mu_s: the model cannot separate them.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cands.csv");
    let mut text = String::from("mu_r,mu_s,e,log_y,d_um\n");
    for a in [0.05, 0.4, 0.75] {
        for e in [0.051, 0.3255, 0.6] {
            for y in [7.41, 8.41, 9.41] {
                for d in [460.0, 575.0, 690.0] {
                    let s = 0.1 + (a - 0.05) / 0.7 * 0.75;
                    text.push_str(&format!("{a},{s},{e},{y},{d}\n"));
                }
            }
        }
    }
    std::fs::write(&path, text).unwrap();
    let spec = SamplerSpec::DOptimal {
        n: 40,
        starts: None,
        candidates: Some("cands.csv".into()),
        keep: None,
        center_points: None,
        exclude: None,
    };
    let err = design::generate(&spec, &spherolac(), &full_quadratic(5), 1, dir.path()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, DesignError::Aliased { .. }), "{msg}");
    assert!(msg.contains("`mu_s`"), "{msg}");
}

#[test]
fn n_equal_to_the_candidate_count_takes_every_candidate() {
    // Three factors at three levels: 27 candidates, 10 terms.
    let f: Vec<Factor> = spherolac().into_iter().take(3).collect();
    let terms = full_quadratic(3);
    let d = design::generate(&d_opt(27), &f, &terms, 1, Path::new(".")).unwrap();
    let r = report(&d.coded, &terms);
    assert_eq!((r.n, r.distinct_points), (27, 27));
    assert!(!r.singular);
    let err = design::generate(&d_opt(28), &f, &terms, 1, Path::new(".")).unwrap_err();
    assert!(
        matches!(err, DesignError::TooManyRuns { available: 27, .. }),
        "{err}"
    );
}

#[test]
fn a_factorial_in_natural_order_still_gives_a_non_singular_design() {
    // The full factorial as a candidate table in natural (nested-loop)
    // order: its first 21 rows vary only the last factors, so a start
    // taken in table order would be singular.
    let factors = spherolac();
    let terms = full_quadratic(5);
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("mu_r,mu_s,e,log_y,d_um\n");
    let nat = design::factorial::full_factorial_coded(&factors);
    for r in &nat {
        let v: Vec<String> = factors
            .iter()
            .zip(r)
            .map(|(f, &c)| f.from_coded(c).to_string())
            .collect();
        text.push_str(&v.join(","));
        text.push('\n');
    }
    std::fs::write(dir.path().join("ff.csv"), text).unwrap();
    let first: Vec<Vec<f64>> = nat[..21].to_vec();
    assert!(
        report(&first, &terms).singular,
        "the premise: natural order is singular"
    );
    let spec = SamplerSpec::DOptimal {
        n: 21,
        starts: Some(5),
        candidates: Some("ff.csv".into()),
        keep: None,
        center_points: None,
        exclude: None,
    };
    let d = design::generate(&spec, &factors, &terms, 1, dir.path()).unwrap();
    let r = report(&d.coded, &terms);
    assert!(!r.singular && r.log_det_xtx.unwrap().is_finite());
}

#[test]
fn keeps_runs_adds_centre_points_and_excludes_candidates() {
    let factors = inhalac();
    let terms = full_quadratic(6);
    let dir = fixtures();
    // Augment the 53 published runs with 7 more, 3 of them centre points,
    // and none where the cohesion is high and the friction high (the
    // combinations that blocked the funnel).
    let spec = SamplerSpec::DOptimal {
        n: 63,
        starts: Some(20),
        candidates: None,
        keep: Some("inhalac251_table4.csv".into()),
        center_points: Some(3),
        exclude: Some("c_j_per_m3 > 60000 && mu_s > 0.7".into()),
    };
    let d = design::generate(&spec, &factors, &terms, 11, &dir).unwrap();
    let kept = coded_table("inhalac251_table4.csv", &factors);
    assert_eq!(d.coded.len(), 63);
    assert_eq!(&d.coded[..53], &kept[..]);
    let added = &d.natural[53..60];
    assert!(
        added.iter().all(|x| !(x[5] > 60000.0 && x[1] > 0.7)),
        "{added:?}"
    );
    let r = report(&d.coded, &terms);
    assert!(r.centre_points >= 3, "{}", r.centre_points);
    let base = report(&kept, &terms).log_det_xtx.unwrap();
    assert!(r.log_det_xtx.unwrap() > base);
    // Too many fixed runs for n is a clear error.
    let spec = SamplerSpec::DOptimal {
        n: 54,
        starts: Some(2),
        candidates: None,
        keep: Some("inhalac251_table4.csv".into()),
        center_points: Some(3),
        exclude: None,
    };
    let err = design::generate(&spec, &factors, &terms, 1, &dir).unwrap_err();
    assert_eq!(err, DesignError::FixedExceedN { fixed: 56, n: 54 });
}

#[test]
fn a_bad_exclusion_is_located() {
    let spec = SamplerSpec::DOptimal {
        n: 40,
        starts: None,
        candidates: None,
        keep: None,
        center_points: None,
        exclude: Some("mu_s > 0.7 && friction < 2".into()),
    };
    let err = design::generate(&spec, &spherolac(), &full_quadratic(5), 1, Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("column 15") && err.contains("friction"),
        "{err}"
    );
}

/// Benchmark: 53 runs, 6 factors, 729 candidates, 28 terms,
/// default starts. Prints the wall time; not a timed assertion.
/// `cargo test --release --test it design_d_optimal:: -- --ignored --nocapture`
#[test]
#[ignore]
fn bench_six_factors_53_runs() {
    use repose::design::bench::process_cpu_seconds;
    let factors = inhalac();
    let terms = full_quadratic(6);
    let mut times = Vec::new();
    for seed in 0..5 {
        let (c0, t0) = (process_cpu_seconds(), std::time::Instant::now());
        let d = design::generate(&d_opt(53), &factors, &terms, seed, Path::new(".")).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        let cpu = process_cpu_seconds().zip(c0).map(|(b, a)| b - a);
        let r = report(&d.coded, &terms);
        println!(
            "seed {seed}: log det {:.4}, D-eff {:.4}, wall {secs:.3} s, cpu {cpu:?} s",
            r.log_det_xtx.unwrap(),
            r.d_efficiency.unwrap()
        );
        times.push((secs, cpu.unwrap_or(f64::NAN)));
    }
    times.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!(
        "median wall time {:.3} s (cpu {:.2} s) on {} threads",
        times[2].0,
        times[2].1,
        rayon::current_num_threads()
    );
}

/// Distribution of the starts' local optima and time, for tuning:
/// `cargo test --release --test it design_d_optimal::explore -- --ignored --nocapture`
#[test]
#[ignore]
fn explore_starts() {
    use repose::design::d_optimal::{Exchange, Fill};
    use repose::design::factorial::full_factorial_coded;
    use repose::fit::terms::model_row;
    for (factors, n) in [(spherolac(), 40), (inhalac(), 53)] {
        let terms = full_quadratic(factors.len());
        let cands: Vec<Vec<f64>> = full_factorial_coded(&factors)
            .iter()
            .map(|x| model_row(&terms, x))
            .collect();
        for fill in [Fill::Random, Fill::Greedy] {
            let mut ex = Exchange::new(&cands, &[], terms.len(), n);
            ex.fill = fill;
            let t0 = std::time::Instant::now();
            let r = ex.all_starts(100, 1);
            let secs = t0.elapsed().as_secs_f64();
            let mut v: Vec<f64> = r.iter().flatten().map(|x| x.0).collect();
            v.sort_by(|a, b| b.total_cmp(a));
            println!(
                "n {n} {fill:?}: {secs:.3} s, best {:.4}, 5th {:.4}, median {:.4}, worst {:.4}",
                v[0],
                v[4],
                v[v.len() / 2],
                v[v.len() - 1]
            );
        }
        for (starts, chains, rounds, kick) in [
            (100, 4, 30, 4),
            (100, 4, 30, 2),
            (100, 4, 30, 8),
            (50, 4, 60, 4),
            (100, 2, 60, 4),
            (100, 8, 15, 4),
        ] {
            let mut ex = Exchange::new(&cands, &[], terms.len(), n);
            ex.polish_chains = chains;
            ex.polish_rounds = rounds;
            ex.kick = kick;
            let mut lds = Vec::new();
            let t0 = std::time::Instant::now();
            for seed in 0..8 {
                lds.push(ex.best_of(starts, seed).unwrap().log_det);
            }
            let secs = t0.elapsed().as_secs_f64() / 8.0;
            lds.sort_by(f64::total_cmp);
            println!(
                "n {n} starts {starts} chains {chains} rounds {rounds} kick {kick}: {secs:.3} s/run, worst {:.4}, median {:.4}, best {:.4}",
                lds[0], lds[4], lds[7]
            );
        }
    }
}
