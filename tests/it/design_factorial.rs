//! Full factorial through `generate`: mixed levels, log-spaced levels,
//! centre points, and the study-table syntax.

use repose::design::{self, SamplerSpec, report};
use repose::fit::terms::full_quadratic;
use repose::study::{Factor, Scale};
use std::path::Path;

#[test]
fn mixed_levels_log_factor_and_centre_points() {
    let mut young = Factor::new("young", 2.6e7, 2.6e9);
    young.scale = Scale::Log10;
    let mut mu = Factor::new("mu_s", 0.1, 0.85);
    mu.levels = 4;
    let mut d = Factor::new("d_um", 460.0, 690.0);
    d.levels = 2;
    let factors = vec![young, mu, d];
    let spec: SamplerSpec =
        toml::from_str("kind = \"full_factorial\"\ncenter_points = 3\n").unwrap();
    let des = design::generate(&spec, &factors, &[], 0, Path::new(".")).unwrap();
    assert_eq!(des.coded.len(), 3 * 4 * 2 + 3);
    // Young's modulus at 0.026, 0.26, 2.6 GPa (STUDY.md §1).
    let mut ys: Vec<f64> = des.natural[..24].iter().map(|r| r[0]).collect();
    ys.sort_by(f64::total_cmp);
    ys.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-12);
    assert_eq!(ys.len(), 3);
    for (g, w) in ys.iter().zip([2.6e7, 2.6e8, 2.6e9]) {
        assert!((g / w - 1.0).abs() < 1e-12, "{ys:?}");
    }
    // Four friction levels: 0.1, 0.35, 0.6, 0.85.
    let mut mus: Vec<f64> = des.natural[..24].iter().map(|r| r[1]).collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    for (g, w) in mus.iter().zip([0.1, 0.35, 0.6, 0.85]) {
        assert!((g - w).abs() < 1e-12, "{mus:?}");
    }
    // Centre points: the geometric mean of the modulus range, 2.6e8.
    assert!((des.natural[24][0] / 2.6e8 - 1.0).abs() < 1e-12);
    let r = report(&des.coded, &full_quadratic(3));
    assert_eq!(r.centre_points, 3);
    // d_um has two levels: on the factorial runs alone its square equals
    // the intercept (singular, reported without NaN); the centre points
    // give it a third value and make the quadratic model estimable.
    assert!(!r.singular && r.log_det_xtx.unwrap().is_finite());
    let r = report(&des.coded[..24], &full_quadratic(3));
    assert!(r.singular && r.log_det_xtx.is_none() && r.max_vif.is_none());
}

#[test]
fn three_level_factorial_is_the_textbook_design() {
    // 3^2 factorial, full quadratic, by hand: over the nine points the
    // columns 1, a, b, ab, a², b² have Σ1 = 9, Σa² = Σa⁴ = 6, Σa²b² = 4 and
    // every odd moment 0, so X'X splits into the block of {1, a², b²},
    // [[9,6,6],[6,6,4],[6,4,6]] with det 36, and the diagonal 6, 6, 4 of
    // a, b, ab: det X'X = 36 · 144 = 5184.
    let factors = vec![Factor::new("a", 0.0, 1.0), Factor::new("b", 0.0, 1.0)];
    let spec = SamplerSpec::FullFactorial {
        center_points: None,
    };
    let des = design::generate(&spec, &factors, &[], 0, Path::new(".")).unwrap();
    let r = report(&des.coded, &full_quadratic(2));
    assert!((r.log_det_xtx.unwrap() - 5184f64.ln()).abs() < 1e-10);
}
