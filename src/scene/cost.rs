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
//!
//! Those scenes have a 10 mm outlet and open when the bed is at rest. The
//! published protocol pours over `fill.insertion_s` and opens at a fixed
//! `stages.open_at_s`, and its 7 mm outlet flows a third as fast, so the
//! first prior gave a third of its runs' cost (2.6e9 against 7-9.5e9
//! particle-steps). The fill then counts the grains as they arrive (a
//! steady pour: on average half of them over the pour, all of them until
//! the opening), the flow follows Beverloo's law, W ∝ (D − k d)^2.5 with
//! k = 1.5, from the 12 g/s measured at 10 mm with the same grains
//! (0.36 of it at 7 mm and 690 µm: 4.3 g/s, measured 3.9-5.0), and the
//! recorded landing adds its fall.

use super::SceneSettings;

/// Simulated seconds of pour and settling before the outlet opens.
const FILL_S: f64 = 0.2;
/// Mass flow of the discharge, kg/s (12 g/s: 0.3 g per 25 ms).
const FLOW_KG_PER_S: f64 = 0.012;
/// Simulated seconds of the heap's settling after the discharge.
const HEAP_S: f64 = 0.1;
/// The outlet the flow above was measured through, mm.
const FLOW_OUTLET_MM: f64 = 10.0;
/// Beverloo's k: the outlet's rim a grain cannot use, in grain diameters.
const BEVERLOO_K: f64 = 1.5;

/// The discharge's mass flow through the scene's outlet, kg/s.
fn flow_kg_per_s(settings: &SceneSettings) -> f64 {
    let d_mm = settings.powder.diameter_um * 1e-3;
    let open = |outlet_mm: f64| (outlet_mm - BEVERLOO_K * d_mm).max(d_mm).powf(2.5);
    FLOW_KG_PER_S * open(settings.funnel.outlet_diameter_mm) / open(FLOW_OUTLET_MM)
}

/// Full-scene seconds of the fill: a fixed timeline counts the pour's
/// grains as they arrive, a rest criterion the measured settling.
fn fill_s(settings: &SceneSettings) -> f64 {
    match settings.stages.open_at_s {
        Some(open) => (open - 0.5 * settings.fill.insertion_s).max(0.0),
        None => FILL_S,
    }
}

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
    let landing = if st.record_landing {
        settings.landing_fall_s()
    } else {
        0.0
    };
    let discharge_s = settings.powder_mass() / flow_kg_per_s(settings) + landing;
    let simulated_s = (fill_s(settings) + discharge_s + HEAP_S).min(cap_s);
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

    /// The published protocol (studies/scene-published-fast.toml): its
    /// SpheroLac 100 design and confirming runs measured 7.0-9.5e9
    /// particle-steps, 8.2e9 on average over 12 runs
    /// (figures/published-scene/spherolac100-published-fast). The prior
    /// is taken at the study's middle restitution, whose damped step is
    /// the design's middle one.
    #[test]
    fn the_prior_follows_the_published_protocol_and_outlet() {
        let mut s = SceneSettings::from_toml_file(std::path::Path::new(
            "studies/scene-published-fast.toml",
        ))
        .unwrap();
        s.particle_particle.sliding_friction = 0.61;
        let c = run_cost(&s);
        assert_eq!(c.grains, 18923);
        assert!((c.particle_steps / 8.2e9 - 1.0).abs() < 0.2, "{c:?}");
        // The 7 mm outlet: about a third of the 10 mm outlet's flow.
        let ratio = flow_kg_per_s(&s) / FLOW_KG_PER_S;
        assert!((ratio - 0.361).abs() < 0.01, "{ratio}");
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
