//! What a run of the scene will cost before it runs: particle-steps from the
//! grains, the time step and the simulated time the stages are expected to
//! take.
//!
//! The simulated time is the pour and settling of the fill, the discharge
//! and the heap's settling. Measured on this project's runs (figures/
//! tradeoff-5g, the quickstart, the cross-check), a run simulates about
//! 0.2 s of pour and settling, then discharges at about 12 g/s, then
//! settles its heap in about 0.1 s: 0.72 s for 5 g (measured 0.66-0.74 s),
//! 0.51 s for 2.5 g (measured 0.47 s), 0.49 s for the 2.4 g quick scene
//! (measured 0.48-0.67 s). The stages' caps bound it from above. The store
//! calibrates it: the campaign's estimate scales this prior by what its
//! finished runs measured (`pipeline::cost`).

use super::SceneSettings;

/// Simulated seconds of pour and settling before the outlet opens.
const FILL_S: f64 = 0.2;
/// Mass flow of the discharge, kg/s (12 g/s: 0.3 g per 25 ms).
const FLOW_KG_PER_S: f64 = 0.012;
/// Simulated seconds of the heap's settling after the discharge.
const HEAP_S: f64 = 0.1;

/// The prior cost of one run of `settings`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunCost {
    pub grains: usize,
    pub dt_s: f64,
    /// Expected simulated time, s.
    pub simulated_s: f64,
    /// Expected particle-steps (grains × steps).
    pub particle_steps: f64,
    /// The most the stage caps allow, particle-steps.
    pub particle_steps_cap: f64,
}

/// The expected cost of one run of the scene as set.
pub fn run_cost(settings: &SceneSettings) -> RunCost {
    let grains = settings.grain_count();
    let (dt, _) = settings.time_step();
    let st = &settings.stages;
    let cap_s = st.fill_cap_s + st.discharge_cap_s + st.heap_cap_s;
    let simulated_s = (FILL_S + settings.powder_mass() / FLOW_KG_PER_S + HEAP_S).min(cap_s);
    RunCost {
        grains,
        dt_s: dt,
        simulated_s,
        particle_steps: grains as f64 * simulated_s / dt,
        particle_steps_cap: grains as f64 * cap_s / dt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prior_is_near_the_measured_5_g_reference() {
        // The 5 g reference (studies/scene-5g.toml) measured 4.33e9
        // particle-steps a run, mean of 9 runs (figures/tradeoff-5g).
        let s =
            SceneSettings::from_toml_file(std::path::Path::new("studies/scene-5g.toml")).unwrap();
        let c = run_cost(&s);
        assert_eq!(c.grains, 18923);
        assert!((c.particle_steps / 4.33e9 - 1.0).abs() < 0.15, "{c:?}");
        assert!(c.particle_steps_cap > 10.0 * c.particle_steps);
    }

    #[test]
    fn half_the_powder_costs_about_a_third() {
        let s =
            SceneSettings::from_toml_file(std::path::Path::new("studies/scene-5g.toml")).unwrap();
        let mut half = s.clone();
        half.powder.mass_g = Some(2.5);
        let (a, b) = (run_cost(&s).particle_steps, run_cost(&half).particle_steps);
        // Half the grains for 0.51 s instead of 0.72 s of simulated time.
        assert!((b / a - 0.5 * 0.51 / 0.72).abs() < 0.03, "{a} {b}");
    }
}
