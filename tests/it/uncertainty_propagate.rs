//! Propagation against closed forms, truncation, the variance split and
//! thread-count independence.

use repose::factor::Factor;
use repose::uncertainty::{
    Budget, Distribution, Marginal, ResponseModels, Surrogate, from_fn, propagate,
};
use statrs::distribution::{Continuous, ContinuousCDF, Normal};

fn boxed<S: Surrogate + 'static>(s: S) -> Box<dyn Surrogate> {
    Box::new(s)
}

/// Every refit at every draw: the split is then exact up to MC error.
fn budget(samples: usize, bins: usize) -> Budget {
    Budget {
        samples,
        models: usize::MAX,
        split_samples: samples,
        bins,
    }
}

fn one(response: &str, model: Box<dyn Surrogate>) -> ResponseModels {
    ResponseModels {
        response: response.into(),
        model,
        bootstrap: vec![],
        noise_sd: None,
    }
}

#[test]
fn linear_model_with_normal_inputs_has_the_exact_mean_and_variance() {
    // y = 3 + 2 x1 − 1.5 x2 + 0.5 x3 with independent normals:
    // E y = 3 + 2·1 − 1.5·(−2) + 0.5·5 = 10.5,
    // Var y = 2²·0.1² + 1.5²·0.3² + 0.5²·1² = 0.04 + 0.2025 + 0.25 = 0.4925.
    // Ranges are ±10 sd, so truncation changes nothing at double precision.
    let (mean, var) = (10.5, 0.4925);
    let params = [(1.0, 0.1), (-2.0, 0.3), (5.0, 1.0)];
    let marginals: Vec<Marginal> = params
        .iter()
        .enumerate()
        .map(|(i, &(m, s))| {
            let f = Factor::new(&format!("x{i}"), m - 10.0 * s, m + 10.0 * s);
            Marginal::new(&Distribution::Normal { mean: m, sd: s }, &f).unwrap()
        })
        .collect();
    let model = from_fn(3, |x: &[f64]| 3.0 + 2.0 * x[0] - 1.5 * x[1] + 0.5 * x[2]);
    let n = 200_000;
    let p = &propagate(&marginals, &[one("y", boxed(model))], budget(n, 30), 42).unwrap()[0];
    // Monte Carlo error bounds at 4 standard errors: sd(mean) = σ/√n;
    // for a normal y, sd(sample variance) = σ² √(2/(n−1)).
    let se_mean = (var / n as f64).sqrt();
    let se_var = var * (2.0 / (n as f64 - 1.0)).sqrt();
    assert!(
        (p.input.mean - mean).abs() < 4.0 * se_mean,
        "mean {}",
        p.input.mean
    );
    let v = p.input.sd * p.input.sd;
    assert!((v - var).abs() < 4.0 * se_var, "variance {v} vs {var}");
    // The median of a normal y is its mean; sd(median) ≈ 1.2533 σ/√n.
    let med = p.input.quantile(0.5).unwrap();
    assert!((med - mean).abs() < 4.0 * 1.2533 * se_mean);
    // No model or noise sources: the total is the input spread.
    assert_eq!(p.total, p.input);
    assert!(p.model.is_none() && p.noise.is_none());
    assert_eq!(p.histogram.input.iter().sum::<u64>(), n as u64);
}

#[test]
fn lognormal_input_has_the_lognormal_mean() {
    // y = x, ln x ~ N(ln 2, 0.2²): E x = 2 e^{0.02}, Var x = (e^{0.04} − 1) e^{2 ln 2 + 0.04}.
    let f = Factor::new("x", 0.01, 100.0); // 0.01…100 is ±18 sigma in ln x.
    let m = Marginal::new(
        &Distribution::Lognormal {
            median: Some(2.0),
            mu: None,
            sigma: 0.2,
        },
        &f,
    )
    .unwrap();
    let n = 100_000;
    let p = &propagate(
        &[m],
        &[one("x", boxed(from_fn(1, |x: &[f64]| x[0])))],
        budget(n, 10),
        3,
    )
    .unwrap()[0];
    let mean = 2.0 * 0.02f64.exp();
    let var = (0.04f64.exp() - 1.0) * (2.0 * 2f64.ln() + 0.04).exp();
    assert!((p.input.mean - mean).abs() < 4.0 * (var / n as f64).sqrt());
}

#[test]
fn truncation_keeps_every_sample_inside_the_range() {
    use rand::SeedableRng;
    let f = Factor::new("mu_s", 0.1, 0.85);
    let dists = [
        Distribution::Normal { mean: 0.8, sd: 0.2 },
        Distribution::Normal { mean: 0.1, sd: 1.0 },
        Distribution::Lognormal {
            median: None,
            mu: Some((0.5f64).ln()),
            sigma: 1.0,
        },
        Distribution::Uniform {
            low: Some(0.0),
            high: Some(2.0),
        },
        Distribution::Triangular {
            low: 0.0,
            mode: 0.8,
            high: 1.5,
        },
        Distribution::Fixed { value: 0.85 },
    ];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    for d in &dists {
        let m = Marginal::new(d, &f).unwrap();
        for _ in 0..50_000 {
            let x = m.sample(&mut rng);
            assert!((0.1..=0.85).contains(&x), "{d:?} gave {x}");
        }
    }
    // And the truncated normal has the truncated normal's mean:
    // μ + σ (φ(α) − φ(β)) / (Φ(β) − Φ(α)), α = (a − μ)/σ, β = (b − μ)/σ.
    let (mu, sd) = (0.8, 0.2);
    let m = Marginal::new(&Distribution::Normal { mean: mu, sd }, &f).unwrap();
    let z = Normal::standard();
    let (al, be) = ((0.1 - mu) / sd, (0.85 - mu) / sd);
    let mass = z.cdf(be) - z.cdf(al);
    let want = mu + sd * (z.pdf(al) - z.pdf(be)) / mass;
    assert!((m.mass_in_range - mass).abs() < 1e-12);
    let n = 100_000;
    let p = &propagate(
        &[m],
        &[one("x", boxed(from_fn(1, |x: &[f64]| x[0])))],
        budget(n, 10),
        8,
    )
    .unwrap()[0];
    // sd of a truncated normal is below σ; σ/√n bounds its standard error.
    assert!(
        (p.input.mean - want).abs() < 4.0 * sd / (n as f64).sqrt(),
        "{} vs {want}",
        p.input.mean
    );
}

#[test]
fn variance_splits_into_input_model_and_noise() {
    // f0 = x, bootstrap models x + δ_b with δ = (−1, 0, 1, 2), noise σ = 0.5,
    // x ~ U(0, 1). Law of total variance: input Var(x + 0.5) = 1/12; model
    // Var over the 4 models (divisor 4) = (1 + 0 + 1 + 4)/4 − 0.5² = 1.25;
    // noise 0.25; total 1/12 + 1.5.
    let f = Factor::new("x", 0.0, 1.0);
    let m = Marginal::new(
        &Distribution::Uniform {
            low: None,
            high: None,
        },
        &f,
    )
    .unwrap();
    let m2 = m.clone();
    let deltas = [-1.0, 0.0, 1.0, 2.0];
    let models = ResponseModels {
        response: "y".into(),
        model: boxed(from_fn(1, |x: &[f64]| x[0])),
        bootstrap: deltas
            .iter()
            .map(|&d| boxed(from_fn(1, move |x: &[f64]| x[0] + d)))
            .collect(),
        noise_sd: Some(0.5),
    };
    let n = 200_000;
    let p = &propagate(&[m], &[models], budget(n, 20), 17).unwrap()[0];
    let v = &p.variance;
    // Var of a U(0,1) sample variance: (μ4 − σ⁴)/n = (1/80 − 1/144)/n.
    let se_input = ((1.0 / 80.0 - 1.0 / 144.0) / n as f64).sqrt();
    assert!((v.input - 1.0 / 12.0).abs() < 4.0 * se_input, "{v:?}");
    // Var_M does not depend on x here: exact up to rounding.
    assert!((v.model - 1.25).abs() < 1e-12, "{v:?}");
    assert_eq!(v.noise, 0.25);
    let want = 1.0 / 12.0 + 1.5;
    // The joint sample's variance matches the split within MC error
    // (y is bounded with kurtosis < 3, so 2σ⁴/n over-bounds its variance).
    assert!(
        (v.sampled_total - want).abs() < 4.0 * want * (2.0 / n as f64).sqrt(),
        "{v:?}"
    );
    assert!((v.sum - want).abs() < 4.0 * se_input);
    // Apart: model at the nominal point x0 = 0.5 over the 4 models (n − 1):
    // values 0.5 + δ, mean 1.0, sd √(5/3).
    let model = p.model.as_ref().unwrap();
    assert!((model.mean - 1.0).abs() < 1e-12 && (model.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
    let noise = p.noise.as_ref().unwrap();
    assert!((noise.mean - 0.5).abs() < 1e-12 && noise.sd == 0.5);
    // 97.5 % of N(0.5, 0.25): 0.5 + 0.5 × 1.959963984540054 (scipy norm.ppf).
    assert!((noise.quantile(0.975).unwrap() - (0.5 + 0.5 * 1.959963984540054)).abs() < 1e-9);

    // Capped: only the first two refits (δ = −1, 0) are used, so the model
    // part is 0.25 (divisor 2), and the split uses the first 5000 draws.
    let capped = Budget {
        samples: n,
        models: 2,
        split_samples: 5000,
        bins: 20,
    };
    let models = ResponseModels {
        response: "y".into(),
        model: boxed(from_fn(1, |x: &[f64]| x[0])),
        bootstrap: deltas
            .iter()
            .map(|&d| boxed(from_fn(1, move |x: &[f64]| x[0] + d)))
            .collect(),
        noise_sd: None,
    };
    let p = &propagate(&[m2], &[models], capped, 17).unwrap()[0];
    assert_eq!((p.bootstrap_models, p.bootstrap_available), (2, 4));
    assert_eq!(p.variance.split_samples, 5000);
    assert!((p.variance.model - 0.25).abs() < 1e-12);
    let want = 1.0 / 12.0 + 0.25;
    assert!((p.variance.sampled_total - want).abs() < 4.0 * want * (2.0 / n as f64).sqrt());
}

#[test]
fn identical_for_any_thread_count() {
    let f = Factor::new("x", 0.0, 1.0);
    let g = Factor::new("y", 1.0, 2.0);
    let ms = vec![
        Marginal::new(&Distribution::Normal { mean: 0.5, sd: 0.2 }, &f).unwrap(),
        Marginal::new(
            &Distribution::Triangular {
                low: 1.0,
                mode: 1.2,
                high: 2.0,
            },
            &g,
        )
        .unwrap(),
    ];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let models = ResponseModels {
                    response: "r".into(),
                    model: boxed(from_fn(2, |x: &[f64]| x[0] * x[1])),
                    bootstrap: (0..5)
                        .map(|b| boxed(from_fn(2, move |x: &[f64]| x[0] * x[1] + 0.01 * b as f64)))
                        .collect(),
                    noise_sd: Some(0.1),
                };
                propagate(
                    &ms,
                    &[models],
                    Budget {
                        samples: 30_000,
                        models: 4,
                        split_samples: 5000,
                        bins: 25,
                    },
                    5,
                )
                .unwrap()
            })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn mismatched_models_are_refused_with_a_message() {
    let f = Factor::new("x", 0.0, 1.0);
    let m = Marginal::new(&Distribution::Fixed { value: 0.3 }, &f).unwrap();
    let e = propagate(
        &[m],
        &[one("y", boxed(from_fn(2, |x: &[f64]| x[0])))],
        budget(100, 10),
        1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("takes 2 inputs"), "{e}");
}
