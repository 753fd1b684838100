//! The plan of the scene's speed–accuracy trade: the reference setting (the
//! laboratory-scale scene), the cheaper settings (each cheapening knob
//! alone, and the promising ones combined), the points of the factor space
//! every setting runs at, and the seeds. The plan becomes a study's design
//! table (one row per setting, seed and point, labelled
//! `setting/point/seed`), so its runs go through the results store like any
//! campaign's: resumable, one point at a time (`repose run-point`), or as a
//! Slurm array (`repose submit`).

use crate::scene::SceneSettings;
use std::fmt::Write as _;

/// The knob a setting moves away from the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Knob {
    Reference,
    PowderMass,
    CoarseGraining,
    YoungsModulus,
    StepFraction,
    RestCriterion,
    PourCloud,
    /// Several knobs at once.
    Combined,
}

impl Knob {
    pub fn label(&self) -> &'static str {
        match self {
            Knob::Reference => "reference",
            Knob::PowderMass => "powder mass",
            Knob::CoarseGraining => "grain size",
            Knob::YoungsModulus => "stiffness",
            Knob::StepFraction => "time step",
            Knob::RestCriterion => "rest criterion",
            Knob::PourCloud => "pour cloud",
            Knob::Combined => "combined",
        }
    }
}

/// A point of the factor space every setting runs at.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TradePoint {
    pub name: &'static str,
    pub mu_s: f64,
    pub mu_r: f64,
    pub e: f64,
}

/// The published centre point and the two friction corners of the
/// free-flowing ranges (El-Kassem et al. 2020, table 3).
pub const POINTS: [TradePoint; 3] = [
    TradePoint {
        name: "C",
        mu_s: 0.48,
        mu_r: 0.4,
        e: 0.3255,
    },
    TradePoint {
        name: "H",
        mu_s: 0.85,
        mu_r: 0.75,
        e: 0.6,
    },
    TradePoint {
        name: "L",
        mu_s: 0.1,
        mu_r: 0.05,
        e: 0.051,
    },
];

/// The scene values a setting fixes (the point's frictions and restitution
/// are laid over them).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneKnobs {
    pub mass_g: f64,
    pub d_um: f64,
    pub youngs_modulus: f64,
    pub step_fraction: f64,
    pub settle_ke_j_per_kg: f64,
    pub fill_solid_fraction: f64,
    /// The step follows the grains' damping (`scene.time.damped_step`):
    /// each point runs at `step_fraction` times the factor of its
    /// restitution, which its design row carries as its step.
    #[serde(default)]
    pub damped_step: bool,
}

impl SceneKnobs {
    /// The knobs of a base scene.
    pub fn of(base: &SceneSettings) -> SceneKnobs {
        SceneKnobs {
            mass_g: base.powder_mass() * 1e3,
            d_um: base.powder.diameter_um,
            youngs_modulus: base.powder.young_pa,
            step_fraction: base.time.step_fraction,
            settle_ke_j_per_kg: base.stages.settle_ke_j_per_kg,
            fill_solid_fraction: base.fill.solid_fraction,
            damped_step: base.time.damped_step,
        }
    }

    /// The knobs of a run at restitution `e`: a damped step resolved into
    /// the fixed step that run takes (the scene's own rule,
    /// `TimeSettings::fraction_at`), so a design row holds it as a number.
    pub fn at(&self, e: f64) -> SceneKnobs {
        let time = crate::scene::settings::TimeSettings {
            step_fraction: self.step_fraction,
            damped_step: self.damped_step,
            ..Default::default()
        };
        SceneKnobs {
            step_fraction: time.fraction_at(e),
            damped_step: false,
            ..*self
        }
    }

    /// The scene parameter names and values, in the design table's order.
    pub fn parameters(&self) -> [(&'static str, f64); 6] {
        [
            ("mass_g", self.mass_g),
            ("d_um", self.d_um),
            ("youngs_modulus", self.youngs_modulus),
            ("step_fraction", self.step_fraction),
            ("settle_ke_j_per_kg", self.settle_ke_j_per_kg),
            ("fill_solid_fraction", self.fill_solid_fraction),
        ]
    }

    /// The scene of these knobs over a base (the base's frictions stay).
    pub fn scene(&self, base: &SceneSettings) -> Result<SceneSettings, super::TradeoffError> {
        let mut p = crate::scene::SceneParams::new();
        for (k, v) in self.parameters() {
            p.set(k, v).map_err(super::TradeoffError::Scene)?;
        }
        let mut s = p.apply(base).map_err(super::TradeoffError::Scene)?;
        s.time.damped_step = self.damped_step;
        Ok(s)
    }
}

/// One setting of the trade.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Setting {
    pub name: String,
    pub knob: Knob,
    pub knobs: SceneKnobs,
    /// Seeds run at every point.
    pub seeds: usize,
}

/// The settings, in the order their rows are run (and appended): the
/// reference; the combinations of the knobs that cost least in accuracy on
/// earlier scenes (a softer grain at a longer step, a looser rest
/// criterion), alone and with less powder or coarser grains, which are
/// the candidates for a fast scene; then every knob alone.
pub fn settings(base: &SceneSettings) -> Vec<Setting> {
    let r = SceneKnobs::of(base);
    let mut out = vec![Setting {
        name: "reference".into(),
        knob: Knob::Reference,
        knobs: r,
        seeds: 3,
    }];
    // The combinations are the candidates for a chosen scene: two seeds.
    // Each knob alone says where an error comes from: one seed at each
    // point (its error then carries one run's noise, a seed spread).
    let mut add = |name: &str, knob: Knob, f: &dyn Fn(&mut SceneKnobs)| {
        let mut k = r;
        f(&mut k);
        out.push(Setting {
            name: name.into(),
            knob,
            knobs: k,
            seeds: if knob == Knob::Combined { 2 } else { 1 },
        });
    };
    let soft = |k: &mut SceneKnobs, y: f64, step: f64| {
        k.youngs_modulus = r.youngs_modulus * y;
        k.step_fraction = step;
        k.settle_ke_j_per_kg = 10.0 * r.settle_ke_j_per_kg;
    };
    use Knob::*;
    // A softer grain at a much longer step: unstable at e = 0.051 (point
    // L; the run fails with an overlap of a third of the radius), so the
    // combinations below use a step of 0.25.
    add("soft5", Combined, &|k| soft(k, 0.2, 0.35));
    add("soft", Combined, &|k| soft(k, 0.2, 0.25));
    add("soft mass/2", Combined, &|k| {
        soft(k, 0.2, 0.25);
        k.mass_g = r.mass_g / 2.0;
    });
    add("soft d x1.25", Combined, &|k| {
        soft(k, 0.2, 0.25);
        k.d_um = r.d_um * 1.25;
    });
    add("soft mass/2 d x1.25", Combined, &|k| {
        soft(k, 0.2, 0.25);
        k.mass_g = r.mass_g / 2.0;
        k.d_um = r.d_um * 1.25;
    });
    add("soft mass/4", Combined, &|k| {
        soft(k, 0.2, 0.25);
        k.mass_g = r.mass_g / 4.0;
    });
    add("mass/2", PowderMass, &|k| k.mass_g = r.mass_g / 2.0);
    add("mass/4", PowderMass, &|k| k.mass_g = r.mass_g / 4.0);
    add("d x1.25", CoarseGraining, &|k| k.d_um = r.d_um * 1.25);
    add("d x1.5", CoarseGraining, &|k| k.d_um = r.d_um * 1.5);
    add("Y/5", YoungsModulus, &|k| {
        k.youngs_modulus = r.youngs_modulus / 5.0
    });
    add("step 0.3", StepFraction, &|k| k.step_fraction = 0.3);
    add("rest x10", RestCriterion, &|k| {
        k.settle_ke_j_per_kg = 10.0 * r.settle_ke_j_per_kg
    });
    add("cloud 0.3", PourCloud, &|k| k.fill_solid_fraction = 0.3);
    // Appended once the first runs showed that halving the mass lowers the
    // angle by 9-12°: the cheap scenes must come from grain size and
    // stiffness, and the reference's own size needs a look from above.
    add("soft d x1.5", Combined, &|k| {
        soft(k, 0.2, 0.25);
        k.d_um = r.d_um * 1.5;
    });
    add("Y/5 d x1.25", Combined, &|k| {
        k.youngs_modulus = r.youngs_modulus / 5.0;
        k.d_um = r.d_um * 1.25;
    });
    add("soft mass x2", Combined, &|k| {
        soft(k, 0.2, 0.25);
        k.mass_g = r.mass_g * 2.0;
    });
    // The fast preset itself (studies/scene-5g-fast.toml): Y/5 d x1.25 at
    // the step the low-restitution corner needs (0.2 and 0.25 go unstable
    // there at mu_s 0.61, studies/stability-corner.toml).
    add("Y/5 d x1.25 step 0.15", Combined, &|k| {
        k.youngs_modulus = r.youngs_modulus / 5.0;
        k.d_um = r.d_um * 1.25;
        k.step_fraction = 0.15;
    });
    // The fast preset with twice the powder: is the 5 g heap converged in
    // its size at the fast preset's grain count per heap diameter?
    add("Y/5 d x1.25 step 0.15 mass x2", Combined, &|k| {
        k.youngs_modulus = r.youngs_modulus / 5.0;
        k.d_um = r.d_um * 1.25;
        k.step_fraction = 0.15;
        k.mass_g = r.mass_g * 2.0;
    });
    // The fast preset with the step following the grains' damping: 0.4 of
    // the Rayleigh time for elastic contacts, 0.147 at e 0.051 (where 0.15
    // is stable and 0.2 is not), 0.23 at 0.3255 and 0.31 at 0.6
    // (studies/scene-5g-fast-damped.toml). Three seeds, as the reference
    // has: on two it passed the fast rule with its flank 0.04° inside the
    // 1° bound at C, and a verdict that close needs more.
    let mut damped = r;
    damped.youngs_modulus = r.youngs_modulus / 5.0;
    damped.d_um = r.d_um * 1.25;
    damped.step_fraction = 0.4;
    damped.damped_step = true;
    out.push(Setting {
        name: "Y/5 d x1.25 damped step 0.4".into(),
        knob: Combined,
        knobs: damped,
        seeds: 3,
    });
    out
}

/// The factor columns of the design table, in order.
pub const COLUMNS: [&str; 9] = [
    "mu_s",
    "mu_r",
    "e",
    "mass_g",
    "d_um",
    "youngs_modulus",
    "step_fraction",
    "settle_ke_j_per_kg",
    "fill_solid_fraction",
];

/// A run's label: `setting/point/seed`.
pub fn label(setting: &str, point: &str, seed: usize) -> String {
    format!("{setting}/{point}/{seed}")
}

/// Split a run label back into (setting, point, seed).
pub fn parse_label(label: &str) -> Option<(&str, &str, usize)> {
    let mut it = label.rsplitn(3, '/');
    let seed = it.next()?.parse().ok()?;
    let point = it.next()?;
    let setting = it.next()?;
    Some((setting, point, seed))
}

/// The design table as CSV: for every setting, seed by seed, every point.
pub fn design_csv(settings: &[Setting]) -> String {
    let mut s = String::from("run,");
    s.push_str(&COLUMNS.join(","));
    s.push('\n');
    for set in settings {
        for seed in 1..=set.seeds {
            for p in &POINTS {
                let _ = write!(
                    s,
                    "{},{},{},{}",
                    label(&set.name, p.name, seed),
                    p.mu_s,
                    p.mu_r,
                    p.e
                );
                for (_, v) in set.knobs.at(p.e).parameters() {
                    let _ = write!(s, ",{v}");
                }
                s.push('\n');
            }
        }
    }
    s
}

/// Check that `new` only appends rows to `old` (same header, the same rows
/// first): a store that ran the old table stays valid for the new one.
pub fn appends_only(old: &str, new: &str) -> Result<(), super::TradeoffError> {
    let rows = |t: &str| -> Vec<Vec<String>> {
        t.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split(',').map(|c| c.trim().to_string()).collect())
            .collect()
    };
    let (a, b) = (rows(old), rows(new));
    let same = |x: &[String], y: &[String]| {
        x.len() == y.len()
            && x.iter().zip(y).all(|(p, q)| {
                p == q || matches!((p.parse::<f64>(), q.parse::<f64>()), (Ok(u), Ok(v)) if u == v)
            })
    };
    for (i, row) in a.iter().enumerate() {
        match b.get(i) {
            Some(r) if same(row, r) => {}
            Some(r) => {
                return Err(super::TradeoffError::Plan(format!(
                    "row {} changes from `{}` to `{}`: the plan may only append rows (a store holds runs of the old ones)",
                    i + 1,
                    row.join(","),
                    r.join(",")
                )));
            }
            None => {
                return Err(super::TradeoffError::Plan(format!(
                    "the new plan has {} rows, fewer than the table's {}: it may only append",
                    b.len(),
                    a.len()
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_round_trip_and_the_table_starts_with_the_reference() {
        assert_eq!(
            parse_label(&label("soft5 mass/2", "H", 2)),
            Some(("soft5 mass/2", "H", 2))
        );
        assert_eq!(parse_label("no-seed"), None);
        let base = SceneSettings::default();
        let s = settings(&base);
        assert_eq!(s[0].knob, Knob::Reference);
        assert_eq!(s[0].knobs.mass_g, 5.0);
        let csv = design_csv(&s);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "run,mu_s,mu_r,e,mass_g,d_um,youngs_modulus,step_fraction,settle_ke_j_per_kg,fill_solid_fraction"
        );
        assert_eq!(
            lines[1],
            "reference/C/1,0.48,0.4,0.3255,5,690,26000000,0.2,0.00002,0.2"
        );
        assert_eq!(
            lines.len() - 1,
            s.iter().map(|x| x.seeds * 3).sum::<usize>()
        );
        let names: std::collections::BTreeSet<&str> = s.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names.len(), s.len(), "setting names are unique");
        for set in &s {
            set.knobs.scene(&base).unwrap();
        }
    }

    #[test]
    fn a_damped_settings_rows_run_at_its_presets_step() {
        // The trade's rows carry a fixed step per point; each must give the
        // step the damped preset takes there (studies/scene-5g-fast-damped.toml,
        // the quickstart's scene).
        let path = |f: &str| std::path::PathBuf::from("studies").join(f);
        let base = SceneSettings::from_toml_file(&path("scene-5g.toml")).unwrap();
        let preset = SceneSettings::from_toml_file(&path("scene-5g-fast-damped.toml")).unwrap();
        assert!(preset.time.damped_step);
        let all = settings(&base);
        let set = all
            .iter()
            .find(|s| s.knobs == SceneKnobs::of(&preset))
            .expect("the damped preset is one of the trade's settings");
        let csv = design_csv(std::slice::from_ref(set));
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').skip(1).collect();
        let mut steps = Vec::new();
        for (line, p) in lines.zip(POINTS) {
            let mut row = crate::scene::SceneParams::new();
            for (k, v) in head.iter().zip(line.split(',').skip(1)) {
                row.set(k, v.parse().unwrap()).unwrap();
            }
            let run = row.apply(&base).unwrap();
            let mut at = crate::scene::SceneParams::new();
            for (k, v) in [("mu_s", p.mu_s), ("mu_r", p.mu_r), ("e", p.e)] {
                at.set(k, v).unwrap();
            }
            let want = at.apply(&preset).unwrap().time_step();
            assert_eq!(run.time_step(), want, "point {}", p.name);
            steps.push(run.time.step_fraction);
        }
        // C (e 0.3255), H (0.6), L (0.051): a longer step at more restitution.
        assert!(steps[2] < steps[0] && steps[0] < steps[1], "{steps:?}");
    }

    #[test]
    fn the_plan_may_only_append() {
        let old = "run,a\nx,1\n";
        appends_only(old, "run,a\nx,1.0\ny,2\n").unwrap();
        assert!(
            appends_only(old, "run,a\nx,2\n")
                .unwrap_err()
                .to_string()
                .contains("row 2")
        );
        assert!(
            appends_only(old, "run,a\n")
                .unwrap_err()
                .to_string()
                .contains("fewer")
        );
    }
}
