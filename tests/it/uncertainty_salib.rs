//! Our Sobol estimates against SALib's, from the committed fixture
//! tests/fixtures/uncertainty/sobol_salib.json written by
//! tests/fixtures/uncertainty/make_sobol_fixture.py (SALib's Saltelli
//! sampler on a scrambled Sobol sequence, SALib's sobol.analyze).
//!
//! Two independent estimates of the same index differ by an error with
//! variance sd_ours² + sd_SALib², where SALib's sd is its reported
//! confidence half-width divided by z(0.975) = 1.959963984540054. They must
//! agree within z · that combined sd at 99.9 % (z = 3.290526731491926,
//! scipy.stats.norm.ppf(0.9995)): about 30 comparisons are made, so a
//! tighter per-comparison level would fail by chance now and then.

use repose::factor::Factor;
use repose::fit::terms::Term;
use repose::uncertainty::exact::exact_indices;
use repose::uncertainty::{Marginal, PolynomialSurrogate, SaltelliDesign, from_fn, sobol_indices};
use serde_json::Value;

const Z975: f64 = 1.959963984540054;
const Z9995: f64 = 3.290526731491926;

fn fixture() -> Value {
    let text = std::fs::read_to_string("tests/fixtures/uncertainty/sobol_salib.json").unwrap();
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn factors_of(v: &Value) -> Vec<Factor> {
    v["bounds"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let b = floats(b);
            Factor::new(&format!("x{}", i + 1), b[0], b[1])
        })
        .collect()
}

fn compare(case: &Value, ours: &repose::uncertainty::SobolResult) {
    let (s1, s1c, st, stc) = (
        floats(&case["S1"]),
        floats(&case["S1_conf"]),
        floats(&case["ST"]),
        floats(&case["ST_conf"]),
    );
    for (i, fi) in ours.indices.iter().enumerate() {
        for (what, e, theirs, conf) in [
            ("S1", &fi.first, s1[i], s1c[i]),
            ("ST", &fi.total, st[i], stc[i]),
        ] {
            let sd = (e.sd * e.sd + (conf / Z975).powi(2)).sqrt();
            // A factor with index exactly 0 on both sides (inert) has sd 0.
            let tol = (Z9995 * sd).max(1e-12);
            assert!(
                (e.value - theirs).abs() <= tol,
                "{} {what}[{i}]: ours {} ± {}, SALib {theirs} ± {conf}",
                ours.response,
                e.value,
                e.sd
            );
        }
    }
}

#[test]
fn ishigami_agrees_with_salib() {
    let fx = fixture();
    let case = &fx["ishigami"];
    let (a, b) = (case["a"].as_f64().unwrap(), case["b"].as_f64().unwrap());
    let factors = factors_of(case);
    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    let ms: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let f = from_fn(3, move |x: &[f64]| {
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    });
    let d = SaltelliDesign::new(&ms, 1 << 15, 101);
    let r = sobol_indices(&d, &f, "ishigami", &names, 300, 0.95, 101);
    compare(case, &r);
}

#[test]
fn quadratic_agrees_with_salib_and_the_exact_indices() {
    let fx = fixture();
    let case = &fx["quadratic"];
    let factors = factors_of(case);
    let k = factors.len();
    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    let terms: Vec<Term> = case["terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| Term {
            powers: t
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p.as_u64().unwrap() as u8)
                .collect(),
        })
        .collect();
    // The fixture's polynomial is in the raw factor values.
    let poly = PolynomialSurrogate {
        terms,
        coefficients: floats(&case["coefficients"]),
        centre: vec![0.0; k],
        scale: vec![1.0; k],
        log10: vec![false; k],
    };
    let ms: Vec<Marginal> = factors
        .iter()
        .map(|f| Marginal::whole_range(f).unwrap())
        .collect();
    let d = SaltelliDesign::new(&ms, 1 << 15, 202);
    let r = sobol_indices(&d, &poly, "quadratic", &names, 300, 0.95, 202);
    compare(case, &r);
    // SALib's estimates also bracket the exact indices (99.9 % of its own
    // normal interval; its inert factor x4 is exactly 0).
    let iv: Vec<(f64, f64)> = factors.iter().map(|f| (f.low, f.high)).collect();
    let exact = exact_indices(&poly, &iv).unwrap();
    for (key, conf, ex) in [
        ("S1", "S1_conf", &exact.first),
        ("ST", "ST_conf", &exact.total),
    ] {
        let (v, c) = (floats(&case[key]), floats(&case[conf]));
        for i in 0..k {
            let tol = (Z9995 * c[i] / Z975).max(1e-12);
            assert!(
                (v[i] - ex[i]).abs() <= tol,
                "{key}[{i}]: SALib {} ± {}, exact {}",
                v[i],
                c[i],
                ex[i]
            );
        }
    }
}
