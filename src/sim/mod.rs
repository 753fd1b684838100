//! The simulator interface and its implementations: `replay` (a recorded
//! table), `dem` (repose's own solver on the angle-of-repose scene) and
//! `external` (another program).
//!
//! A run yields named responses, or a failure with its reason (blocked
//! funnel, unstable step, time-out, no recorded run). A failure is an
//! outcome to record, never a zero.

pub mod dem;
mod error;
pub mod external;
pub mod matched;
pub mod replay;

pub use error::SimError;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// What a simulator's set-up reads from its configuration: the
/// `[simulator]` table, the `[scene]` table if there is one, the factors and
/// the responses, and the source for located errors and the files it names.
pub struct Setup<'a> {
    pub source: &'a dyn crate::util::source::Source,
    pub table: &'a toml::Table,
    pub scene: Option<&'a toml::Table>,
    pub factors: &'a [crate::factor::Factor],
    pub responses: &'a [String],
}

impl Setup<'_> {
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }
}

/// One run to make.
#[derive(Clone, Debug)]
pub struct RunRequest<'a> {
    /// Position in the design (0-based).
    pub index: usize,
    /// The run's label (from the design table, or its 1-based number).
    pub run: &'a str,
    /// Factor values in natural units, in the study's factor order.
    pub values: &'a [f64],
    pub factor_names: &'a [String],
    /// Seed of this run (packing, for a stochastic simulator).
    pub seed: u64,
    /// A folder of this run's own, for time series and snapshots.
    pub work_dir: &'a Path,
    /// The responses the study needs (a simulator may skip the rest).
    pub responses: &'a [String],
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Done,
    Failed,
}

/// What a run gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub status: Status,
    /// Why the run failed (blocked funnel, unstable step, ...).
    pub failure: Option<String>,
    pub responses: BTreeMap<String, f64>,
    /// Responses without a value, and why.
    pub missing: BTreeMap<String, String>,
    /// Wall-clock seconds of this run.
    pub wall_s: f64,
    /// Machine-independent cost (particle-steps), if the simulator knows it.
    pub particle_steps: Option<f64>,
    #[serde(default)]
    pub notes: Vec<String>,
}

impl RunResult {
    /// A failed run: every wanted response missing for the same reason.
    pub fn failed(reason: impl Into<String>, responses: &[String], wall_s: f64) -> Self {
        let reason = reason.into();
        RunResult {
            status: Status::Failed,
            missing: responses
                .iter()
                .map(|r| (r.clone(), format!("run failed: {reason}")))
                .collect(),
            failure: Some(reason),
            responses: BTreeMap::new(),
            wall_s,
            particle_steps: None,
            notes: vec![],
        }
    }

    /// A run that gave a value beyond any physical bound
    /// ([`PHYSICAL_BOUND`]) failed: such a number is a fault of the program
    /// or of the table (a unit slip, an uninitialised variable), and as a
    /// model input it would swamp every other run (a fit of 1e308 has a
    /// NaN RMSE). The other values and the cost are kept for the record.
    pub fn bounded(mut self) -> Self {
        if self.status != Status::Done {
            return self;
        }
        let Some((name, v)) = self
            .responses
            .iter()
            .find(|(_, v)| beyond_bound(**v))
            .map(|(k, v)| (k.clone(), *v))
        else {
            return self;
        };
        let reason = beyond_bound_reason(&name, v);
        self.status = Status::Failed;
        for r in self.responses.keys() {
            self.missing
                .insert(r.clone(), format!("run failed: {reason}"));
        }
        self.responses.clear();
        self.failure = Some(reason);
        self
    }

    /// The value of a response or the reason it has none. A value beyond
    /// the physical bound (a record made before runs were bounded) is no
    /// value.
    pub fn value(&self, response: &str) -> Result<f64, String> {
        match self.responses.get(response) {
            Some(v) if beyond_bound(*v) => Err(beyond_bound_reason(response, *v)),
            Some(v) => Ok(*v),
            None => Err(self
                .missing
                .get(response)
                .cloned()
                .or_else(|| self.failure.clone().map(|f| format!("run failed: {f}")))
                .unwrap_or_else(|| "the simulator gave no value".into())),
        }
    }
}

/// No measured response of a powder comes near this in magnitude, in any
/// unit repose's studies use (degrees, percent, g/s, mJ); a value past it
/// is a fault, not a measurement.
pub const PHYSICAL_BOUND: f64 = 1e12;

/// Is `v` a finite number past [`PHYSICAL_BOUND`]? (A non-finite value is
/// a missing one, said elsewhere.)
pub fn beyond_bound(v: f64) -> bool {
    v.is_finite() && v.abs() > PHYSICAL_BOUND
}

fn beyond_bound_reason(response: &str, v: f64) -> String {
    format!(
        "{response} = {v:e} is beyond any physical value (|x| > {PHYSICAL_BOUND:e}): a fault of the program or the table, not a measurement; check its units and output"
    )
}

/// A simulator: turns a design point into responses.
pub trait Simulator: Send + Sync {
    /// A line for reports: what this simulator is.
    fn describe(&self) -> String;
    /// Does the same point give different results with different seeds?
    fn stochastic(&self) -> bool;
    /// May several runs go at once? (A simulator that uses every core
    /// itself says no.)
    fn parallel_runs(&self) -> bool {
        true
    }
    /// Can it run a point nobody ran before? (A replay of recorded runs
    /// cannot, so a calibration's answer is not "confirmed" by it.)
    fn runs_new_points(&self) -> bool {
        true
    }
    /// The particle-steps a run of `req` is expected to take, before it
    /// runs, when the simulator can say (the campaign's cost estimate).
    fn expected_particle_steps(&self, _req: &RunRequest<'_>) -> Option<f64> {
        None
    }
    /// Threads one run uses (for CPU-hours); `None`: every core.
    fn threads_per_run(&self) -> Option<usize> {
        Some(1)
    }
    /// A fingerprint of everything besides the factor values and the seed
    /// that decides a run's result (the scene in force, the program and its
    /// input template, the recorded table). A stored run made under another
    /// fingerprint is not this set-up's. `None`: the simulator cannot say.
    fn setup_fingerprint(&self) -> Option<String> {
        None
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult;
}
