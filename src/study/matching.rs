//! The `[match]` table: a study whose factors are scene settings and whose
//! targets are a recorded campaign's responses at several conditions.
//!
//! Each design point (a scene) runs once at every condition: a row of the
//! recorded table, whose condition columns (`mu_s`, `mu_r`, `e`, ...) are
//! laid over the scene as parameters. The study's responses are derived:
//! `<response>@<run>` for each matched response and each row, and so are
//! its calibration targets (the recorded value, with the matched
//! response's tolerance). The usual stages then fit each derived response
//! over the scene settings and invert them all at once: the scene whose
//! predictions come nearest the whole recorded campaign.

use super::*;

pub use crate::sim::matched::derived_name;

/// One recorded run the scene is matched at.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// Its label in the table's run column.
    pub run: String,
    /// The condition columns' values, in [`MatchSpec::conditions`] order.
    pub values: Vec<f64>,
    /// The recorded value of each matched response (`None` where the table
    /// has none, as for a blocked run), in [`MatchSpec::responses`] order.
    pub recorded: Vec<Option<f64>>,
}

/// A scene response matched against a recorded column.
#[derive(Clone, Debug, PartialEq)]
pub struct MatchedResponse {
    /// The simulator's response (`aor_side_deg`).
    pub response: String,
    /// The table's column (`aor_deg`).
    pub column: String,
    pub label: String,
    pub unit: String,
    /// What counts as a match: an absolute deviation, or a fraction of the
    /// recorded value.
    pub tolerance: Tolerance,
}

/// The deviation that counts as one unit of misfit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    Absolute(f64),
    Relative(f64),
}

impl Tolerance {
    /// The tolerance at a recorded value (a relative one of a zero value is
    /// the fraction itself, so it stays positive).
    pub fn at(&self, recorded: f64) -> f64 {
        match *self {
            Tolerance::Absolute(t) => t,
            Tolerance::Relative(f) if recorded != 0.0 => f * recorded.abs(),
            Tolerance::Relative(f) => f,
        }
    }
}

/// A validated `[match]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MatchSpec {
    /// The recorded table, as the study names it.
    pub table: String,
    /// The condition columns: scene parameters set at each run.
    pub conditions: Vec<String>,
    pub responses: Vec<MatchedResponse>,
    pub rows: Vec<Condition>,
}

impl MatchSpec {
    /// The derived responses' names, condition by condition.
    pub fn derived_names(&self) -> Vec<String> {
        self.rows
            .iter()
            .flat_map(|c| {
                self.responses
                    .iter()
                    .map(|r| derived_name(&r.response, &c.run))
            })
            .collect()
    }

    /// What the simulator of a match needs.
    pub fn conditions(&self) -> crate::sim::matched::Conditions {
        crate::sim::matched::Conditions {
            source: self.table.clone(),
            names: self.conditions.clone(),
            rows: self
                .rows
                .iter()
                .map(|c| (c.run.clone(), c.values.clone()))
                .collect(),
            responses: self.base_responses(),
        }
    }

    /// The scene responses each condition's run must measure.
    pub fn base_responses(&self) -> Vec<String> {
        self.responses.iter().map(|r| r.response.clone()).collect()
    }

    /// The condition columns as factors (their range over the rows), for a
    /// simulator that checks the names it is given.
    pub fn condition_factors(&self) -> Vec<Factor> {
        self.conditions
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let v = self.rows.iter().map(|c| c.values[k]);
                let lo = v.clone().fold(f64::INFINITY, f64::min);
                let hi = v.fold(f64::NEG_INFINITY, f64::max);
                Factor::new(name, lo, if hi > lo { hi } else { lo + 1.0 })
            })
            .collect()
    }

    /// The calibration targets: every recorded value of a matched response.
    pub fn targets(&self) -> Vec<Target> {
        let mut out = Vec::new();
        for c in &self.rows {
            for (r, rec) in self.responses.iter().zip(&c.recorded) {
                if let Some(v) = rec {
                    out.push(Target {
                        response: derived_name(&r.response, &c.run),
                        value: *v,
                        weight: 1.0,
                        tolerance: Some(r.tolerance.at(*v)),
                    });
                }
            }
        }
        out
    }
}

/// Validate `[match]`: its table (read through the study), the rows, the
/// condition columns (scene parameters, not the study's factors) and the
/// matched responses with their tolerances.
pub(super) fn validate_match(
    loc: &Locator<'_>,
    m: &schema::MatchSection,
    study: &Study,
) -> Result<MatchSpec, StudyError> {
    let at = |k: &'static str| [Seg::Key("match"), Seg::Key(k)];
    let text = study.read_referenced(&m.table).map_err(|e| {
        loc.error(
            &at("table"),
            e,
            "name the recorded campaign's CSV table, relative to the study file",
        )
    })?;
    // The design's and the replay's reader: a column named twice is
    // refused there, so which of two the match reads is never a guess.
    let table = crate::design::table::read_csv(&text).map_err(|e| {
        loc.error(
            &at("table"),
            format!("{}: {e}", m.table),
            "give a CSV table with a header row, each column named once",
        )
    })?;
    let headers = &table.headers;
    let column = |name: &str, key: &'static str| -> Result<usize, StudyError> {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            loc.error(
                &at(key),
                format!("{} has no column `{name}`", m.table),
                &format!("use one of its columns: {}", headers.join(", ")),
            )
        })
    };
    let run_col = column(&m.run_column, "run_column")?;
    if m.conditions.is_empty() {
        return Err(loc.error(
            &at("conditions"),
            "no condition columns: every run of the match would be the same".into(),
            "name the table's columns that set each recorded run, e.g. [\"mu_s\", \"mu_r\", \"e\"]",
        ));
    }
    let factor_names = study.factor_names();
    let mut cond_cols = Vec::new();
    for name in &m.conditions {
        if factor_names.contains(name) {
            return Err(loc.error(
                &at("conditions"),
                format!("`{name}` is both a factor and a condition"),
                "a factor is what the match finds, a condition what each recorded run was made at: name it once",
            ));
        }
        if cond_cols.iter().any(|(n, _)| n == name) {
            return Err(loc.error(
                &at("conditions"),
                format!("`{name}` is named twice"),
                "name each condition column once",
            ));
        }
        cond_cols.push((name.clone(), column(name, "conditions")?));
    }
    if m.responses.is_empty() {
        return Err(loc.error(
            &at("responses"),
            "no matched responses".into(),
            "add [[match.responses]] with response, column and tolerance",
        ));
    }
    let mut responses = Vec::new();
    for (i, r) in m.responses.iter().enumerate() {
        let at = |k: &'static str| {
            [
                Seg::Key("match"),
                Seg::Key("responses"),
                Seg::Index(i),
                Seg::Key(k),
            ]
        };
        if !is_identifier(&r.response) {
            return Err(loc.error(
                &at("response"),
                format!("response name `{}` is not a plain name", r.response),
                "use letters, digits and `_`",
            ));
        }
        if responses
            .iter()
            .any(|o: &MatchedResponse| o.response == r.response)
        {
            return Err(loc.error(
                &at("response"),
                format!("`{}` is matched twice", r.response),
                "match each response once",
            ));
        }
        let tolerance = match (r.tolerance, r.relative_tolerance) {
            (Some(t), None) if t > 0.0 && t.is_finite() => Tolerance::Absolute(t),
            (None, Some(f)) if f > 0.0 && f.is_finite() => Tolerance::Relative(f),
            (Some(_), Some(_)) => {
                return Err(loc.error(
                    &at("tolerance"),
                    "both tolerance and relative_tolerance".into(),
                    "give one: an absolute deviation, or a fraction of the recorded value",
                ));
            }
            (None, None) => {
                return Err(loc.error(
                    &at("response"),
                    format!("`{}` has no tolerance", r.response),
                    "add tolerance (in the response's units) or relative_tolerance (a fraction of the recorded value)",
                ));
            }
            (t, f) => {
                let key = if t.is_some() {
                    "tolerance"
                } else {
                    "relative_tolerance"
                };
                return Err(loc.error(
                    &at(key),
                    format!(
                        "{key} {} must be a positive number",
                        t.or(f).unwrap_or(f64::NAN)
                    ),
                    "give the deviation that counts as a match",
                ));
            }
        };
        column(&r.column, "responses")?;
        let label = r.label.clone().unwrap_or_else(|| r.response.clone());
        printable(
            loc,
            &at("label"),
            "a matched response's",
            "label",
            Some(&label),
        )?;
        printable(
            loc,
            &at("unit"),
            "a matched response's",
            "unit",
            Some(&r.unit),
        )?;
        responses.push(MatchedResponse {
            response: r.response.clone(),
            column: r.column.clone(),
            label,
            unit: r.unit.clone(),
            tolerance,
        });
    }
    let resp_cols: Vec<usize> = responses
        .iter()
        .map(|r| {
            headers
                .iter()
                .position(|h| *h == r.column)
                .expect("checked above")
        })
        .collect();
    let mut rows = Vec::new();
    for (line, rec) in table.rows.iter().enumerate() {
        let cell = |k: usize| rec.get(k).map_or("", String::as_str);
        let run = cell(run_col).to_string();
        if !m.runs.is_empty() && !m.runs.contains(&run) {
            continue;
        }
        let file_line = line + 2;
        if run.is_empty()
            || !run
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        {
            return Err(loc.error(
                &at("table"),
                format!(
                    "{}:{file_line}: run label `{run}` is not a plain label",
                    m.table
                ),
                "use letters, digits, `_`, `-` and `.` (it names the derived responses and files)",
            ));
        }
        if rows.iter().any(|c: &Condition| c.run == run) {
            return Err(loc.error(
                &at("table"),
                format!("{}:{file_line}: run `{run}` appears twice", m.table),
                "give each recorded run its own label",
            ));
        }
        let mut values = Vec::new();
        for (name, k) in &cond_cols {
            let cell = cell(*k);
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => values.push(v),
                _ => {
                    return Err(loc.error(
                        &at("conditions"),
                        format!(
                            "{}:{file_line}: run `{run}` has `{cell}` for `{name}`, not a number",
                            m.table
                        ),
                        "every condition of a matched run must be recorded",
                    ));
                }
            }
        }
        // A recorded response may be absent (a blocked run): no target.
        let recorded = resp_cols
            .iter()
            .map(|&k| cell(k).parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        rows.push(Condition {
            run,
            values,
            recorded,
        });
    }
    for want in &m.runs {
        if !rows.iter().any(|c| &c.run == want) {
            return Err(loc.error(
                &at("runs"),
                format!(
                    "{} has no run `{want}` in column `{}`",
                    m.table, m.run_column
                ),
                "name runs of the table",
            ));
        }
    }
    if rows.is_empty() {
        return Err(loc.error(
            &at("table"),
            format!("{} holds no runs to match", m.table),
            "give a table with rows",
        ));
    }
    if rows.iter().all(|c| c.recorded.iter().all(Option::is_none)) {
        return Err(loc.error(
            &at("responses"),
            format!(
                "{} records none of the matched columns at these runs",
                m.table
            ),
            "match columns the table holds numbers in",
        ));
    }
    Ok(MatchSpec {
        table: m.table.clone(),
        conditions: m.conditions.clone(),
        responses,
        rows,
    })
}

/// The derived responses of a match, each fitted with the study's model.
pub(super) fn derived_responses(
    loc: &Locator<'_>,
    raw: &StudyFile,
    spec: &MatchSpec,
    names: &[String],
) -> Result<Vec<ResponseSpec>, StudyError> {
    if !raw.responses.is_empty() {
        return Err(loc.error(
            &[Seg::Key("responses")],
            "a study with [match] derives its responses from it".into(),
            "remove the [[responses]] tables and list the matched responses in [[match.responses]]",
        ));
    }
    let (terms, formula) = super::responses::default_terms(loc, &raw.fit, names.len(), names)?;
    let mut out = Vec::new();
    for c in &spec.rows {
        for r in &spec.responses {
            out.push(ResponseSpec {
                name: derived_name(&r.response, &c.run),
                label: format!("{} at run {}", r.label, c.run),
                unit: r.unit.clone(),
                transform: TransformChoice::None,
                terms: terms.clone(),
                formula: formula.clone(),
            });
        }
    }
    Ok(out)
}
