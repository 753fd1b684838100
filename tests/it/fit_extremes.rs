//! The fitting layer at its extremes, and the bootstrap's honesty.
//!
//! Expected values here are known by construction: synthetic data with
//! known coefficients, exact aliases, and identities (a prediction must not
//! depend on the units the factors are written in).

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;
use repose::factor::Factor;
use repose::fit::terms::{Term, full_quadratic};
use repose::fit::{
    BootstrapKind, BootstrapSpec, FitError, FitOptions, ResponseData, TransformChoice, fit_response,
};

fn options(terms: Vec<Term>) -> FitOptions {
    FitOptions {
        terms,
        select: false,
        alpha: 0.05,
        transform: TransformChoice::None,
        bootstrap: None,
        seed: 7,
        exclude: vec![],
    }
}

fn data(factors: Vec<Factor>, x: Vec<Vec<f64>>, y: Vec<f64>) -> ResponseData {
    ResponseData {
        response: "y".into(),
        unit: "-".into(),
        runs: (1..=x.len()).map(|i| i.to_string()).collect(),
        factors,
        x,
        y: y.into_iter().map(Ok).collect(),
    }
}

/// Factors of wildly different magnitudes, as a DEM study writes them in SI
/// units: cohesion to 7e4 J/m³, grain diameter in metres near 5e-4, Young's
/// modulus in Pa to 2.6e9 on a linear scale, with squares in the model.
#[test]
fn natural_units_of_wildly_different_magnitude_predict_as_coded_units() {
    let f_nat = vec![
        Factor::new("c", 3e4, 7e4),
        Factor::new("d", 4.6e-4, 6.9e-4),
        Factor::new("y", 2.6e7, 2.6e9),
    ];
    let mut rng = Pcg64::seed_from_u64(11);
    let n = 40;
    let x: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            f_nat
                .iter()
                .map(|f| f.from_coded(rng.random_range(-1.0..1.0)))
                .collect()
        })
        .collect();
    let coded: Vec<Vec<f64>> = x
        .iter()
        .map(|r| r.iter().zip(&f_nat).map(|(v, f)| f.to_coded(*v)).collect())
        .collect();
    let noise = Normal::new(0.0, 0.3).unwrap();
    // A response built in coded units: 30 + 3c − 2d + y + c·d − 1.5 y² + noise.
    let yv: Vec<f64> = coded
        .iter()
        .map(|c| {
            30.0 + 3.0 * c[0] - 2.0 * c[1] + c[2] + c[0] * c[1] - 1.5 * c[2] * c[2]
                + noise.sample(&mut rng)
        })
        .collect();
    let terms = full_quadratic(3);
    let m_nat = fit_response(
        &data(f_nat.clone(), x.clone(), yv.clone()),
        &options(terms.clone()),
    )
    .unwrap();
    let f_cod: Vec<Factor> = ["c", "d", "y"]
        .iter()
        .map(|n| Factor::new(n, -1.0, 1.0))
        .collect();
    let m_cod = fit_response(&data(f_cod, coded.clone(), yv), &options(terms)).unwrap();
    let mut probe = Pcg64::seed_from_u64(12);
    for _ in 0..200 {
        let c: Vec<f64> = (0..3).map(|_| probe.random_range(-1.0..1.0)).collect();
        let xn: Vec<f64> = c
            .iter()
            .zip(&f_nat)
            .map(|(v, f)| f.from_coded(*v))
            .collect();
        let a = m_nat.predict(&xn);
        let b = m_cod.predict(&c);
        let e = m_nat.predict_natural_equation(&xn);
        assert!((a - b).abs() <= 1e-9 * b.abs(), "natural {a} vs coded {b}");
        assert!(
            (e - b).abs() <= 1e-9 * b.abs(),
            "natural equation {e} vs coded {b}"
        );
    }
}

#[test]
fn an_exactly_collinear_design_is_refused_naming_the_aliased_terms() {
    // b = 2a in every run: `b` is aliased with `a`.
    let f = vec![Factor::new("a", 0.0, 1.0), Factor::new("b", 0.0, 2.0)];
    let x: Vec<Vec<f64>> = (0..10)
        .map(|i| vec![i as f64 / 9.0, 2.0 * i as f64 / 9.0])
        .collect();
    let y: Vec<f64> = (0..10).map(|i| i as f64).collect();
    let terms = vec![Term::intercept(2), Term::linear(2, 0), Term::linear(2, 1)];
    let e = fit_response(&data(f, x, y), &options(terms)).unwrap_err();
    let FitError::Aliased { message, .. } = &e else {
        panic!("expected aliasing, got {e}")
    };
    assert!(
        message.contains("`b` is aliased with") || message.contains("`a` is aliased with"),
        "{message}"
    );
    assert!(message.contains("rank 2 for 3 terms"), "{message}");
    assert!(
        e.to_string().contains("drop one of the aliased terms"),
        "{e}"
    );
}

#[test]
fn fewer_usable_runs_than_terms_is_refused_with_the_counts() {
    let f = vec![Factor::new("a", 0.0, 1.0), Factor::new("b", 0.0, 1.0)];
    let x: Vec<Vec<f64>> = (0..7)
        .map(|i| vec![(i % 3) as f64 / 2.0, (i % 2) as f64])
        .collect();
    let mut d = data(f, x, (0..7).map(|i| i as f64).collect());
    d.y[0] = Err("blocked".into());
    d.y[1] = Err("blocked".into());
    let e = fit_response(&d, &options(full_quadratic(2))).unwrap_err();
    assert_eq!(
        e,
        FitError::TooFewRuns {
            response: "y".into(),
            runs: 5,
            terms: 6
        }
    );
    assert!(
        e.to_string().contains("5 usable runs for 6 model terms"),
        "{e}"
    );
}

#[test]
fn failed_runs_are_dropped_with_their_reason_never_zeros() {
    let f = vec![Factor::new("a", 0.0, 1.0)];
    let x: Vec<Vec<f64>> = (0..8).map(|i| vec![i as f64 / 7.0]).collect();
    let mut d = data(f, x, (0..8).map(|i| 1.0 + 2.0 * i as f64 / 7.0).collect());
    d.y[3] = Err("run failed: blocked".into());
    let m = fit_response(&d, &options(vec![Term::intercept(1), Term::linear(1, 0)])).unwrap();
    assert_eq!(m.n_runs, 7);
    assert_eq!(m.dropped.len(), 1);
    assert_eq!(m.dropped[0].run, "4");
    assert!(m.dropped[0].reason.contains("blocked"));
    assert!(
        (m.predict(&[0.0]) - 1.0).abs() < 1e-12,
        "exact line recovered without the dropped run"
    );
}

/// Known truth, seeded: the 95 % percentile intervals of the residual
/// bootstrap must cover the true coefficients in 93–97 % of replications.
#[test]
fn bootstrap_intervals_cover_the_truth_at_the_stated_rate() {
    let f = vec![Factor::new("a", -1.0, 1.0), Factor::new("b", -1.0, 1.0)];
    // A 5 × 5 grid plus 5 centre points: 30 runs, full quadratic (6 terms).
    let mut x = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            x.push(vec![-1.0 + 0.5 * i as f64, -1.0 + 0.5 * j as f64]);
        }
    }
    for _ in 0..5 {
        x.push(vec![0.0, 0.0]);
    }
    let truth = [10.0, 2.0, -1.0, 0.5, 1.5, -0.8]; // 1, a, b, a:b, a^2, b^2
    let terms = full_quadratic(2);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let mut rng = Pcg64::seed_from_u64(2024);
    let reps = 400;
    let mut covered = 0usize;
    let mut total = 0usize;
    for rep in 0..reps {
        let y: Vec<f64> = x
            .iter()
            .map(|r| {
                terms
                    .iter()
                    .zip(&truth)
                    .map(|(t, c)| c * t.eval(r))
                    .sum::<f64>()
                    + noise.sample(&mut rng)
            })
            .collect();
        let mut o = options(terms.clone());
        o.seed = rep as u64;
        o.bootstrap = Some(BootstrapSpec {
            kind: BootstrapKind::Residual,
            resamples: 1000,
            level: 0.95,
        });
        let m = fit_response(&data(f.clone(), x.clone(), y), &o).unwrap();
        // The mean response at three points, through the bootstrap draws.
        for p in [[0.0, 0.0], [1.0, -1.0], [-0.5, 0.5]] {
            let want: f64 = terms.iter().zip(&truth).map(|(t, c)| c * t.eval(&p)).sum();
            let ci = m.predict_with_intervals(&p, 0.95).bootstrap_ci.unwrap();
            total += 1;
            if ci.0 <= want && want <= ci.1 {
                covered += 1;
            }
        }
        // And every coefficient on standardised factors against its truth
        // expressed on that scale (the grid's means and spreads).
        let z_scale: Vec<(f64, f64)> = m.factors.iter().map(|s| (s.mean, s.sd)).collect();
        let std_truth = standardised_truth(&truth, &z_scale);
        for (j, t) in m.terms.iter().enumerate() {
            total += 1;
            if t.ci_low.unwrap() <= std_truth[j] && std_truth[j] <= t.ci_high.unwrap() {
                covered += 1;
            }
        }
    }
    let rate = covered as f64 / total as f64;
    eprintln!("bootstrap coverage: {covered} of {total} intervals = {rate:.4}");
    assert!(
        (0.93..=0.97).contains(&rate),
        "coverage {rate:.4} over {total} intervals"
    );
}

/// Coefficients of the same quadratic on z = (x − m)/s: substitute x = m + s z.
fn standardised_truth(c: &[f64; 6], scale: &[(f64, f64)]) -> [f64; 6] {
    let (ma, sa) = scale[0];
    let (mb, sb) = scale[1];
    let [c0, ca, cb, cab, caa, cbb] = *c;
    [
        c0 + ca * ma + cb * mb + cab * ma * mb + caa * ma * ma + cbb * mb * mb,
        sa * (ca + cab * mb + 2.0 * caa * ma),
        sb * (cb + cab * ma + 2.0 * cbb * mb),
        cab * sa * sb,
        caa * sa * sa,
        cbb * sb * sb,
    ]
}

/// The cohesive full quadratic (51 usable runs, 28 terms): case resamples
/// that are rank-deficient or ill-conditioned are detected, counted and
/// kept out of the intervals; the residual bootstrap has none.
#[test]
fn case_bootstrap_on_the_cohesive_quadratic_detects_degenerate_resamples() {
    let mut r = csv::Reader::from_path("data/inhalac251_table4.csv").unwrap();
    let names = ["mu_r", "mu_s", "e", "log_y", "d_um", "c_j_per_m3"];
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let mut x = Vec::new();
    let mut y = Vec::new();
    for rec in r.records() {
        let rec = rec.unwrap();
        x.push(
            names
                .iter()
                .map(|n| rec[col(n)].parse::<f64>().unwrap())
                .collect::<Vec<_>>(),
        );
        y.push(
            rec[col("aor_deg")]
                .parse::<f64>()
                .map_err(|_| "blocked".to_string()),
        );
    }
    let factors: Vec<Factor> = names.iter().map(|n| Factor::new(n, 0.0, 1.0)).collect();
    let d = ResponseData {
        response: "aor_deg".into(),
        unit: "deg".into(),
        runs: (1..=x.len()).map(|i| i.to_string()).collect(),
        factors,
        x,
        y,
    };
    let mut o = options(full_quadratic(6));
    o.bootstrap = Some(BootstrapSpec {
        kind: BootstrapKind::Case,
        resamples: 2000,
        level: 0.95,
    });
    let m = fit_response(&d, &o).unwrap();
    assert_eq!(m.n_runs, 51);
    let b = m.bootstrap.as_ref().unwrap();
    let left_out = b.rank_deficient + b.ill_conditioned;
    eprintln!(
        "case bootstrap: {} rank-deficient, {} ill-conditioned of 2000",
        b.rank_deficient, b.ill_conditioned
    );
    assert!(
        left_out > 0,
        "some case resamples of 51 runs for 28 terms are degenerate"
    );
    assert_eq!(b.draws.len() + left_out, 2000);
    assert!(b.why.contains("left out"), "{}", b.why);
    for (j, t) in m.terms.iter().enumerate() {
        assert!(
            b.draws.iter().all(|d| d[j].is_finite()),
            "{}: a non-finite draw got in",
            t.name
        );
    }
    o.bootstrap = Some(BootstrapSpec::default());
    let m = fit_response(&d, &o).unwrap();
    let b = m.bootstrap.as_ref().unwrap();
    assert_eq!(
        b.kind,
        BootstrapKind::Residual,
        "the residual bootstrap is the default"
    );
    assert_eq!(
        (b.rank_deficient, b.ill_conditioned, b.draws.len()),
        (0, 0, 2000)
    );
    // Its standard errors stay near the model's (within a factor of 1.5).
    for (j, t) in m.terms.iter().enumerate() {
        let ratio = b.coefficient_se(j) / t.se;
        assert!(
            (0.6..1.5).contains(&ratio),
            "{}: bootstrap SE / model SE = {ratio}",
            t.name
        );
    }
}

#[test]
fn bootstrap_is_identical_for_any_number_of_threads() {
    let f = vec![Factor::new("a", 0.0, 1.0), Factor::new("b", 0.0, 1.0)];
    let mut rng = Pcg64::seed_from_u64(5);
    let x: Vec<Vec<f64>> = (0..25)
        .map(|_| vec![rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)])
        .collect();
    let y: Vec<f64> = x
        .iter()
        .map(|r| r[0] - r[1] + r[0] * r[1] + rng.random_range(-0.1..0.1))
        .collect();
    let d = data(f, x, y);
    for kind in [BootstrapKind::Residual, BootstrapKind::Case] {
        let mut o = options(full_quadratic(2));
        o.bootstrap = Some(BootstrapSpec {
            kind,
            resamples: 500,
            level: 0.95,
        });
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| fit_response(&d, &o).unwrap());
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| fit_response(&d, &o).unwrap());
        assert_eq!(one.bootstrap, two.bootstrap, "{kind:?}");
    }
}
