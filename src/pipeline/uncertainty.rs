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

use super::{PipelineError, Result};
use serde::Deserialize;

use crate::fit::FittedModel;
use crate::layout::OutputLayout;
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
    let text = std::fs::read_to_string(OutputLayout::new(out).calibration_file("calibration.json"))
        .ok()?;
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

/// Read and check the study's `[uncertainty]` (`None` if it has none), so
/// that `check` and the start of `run` refuse what the stage would refuse,
/// each error at its key.
pub fn check(study: &Study) -> Result<Option<UncertaintySectionChecked>> {
    let Some(table) = &study.uncertainty else {
        return Ok(None);
    };
    let located = |path: &[&str], msg: String, fix: &str| {
        PipelineError::from(study.sub_table_error(path, &msg, fix))
    };
    let sec: UncertaintySection = table.clone().try_into().map_err(|e: toml::de::Error| {
        study.sub_table_error(
            &["uncertainty"],
            &e.message().to_string(),
            "[uncertainty] takes at, inputs, noise_sd and settings",
        )
    })?;
    for (name, sd) in &sec.noise_sd {
        if study.response(name).is_none() {
            return Err(located(
                &["uncertainty", "noise_sd"],
                format!("noise_sd names `{name}`, which is not a response of the study"),
                "name responses of the study",
            ));
        }
        if !(sd.is_finite() && *sd >= 0.0) {
            return Err(located(
                &["uncertainty", "noise_sd"],
                format!("noise_sd of `{name}` is {sd}; it must be a finite number ≥ 0"),
                "give the simulator's seed-to-seed standard deviation of the response",
            ));
        }
    }
    let centre = match sec.at.as_deref() {
        None | Some("calibrated") => false,
        Some("centre") | Some("center") => true,
        Some(other) => {
            return Err(located(
                &["uncertainty", "at"],
                format!("at = \"{other}\" is not a place to hold the other factors"),
                "use at = \"calibrated\" or \"centre\"",
            ));
        }
    };
    let inputs = uncertainty::resolve_inputs(&sec.inputs, &study.factors, None).map_err(|e| {
        located(
            &["uncertainty", "inputs"],
            e.to_string(),
            "name factors of the study",
        )
    })?;
    uncertainty::check_inputs(&inputs, &study.factors).map_err(|e| {
        located(
            &["uncertainty", "inputs"],
            e.to_string(),
            "see the book's uncertainty chapter for the distributions and their parameters",
        )
    })?;
    sec.settings.validate().map_err(|e| {
        located(
            &["uncertainty", "settings"],
            e.to_string(),
            "lower the count; the defaults suit a study",
        )
    })?;
    Ok(Some(UncertaintySectionChecked { sec, centre }))
}

/// A checked `[uncertainty]`.
pub struct UncertaintySectionChecked {
    sec: UncertaintySection,
    centre: bool,
}

/// Run the stage if the study has `[uncertainty]`; `None` otherwise.
pub fn run(
    study: &Study,
    models: &[FittedModel],
    out: &Path,
) -> Result<Option<(UncertaintyReport, Section)>> {
    let Some(UncertaintySectionChecked { sec, centre }) = check(study)? else {
        return Ok(None);
    };
    let point = if centre {
        None
    } else {
        calibrated_point(study, out)
    };
    let inputs = uncertainty::resolve_inputs(&sec.inputs, &study.factors, point.as_deref())
        .map_err(|e| uncertainty_error(study, e.into()))?;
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
    .map_err(|e| uncertainty_error(study, e))?;
    let dir = OutputLayout::new(out).uncertainty_dir();
    report
        .write(&dir)
        .map_err(|e| uncertainty_error(study, e))?;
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

fn uncertainty_error(study: &Study, source: uncertainty::UncertaintyError) -> PipelineError {
    PipelineError::Uncertainty {
        study: study.display_name().to_string(),
        inner: source,
    }
}
