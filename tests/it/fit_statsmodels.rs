//! The fitting layer against statsmodels on the two published tables.
//!
//! Expected numbers: tests/fixtures/fit/expected.json, written by
//! tests/fixtures/fit/make_fixtures.py (statsmodels OLS on model matrices
//! built with numpy). Agreement to 1e-8 relative.

use std::collections::BTreeMap;

use repose::factor::Factor;
use repose::fit::terms::{Term, full_quadratic, parse_formula};
use repose::fit::{FitOptions, ResponseData, TransformChoice, fit_response};
use serde_json::Value;

fn load_table(path: &str) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let headers: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            let rec = rec.unwrap();
            headers
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect();
    (headers, rows)
}

fn data_for(table: &str, response: &str) -> ResponseData {
    let (path, names): (&str, Vec<&str>) = match table {
        "spherolac100" => (
            "data/spherolac100_table3.csv",
            vec!["mu_r", "mu_s", "e", "log_y", "d_um"],
        ),
        _ => (
            "data/inhalac251_table4.csv",
            vec!["mu_r", "mu_s", "e", "log_y", "d_um", "c_j_per_m3"],
        ),
    };
    let (_, rows) = load_table(path);
    let factors: Vec<Factor> = names
        .iter()
        .map(|n| {
            let v: Vec<f64> = rows.iter().map(|r| r[*n].parse().unwrap()).collect();
            let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            Factor::new(n, lo, hi)
        })
        .collect();
    ResponseData {
        response: response.to_string(),
        unit: String::new(),
        runs: rows.iter().map(|r| r["run"].clone()).collect(),
        x: rows
            .iter()
            .map(|r| names.iter().map(|n| r[*n].parse().unwrap()).collect())
            .collect(),
        y: rows
            .iter()
            .map(|r| {
                r[response]
                    .parse::<f64>()
                    .map_err(|_| format!("`{}`", r[response]))
            })
            .collect(),
        factors,
    }
}

fn close(got: f64, want: f64, tol: f64, what: &str) {
    let scale = want.abs().max(1e-300);
    assert!(
        (got - want).abs() <= tol * scale || (got - want).abs() < 1e-300,
        "{what}: got {got:e}, statsmodels {want:e} (rel {:e})",
        (got - want).abs() / scale
    );
}

fn arr(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn options(terms: Vec<Term>, select: bool) -> FitOptions {
    FitOptions {
        terms,
        select,
        alpha: 0.05,
        transform: TransformChoice::None,
        bootstrap: None,
        seed: 1,
        exclude: vec![],
    }
}

#[test]
fn agrees_with_statsmodels_on_both_published_tables() {
    let fx: Value =
        serde_json::from_str(&std::fs::read_to_string("tests/fixtures/fit/expected.json").unwrap())
            .unwrap();
    let reduced = fx["reduced_formula"].as_str().unwrap();
    let mut checked = 0;
    for case in fx["cases"].as_array().unwrap() {
        let table = case["table"].as_str().unwrap();
        let response = case["response"].as_str().unwrap();
        let model = case["model"].as_str().unwrap();
        let data = data_for(table, response);
        let names: Vec<String> = data.factors.iter().map(|f| f.name.clone()).collect();
        let terms = if model == "quadratic" {
            full_quadratic(names.len())
        } else {
            parse_formula(reduced, &names).unwrap()
        };
        let fit = fit_response(&data, &options(terms.clone(), false)).unwrap();
        let tag = format!("{table}/{response}/{model}");
        assert_eq!(fit.n_runs as u64, case["n"].as_u64().unwrap(), "{tag}");
        let want_names: Vec<&str> = case["standardised"]["terms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        let got_names: Vec<&str> = fit.terms.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(got_names, want_names, "{tag}");
        let s = &case["standardised"];
        for (j, t) in fit.terms.iter().enumerate() {
            close(
                t.estimate_std,
                arr(&s["params"])[j],
                1e-8,
                &format!("{tag} {} estimate_std", t.name),
            );
            close(
                t.se,
                arr(&s["bse"])[j],
                1e-8,
                &format!("{tag} {} se", t.name),
            );
            close(
                t.t,
                arr(&s["tvalues"])[j],
                1e-8,
                &format!("{tag} {} t", t.name),
            );
            close(
                t.p,
                arr(&s["pvalues"])[j],
                1e-8,
                &format!("{tag} {} p", t.name),
            );
        }
        // Natural units: the model's own terms are hierarchical here, so the
        // natural equation has the same terms in the same order. Reference:
        // the 60-digit solve of the fixture; statsmodels' double-precision
        // natural fit is a cross-check to 1e-3 (its matrix, with C² near
        // 5e9 beside an intercept of 1, loses digits that ours keeps).
        let nat = &case["natural"];
        for (j, t) in fit.natural.iter().enumerate() {
            let what = format!("{tag} {} natural", t.name);
            close(
                t.estimate,
                arr(&nat["exact"]["params"])[j],
                1e-8,
                &format!("{what} estimate"),
            );
            close(
                t.se,
                arr(&nat["exact"]["bse"])[j],
                1e-8,
                &format!("{what} se"),
            );
            close(
                t.estimate,
                arr(&nat["params"])[j],
                1e-3,
                &format!("{what} estimate vs statsmodels"),
            );
            close(
                t.p,
                arr(&nat["pvalues"])[j],
                1e-3,
                &format!("{what} p vs statsmodels"),
            );
        }
        close(
            fit.r2,
            s["rsquared"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} r2"),
        );
        close(
            fit.r2_adj,
            s["rsquared_adj"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} r2_adj"),
        );
        close(
            fit.press,
            s["press"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} press"),
        );
        close(
            fit.r2_pred,
            s["r2_pred"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} r2_pred"),
        );
        close(
            fit.rmse,
            s["rmse"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} rmse"),
        );
        close(
            fit.f_model,
            s["fvalue"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} F"),
        );
        close(
            fit.p_model,
            s["f_pvalue"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} p(F)"),
        );
        let resid = fit.anova.iter().find(|r| r.source == "Residual").unwrap();
        close(
            resid.ss,
            s["ssr"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} SSE"),
        );
        let modl = fit.anova.iter().find(|r| r.source == "Model").unwrap();
        close(
            modl.ss,
            s["ess"].as_f64().unwrap(),
            1e-8,
            &format!("{tag} SSM"),
        );
        for (j, d) in fit.diagnostics.iter().enumerate() {
            close(
                d.leverage,
                arr(&s["leverage"])[j],
                1e-8,
                &format!("{tag} leverage {j}"),
            );
            close(
                d.studentized,
                arr(&s["student_ext"])[j],
                1e-8,
                &format!("{tag} studentized {j}"),
            );
            close(
                d.cooks_distance,
                arr(&s["cooks"])[j],
                1e-8,
                &format!("{tag} Cook {j}"),
            );
        }
        let vif = arr(&case["vif"]);
        for (j, t) in fit.terms.iter().skip(1).enumerate() {
            close(
                t.vif.unwrap(),
                vif[j],
                1e-8,
                &format!("{tag} {} VIF", t.name),
            );
        }
        // Predictions from the natural equation equal those on standardised factors.
        for x in &data.x {
            close(
                fit.predict_natural_equation(x),
                fit.predict(x),
                1e-9,
                &format!("{tag} natural prediction"),
            );
        }
        if let Some(sel) = case.get("selected_terms") {
            let fit = fit_response(&data, &options(terms, true)).unwrap();
            let got: Vec<&str> = fit.terms.iter().map(|t| t.name.as_str()).collect();
            let want: Vec<&str> = sel
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            assert_eq!(got, want, "{tag}: hierarchical backward elimination");
        }
        if let (Some(l), "ct_h") = (case.get("boxcox_lambda"), response) {
            let adv = fit.transform_advice.as_ref().expect("ct_h > 0 gets advice");
            close(
                adv.lambda,
                l.as_f64().unwrap(),
                1e-5,
                &format!("{tag} Box-Cox lambda"),
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 20);
}

/// Lack of fit against pure error on a replicated design (fixture
/// `replicates.csv`; expected F and p from scipy in make_fixtures.py).
#[test]
fn lack_of_fit_and_pure_error_on_replicates() {
    let fx: Value =
        serde_json::from_str(&std::fs::read_to_string("tests/fixtures/fit/expected.json").unwrap())
            .unwrap();
    let want = &fx["replicates"];
    let (_, rows) = load_table("tests/fixtures/fit/replicates.csv");
    let data = ResponseData {
        response: "y".into(),
        unit: String::new(),
        factors: vec![Factor::new("a", -1.0, 1.0), Factor::new("b", -1.0, 1.0)],
        runs: rows.iter().map(|r| r["run"].clone()).collect(),
        x: rows
            .iter()
            .map(|r| vec![r["a"].parse().unwrap(), r["b"].parse().unwrap()])
            .collect(),
        y: rows.iter().map(|r| Ok(r["y"].parse().unwrap())).collect(),
    };
    let fit = fit_response(&data, &options(full_quadratic(2), false)).unwrap();
    let lof = fit
        .anova
        .iter()
        .find(|a| a.source == "Lack of fit")
        .expect("lack of fit row");
    let pe = fit
        .anova
        .iter()
        .find(|a| a.source == "Pure error")
        .expect("pure error row");
    assert_eq!(lof.df, want["df_lack_of_fit"].as_f64().unwrap());
    assert_eq!(pe.df, want["df_pure_error"].as_f64().unwrap());
    close(
        pe.ss,
        want["ss_pure_error"].as_f64().unwrap(),
        1e-8,
        "SS pure error",
    );
    close(
        lof.ss,
        want["ss_lack_of_fit"].as_f64().unwrap(),
        1e-8,
        "SS lack of fit",
    );
    close(
        lof.f.unwrap(),
        want["f"].as_f64().unwrap(),
        1e-8,
        "F lack of fit",
    );
    close(
        lof.p.unwrap(),
        want["p"].as_f64().unwrap(),
        1e-8,
        "p lack of fit",
    );
}
