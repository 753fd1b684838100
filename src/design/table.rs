//! Tables of labelled runs in CSV: a study's design table (its points in
//! natural units and their labels) and the recorded runs a replay
//! simulator reads.

use crate::factor::Factor;

/// A parsed CSV table: header and rows of text cells.
pub(crate) struct Table {
    pub(crate) headers: Vec<String>,
    pub(crate) rows: Vec<Vec<String>>,
}

pub(crate) fn read_csv(text: &str) -> Result<Table, String> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers: Vec<String> = r
        .headers()
        .map_err(|e| format!("cannot read the header line: {e}"))?
        .iter()
        .map(String::from)
        .collect();
    // A name given twice is two columns for one quantity: which one a
    // replay or a design reads would be the first, silently.
    for (j, h) in headers.iter().enumerate() {
        if let Some(k) = headers[..j].iter().position(|o| o == h) {
            return Err(format!(
                "line 1: column `{h}` appears twice (columns {} and {}); give each column its own name",
                k + 1,
                j + 1
            ));
        }
    }
    let mut rows = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| format!("line {}: {e}", i + 2))?;
        rows.push(rec.iter().map(String::from).collect());
    }
    Ok(Table { headers, rows })
}

impl Table {
    pub(crate) fn column(&self, name: &str) -> Result<usize, String> {
        self.headers.iter().position(|h| h == name).ok_or_else(|| {
            format!(
                "the table has no column `{name}`; its columns are: {}",
                self.headers.join(", ")
            )
        })
    }
}

pub(crate) fn parse_number(cell: &str, line: usize, column: &str) -> Result<f64, String> {
    let v = cell
        .parse::<f64>()
        .map_err(|_| format!("line {line}, column `{column}`: `{cell}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!(
            "line {line}, column `{column}`: `{cell}` is not a finite number"
        ));
    }
    Ok(v)
}

/// What is wrong with a design's runs, if anything: the 0-based row, the
/// message and the fix. A design's values must lie inside their factors'
/// ranges (the models are fitted, coded and inverted on those ranges) and
/// its labels must be unique and printable (they name files, rows and
/// points in charts).
pub fn check_design_rows(
    runs: &[String],
    points: &[Vec<f64>],
    factors: &[Factor],
) -> Result<(), (usize, String, String)> {
    let mut seen = std::collections::BTreeMap::new();
    for (i, (run, x)) in runs.iter().zip(points).enumerate() {
        if let Some(c) = run.chars().find(|c| c.is_control()) {
            return Err((
                i,
                format!("run label {run:?} holds the control character {c:?}"),
                "use printable characters in run labels".into(),
            ));
        }
        if let Some(first) = seen.insert(run.as_str(), i) {
            return Err((
                i,
                format!(
                    "run label `{run}` is used twice (rows {} and {})",
                    first + 1,
                    i + 1
                ),
                "give every run its own label (replicates too: `C/1`, `C/2`)".into(),
            ));
        }
        for (v, f) in x.iter().zip(factors) {
            let (lo, hi) = (f.low.min(f.high), f.low.max(f.high));
            let slack = 1e-9 * (hi - lo).abs().max(f64::MIN_POSITIVE);
            if !v.is_finite() {
                return Err((
                    i,
                    format!("run `{run}`: {} = {v} is not a finite number", f.name),
                    "give a finite value".into(),
                ));
            }
            if *v < lo - slack || *v > hi + slack {
                return Err((
                    i,
                    format!(
                        "run `{run}`: {} = {v} lies outside the factor's range {}–{}",
                        f.name, f.low, f.high
                    ),
                    format!(
                        "widen [[factors]] `{}` (low, high) to cover every run, or correct the value",
                        f.name
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Read a design table: one column per factor (others ignored), and the run
/// labels from `run_column` (default `run` if present, else 1, 2, ...).
pub fn read_design_table(
    text: &str,
    factors: &[Factor],
    run_column: Option<&str>,
) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let t = read_csv(text)?;
    let cols: Vec<usize> = factors
        .iter()
        .map(|f| t.column(&f.name))
        .collect::<Result<_, _>>()?;
    let run_col = match run_column {
        Some(c) => Some(t.column(c)?),
        None => t.column("run").ok(),
    };
    let mut runs = Vec::new();
    let mut points = Vec::new();
    for (i, row) in t.rows.iter().enumerate() {
        let line = i + 2;
        let p: Vec<f64> = cols
            .iter()
            .zip(factors)
            .map(|(&c, f)| parse_number(&row[c], line, &f.name))
            .collect::<Result<_, _>>()?;
        runs.push(run_col.map_or_else(|| (i + 1).to_string(), |c| row[c].clone()));
        points.push(p);
    }
    if points.is_empty() {
        return Err("the table has no runs".into());
    }
    Ok((runs, points))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column named twice (a replay's `y`, a design's factor) is refused,
    /// naming both columns: the first would be read, the second ignored.
    #[test]
    fn a_column_named_twice_is_refused() {
        let e = read_csv("a,y,y\n0,1,2\n").err().unwrap();
        assert!(e.contains("`y` appears twice (columns 2 and 3)"), "{e}");
        assert!(read_csv("a,y\n0,1\n").is_ok());
    }
}
