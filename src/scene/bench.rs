//! The funnel-scene benchmark: one whole angle-of-repose run (pour, settle,
//! discharge, heap) timed at a given thread count, with the end state it
//! reached, so that a faster run is seen to give the same answer and a
//! thread count is seen not to change it.

use super::{SceneError, SceneParams, SceneSettings, run_scene};
use std::collections::BTreeMap;

/// The published centre point (El-Kassem et al. 2020): the point the scene
/// presets are written at and the funnel benchmark runs.
pub const CENTRE_POINT: [(&str, f64); 3] = [("mu_s", 0.48), ("mu_r", 0.4), ("e", 0.3255)];

/// One timed run of the scene.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FunnelTiming {
    pub threads: usize,
    pub grains: usize,
    pub particle_steps: u64,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    /// The contact tests a particle-step made, on average over the run.
    pub per_particle_step: crate::dem::ContactWorkRates,
    /// Per stage (fill, discharge, heap): its particle-steps, their rate
    /// (by the stage's wall time) and the contact tests a particle-step
    /// made in it.
    pub stage_work: Vec<StageWork>,
    /// Seconds per stage (fill, discharge, heap), in the order they ran.
    pub stage_seconds: Vec<(String, f64)>,
    /// The responses the run measured (wall time left out: it is `seconds`).
    pub end_state: BTreeMap<String, f64>,
    /// Why the run has no heap, when it has none.
    pub blocked: Option<String>,
}

/// Run the scene `settings` at the centre point with `seed` in a pool of
/// `threads` threads and time it.
pub fn time_funnel(
    settings: &SceneSettings,
    threads: usize,
    seed: u64,
) -> Result<FunnelTiming, SceneError> {
    let mut params = SceneParams::new();
    for (name, value) in CENTRE_POINT {
        params.set(name, value).map_err(SceneError::Settings)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SceneError::Settings(format!("building a pool of {threads} threads: {e}")))?;
    let stage_clock = std::sync::Mutex::new(StageClock::default());
    let progress = |stage: &str, _t: f64| stage_clock.lock().unwrap().tick(stage);
    let out = pool.install(|| run_scene(settings, &params, &[], seed, Some(&progress)))?;
    let mut end_state = out.responses.clone();
    end_state.remove("ct_h");
    let mut stage_seconds = stage_clock.into_inner().unwrap().finish();
    // The clock starts at the first tick; the set-up before it is the fill's.
    let ticked: f64 = stage_seconds.iter().map(|s| s.1).sum();
    if let Some(first) = stage_seconds.first_mut() {
        first.1 += (out.wall_seconds - ticked).max(0.0);
    }
    Ok(FunnelTiming {
        threads,
        grains: out.grains,
        particle_steps: out.particle_steps,
        seconds: out.wall_seconds,
        particle_steps_per_s: out.particle_steps as f64 / out.wall_seconds.max(1e-9),
        per_particle_step: out.work.per_particle_step(),
        stage_work: stage_work(&out.stages, &stage_seconds),
        stage_seconds,
        end_state,
        blocked: out.blocked,
    })
}

/// One stage's share of a timed run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StageWork {
    pub stage: String,
    pub particle_steps: u64,
    pub particle_steps_per_s: f64,
    pub per_particle_step: crate::dem::ContactWorkRates,
}

/// The work of each stage: the difference of the run's work at its end and
/// at the end of the stage before, timed by the stage clock.
fn stage_work(stages: &[super::StageRecord], seconds: &[(String, f64)]) -> Vec<StageWork> {
    let mut before = crate::dem::ContactWork::default();
    stages
        .iter()
        .map(|s| {
            let w = s.work.since(&before);
            before = s.work;
            let secs = seconds
                .iter()
                .find(|(name, _)| name == &s.stage)
                .map_or(f64::NAN, |t| t.1);
            StageWork {
                stage: s.stage.clone(),
                particle_steps: w.particle_steps,
                particle_steps_per_s: w.particle_steps as f64 / secs,
                per_particle_step: w.per_particle_step(),
            }
        })
        .collect()
}

/// Wall time per stage, from the progress ticks (each tick names the stage
/// running).
#[derive(Default)]
struct StageClock {
    current: Option<(String, std::time::Instant)>,
    done: Vec<(String, f64)>,
}

impl StageClock {
    fn tick(&mut self, stage: &str) {
        let now = std::time::Instant::now();
        match &self.current {
            Some((name, _)) if name == stage => {}
            _ => {
                self.close(now);
                self.current = Some((stage.to_string(), now));
            }
        }
    }

    fn close(&mut self, now: std::time::Instant) {
        if let Some((name, start)) = self.current.take() {
            let secs = (now - start).as_secs_f64();
            match self.done.iter_mut().find(|d| d.0 == name) {
                Some(d) => d.1 += secs,
                None => self.done.push((name, secs)),
            }
        }
    }

    fn finish(mut self) -> Vec<(String, f64)> {
        self.close(std::time::Instant::now());
        self.done
    }
}

/// Whether two runs reached the same end state, bit for bit (the solver's
/// trajectory does not depend on the thread count).
pub fn same_end_state(a: &FunnelTiming, b: &FunnelTiming) -> bool {
    a.particle_steps == b.particle_steps
        && a.end_state.len() == b.end_state.len()
        && a.end_state
            .iter()
            .zip(&b.end_state)
            .all(|((ka, va), (kb, vb))| ka == kb && va.to_bits() == vb.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_clock_sums_repeated_stages_in_first_order() {
        let mut c = StageClock::default();
        c.tick("fill");
        c.tick("fill");
        c.tick("discharge");
        c.tick("fill");
        let done = c.finish();
        let names: Vec<&str> = done.iter().map(|d| d.0.as_str()).collect();
        assert_eq!(names, ["fill", "discharge"]);
        assert!(done.iter().all(|d| d.1 >= 0.0));
    }

    #[test]
    fn end_states_compare_bit_for_bit() {
        let run = |v: f64| FunnelTiming {
            threads: 1,
            grains: 10,
            particle_steps: 100,
            seconds: 1.0,
            particle_steps_per_s: 100.0,
            per_particle_step: Default::default(),
            stage_work: Vec::new(),
            stage_seconds: vec![],
            end_state: BTreeMap::from([("aor_deg".to_string(), v)]),
            blocked: None,
        };
        assert!(same_end_state(&run(30.0), &run(30.0)));
        assert!(!same_end_state(&run(30.0), &run(30.0 + 1e-12)));
    }
}
