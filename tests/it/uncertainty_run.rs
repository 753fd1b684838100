//! The stage end to end: study-file settings and inputs, `run`, the files
//! it writes (JSON, CSV, SVG that an SVG renderer accepts) and the
//! markdown section.

use repose::factor::{Factor, Scale};
use repose::fit::terms::full_quadratic;
use repose::uncertainty::{
    Distribution, PolynomialSurrogate, ResponseModels, Surrogate, UncertaintyReport,
    UncertaintySettings, resolve_inputs, run,
};
use std::collections::BTreeMap;

fn factors() -> Vec<Factor> {
    let mut e = Factor::new("E", 2.6e7, 2.6e9);
    e.scale = Scale::Log10;
    vec![
        Factor::new("mu_s", 0.1, 0.85),
        Factor::new("mu_r", 0.0, 0.3),
        e,
    ]
}

fn poly(shift: f64) -> PolynomialSurrogate {
    let terms = full_quadratic(3);
    let coefficients = vec![30.0 + shift, 6.0, 3.0, -1.0, 1.5, 0.3, 0.0, -2.0, 0.7, 0.1];
    PolynomialSurrogate::coded(terms, coefficients, &factors())
}

#[derive(serde::Deserialize)]
struct StudySection {
    #[serde(default)]
    settings: UncertaintySettings,
    inputs: BTreeMap<String, Distribution>,
}

fn report() -> UncertaintyReport {
    let section: StudySection = toml::from_str(
        r#"
        [settings]
        samples = 20000
        sobol_samples = 4096
        sobol_bootstrap = 100
        [inputs]
        mu_s = { kind = "normal", mean = 0.61, sd = 0.03 }
        "#,
    )
    .unwrap();
    let fs = factors();
    let inputs = resolve_inputs(&section.inputs, &fs, Some(&[0.61, 0.12, 2.6e8])).unwrap();
    let responses = vec![ResponseModels {
        response: "angle of repose".into(),
        model: Box::new(poly(0.0)),
        bootstrap: (0..20)
            .map(|b| Box::new(poly(0.05 * (b as f64 - 9.5))) as Box<dyn Surrogate>)
            .collect(),
        noise_sd: Some(0.4),
    }];
    run(&inputs, &fs, &responses, &section.settings, 7).unwrap()
}

#[test]
fn writes_json_csv_svg_and_markdown() {
    let r = report();
    assert_eq!(r.settings.confidence, 0.95); // default kept
    let resp = &r.responses[0];
    // Only mu_s varies in the propagation; the other inputs are fixed at the point.
    assert_eq!(r.inputs[1].distribution, "fixed(0.12)");
    assert!(resp.propagation.noise.is_some() && resp.propagation.model.is_some());
    // Whole-range Sobol on a polynomial with uniform inputs: exact indices attached.
    assert!(resp.sobol.exact.is_some());
    assert!(resp.sobol.indices.iter().all(|i| i.exact_total.is_some()));

    let dir = tempfile::tempdir().unwrap();
    let written = r.write(dir.path()).unwrap();
    assert_eq!(written.len(), 5);
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("uncertainty.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["responses"][0]["response"], "angle of repose");
    let back: UncertaintyReport = serde_json::from_value(json).unwrap();
    assert_eq!(back.responses[0].sobol.indices.len(), 3);

    let sobol = std::fs::read_to_string(dir.path().join("sobol.csv")).unwrap();
    assert_eq!(sobol.lines().count(), 1 + 3);
    assert!(
        sobol
            .lines()
            .next()
            .unwrap()
            .starts_with("response,factor,S1,S1_low")
    );
    let prop = std::fs::read_to_string(dir.path().join("propagation.csv")).unwrap();
    assert_eq!(prop.lines().count(), 1 + 4); // input, model, noise, total

    for name in [
        "uncertainty_angle_of_repose.svg",
        "sobol_angle_of_repose.svg",
    ] {
        let svg = std::fs::read_to_string(dir.path().join(name)).unwrap();
        let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default());
        assert!(tree.is_ok(), "{name} is not valid SVG");
        assert!(svg.contains("angle of repose"), "{name} has no title");
    }
    let md = r.markdown("uncertainty/");
    assert!(md.starts_with("## Uncertainty"));
    assert!(md.contains("](uncertainty/sobol_angle_of_repose.svg)"));
    assert!(md.contains("| angle of repose | mu_s |"));
}

#[test]
fn same_report_for_the_same_seed() {
    assert_eq!(report(), report());
}

#[test]
fn clear_errors() {
    let fs = factors();
    let settings = UncertaintySettings::default();
    let e = run(&[], &fs, &[], &settings, 1).unwrap_err();
    assert!(
        e.to_string().contains("mu_s") && e.to_string().contains("no distribution"),
        "{e}"
    );
    let bad: Result<UncertaintySettings, _> = toml::from_str("sample = 10");
    assert!(bad.unwrap_err().to_string().contains("sample"));
    let s = UncertaintySettings {
        confidence: 1.5,
        ..Default::default()
    };
    let inputs = resolve_inputs(&BTreeMap::new(), &fs, None).unwrap();
    assert!(
        run(&inputs, &fs, &[], &s, 1)
            .unwrap_err()
            .to_string()
            .contains("confidence")
    );
}
