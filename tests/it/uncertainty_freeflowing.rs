//! Figures for the book's uncertainty chapter, not a check: the Sobol indices of
//! the five responses of the free-flowing replay study, and the spread of
//! angle of repose and porosity at the calibrated point with the sliding
//! friction 0.61 ± 0.03. Needs the outputs of
//! `repose run studies/spherolac100-paper.toml --out DIR` and then
//! `REPOSE_FF_OUT=DIR cargo test --test it uncertainty_freeflowing:: -- --ignored --nocapture`.

use repose::factor::Factor;
use repose::fit::model::FittedModel;
use repose::uncertainty::from_fit::response_models;
use repose::uncertainty::{Distribution, UncertaintySettings, resolve_inputs, run};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[test]
#[ignore]
fn free_flowing_study_figures() {
    let out = PathBuf::from(std::env::var("REPOSE_FF_OUT").unwrap_or("/tmp/ff".into()));
    let cal: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("calibration/calibration.json")).unwrap(),
    )
    .unwrap();
    let point = &cal["solutions"][0]["point"];
    let names = [
        "aor_deg",
        "porosity_pct",
        "mdot_g_per_25ms",
        "na_tke_mj_per_s",
        "ct_h",
    ];
    let models: Vec<FittedModel> = names
        .iter()
        .map(|n| FittedModel::load(&out.join(format!("models/{n}.json"))).unwrap())
        .collect();
    let factors: Vec<Factor> = models[0]
        .factors
        .iter()
        .map(|f| {
            let mut g = Factor::new(&f.name, f.low, f.high);
            g.scale = f.scale;
            g
        })
        .collect();
    let at: Vec<f64> = factors
        .iter()
        .map(|f| {
            point
                .as_array()
                .and_then(|a| a.iter().find(|p| p["name"] == f.name.as_str()))
                .and_then(|p| p["value"].as_f64())
                .or_else(|| point[&f.name].as_f64())
                .unwrap()
        })
        .collect();
    println!(
        "calibrated point: {:?}",
        factors.iter().map(|f| &f.name).zip(&at).collect::<Vec<_>>()
    );
    let mut map = BTreeMap::new();
    map.insert(
        "mu_s".to_string(),
        Distribution::Normal {
            mean: 0.61,
            sd: 0.03,
        },
    );
    let inputs = resolve_inputs(&map, &factors, Some(&at)).unwrap();
    let responses: Vec<_> = models.iter().map(|m| response_models(m, None)).collect();
    let t = std::time::Instant::now();
    let report = run(
        &inputs,
        &factors,
        &responses,
        &UncertaintySettings::default(),
        2020,
    )
    .unwrap();
    println!("uncertainty stage: {:.2} s", t.elapsed().as_secs_f64());
    report.write(&out.join("uncertainty")).unwrap();
    let md = report.markdown("uncertainty/");
    std::fs::write(out.join("uncertainty/section.md"), &md).unwrap();
    println!("{md}");
}
