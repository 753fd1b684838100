//! The replay simulator: results looked up in a CSV of recorded runs by
//! matching factor values. A recorded `blocked` (or any non-numeric) entry,
//! or an empty cell, is a missing response with its reason, never a zero.

use std::collections::BTreeMap;
use std::time::Instant;

use super::{RunRequest, RunResult, Simulator, Status};
use crate::design::table::{read_csv, read_design_table};
use crate::factor::Factor;

/// Recorded runs, looked up by factor values.
pub struct Replay {
    source: String,
    factor_names: Vec<String>,
    runs: Vec<String>,
    points: Vec<Vec<f64>>,
    /// Per response, per row: the value or why there is none.
    values: BTreeMap<String, Vec<Result<f64, String>>>,
    tolerance: f64,
}

impl Replay {
    /// Read a recorded table. Every factor and every response must have a
    /// column.
    pub fn from_csv(
        source: &str,
        text: &str,
        factors: &[Factor],
        responses: &[String],
        run_column: Option<&str>,
        tolerance: f64,
    ) -> Result<Self, crate::sim::SimError> {
        // Every factor and response needs its column; which one is missing
        // is told by name, so the study can say where it asked for it.
        let t =
            read_csv(text).map_err(|e| crate::sim::SimError::Table(format!("{source}: {e}")))?;
        let factor_names = factors.iter().map(|f| (f.name.as_str(), "factor"));
        let response_names = responses.iter().map(|r| (r.as_str(), "response"));
        if let Some((column, of)) = factor_names
            .chain(response_names)
            .find(|(name, _)| !t.headers.iter().any(|h| h == name))
        {
            return Err(crate::sim::SimError::NoColumn {
                table: source.to_string(),
                column: column.to_string(),
                of,
                columns: t.headers.join(", "),
            });
        }
        Self::build(source, &t, text, factors, responses, run_column, tolerance)
            .map_err(crate::sim::SimError::Table)
    }

    fn build(
        source: &str,
        t: &crate::design::table::Table,
        text: &str,
        factors: &[Factor],
        responses: &[String],
        run_column: Option<&str>,
        tolerance: f64,
    ) -> Result<Self, String> {
        let (runs, points) =
            read_design_table(text, factors, run_column).map_err(|e| format!("{source}: {e}"))?;
        let mut values = BTreeMap::new();
        for r in responses {
            // Every response's column is there (`from_csv` checked).
            let c = t.column(r).map_err(|e| format!("{source}: {e}"))?;
            let col: Vec<Result<f64, String>> = t
                .rows
                .iter()
                .map(|row| {
                    let cell = row[c].trim();
                    if cell.is_empty() {
                        Err("no value recorded in the replay table".to_string())
                    } else {
                        cell.parse::<f64>()
                            .map_err(|_| format!("recorded as `{cell}` in the replay table"))
                    }
                })
                .collect();
            values.insert(r.clone(), col);
        }
        Ok(Replay {
            source: source.to_string(),
            factor_names: factors.iter().map(|f| f.name.clone()).collect(),
            runs,
            points,
            values,
            tolerance,
        })
    }

    fn matches(&self, row: &[f64], x: &[f64]) -> bool {
        row.iter().zip(x).all(|(a, b)| {
            let scale = a.abs().max(b.abs()).max(1e-300);
            (a - b).abs() <= self.tolerance * scale
        })
    }

    /// The row recorded at `x`, preferring one with the same run label.
    pub fn find(&self, run: &str, x: &[f64]) -> Option<usize> {
        let hits: Vec<usize> = (0..self.points.len())
            .filter(|&i| self.matches(&self.points[i], x))
            .collect();
        hits.iter()
            .copied()
            .find(|&i| self.runs[i] == run)
            .or_else(|| hits.first().copied())
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

impl Simulator for Replay {
    fn runs_new_points(&self) -> bool {
        false
    }

    /// The recorded table's points and values.
    fn setup_fingerprint(&self) -> Option<String> {
        let text = format!(
            "{:?}|{:?}|{:?}|{:?}|{}",
            self.factor_names, self.runs, self.points, self.values, self.tolerance
        );
        Some(crate::util::digest::fingerprint(&text))
    }

    fn describe(&self) -> String {
        format!(
            "replay of {} recorded runs from {}",
            self.points.len(),
            self.source
        )
    }

    fn stochastic(&self) -> bool {
        false
    }

    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        let t0 = Instant::now();
        let Some(row) = self.find(req.run, req.values) else {
            let at: Vec<String> = self
                .factor_names
                .iter()
                .zip(req.values)
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            return RunResult::failed(
                format!(
                    "the replay table {} holds no run at {} (tolerance {:e} relative)",
                    self.source,
                    at.join(", "),
                    self.tolerance
                ),
                req.responses,
                t0.elapsed().as_secs_f64(),
            );
        };
        let mut responses = BTreeMap::new();
        let mut missing = BTreeMap::new();
        let mut failure = None;
        for r in req.responses {
            match self.values.get(r).map(|c| &c[row]) {
                Some(Ok(v)) => {
                    responses.insert(r.clone(), *v);
                }
                Some(Err(why)) => {
                    // A non-numeric entry such as `blocked` is the run's outcome.
                    if why.starts_with("recorded as") && failure.is_none() {
                        failure = Some(format!("{why} (run {})", self.runs[row]));
                    }
                    missing.insert(r.clone(), why.clone());
                }
                None => {
                    missing.insert(r.clone(), "not in the replay table".into());
                }
            }
        }
        if let Some(f) = &failure {
            for why in missing.values_mut() {
                if why.starts_with("no value") {
                    *why = format!("run failed: {f}");
                }
            }
        }
        RunResult {
            status: if failure.is_some() {
                Status::Failed
            } else {
                Status::Done
            },
            failure,
            responses,
            missing,
            wall_s: t0.elapsed().as_secs_f64(),
            particle_steps: None,
            notes: vec![format!(
                "replayed run {} of {}",
                self.runs[row], self.source
            )],
        }
    }
}
