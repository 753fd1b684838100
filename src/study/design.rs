//! The `[design]` table, and the bounds on what a design may ask for.

use super::*;

/// A sampled design must be able to fit the study's model: more runs than
/// terms (n = p leaves no residual, so no test, interval or selection).
/// A full factorial counts its grid and centre points (two factors at two
/// levels and a centre are 5 runs, short of a quadratic's 6 terms). Tables
/// are taken as they are (a campaign of reference runs has no model).
pub(super) fn check_design_size(loc: &Locator<'_>, study: &Study) -> Result<(), StudyError> {
    let DesignSpec::Sampler(spec) = &study.design else {
        return Ok(());
    };
    let n = match spec {
        crate::design::SamplerSpec::LatinHypercube {
            n, center_points, ..
        } => n + center_points.unwrap_or(0),
        crate::design::SamplerSpec::DOptimal { n, .. } => *n,
        crate::design::SamplerSpec::FullFactorial { center_points } => {
            crate::design::factorial::full_factorial_size(&study.factors)
                .unwrap_or(usize::MAX)
                .saturating_add(center_points.unwrap_or(0))
        }
    };
    let p = study.design_terms().len();
    let key = match spec {
        crate::design::SamplerSpec::FullFactorial { .. } => "kind",
        _ => "n",
    };
    if n <= p {
        let fix = if key == "kind" {
            format!(
                "give the factors more levels (3 each for a quadratic) or more center_points, for at least {} runs, or a smaller model ([fit] model or terms)",
                p + 3
            )
        } else {
            format!(
                "use n ≥ {} (the terms plus a few runs for the residual), or a smaller model ([fit] model or terms)",
                p + 3
            )
        };
        return Err(loc.error(
            &[Seg::Key("design"), Seg::Key(key)],
            format!("n = {n} runs cannot fit the study's model of {p} terms"),
            &fix,
        ));
    }
    Ok(())
}

/// Every count of a sampler bounded, at its key.
pub(super) fn check_sampler_bounds(
    loc: &Locator<'_>,
    spec: &crate::design::SamplerSpec,
) -> Result<(), StudyError> {
    use crate::design::SamplerSpec::*;
    let counts: Vec<(&str, Option<usize>, usize)> = match spec {
        FullFactorial { center_points } => vec![("center_points", *center_points, MAX_DESIGN_RUNS)],
        LatinHypercube {
            n,
            iterations,
            starts,
            center_points,
            ..
        } => vec![
            ("n", Some(*n), MAX_DESIGN_RUNS),
            ("center_points", *center_points, MAX_DESIGN_RUNS),
            ("iterations", *iterations, MAX_SAMPLER_EFFORT),
            ("starts", *starts, MAX_SAMPLER_EFFORT),
        ],
        DOptimal {
            n,
            starts,
            center_points,
            ..
        } => vec![
            ("n", Some(*n), MAX_DESIGN_RUNS),
            ("starts", *starts, MAX_SAMPLER_EFFORT),
            ("center_points", *center_points, MAX_DESIGN_RUNS),
        ],
    };
    for (key, v, max) in counts {
        if let Some(v) = v
            && v > max
        {
            return Err(loc.error(
                &[Seg::Key("design"), Seg::Key(key)],
                format!("{key} = {v} is more than the {max} a design may ask for"),
                &format!("use {key} of at most {max}"),
            ));
        }
    }
    Ok(())
}

pub(super) fn validate_design(
    loc: &Locator<'_>,
    t: &toml::Spanned<toml::Table>,
    study: &Study,
) -> Result<DesignSpec, StudyError> {
    let kind = kind_of(
        loc,
        "design",
        t,
        "\"table\", \"full_factorial\", \"latin_hypercube\", \"d_optimal\"",
    )?;
    if kind != "table" {
        let spec: crate::design::SamplerSpec = t.get_ref().clone().try_into().map_err(|e: toml::de::Error| {
            loc.sub_table_error(
                &[Seg::Key("design")],
                &e.message().to_string(),
                "kinds: \"table\", \"full_factorial\", \"latin_hypercube\" (n), \"d_optimal\" (n, starts, candidates, keep, center_points, exclude); see the book's design chapter",
            )
        })?;
        check_sampler_bounds(loc, &spec)?;
        return Ok(DesignSpec::Sampler(spec));
    }
    let d: TableDesignSection = t
        .get_ref()
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| {
            loc.sub_table_error(
                &[Seg::Key("design")],
                &e.message().to_string(),
                "a table design takes kind, table (a CSV), run_column and points",
            )
        })?;
    let k = study.factors.len();
    match (&d.table, &d.points) {
        (Some(_), Some(_)) | (None, None) => Err(loc.error_at(
            Some(t.span()),
            "a table design needs exactly one of `table` (a CSV file) or `points` (inline runs)"
                .into(),
            "keep one of the two keys",
        )),
        (None, Some(points)) => {
            for (i, p) in points.iter().enumerate() {
                if p.len() != k {
                    return Err(loc.error(
                        &[Seg::Key("design"), Seg::Key("points"), Seg::Index(i)],
                        format!("run {} has {} values for {} factors", i + 1, p.len(), k),
                        &format!(
                            "give one value per factor, in the order {}",
                            study.factor_names().join(", ")
                        ),
                    ));
                }
            }
            let runs: Vec<String> = (1..=points.len()).map(|i| i.to_string()).collect();
            crate::design::table::check_design_rows(&runs, points, &study.factors).map_err(
                |(i, msg, fix)| {
                    loc.error(
                        &[Seg::Key("design"), Seg::Key("points"), Seg::Index(i)],
                        msg,
                        &fix,
                    )
                },
            )?;
            Ok(DesignSpec::Table {
                runs,
                points: points.clone(),
            })
        }
        (Some(table), None) => {
            let text = study.read_referenced(table).map_err(|e| {
                loc.error(
                    &[Seg::Key("design"), Seg::Key("table")],
                    e,
                    "give the CSV's path relative to the study file",
                )
            })?;
            let (runs, points) = crate::design::table::read_design_table(
                &text,
                &study.factors,
                d.run_column.as_deref(),
            )
            .map_err(|e| {
                loc.error(
                    &[Seg::Key("design"), Seg::Key("table")],
                    format!("{table}: {e}"),
                    "the design table needs one column per factor, named as the factors",
                )
            })?;
            crate::design::table::check_design_rows(&runs, &points, &study.factors).map_err(
                |(i, msg, fix)| {
                    loc.error(
                        &[Seg::Key("design"), Seg::Key("table")],
                        format!("{table}, line {}: {msg}", i + 2),
                        &fix,
                    )
                },
            )?;
            Ok(DesignSpec::Table { runs, points })
        }
    }
}
