//! Charts drawn from fitted models: the adjusted points are right.

use repose::factor::Factor;
use repose::fit::terms::{Term, linear_model};
use repose::fit::{FitOptions, ResponseData, TransformChoice, fit_response};
use repose::report::figures::adjusted_input;

/// For a model exactly linear in a factor, the adjusted points of that
/// factor lie on its effect line: y = 1 + 2a + 3b exactly, so every
/// residual is 0 and the partial residual of run i is the line at a_i.
#[test]
fn adjusted_points_of_an_exact_linear_model_lie_on_the_effect_line() {
    let factors = vec![Factor::new("a", 0.0, 1.0), Factor::new("b", 0.0, 1.0)];
    let x: Vec<Vec<f64>> = (0..12)
        .map(|i| vec![(i % 4) as f64 / 3.0, (i % 3) as f64 / 2.0])
        .collect();
    let y: Vec<f64> = x.iter().map(|r| 1.0 + 2.0 * r[0] + 3.0 * r[1]).collect();
    let design: Vec<(String, Vec<f64>)> = x
        .iter()
        .enumerate()
        .map(|(i, r)| ((i + 1).to_string(), r.clone()))
        .collect();
    let data = ResponseData {
        response: "y".into(),
        unit: "-".into(),
        factors,
        runs: design.iter().map(|d| d.0.clone()).collect(),
        x: x.clone(),
        y: y.into_iter().map(Ok).collect(),
    };
    let terms: Vec<Term> = linear_model(2);
    let opts = FitOptions {
        terms,
        select: false,
        alpha: 0.05,
        transform: TransformChoice::None,
        bootstrap: None,
        seed: 1,
        exclude: vec![],
    };
    let m = fit_response(&data, &opts).unwrap();
    let input = adjusted_input(&m, "y (-)", &["a (-)".into(), "b (-)".into()], &design);
    assert_eq!(input.panels.len(), 2);
    let mean_b = x.iter().map(|r| r[1]).sum::<f64>() / x.len() as f64;
    let mean_a = x.iter().map(|r| r[0]).sum::<f64>() / x.len() as f64;
    let lines = [
        |v: f64, o: f64| 1.0 + 2.0 * v + 3.0 * o,
        |v: f64, o: f64| 1.0 + 2.0 * o + 3.0 * v,
    ];
    for (j, panel) in input.panels.iter().enumerate() {
        let other = if j == 0 { mean_b } else { mean_a };
        assert_eq!(panel.points.len(), 12);
        for &(xv, yv) in &panel.points {
            let want = lines[j](xv, other);
            assert!(
                (yv - want).abs() < 1e-9,
                "panel {j}: point ({xv}, {yv}) off the line {want}"
            );
        }
        for &(xv, yv) in &panel.line {
            assert!((yv - lines[j](xv, other)).abs() < 1e-9);
        }
        for &(_, lo, hi) in &panel.band {
            assert!(lo <= hi);
        }
    }
}
