//! The settings of the speed–accuracy study and their runs: a reference
//! scene (the most faithful this machine affords) and cheaper ones, each
//! moving one knob (coarse-graining, Young's modulus, step fraction, powder
//! mass, settling criterion), each run with several packing seeds.

use crate::scene::{SceneParams, SceneSettings, run_scene};

/// The knob a setting moves away from the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Knob {
    Reference,
    CoarseGraining,
    YoungsModulus,
    StepFraction,
    PowderMass,
    SettleCriterion,
    /// Several knobs at once (stiffness and step together).
    Combined,
}

impl Knob {
    pub fn label(&self) -> &'static str {
        match self {
            Knob::Reference => "reference",
            Knob::CoarseGraining => "coarse-graining",
            Knob::YoungsModulus => "Young's modulus",
            Knob::StepFraction => "step fraction",
            Knob::PowderMass => "powder mass",
            Knob::SettleCriterion => "settling criterion",
            Knob::Combined => "combined",
        }
    }
}

/// One setting: the reference with some values replaced.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Setting {
    pub name: String,
    pub knob: Knob,
    /// Grain diameter, µm (the powder mass is kept when it changes).
    pub d_um: f64,
    pub mass_g: f64,
    pub young_pa: f64,
    pub step_fraction: f64,
    /// "At rest" threshold of the fill and heap stages, J/kg.
    pub settle_ke_j_per_kg: f64,
}

impl Setting {
    /// The scene of this setting over `base`.
    pub fn scene(&self, base: &SceneSettings) -> Result<SceneSettings, String> {
        let mut s = SceneParams::new()
            .with("d_um", self.d_um)?
            .with("mass_g", self.mass_g)?
            .with("youngs_modulus", self.young_pa)?
            .with("step_fraction", self.step_fraction)?
            .apply(base)?;
        s.stages.settle_ke_j_per_kg = self.settle_ke_j_per_kg;
        s.validate()?;
        Ok(s)
    }
}

/// The study's plan: the reference and the one-knob variations.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Plan {
    pub settings: Vec<Setting>,
    pub seeds: Vec<u64>,
}

/// The plan for a base scene. The reference keeps the base's powder mass
/// and grains, doubles the particle stiffness and halves the step to 0.1 of
/// the Rayleigh time (finer grains or a stiffer powder cost more than this
/// 2-core machine gives a 20-minute study: each halving of the diameter
/// costs 16 times, each quadrupling of Y twice); the cheaper settings move
/// one of these (or the mass, or the rest criterion) at a time. `quick`
/// keeps one variation per knob, to measure the cost before the full study.
pub fn plan(base: &SceneSettings, seeds: usize, quick: bool) -> Plan {
    let mass_g = base.powder_mass() * 1e3;
    let (d_factor, y_factor) = (1.0, 2.0);
    let reference = Setting {
        name: "reference".into(),
        knob: Knob::Reference,
        d_um: base.powder.diameter_um * d_factor,
        mass_g,
        young_pa: base.powder.young_pa * y_factor,
        step_fraction: 0.1,
        settle_ke_j_per_kg: base.stages.settle_ke_j_per_kg,
    };
    let r = &reference;
    let mut out = vec![reference.clone()];
    let mut add = |name: String, knob: Knob, f: &dyn Fn(&mut Setting)| {
        let mut s = r.clone();
        s.name = name;
        s.knob = knob;
        f(&mut s);
        out.push(s);
    };
    let coarse: &[f64] = if quick { &[1.3] } else { &[1.3, 1.6] };
    for &c in coarse {
        add(
            format!("d x{c}"),
            Knob::CoarseGraining,
            &|s: &mut Setting| s.d_um *= c,
        );
    }
    let soft: &[f64] = if quick { &[0.25] } else { &[0.5, 0.125] };
    for &c in soft {
        add(
            format!("Y x{c}"),
            Knob::YoungsModulus,
            &|s: &mut Setting| s.young_pa *= c,
        );
    }
    let steps: &[f64] = if quick {
        &[0.3]
    } else {
        &[0.05, 0.2, 0.35, 0.5]
    };
    for &f in steps {
        add(
            format!("step {f}"),
            Knob::StepFraction,
            &|s: &mut Setting| s.step_fraction = f,
        );
    }
    let masses: &[f64] = if quick { &[0.5] } else { &[0.6, 0.35] };
    for &m in masses {
        add(
            format!("mass x{m}"),
            Knob::PowderMass,
            &|s: &mut Setting| s.mass_g *= m,
        );
    }
    let settle: &[f64] = if quick { &[10.0] } else { &[10.0, 100.0] };
    for &k in settle {
        add(
            format!("rest x{k}"),
            Knob::SettleCriterion,
            &|s: &mut Setting| s.settle_ke_j_per_kg *= k,
        );
    }
    if !quick {
        // The knobs that cost least in accuracy, turned together: a softer
        // powder (whose Rayleigh time is longer) at a larger fraction of it.
        for (y, f) in [(0.5, 0.35), (0.125, 0.35)] {
            add(
                format!("Y x{y} + step {f}"),
                Knob::Combined,
                &|s: &mut Setting| {
                    s.young_pa *= y;
                    s.step_fraction = f;
                },
            );
        }
    }
    Plan {
        settings: out,
        seeds: (1..=seeds as u64).collect(),
    }
}

/// One run of one setting.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    pub setting: String,
    pub seed: u64,
    /// `None` when the run did not give numbers; then `failure` says why.
    pub responses: Option<std::collections::BTreeMap<String, f64>>,
    pub failure: Option<String>,
    pub wall_seconds: f64,
    pub particle_steps: u64,
    pub grains: usize,
    pub dt_s: f64,
    pub warnings: Vec<String>,
}

/// Run every setting with every seed, in order (each run uses the current
/// rayon pool). `log` receives one line per finished run.
pub fn run_plan(
    base: &SceneSettings,
    plan: &Plan,
    mut log: impl FnMut(&RunRecord),
) -> Result<Vec<RunRecord>, String> {
    let mut out = Vec::new();
    for s in &plan.settings {
        let scene = s
            .scene(base)
            .map_err(|e| format!("setting `{}`: {e}", s.name))?;
        for &seed in &plan.seeds {
            let clock = std::time::Instant::now();
            let rec = match run_scene(&scene, &SceneParams::new(), &[], seed, None) {
                Ok(o) => {
                    let mut resp = o.responses.clone();
                    resp.remove("ct_h");
                    resp.remove("particle_steps");
                    RunRecord {
                        setting: s.name.clone(),
                        seed,
                        failure: o.blocked.clone().map(|b| format!("blocked: {b}")),
                        responses: if o.blocked.is_some() {
                            None
                        } else {
                            Some(resp)
                        },
                        wall_seconds: o.wall_seconds,
                        particle_steps: o.particle_steps,
                        grains: o.grains,
                        dt_s: o.dt_s,
                        warnings: o.warnings,
                    }
                }
                Err(e) => RunRecord {
                    setting: s.name.clone(),
                    seed,
                    responses: None,
                    failure: Some(e.to_string()),
                    wall_seconds: clock.elapsed().as_secs_f64(),
                    particle_steps: 0,
                    grains: 0,
                    dt_s: 0.0,
                    warnings: Vec::new(),
                },
            };
            log(&rec);
            out.push(rec);
        }
    }
    Ok(out)
}
