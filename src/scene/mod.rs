//! The angle-of-repose scene on top of the DEM solver: a funnel filled with
//! powder over a catching container; the powder settles, the outlet opens,
//! the powder discharges and forms a heap. The scene turns a set of DEM
//! parameters into the responses of the book's model chapter or the outcome "blocked".
//!
//! # Entry point (stable; the study adapter `src/sim/dem.rs` calls it)
//!
//! ```text
//! pub fn run_scene(
//!     settings: &SceneSettings,          // the [scene] table (geometry, powder, materials, stages)
//!     params: &SceneParams,              // DEM parameters set by name over it (mu_s, log_y, d_um, ...)
//!     wanted: &[String],                 // response names; empty = all
//!     seed: u64,                         // packing seed (same seed, same run, any thread count)
//!     progress: Option<Progress>,    // told the stage and the simulated time
//! ) -> Result<SceneOutcome, SceneError>
//! ```
//!
//! Response names ([`RESPONSES`]): `aor_deg` (flank fit), `aor_cone_deg`
//! (the laboratory's fixed-funnel angle atan(2h/D)), `porosity_pct`,
//! `mdot_g_per_25ms`, `na_tke_mj_per_s`, `ct_h` (wall-clock hours); the map
//! also holds `particle_steps` (machine-independent cost). Only what is asked
//! for is simulated: porosity alone stops after the fill; flow and energy
//! without the angle skip the heap settling. A response that could not be
//! measured is absent from the map and a warning says why (for example the
//! heap reached the container wall). A blocked funnel is
//! `SceneOutcome::blocked = Some(reason)` with only the fill responses and
//! costs in the map; the campaign goes on. A solver failure (instability) is
//! `Err(SceneError::Solver { .. })` with its cause, never numbers.
//!
//! The run uses the current rayon pool (`pool.install(|| run_scene(..))`).
//! VTK snapshots go to `settings.output.vtk_dir` when set (the adapter can
//! point it at the run's folder); a ParaView time series of the whole run
//! (`dem::frames`) to `settings.output.frames_dir` when
//! `output.frames_every_ms` is set (the adapter puts it in the run's
//! folder); the discharge's time series goes to
//! `settings.output.time_series_csv` when set, or is written by the caller
//! with [`SceneOutcome::write_time_series_csv`].

pub mod bench;
pub mod cohesion;
pub mod cost;
pub mod dump;
pub mod end_state;
pub mod measure;
pub mod params;
pub mod remeasure;
pub mod settings;
mod stages;

pub use params::SceneParams;
pub use settings::SceneSettings;

use crate::dem::{DemError, SimFailure};
use end_state::PorosityRecord;
use measure::{AorMeasurement, FlowMeasurement};
use std::collections::BTreeMap;
use std::path::Path;

/// Told the stage and the simulated time (s) as a run goes on, every few
/// milliseconds of simulated time; whoever runs the scene shows it.
pub type Progress<'a> = &'a (dyn Fn(&str, f64) + Sync);

/// The responses a scene can measure.
pub const RESPONSES: &[&str] = &[
    "aor_deg",
    "aor_cone_deg",
    "aor_side_deg",
    "porosity_pct",
    "porosity_funnel_pct",
    "mdot_g_per_25ms",
    "na_tke_mj_per_s",
    "mdot_total_g_per_25ms",
    "na_tke_total_mj_per_s",
    "ct_h",
];

/// The responses of the settled heap: asking for one runs the heap stage.
const HEAP_RESPONSES: &[&str] = &["aor_deg", "aor_cone_deg", "aor_side_deg"];
/// The responses of the discharge record: asking for one opens the outlet.
const DISCHARGE_RESPONSES: &[&str] = &[
    "mdot_g_per_25ms",
    "na_tke_mj_per_s",
    "mdot_total_g_per_25ms",
    "na_tke_total_mj_per_s",
];

/// Why a scene could not run. A blocked funnel is not an error (see
/// [`SceneOutcome::blocked`]).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("scene settings: {0}")]
    Settings(String),
    #[error("DEM setup: {0}")]
    Dem(#[from] DemError),
    #[error("solver failed during the {stage} stage: {failure}")]
    Solver { stage: String, failure: SimFailure },
    #[error("measurement: {0}")]
    Measure(String),
    #[error("output: {0}")]
    Io(String),
}

/// One 1 ms sample after the outlet opened.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SeriesRow {
    /// Time since the outlet opened, s.
    pub t_s: f64,
    /// Mass below the outlet plane, g.
    pub discharged_g: f64,
    /// Mass still in the funnel, g.
    pub in_funnel_g: f64,
    /// Total translational kinetic energy of all grains, J.
    pub ke_translational_j: f64,
}

/// How a stage ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StageRecord {
    pub stage: String,
    /// Simulated time at its end, s.
    pub end_time_s: f64,
    pub reason: String,
    /// The run's contact work up to the stage's end (what the stage's
    /// particle-steps cost is the difference from the stage before).
    pub work: crate::dem::ContactWork,
}

/// Everything a run produced.
#[derive(Clone, Debug)]
pub struct SceneOutcome {
    /// Response values by name (see [`RESPONSES`]) plus `particle_steps`.
    pub responses: BTreeMap<String, f64>,
    /// Particles integrated, summed over steps.
    pub particle_steps: u64,
    /// The contact work of the run (what its particle-steps cost).
    pub work: crate::dem::ContactWork,
    /// Wall-clock time of the run, s.
    pub wall_seconds: f64,
    /// `Some(reason)` when the funnel blocked (or the discharge hit its cap).
    pub blocked: Option<String>,
    /// Everything a reader of the results should know (heap at the wall, no
    /// heap, stage caps reached, ...).
    pub warnings: Vec<String>,
    /// Why each response asked for has no value, by name (the reader's
    /// reason for that response, not the run's last warning).
    pub missing: BTreeMap<String, String>,
    /// Samples every 1 ms after opening (the flow uses every 25th).
    pub series: Vec<SeriesRow>,
    /// How each stage ended.
    pub stages: Vec<StageRecord>,
    /// Grains simulated and their mass, g.
    pub grains: usize,
    pub mass_g: f64,
    /// Time step, s, and the contact model used (e.g. `hertz+mindlin+epsd2`).
    pub dt_s: f64,
    pub contact_model: String,
    /// The measurements behind the responses, with their error estimates.
    pub aor: Option<AorMeasurement>,
    pub porosity: Option<PorosityRecord>,
    pub flow: Option<FlowMeasurement>,
    /// The ParaView time series, when `[scene.output] frames_every_ms` asks.
    pub frames: Option<FramesWritten>,
}

/// A run's time series as written: how many frames, their size on disk,
/// and the time their writing took of the run's wall time.
#[derive(Clone, Debug)]
pub struct FramesWritten {
    pub frames: usize,
    pub bytes: u64,
    pub seconds: f64,
    pub dir: std::path::PathBuf,
}

impl FramesWritten {
    /// One line for a run's notes.
    pub fn note(&self, wall_seconds: f64) -> String {
        format!(
            "time series: {} frames, {:.1} MiB in {}, written in {:.2} s ({:.1} % of the run's {:.1} s)",
            self.frames,
            self.bytes as f64 / f64::from(1u32 << 20),
            self.dir.display(),
            self.seconds,
            100.0 * self.seconds / wall_seconds.max(f64::MIN_POSITIVE),
            wall_seconds
        )
    }
}

impl SceneOutcome {
    /// Write the time series as CSV (`t_s,discharged_g,in_funnel_g,ke_translational_j`).
    pub fn write_time_series_csv(&self, path: &Path) -> Result<(), SceneError> {
        let io = |e: String| SceneError::Io(format!("{}: {e}", path.display()));
        let mut w = csv::Writer::from_path(path).map_err(|e| io(e.to_string()))?;
        for r in &self.series {
            w.serialize(r).map_err(|e| io(e.to_string()))?;
        }
        w.flush().map_err(|e| io(e.to_string()))
    }
}

/// Run the angle-of-repose scene (see the module documentation).
pub fn run_scene(
    settings: &SceneSettings,
    params: &SceneParams,
    wanted: &[String],
    seed: u64,
    progress: Option<Progress<'_>>,
) -> Result<SceneOutcome, SceneError> {
    let clock = std::time::Instant::now();
    for w in wanted {
        if !RESPONSES.contains(&w.as_str()) && w != "particle_steps" {
            return Err(SceneError::Settings(format!(
                "unknown response `{w}`; the scene measures {}",
                RESPONSES.join(", ")
            )));
        }
    }
    let want = |name: &str| wanted.is_empty() || wanted.iter().any(|w| w == name);
    let need_aor = HEAP_RESPONSES.iter().any(|r| want(r));
    let need_discharge = need_aor || DISCHARGE_RESPONSES.iter().any(|r| want(r));

    let s = params.apply(settings).map_err(SceneError::Settings)?;
    let mut run = stages::SceneRun::build(&s, progress)?;
    run.fill(seed)?;
    let mut responses = BTreeMap::new();
    let mut missing = BTreeMap::new();
    // A response asked for goes into the map, or its reason into the
    // missing ones and the warnings; one not asked for is dropped.
    let mut keep = |measured: Vec<end_state::Measured>, warnings: &mut Vec<String>| {
        for (name, v) in measured {
            match v {
                Ok(v) if want(name) => {
                    responses.insert(name.to_string(), v);
                }
                Err(why) if want(name) => {
                    if !warnings.contains(&why) {
                        warnings.push(why.clone());
                    }
                    missing.insert(name.to_string(), why);
                }
                _ => {}
            }
        }
    };
    let (fill, porosity) = run.fill_responses();
    keep(fill, &mut run.warnings);

    let mut series = Vec::new();
    let mut blocked = None;
    let mut flow = None;
    let mut aor = None;
    if need_discharge {
        let (rows, outcome) = run.discharge()?;
        blocked = outcome;
        if blocked.is_none() {
            let record: Vec<end_state::DischargeSample> = rows
                .iter()
                .map(|r| (r.t_s, r.discharged_g, Some(r.ke_translational_j)))
                .collect();
            let (measured, f) = end_state::discharge_responses(&record);
            // With no mass out, the flow responses are missing with that
            // reason (not silently absent), and the run says why.
            if f.is_none() {
                run.warnings
                    .push("no mass left the funnel: flow not measured".into());
            }
            keep(measured, &mut run.warnings);
            flow = f;
            if need_aor {
                run.settle_heap()?;
                let (measured, warnings, m) = run.heap_responses();
                run.warnings.extend(warnings);
                keep(measured, &mut run.warnings);
                aor = m;
            }
        }
        series = rows;
    }
    let particle_steps = run.sim.particle_steps();
    let wall_seconds = clock.elapsed().as_secs_f64();
    responses.insert("ct_h".into(), wall_seconds / 3600.0);
    responses.insert("particle_steps".into(), particle_steps as f64);
    let frames = run.frames_written();
    let outcome = SceneOutcome {
        frames,
        responses,
        particle_steps,
        work: run.sim.contact_work(),
        wall_seconds,
        blocked,
        warnings: run.warnings,
        missing,
        series,
        stages: run.stages,
        grains: run.sim.len(),
        mass_g: run.powder_mass * 1e3,
        dt_s: run.sim.dt(),
        contact_model: run.sim.model().to_string(),
        aor,
        porosity,
        flow,
    };
    if let Some(path) = &s.output.time_series_csv {
        outcome.write_time_series_csv(Path::new(path))?;
    }
    Ok(outcome)
}
