//! The `[calibration]` table: targets, fixed factors, the reference and the refinement.

use super::*;

pub(super) fn validate_calibration(
    loc: &Locator<'_>,
    c: &CalibrationSection,
    study: &Study,
    derived: Option<Vec<Target>>,
) -> Result<CalibrationSpec, StudyError> {
    let fixed = calibration_fixed(loc, c, study)?;
    let targets = match derived {
        None => calibration_targets(loc, c, study)?,
        Some(_) if !c.targets.is_empty() => {
            return Err(loc.error(
                &[Seg::Key("calibration"), Seg::Key("targets")],
                "a study with [match] takes its targets from the recorded runs".into(),
                "remove [[calibration.targets]]; [[match.responses]] sets each response's tolerance",
            ));
        }
        Some(t) => t,
    };
    if fixed.len() == study.factors.len() {
        return Err(loc.error(
            &[Seg::Key("calibration"), Seg::Key("fixed")],
            "every factor is fixed: nothing is left to calibrate".into(),
            "free at least one factor",
        ));
    }
    let desirability = match c.objective.as_deref() {
        None | Some("least_squares") => false,
        Some("desirability") => true,
        Some(o) => {
            return Err(loc.error(
                &[Seg::Key("calibration"), Seg::Key("objective")],
                format!("unknown objective `{o}`"),
                "use \"least_squares\" or \"desirability\"",
            ));
        }
    };
    for (key, value, max) in [
        ("starts", c.starts, MAX_STARTS),
        ("confirm_runs", c.confirm_runs, MAX_CONFIRM_RUNS),
    ] {
        if let Some(v) = value
            && (v == 0 || v > max)
        {
            return Err(loc.error(
                &[Seg::Key("calibration"), Seg::Key(key)],
                format!("{key} = {v} is outside 1 to {max}"),
                &format!("use a count from 1 to {max}"),
            ));
        }
    }
    let refine = match &c.refine {
        None => None,
        Some(v) => Some(calibration_refine(loc, v, study)?),
    };
    let reference = match &c.reference {
        None => None,
        Some(r) => Some(calibration_reference(loc, r, study)?),
    };
    Ok(CalibrationSpec {
        fixed,
        targets,
        starts: c.starts.unwrap_or(64).max(1),
        confirm_runs: c.confirm_runs,
        desirability,
        refine,
        reference,
    })
}

/// `[calibration.reference]`: a source, values of the study's factors, and
/// positive counts and hours.
pub(super) fn calibration_reference(
    loc: &Locator<'_>,
    r: &schema::ReferenceEntry,
    study: &Study,
) -> Result<crate::calibrate::reference::Reference, StudyError> {
    let at = |k: &'static str| [Seg::Key("calibration"), Seg::Key("reference"), Seg::Key(k)];
    if r.source.trim().is_empty() {
        return Err(loc.error(
            &at("source"),
            "the reference has no source".into(),
            "say where the reference calibration comes from (paper, table, program)",
        ));
    }
    let mut values = Vec::new();
    for (name, v) in &r.values {
        let at = [
            Seg::Key("calibration"),
            Seg::Key("reference"),
            Seg::Key("values"),
            Seg::Key(name.as_str()),
        ];
        if study.factor_index(name).is_none() {
            return Err(loc.error(
                &at,
                format!("reference value `{name}` is not a factor of the study"),
                &format!("use one of: {}", study.factor_names().join(", ")),
            ));
        }
        let value = match v {
            toml::Value::Float(f) if f.is_finite() => *f,
            toml::Value::Integer(n) => *n as f64,
            _ => {
                return Err(loc.error(
                    &at,
                    format!("reference value of `{name}` must be a finite number"),
                    "write the published value as a number, without quotes",
                ));
            }
        };
        values.push((name.clone(), value));
    }
    // In the study's factor order, as the report lists them.
    values.sort_by_key(|(n, _)| study.factor_index(n));
    if let Some(h) = r.wall_hours
        && !(h > 0.0 && h.is_finite())
    {
        return Err(loc.error(
            &at("wall_hours"),
            format!("wall_hours = {h} must be a positive number"),
            "give the reference's wall time in hours",
        ));
    }
    for (key, n) in [("runs", r.runs), ("cpus", r.cpus)] {
        if n == Some(0) {
            return Err(loc.error(
                &at(key),
                format!("{key} = 0"),
                "give a count of at least 1, or leave it out",
            ));
        }
    }
    Ok(crate::calibrate::reference::Reference {
        source: r.source.clone(),
        values,
        runs: r.runs,
        wall_hours: r.wall_hours,
        cpus: r.cpus,
    })
}

/// `[calibration] fixed`: factors of the study, held at numbers inside
/// their design ranges.
pub(super) fn calibration_fixed(
    loc: &Locator<'_>,
    c: &CalibrationSection,
    study: &Study,
) -> Result<Vec<(usize, f64)>, StudyError> {
    let mut fixed = Vec::new();
    for (name, v) in &c.fixed {
        let at = [
            Seg::Key("calibration"),
            Seg::Key("fixed"),
            Seg::Key(name.as_str()),
        ];
        let Some(i) = study.factor_index(name) else {
            return Err(loc.error(
                &at,
                format!("fixed factor `{name}` is not a factor of the study"),
                &format!("use one of: {}", study.factor_names().join(", ")),
            ));
        };
        let value = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(n) => *n as f64,
            _ => {
                return Err(loc.error(
                    &at,
                    format!("fixed value of `{name}` must be a number"),
                    "write the value without quotes",
                ));
            }
        };
        let f = &study.factors[i];
        if !value.is_finite() {
            return Err(loc.error(
                &at,
                format!("fixed value of `{name}` is {value}"),
                "give a finite number inside the factor's range",
            ));
        }
        if value < f.low.min(f.high) || value > f.high.max(f.low) {
            return Err(loc.error(
                &at,
                format!(
                    "fixed `{name}` = {value} lies outside the design range {} to {}",
                    f.low, f.high
                ),
                "the models only hold inside the designed range: pick a value within it",
            ));
        }
        fixed.push((i, value));
    }
    Ok(fixed)
}

/// `[[calibration.targets]]`: at least one, each a response of the study
/// with a finite value, a positive weight and tolerance.
pub(super) fn calibration_targets(
    loc: &Locator<'_>,
    c: &CalibrationSection,
    study: &Study,
) -> Result<Vec<Target>, StudyError> {
    if c.targets.is_empty() {
        return Err(loc.error(
            &[Seg::Key("calibration")],
            "calibration has no targets".into(),
            "add [[calibration.targets]] with response and value",
        ));
    }
    let mut targets = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let at = |k: &'static str| {
            [
                Seg::Key("calibration"),
                Seg::Key("targets"),
                Seg::Index(i),
                Seg::Key(k),
            ]
        };
        if study.response(&t.response).is_none() {
            return Err(loc.error(
                &at("response"),
                format!(
                    "target response `{}` is not a response of the study",
                    t.response
                ),
                &format!(
                    "use one of: {}",
                    study
                        .responses
                        .iter()
                        .map(|r| r.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        if let Some(k) = c.targets[..i].iter().position(|o| o.response == t.response) {
            return Err(loc.error(
                &at("response"),
                format!(
                    "response `{}` has a second target (targets {} and {}): a calibration asks one value of each response",
                    t.response,
                    k + 1,
                    i + 1
                ),
                "keep one target per response (their mean, with a tolerance that covers both)",
            ));
        }
        if !t.value.is_finite() {
            return Err(loc.error(
                &at("value"),
                format!("target value {} is not a finite number", t.value),
                "give the laboratory's measured value",
            ));
        }
        let weight = t.weight.unwrap_or(1.0);
        if !(weight > 0.0 && weight.is_finite()) {
            return Err(loc.error(
                &at("weight"),
                format!("weight {weight} must be positive"),
                "use a positive weight (1 by default)",
            ));
        }
        if let Some(tol) = t.tolerance
            && !(tol > 0.0 && tol.is_finite())
        {
            return Err(loc.error(
                &at("tolerance"),
                format!("tolerance {tol} must be positive"),
                "give the deviation that counts as one unit, in the response's units",
            ));
        }
        targets.push(Target {
            response: t.response.clone(),
            value: t.value,
            weight,
            tolerance: t.tolerance,
        });
    }
    Ok(targets)
}

/// `[calibration] refine`: its keys, factors named in its tolerances and
/// counts inside their bounds.
pub(super) fn calibration_refine(
    loc: &Locator<'_>,
    v: &toml::Value,
    study: &Study,
) -> Result<crate::calibrate::refine::RefineSpec, StudyError> {
    let at = [Seg::Key("calibration"), Seg::Key("refine")];
    let spec: crate::calibrate::refine::RefineSpec =
        v.clone().try_into().map_err(|e: toml::de::Error| {
            loc.error(
                &at,
                format!("refine: {}", e.message()),
                "refine takes budget, rounds, add, tolerance = { factor = width }, margin, min_width, levels, replicates, local",
            )
        })?;
    for name in spec.tolerance.keys() {
        if study.factor_index(name).is_none() {
            return Err(loc.error(
                &at,
                format!("refine tolerance names `{name}`, which is not a factor of the study"),
                &format!("use one of: {}", study.factor_names().join(", ")),
            ));
        }
    }
    if spec.budget > MAX_REFINE_BUDGET
        || spec.rounds > MAX_REFINE_BUDGET
        || spec.add > MAX_REFINE_BUDGET
        || spec.replicates > MAX_REFINE_BUDGET
        || spec.levels > MAX_REFINE_LEVELS
    {
        return Err(loc.error(
            &at,
            format!(
                "refine counts are bounded: budget, rounds, add and replicates at most {MAX_REFINE_BUDGET}, levels at most {MAX_REFINE_LEVELS}"
            ),
            "lower the offending count",
        ));
    }
    if spec
        .tolerance
        .values()
        .any(|t| t.is_nan() || *t <= 0.0 || t.is_infinite())
    {
        return Err(loc.error(
            &at,
            "every refine tolerance must be a positive finite width".into(),
            "give each factor's interval width in its natural units",
        ));
    }
    if spec.budget == 0
        || spec.levels < 2
        || spec.margin.is_nan()
        || spec.margin < 0.0
        || spec.min_width.is_nan()
        || spec.min_width <= 0.0
    {
        return Err(loc.error(
            &at,
            "refine needs budget ≥ 1, levels ≥ 2, margin ≥ 0 and min_width > 0".into(),
            "fix the offending value (defaults: budget 60, levels 7, margin 0.1, min_width 0.3)",
        ));
    }
    Ok(spec)
}
