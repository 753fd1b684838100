//! The `dem` simulator: a design point becomes the DEM parameters of the
//! angle-of-repose scene (`scene/`), which repose's own solver runs.
//!
//! `[simulator] kind = "dem"` takes `threads` (threads per run; default:
//! all cores for one run at a time), `time_series` (write each run's
//! discharge series as CSV, default true) and `dumps` (write the end states
//! of the fill and the heap as `fill.dump` and `heap.dump` into the run's
//! folder, default true, so a run can be measured again). The scene is the study's
//! `[scene]` table (a `preset = "quickstart-scene.toml"` key there names a
//! preset file beside the study). Each factor's name must be a scene
//! parameter (`mu_s`, `mu_r`, `e`, `youngs_modulus` or `log_y`, `d_um`,
//! `c_j_per_m3`, `step_fraction`, `mass_g`, ...).

use std::path::Path;
use std::time::Instant;

use serde::Deserialize;

use super::{RunRequest, RunResult, Setup, Simulator, Status};
use crate::scene::{self, SceneParams, SceneSettings};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DemSection {
    #[allow(dead_code)]
    kind: String,
    threads: Option<usize>,
    time_series: Option<bool>,
    dumps: Option<bool>,
}

/// Threads one run may ask for.
pub const MAX_THREADS: usize = 1024;

/// repose's solver on the study's scene.
pub struct DemSimulator {
    settings: SceneSettings,
    threads: Option<usize>,
    time_series: bool,
    dumps: bool,
    describe: String,
}

impl DemSimulator {
    /// Build from a `[simulator] kind = "dem"` table and the `[scene]`.
    pub fn from_setup(setup: &Setup<'_>) -> Result<Self, crate::sim::SimError> {
        Self::build(setup).map_err(crate::sim::SimError::Setup)
    }

    /// [`Self::from_setup`], its messages located in the study by `setup`.
    fn build(setup: &Setup<'_>) -> Result<Self, String> {
        let sec: DemSection = setup
            .table
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| {
                setup.source.located(
                    &["simulator"],
                    &e.message().to_string(),
                    "a dem simulator takes kind, threads, time_series and dumps",
                )
            })?;
        let base = setup.source.base_dir()?;
        let scene_table = setup.scene.cloned().unwrap_or_default();
        let settings = SceneSettings::from_table(&scene_table, &base).map_err(|e| {
            setup.source.located(
                &["scene"],
                &e,
                "see the scene reference in the book (dem.md)",
            )
        })?;
        for (k, r) in setup.responses.iter().enumerate() {
            if !scene::RESPONSES.contains(&r.as_str()) {
                return Err(setup.source.located_entry(
                    "responses",
                    k,
                    "name",
                    &format!("the DEM scene does not measure `{r}`"),
                    &format!("use one of {}", scene::RESPONSES.join(", ")),
                ));
            }
        }
        for (i, f) in setup.factors.iter().enumerate() {
            SceneParams::new().set(&f.name, f.low).map_err(|e| {
                setup.source.located_entry(
                    "factors",
                    i,
                    "name",
                    &format!("factor `{}`: {e}", f.name),
                    "a DEM study's factors are parameters of its scene; name one of those listed",
                )
            })?;
        }
        if let Some(t) = sec.threads
            && !(1..=MAX_THREADS).contains(&t)
        {
            return Err(setup.source.located(
                &["simulator", "threads"],
                &format!("threads = {t} is outside 1 to {MAX_THREADS}"),
                "give the threads one run uses (1 runs as many runs at once as there are cores), or leave it out to give one run every core",
            ));
        }
        let amount = match (settings.powder.mass_g, settings.powder.grains) {
            (Some(m), _) => format!("{m} g of powder"),
            (None, Some(n)) => format!("{n} grains"),
            (None, None) => "powder".to_string(),
        };
        let describe = format!(
            "repose DEM, angle-of-repose scene ({amount}, grains of {} µm unless a factor sets it)",
            settings.powder.diameter_um
        );
        Ok(DemSimulator {
            settings,
            threads: sec.threads,
            time_series: sec.time_series.unwrap_or(true),
            dumps: sec.dumps.unwrap_or(true),
            describe,
        })
    }

    fn run_scene(&self, req: &RunRequest<'_>) -> Result<scene::SceneOutcome, String> {
        let mut params = SceneParams::new();
        for (name, v) in req.factor_names.iter().zip(req.values) {
            params.set(name, *v)?;
        }
        let mut settings = self.settings.clone();
        if self.dumps {
            settings.output.dump_dir = Some(req.work_dir.to_string_lossy().into_owned());
        }
        // Each run's frames in its own folder (a campaign's runs would
        // overwrite one shared folder's).
        if let Some((_, dir, _)) = settings.output.frames() {
            let dir = req.work_dir.join(dir);
            settings.output.frames_dir = Some(dir.to_string_lossy().into_owned());
        }
        let go = || {
            scene::run_scene(&settings, &params, req.responses, req.seed, None)
                .map_err(|e| e.to_string())
        };
        match self.threads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| e.to_string())?
                .install(go),
            None => go(),
        }
    }
}

fn write_series(dir: &Path, out: &scene::SceneOutcome) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    out.write_time_series_csv(&dir.join(scene::remeasure::SERIES_CSV))
        .map_err(|e| e.to_string())
}

impl Simulator for DemSimulator {
    fn describe(&self) -> String {
        self.describe.clone()
    }

    /// The scene in force, presets resolved (the thread count and the
    /// output switches do not change a run's numbers).
    fn setup_fingerprint(&self) -> Option<String> {
        // What a run writes (snapshots, dumps, a time series, frames)
        // changes no number: asking for any of it keeps the stored runs
        // (and their fingerprint) as they were.
        let mut settings = self.settings.clone();
        settings.output = Default::default();
        let scene = serde_json::to_string(&settings).ok()?;
        Some(crate::util::digest::fingerprint(&scene))
    }

    fn stochastic(&self) -> bool {
        true
    }

    /// One run at a time when it uses every core itself; several at once
    /// when each run is given a few threads.
    fn parallel_runs(&self) -> bool {
        self.threads.is_some()
    }

    fn threads_per_run(&self) -> Option<usize> {
        self.threads
    }

    fn expected_particle_steps(&self, req: &RunRequest<'_>) -> Option<f64> {
        let mut params = SceneParams::new();
        for (name, v) in req.factor_names.iter().zip(req.values) {
            params.set(name, *v).ok()?;
        }
        let settings = params.apply(&self.settings).ok()?;
        Some(scene::cost::run_cost(&settings).particle_steps)
    }

    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        let t0 = Instant::now();
        match self.run_scene(req) {
            Err(e) => RunResult::failed(e, req.responses, t0.elapsed().as_secs_f64()),
            Ok(out) => {
                let mut notes = out.warnings.clone();
                notes.push(format!(
                    "{} grains, {:.3} g, dt {:.3e} s, {}",
                    out.grains, out.mass_g, out.dt_s, out.contact_model
                ));
                if let Some(f) = &out.frames {
                    notes.push(f.note(out.wall_seconds));
                }
                if self.time_series
                    && !out.series.is_empty()
                    && let Err(e) = write_series(req.work_dir, &out)
                {
                    notes.push(format!("time series not written: {e}"));
                }
                let mut responses = std::collections::BTreeMap::new();
                let mut missing = std::collections::BTreeMap::new();
                for r in req.responses {
                    match out.responses.get(r) {
                        Some(v) => {
                            responses.insert(r.clone(), *v);
                        }
                        None => {
                            let why = match (&out.blocked, out.missing.get(r)) {
                                (Some(b), _) => format!("run failed: {b}"),
                                (None, Some(why)) => why.clone(),
                                (None, None) => out
                                    .warnings
                                    .last()
                                    .cloned()
                                    .unwrap_or_else(|| "the scene did not measure it".into()),
                            };
                            missing.insert(r.clone(), why);
                        }
                    }
                }
                RunResult {
                    status: if out.blocked.is_some() {
                        Status::Failed
                    } else {
                        Status::Done
                    },
                    failure: out.blocked.clone(),
                    responses,
                    missing,
                    wall_s: t0.elapsed().as_secs_f64(),
                    particle_steps: Some(out.particle_steps as f64),
                    notes,
                }
            }
        }
    }
}
