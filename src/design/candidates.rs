//! Points read from tables (candidate sets, runs to keep, existing designs)
//! and the candidate set of a D-optimal design.

use super::DesignError;
use super::condition::Condition;
use super::factorial::{full_factorial_coded, full_factorial_size};
use crate::factor::Factor;
use std::path::Path;

/// Coded values may exceed ±1 by this much (rounded natural values in a
/// table, such as 0.48 for a centre of 0.475, are well inside it).
const RANGE_TOL: f64 = 1e-6;

/// Largest full factorial used as a default candidate set.
const MAX_FACTORIAL_CANDIDATES: usize = 200_000;

/// Read points in natural units from a CSV table with a header row: one
/// column per factor, found by name; other columns (run numbers,
/// responses) are ignored. Returns one row per line, in factor order.
pub fn read_points(path: &Path, factors: &[Factor]) -> Result<Vec<Vec<f64>>, DesignError> {
    let shown = path.display().to_string();
    let csv_err = |message: String| DesignError::Table {
        path: shown.clone(),
        message,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| csv_err(format!("cannot open: {e}")))?;
    let header = rdr
        .headers()
        .map_err(|e| csv_err(format!("cannot read the header row: {e}")))?
        .clone();
    let mut cols = Vec::with_capacity(factors.len());
    for f in factors {
        match header.iter().position(|h| h == f.name) {
            Some(c) => cols.push(c),
            None => {
                return Err(csv_err(format!(
                    "no column `{}`; the header has: {}",
                    f.name,
                    header.iter().collect::<Vec<_>>().join(", ")
                )));
            }
        }
    }
    let mut out = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        // Line numbers count the header as line 1.
        let line = i + 2;
        let rec = rec.map_err(|e| csv_err(format!("line {line}: {e}")))?;
        let mut row = Vec::with_capacity(factors.len());
        for (f, &c) in factors.iter().zip(&cols) {
            let cell = rec.get(c).unwrap_or("");
            let v: f64 = cell.parse().map_err(|_| {
                csv_err(format!(
                    "line {line}, column `{}`: `{cell}` is not a number",
                    f.name
                ))
            })?;
            if !v.is_finite() || (f.scale == crate::factor::Scale::Log10 && v <= 0.0) {
                return Err(csv_err(format!(
                    "line {line}, column `{}`: `{cell}` is not a usable value for this factor",
                    f.name
                )));
            }
            row.push(v);
        }
        out.push(row);
    }
    Ok(out)
}

/// Natural points → coded, refusing points outside the factors' ranges.
pub fn code_points(
    natural: &[Vec<f64>],
    factors: &[Factor],
    what: &str,
) -> Result<Vec<Vec<f64>>, DesignError> {
    let mut out = Vec::with_capacity(natural.len());
    for (r, row) in natural.iter().enumerate() {
        let coded: Vec<f64> = factors
            .iter()
            .zip(row)
            .map(|(f, &x)| f.to_coded(x))
            .collect();
        for (f, (&c, &x)) in factors.iter().zip(coded.iter().zip(row)) {
            if c.abs() > 1.0 + RANGE_TOL {
                return Err(DesignError::OutOfRange {
                    what: what.to_string(),
                    row: r + 1,
                    factor: f.name.clone(),
                    value: x,
                    low: f.low,
                    high: f.high,
                });
            }
        }
        out.push(coded);
    }
    Ok(out)
}

/// The candidate set in coded units: the user's table, or the full
/// factorial of the levels; minus excluded points and duplicates.
/// Returns the points and a description for the design's origin.
pub fn candidate_set(
    factors: &[Factor],
    table: Option<&Path>,
    exclude: Option<&str>,
) -> Result<(Vec<Vec<f64>>, String), DesignError> {
    let (mut coded, mut what) = match table {
        Some(path) => {
            let nat = read_points(path, factors)?;
            (
                code_points(&nat, factors, "candidate")?,
                format!("{} candidates from {}", nat.len(), path.display()),
            )
        }
        None => {
            let size = full_factorial_size(factors).unwrap_or(usize::MAX);
            if size > MAX_FACTORIAL_CANDIDATES {
                return Err(DesignError::TooManyCandidates {
                    count: size,
                    max: MAX_FACTORIAL_CANDIDATES,
                });
            }
            let pts = full_factorial_coded(factors);
            let levels: Vec<String> = factors.iter().map(|f| f.levels.to_string()).collect();
            let what = format!(
                "{} candidates (full factorial of the levels, {})",
                pts.len(),
                levels.join(" x ")
            );
            (pts, what)
        }
    };
    if let Some(text) = exclude {
        let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
        let cond = Condition::parse(text, &names).map_err(|e| DesignError::Condition {
            text: text.to_string(),
            column: e.column,
            message: e.message,
        })?;
        let before = coded.len();
        coded.retain(|c| {
            let nat: Vec<f64> = factors
                .iter()
                .zip(c)
                .map(|(f, &x)| f.from_coded(x))
                .collect();
            !cond.matches(&nat)
        });
        what.push_str(&format!(", {} excluded by `{text}`", before - coded.len()));
    }
    let before = coded.len();
    dedupe(&mut coded);
    if coded.len() < before {
        what.push_str(&format!(", {} duplicates removed", before - coded.len()));
    }
    if coded.is_empty() {
        return Err(DesignError::NoCandidates { detail: what });
    }
    Ok((coded, what))
}

/// Remove repeated points (equal to 1e-9 in coded units), keeping the first.
fn dedupe(points: &mut Vec<Vec<f64>>) {
    let key = |p: &[f64]| -> Vec<i64> { p.iter().map(|x| (x * 1e9).round() as i64).collect() };
    let mut seen = std::collections::HashSet::new();
    points.retain(|p| seen.insert(key(p)));
}
