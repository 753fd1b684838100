//! Fitted models become surrogates that predict what the fit predicts, and
//! keep their exact Sobol indices.

use repose::factor::Factor;
use repose::fit::terms::full_quadratic;
use repose::fit::{
    BootstrapKind, BootstrapSpec, FitOptions, ResponseData, TransformChoice, fit_response,
};
use repose::uncertainty::Surrogate;
use repose::uncertainty::exact::exact_indices;
use repose::uncertainty::from_fit::response_models;

fn data(f: impl Fn(f64, f64) -> f64) -> ResponseData {
    let factors = vec![Factor::new("x1", 1.0, 3.0), Factor::new("x2", -1.0, 1.0)];
    let mut x = Vec::new();
    for a in [1.0, 1.5, 2.0, 2.5, 3.0] {
        for b in [-1.0, -0.5, 0.0, 0.5, 1.0] {
            x.push(vec![a, b]);
        }
    }
    // A small deterministic wobble so the residual bootstrap has residuals.
    let y = x
        .iter()
        .enumerate()
        .map(|(i, r)| Ok(f(r[0], r[1]) + 1e-3 * (((i * 7) % 5) as f64 - 2.0)))
        .collect();
    ResponseData {
        response: "y".into(),
        unit: "-".into(),
        factors,
        runs: (0..x.len()).map(|i| format!("r{i}")).collect(),
        x,
        y,
    }
}

fn options(transform: TransformChoice) -> FitOptions {
    FitOptions {
        terms: full_quadratic(2),
        select: false,
        alpha: 0.05,
        transform,
        bootstrap: Some(BootstrapSpec {
            kind: BootstrapKind::Residual,
            resamples: 50,
            level: 0.95,
        }),
        seed: 3,
        exclude: vec![],
    }
}

#[test]
fn surrogate_predicts_what_the_fit_predicts() {
    // The hand-derived quadratic of tests/uncertainty_sobol.rs:
    // y = x1 + x2² + x1 x2, x1 ~ U(1, 3), x2 ~ U(−1, 1): S1 = 15/84, S2 = 64/84,
    // ST1 = 20/84, ST2 = 69/84. The wobble of ±2e-3 moves them by < 1e-3.
    let fit = fit_response(
        &data(|a, b| a + b * b + a * b),
        &options(TransformChoice::None),
    )
    .unwrap();
    let rm = response_models(&fit, Some(0.1));
    for p in [[1.2, -0.3], [2.9, 0.8], [2.0, 0.0]] {
        assert!((rm.model.predict(&p) - fit.predict(&p)).abs() < 1e-10);
    }
    assert_eq!(
        rm.bootstrap.len(),
        fit.bootstrap.as_ref().unwrap().draws.len()
    );
    assert!(!rm.bootstrap.is_empty());
    let poly = rm
        .model
        .as_polynomial()
        .expect("untransformed fit is a polynomial");
    let iv = vec![(1.0, 3.0), (-1.0, 1.0)];
    let e = exact_indices(poly, &iv).unwrap();
    let want = [15.0 / 84.0, 64.0 / 84.0, 20.0 / 84.0, 69.0 / 84.0];
    for (g, w) in [e.first[0], e.first[1], e.total[0], e.total[1]]
        .iter()
        .zip(want)
    {
        assert!((g - w).abs() < 1e-3, "{g} vs {w}");
    }
}

#[test]
fn transformed_fit_predicts_in_response_units() {
    let fit = fit_response(
        &data(|a, b| (0.2 * a + 0.1 * b).exp()),
        &options(TransformChoice::Log),
    )
    .unwrap();
    let rm = response_models(&fit, None);
    let p = [2.2, 0.4];
    assert!((rm.model.predict(&p) - fit.predict(&p)).abs() < 1e-10);
    assert!(rm.model.as_polynomial().is_none());
    let mut out = [0.0];
    rm.model.predict_rows(&p, &mut out);
    assert!((out[0] - fit.predict(&p)).abs() < 1e-10);
}
