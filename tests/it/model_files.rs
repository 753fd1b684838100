//! Saved models as `predict` meets them: a damaged file is refused with its
//! path, the line of the offending key and the fix (never a panic), and a
//! point outside the fitted ranges is predicted but flagged as
//! extrapolation, on screen and in `--json`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repose(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A fitted quadratic in one factor (replayed runs), as `repose run` saves it.
fn fitted_model(dir: &Path) -> PathBuf {
    let mut csv = String::from("a,y\n");
    for i in 0..7 {
        let a = 0.05 + 0.7 * i as f64 / 6.0;
        let noise = [0.03, -0.02, 0.01, -0.04, 0.02, 0.0, -0.01][i];
        csv.push_str(&format!("{a},{}\n", 20.0 + 10.0 * a - 4.0 * a * a + noise));
    }
    std::fs::write(dir.join("runs.csv"), &csv).unwrap();
    let points: Vec<String> = (0..7)
        .map(|i| format!("[{}]", 0.05 + 0.7 * i as f64 / 6.0))
        .collect();
    std::fs::write(
        dir.join("study.toml"),
        format!(
            r#"[study]
name = "model-files"
[simulator]
kind = "replay"
table = "runs.csv"
[[factors]]
name = "a"
low = 0.05
high = 0.75
[design]
kind = "table"
points = [{}]
[[responses]]
name = "y"
[fit]
model = "quadratic"
select = false
bootstrap = false
"#,
            points.join(", ")
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let (ok, so, se) = repose(&[
        "run",
        &dir.join("study.toml").display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(ok, "{so}{se}");
    out.join("models/y.json")
}

#[test]
fn damaged_model_files_get_a_located_error_and_never_a_panic() {
    let d = tempfile::tempdir().unwrap();
    let model = fitted_model(d.path());
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let (ok, so, se) = repose(&["predict", &model.display().to_string(), "--at", "a=0.4"]);
    assert!(ok && so.starts_with("y = "), "{so}{se}");

    type Damage = fn(&mut serde_json::Value);
    let cases: [(&str, Damage, &str); 8] = [
        (
            "cov_unscaled",
            |m| {
                m["cov_unscaled"].as_array_mut().unwrap().pop();
            },
            "cov_unscaled is 2×3 but the model has 3 terms",
        ),
        ("df_resid", |m| m["df_resid"] = 0.0.into(), "df_resid is 0"),
        (
            "df_resid",
            |m| m["df_resid"] = 9999999999.0.into(),
            "df_resid is 9999999999, but a fit of",
        ),
        (
            "terms",
            |m| m["terms"][1]["powers"] = serde_json::json!([1, 0]),
            "has 2 powers for 1 factors",
        ),
        (
            "terms",
            |m| m["terms"][0]["estimate_std"] = serde_json::Value::Null,
            "non-finite coefficient",
        ),
        (
            "factors",
            |m| m["factors"][0]["sd"] = 0.0.into(),
            "sd 0 ≤ 0",
        ),
        (
            "cov_unscaled",
            |m| m["cov_unscaled"][1][1] = (-1.0).into(),
            "negative variance",
        ),
        (
            "terms",
            |m| m["terms"][0]["estimate_std"] = 1e300.into(),
            "beyond any fit",
        ),
    ];
    for (key, damage, why) in cases {
        let mut m = good.clone();
        damage(&mut m);
        let text = serde_json::to_string_pretty(&m).unwrap();
        let path = d.path().join(format!("damaged-{key}.json"));
        std::fs::write(&path, &text).unwrap();
        let line = text
            .lines()
            .position(|l| l.contains(&format!("\"{key}\":")))
            .unwrap()
            + 1;
        let (ok, so, se) = repose(&["predict", &path.display().to_string(), "--at", "a=0.4"]);
        assert!(!ok, "{key}: accepted\n{so}");
        assert!(!se.contains("panicked"), "{key}: {se}");
        let place = format!("{}:{line}: ", path.display());
        assert!(
            se.contains(&place) && se.contains(why),
            "{key}: {place} / {why} not in {se}"
        );
        assert!(se.contains("refit"), "{key}: no fix in {se}");
    }
}

#[test]
fn points_outside_the_fitted_range_are_flagged_as_extrapolation() {
    let d = tempfile::tempdir().unwrap();
    let model = model_path(&d);
    let m = model.display().to_string();
    let (ok, so, se) = repose(&["predict", &m, "--at", "a=40"]);
    assert!(ok, "{se}");
    assert!(so.starts_with("y = "), "{so}");
    assert!(
        se.contains("extrapolation") && se.contains("a = 40 (range 0.05–0.75)"),
        "{se}"
    );
    let (ok, so, _) = repose(&["predict", &m, "--at", "a=40", "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(v["extrapolation"], true);
    assert_eq!(v["outside_range"][0], "a = 40 (range 0.05–0.75)");
    let (_, so, se) = repose(&["predict", &m, "--at", "a=0.3", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(v["extrapolation"], false, "{se}");
    for bad in ["a=nan", "a=inf", "a=0.3,a=0.4"] {
        let (ok, _, se) = repose(&["predict", &m, "--at", bad]);
        assert!(
            !ok && se.contains("--at") && !se.contains("panicked"),
            "{bad}: {se}"
        );
    }
}

fn model_path(d: &tempfile::TempDir) -> PathBuf {
    fitted_model(d.path())
}

/// A model whose statistics are not finite (a NaN RMSE, as a fit of
/// responses near 1e308 gave) is never written: `predict` would call the
/// file damaged. Saving it is an error naming the file and the key.
#[test]
fn a_model_with_a_nan_statistic_is_never_written() {
    let d = tempfile::tempdir().unwrap();
    let good = repose::fit::FittedModel::load(&fitted_model(d.path())).unwrap();
    let mut bad = good.clone();
    bad.rmse = f64::NAN;
    let path = d.path().join("nan.json");
    let e = bad.save(&path).unwrap_err().to_string();
    assert!(e.contains("nan.json") && e.contains("rmse"), "{e}");
    assert!(!path.exists(), "nothing written");
    let mut bad = good.clone();
    bad.cov_unscaled[0][0] = f64::NAN;
    assert!(bad.save(&path).is_err() && !path.exists());
    good.save(&path).unwrap();
    assert!(repose::fit::FittedModel::load(&path).is_ok());
}
