//! Sobol indices against closed forms: the Ishigami function, and a
//! quadratic whose exact indices are derived by hand below.

use repose::factor::{Factor, Scale};
use repose::fit::terms::{Term, full_quadratic};
use repose::uncertainty::exact::exact_indices;
use repose::uncertainty::{Marginal, PolynomialSurrogate, SaltelliDesign, from_fn, sobol_indices};
use std::f64::consts::PI;

/// Closed-form Ishigami indices (Ishigami & Homma 1990; e.g. Saltelli et
/// al. 2008, "Global Sensitivity Analysis: The Primer", §4.1), for
/// f = sin x1 + a sin² x2 + b x3⁴ sin x1, x_i ~ U(−π, π):
/// V1 = (1 + bπ⁴/5)²/2, V2 = a²/8, V13 = 8 b² π⁸ / 225,
/// V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2.
fn ishigami_exact(a: f64, b: f64) -> ([f64; 3], [f64; 3]) {
    let pi4 = PI.powi(4);
    let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * PI.powi(8) / 18.0 + 0.5;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

fn ishigami_factors() -> Vec<Factor> {
    (1..=3)
        .map(|i| Factor::new(&format!("x{i}"), -PI, PI))
        .collect()
}

fn names(f: &[Factor]) -> Vec<String> {
    f.iter().map(|f| f.name.clone()).collect()
}

#[test]
fn ishigami_closed_form_inside_the_bootstrap_interval() {
    let (s1, st) = ishigami_exact(7.0, 0.1);
    // The values usually quoted, as a check on the formulas above.
    for (got, quoted) in s1
        .iter()
        .chain(&st)
        .zip([0.3139, 0.4424, 0.0, 0.5576, 0.4424, 0.2437])
    {
        assert!((got - quoted).abs() < 5e-5, "{got} vs {quoted}");
    }
    let factors = ishigami_factors();
    let marginals: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let design = SaltelliDesign::new(&marginals, 1 << 15, 11);
    let f = from_fn(3, |x: &[f64]| {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    });
    // Six intervals are checked at once: at 99.9 % each (Bonferroni for a
    // family-wise level above 99 %) rather than 95 %, at which all six
    // would cover only ~74 % of the time. That the intervals are calibrated
    // (not merely wide) is checked in `bootstrap_intervals_are_calibrated`.
    let r = sobol_indices(&design, &f, "ishigami", &names(&factors), 400, 0.999, 11);
    for i in 0..3 {
        let fi = &r.indices[i];
        assert!(
            fi.first.contains(s1[i]),
            "S1[{i}] {:?} vs exact {}",
            fi.first,
            s1[i]
        );
        assert!(
            fi.total.contains(st[i]),
            "ST[{i}] {:?} vs exact {}",
            fi.total,
            st[i]
        );
        // The intervals must be tight enough to mean something.
        assert!(fi.first.high - fi.first.low < 0.08, "{:?}", fi.first);
        assert!(fi.total.high - fi.total.low < 0.08, "{:?}", fi.total);
    }
    assert_eq!(r.evaluations, 5 << 15);
}

/// f = z1 + z2² + z1 z2 with z = x (centre 0, scale 1), x1 ~ U(1, 3),
/// x2 ~ U(−1, 1). With x1 = 2 + u1: f = 2 + u1 + (2 u2 + u2²) + u1 u2, u ~ U(−1,1).
/// Var u = 1/3, Var u² = 1/5 − 1/9 = 4/45, Cov(u, u²) = 0, so
/// V1 = 1/3, V2 = 4/3 + 4/45 = 64/45, V12 = 1/9, V = 84/45:
/// S1 = 15/84, S2 = 64/84, ST1 = 20/84, ST2 = 69/84; mean = 2 + 1/3.
fn hand_quadratic(log10_second: bool) -> (PolynomialSurrogate, Vec<Factor>) {
    let terms = vec![
        Term::linear(2, 0),
        Term::square(2, 1),
        Term::interaction(2, 0, 1),
    ];
    let mut x2 = Factor::new("x2", -1.0, 1.0);
    let mut centre2 = 0.0;
    if log10_second {
        // log10 x2 − 2 uniform on [−1, 1] when x2 is log-uniform on [10, 1000].
        x2 = Factor::new("x2", 10.0, 1000.0);
        x2.scale = Scale::Log10;
        centre2 = 2.0;
    }
    let poly = PolynomialSurrogate {
        terms,
        coefficients: vec![1.0, 1.0, 1.0],
        centre: vec![0.0, centre2],
        scale: vec![1.0, 1.0],
        log10: vec![false, log10_second],
    };
    (poly, vec![Factor::new("x1", 1.0, 3.0), x2])
}

#[test]
fn exact_polynomial_indices_match_the_hand_derivation() {
    for log10 in [false, true] {
        let (poly, factors) = hand_quadratic(log10);
        let iv: Vec<(f64, f64)> = factors
            .iter()
            .map(|f| {
                Marginal::whole_range(f)
                    .unwrap()
                    .model_scale_interval(f)
                    .unwrap()
            })
            .collect();
        let e = exact_indices(&poly, &iv).unwrap();
        let want = [15.0 / 84.0, 64.0 / 84.0, 20.0 / 84.0, 69.0 / 84.0];
        let got = [e.first[0], e.first[1], e.total[0], e.total[1]];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-13, "log10 {log10}: {got:?} vs {want:?}");
        }
        assert!((e.variance - 84.0 / 45.0).abs() < 1e-13);
        assert!((e.mean - (2.0 + 1.0 / 3.0)).abs() < 1e-13);
        // The interaction component holds V12 / V = 5/84.
        let inter = e.components.iter().find(|c| c.0 == vec![0, 1]).unwrap();
        assert!((inter.1 - 5.0 / 84.0).abs() < 1e-13);
    }
}

#[test]
fn estimator_agrees_with_exact_indices_of_a_full_quadratic() {
    // Four factors on unequal ranges, one log10, all 15 terms present; the
    // polynomial is in coded units as the designs use.
    let mut factors = vec![
        Factor::new("a", 0.1, 0.9),
        Factor::new("b", 2.0, 5.0),
        Factor::new("c", 1e6, 1e8),
        Factor::new("d", -1.0, 0.0),
    ];
    factors[2].scale = Scale::Log10;
    let terms = full_quadratic(4);
    let coefficients: Vec<f64> = (0..terms.len())
        .map(|t| ((t * 7 + 3) % 11) as f64 / 5.0 - 1.0)
        .collect();
    let poly = PolynomialSurrogate::coded(terms, coefficients, &factors);
    let marginals: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let iv: Vec<(f64, f64)> = marginals
        .iter()
        .zip(&factors)
        .map(|(m, f)| m.model_scale_interval(f).unwrap())
        .collect();
    let exact = exact_indices(&poly, &iv).unwrap();
    let design = SaltelliDesign::new(&marginals, 1 << 14, 5);
    let r = sobol_indices(&design, &poly, "y", &names(&factors), 400, 0.99, 5)
        .with_exact(exact.clone());
    for (i, fi) in r.indices.iter().enumerate() {
        assert!(
            fi.first.contains(exact.first[i]),
            "{i}: {:?} vs {}",
            fi.first,
            exact.first[i]
        );
        assert!(
            fi.total.contains(exact.total[i]),
            "{i}: {:?} vs {}",
            fi.total,
            exact.total[i]
        );
        assert_eq!(fi.exact_first, Some(exact.first[i]));
    }
    // The exact variance against the design's sample variance: within 5 %.
    assert!(
        (r.variance / exact.variance - 1.0).abs() < 0.05,
        "{} vs {}",
        r.variance,
        exact.variance
    );
}

#[test]
fn bootstrap_intervals_are_calibrated() {
    // Over 60 seeds, (estimate − exact) / bootstrap sd of each Ishigami
    // index should look standard normal. The six indices of one seed share
    // the variance estimate V (their errors are correlated), so each index
    // is checked over the seeds alone: 60 independent z have a mean within
    // ±0.55 (about 4 standard errors, 1/√60 = 0.13) and an sd near 1.
    let (s1, st) = ishigami_exact(7.0, 0.1);
    let exact = [s1[0], st[0], s1[1], st[1], s1[2], st[2]];
    let factors = ishigami_factors();
    let marginals: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let f = from_fn(3, |x: &[f64]| {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    });
    let mut z = vec![Vec::new(); 6];
    for seed in 1000..1060 {
        let d = SaltelliDesign::new(&marginals, 1 << 13, seed);
        let r = sobol_indices(&d, &f, "ishigami", &names(&factors), 100, 0.95, seed);
        for i in 0..3 {
            for (j, e) in [
                (2 * i, &r.indices[i].first),
                (2 * i + 1, &r.indices[i].total),
            ] {
                z[j].push((e.value - exact[j]) / e.sd);
            }
        }
    }
    for (j, zj) in z.iter().enumerate() {
        let n = zj.len() as f64;
        let mean = zj.iter().sum::<f64>() / n;
        let sd = (zj.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!(mean.abs() < 0.55, "index {j}: mean z {mean}");
        assert!((0.65..1.45).contains(&sd), "index {j}: sd of z {sd}");
    }
}

#[test]
fn identical_for_any_thread_count() {
    let factors = ishigami_factors();
    let marginals: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let f = from_fn(3, |x: &[f64]| {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    });
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let d = SaltelliDesign::new(&marginals, 10_000, 3);
                sobol_indices(&d, &f, "y", &names(&factors), 50, 0.95, 3)
            })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn constant_response_is_reported_not_divided_by_zero() {
    let factors = ishigami_factors();
    let marginals: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let d = SaltelliDesign::new(&marginals, 100, 1);
    let r = sobol_indices(
        &d,
        &from_fn(3, |_: &[f64]| 4.2),
        "flat",
        &names(&factors),
        10,
        0.95,
        1,
    );
    assert!(r.note.as_deref().unwrap().contains("does not vary"));
    assert!(
        r.indices
            .iter()
            .all(|i| i.first.value == 0.0 && i.total.value == 0.0)
    );
}
