//! The uncertainty stage of a study (`[uncertainty]`): input distributions
//! propagated through the fitted models and their bootstrap refits, and the
//! Sobol indices of every response.
//!
//! ```toml
//! [uncertainty]
//! at = "calibrated"            # or "centre": where unlisted factors are held
//! inputs = { mu_s = { kind = "normal", mean = 0.61, sd = 0.03 } }
//! noise_sd = { aor_deg = 0.6 } # seed-to-seed spread of the simulator
//! settings = { samples = 100000, sobol_samples = 8192 }
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::Deserialize;

use crate::fit::FittedModel;
use crate::report::markdown::Section;
use crate::study::Study;
use crate::uncertainty::{self, Distribution, UncertaintyReport, UncertaintySettings};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct UncertaintySection {
    at: Option<String>,
    #[serde(default)]
    inputs: BTreeMap<String, Distribution>,
    #[serde(default)]
    noise_sd: BTreeMap<String, f64>,
    #[serde(default)]
    settings: UncertaintySettings,
}

/// The calibrated point of a finished calibration, if there is one.
fn calibrated_point(study: &Study, out: &Path) -> Option<Vec<f64>> {
    let text = std::fs::read_to_string(out.join("calibration").join("calibration.json")).ok()?;
    let c: crate::calibrate::CalibrationReport = serde_json::from_str(&text).ok()?;
    let chosen = c.chosen();
    study
        .factors
        .iter()
        .map(|f| {
            chosen
                .point
                .iter()
                .find(|v| v.name == f.name)
                .map(|v| v.value)
        })
        .collect()
}

/// Run the stage if the study has `[uncertainty]`; `None` otherwise.
pub fn run(
    study: &Study,
    models: &[FittedModel],
    out: &Path,
) -> Result<Option<(UncertaintyReport, Section)>> {
    let Some(table) = &study.uncertainty else {
        return Ok(None);
    };
    let sec: UncertaintySection = table.clone().try_into().map_err(|e: toml::de::Error| {
        study.sub_table_error(
            &["uncertainty"],
            &e.message().to_string(),
            "[uncertainty] takes at, inputs, noise_sd and settings",
        )
    })?;
    for name in sec.noise_sd.keys() {
        if study.response(name).is_none() {
            bail!(
                "{}: [uncertainty] noise_sd names `{name}`, which is not a response of the study",
                study.display_name()
            );
        }
    }
    let point = match sec.at.as_deref() {
        None | Some("calibrated") => calibrated_point(study, out),
        Some("centre") | Some("center") => None,
        Some(other) => bail!(
            "{}: [uncertainty] at = \"{other}\": use \"calibrated\" or \"centre\"",
            study.display_name()
        ),
    };
    let inputs = uncertainty::resolve_inputs(&sec.inputs, &study.factors, point.as_deref())
        .map_err(|e| anyhow::anyhow!("{}: [uncertainty] {e}", study.display_name()))?;
    let responses: Vec<_> = models
        .iter()
        .map(|m| uncertainty::from_fit::response_models(m, sec.noise_sd.get(&m.response).copied()))
        .collect();
    let report = uncertainty::run(
        &inputs,
        &study.factors,
        &responses,
        &sec.settings,
        study.seed,
    )
    .context("uncertainty stage")?;
    let dir = out.join("uncertainty");
    report.write(&dir)?;
    let md = report.markdown("uncertainty/");
    let body = md
        .trim_start()
        .strip_prefix("## Uncertainty")
        .unwrap_or(&md)
        .trim_start()
        .to_string();
    Ok(Some((
        report,
        Section {
            title: "Uncertainty".into(),
            body,
        },
    )))
}
