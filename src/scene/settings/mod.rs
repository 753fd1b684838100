//! The scene description: funnel, container, powder, materials per pair of
//! materials, time step, stage criteria, measurements and output. It is the
//! `[scene]` table of a study file (or of a preset file that a study
//! includes); every key has a default, unknown keys are errors, and
//! [`SceneSettings::validate`] names the key and the fix of every problem.
//!
//! Lengths are in the unit their key names (`_mm`, `_um`), so a file reads
//! like a laboratory drawing. The defaults are a laboratory funnel holding
//! 5 g of SpheroLac 100 at the published centre point (the book's model chapter): steel
//! funnel of 40 mm top and 10 mm outlet diameter, cone half-angle 30°, a
//! 10 mm outlet pipe whose end is 30 mm above the floor of a 100 mm glass
//! dish. The dish floor has its own friction, equal to the particle–particle
//! values unless set, because with the wall friction of 0.115 on the floor no
//! heap forms (the LIGGGHTS observation in the book's model chapter).

mod apparatus;
mod file;
mod measure;
mod output;
mod powder;
mod protocol;
mod validate;

pub use apparatus::{
    CONTAINER_FACETS, ContainerSettings, FUNNEL_FACETS, FunnelSettings, FunnelWalls, Geometry,
};
pub use measure::{ControlVolumeKind, ControlVolumeSettings, MeasureSettings};
pub use output::{FRAMES_DIR, OutputSettings};
pub use powder::{FloorPairSettings, PairSettings, PowderSettings};
pub use protocol::{FillMethod, FillSettings, InsertInto, PourCloud, StageSettings, TimeSettings};

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneSettings {
    pub funnel: FunnelSettings,
    pub container: ContainerSettings,
    pub powder: PowderSettings,
    /// Particle–particle contact coefficients.
    pub particle_particle: PairSettings,
    /// Particle–funnel (steel) contact coefficients.
    pub particle_funnel: PairSettings,
    /// Particle–container floor contact coefficients (frictions follow the
    /// particle–particle values unless set).
    pub particle_floor: FloorPairSettings,
    /// Particle–container side wall contact coefficients.
    pub particle_wall: PairSettings,
    pub time: TimeSettings,
    /// How the closed funnel is filled.
    pub fill: FillSettings,
    pub stages: StageSettings,
    pub measure: MeasureSettings,
    pub output: OutputSettings,
}

impl Default for SceneSettings {
    fn default() -> Self {
        SceneSettings {
            funnel: FunnelSettings::default(),
            container: ContainerSettings::default(),
            powder: PowderSettings::default(),
            particle_particle: PairSettings::published_particle_particle(),
            particle_funnel: PairSettings::published_particle_wall(),
            particle_floor: FloorPairSettings::default(),
            particle_wall: PairSettings::published_particle_wall(),
            time: TimeSettings::default(),
            fill: FillSettings::default(),
            stages: StageSettings::default(),
            measure: MeasureSettings::default(),
            output: OutputSettings::default(),
        }
    }
}

impl SceneSettings {
    /// Parse a `[scene]` table given as TOML text of the table's contents.
    pub fn from_toml_table_str(text: &str) -> Result<Self, String> {
        let table: toml::Table = text.parse().map_err(|e| format!("scene settings: {e}"))?;
        Self::from_value(toml::Value::Table(table)).map_err(|e| format!("scene settings: {e}"))
    }

    /// Load the `[scene]` table of a TOML file (a preset or a whole study
    /// file; other top-level tables are left to their readers). A `preset`
    /// key inside the table names another file (relative to this one) whose
    /// `[scene]` table is read first; the keys given here override it.
    pub fn from_toml_file(path: &Path) -> Result<Self, String> {
        let table = file::load_scene_table(path, 0)?;
        Self::from_value(toml::Value::Table(table))
            .map_err(|e| format!("{}: [scene]: {e}", path.display()))
    }

    /// Build from an already-parsed `[scene]` table (the study loader's
    /// entry point). A `preset` key is resolved against `base_dir`.
    pub fn from_table(table: &toml::Table, base_dir: &Path) -> Result<Self, String> {
        let merged = file::resolve_preset(table.clone(), base_dir, 0)?;
        Self::from_value(toml::Value::Table(merged)).map_err(|e| format!("[scene]: {e}"))
    }

    /// Lay the user's table over the defaults key by key (so a partial table,
    /// such as one friction of one pair, keeps the other defaults), then read
    /// it strictly: unknown keys are errors.
    fn from_value(v: toml::Value) -> Result<Self, String> {
        let toml::Value::Table(user) = v else {
            return Err("the scene must be a table".to_string());
        };
        let mut base = match toml::Value::try_from(SceneSettings::default()) {
            Ok(toml::Value::Table(t)) => t,
            _ => return Err("internal: default scene does not serialise".to_string()),
        };
        // The powder amount is one of two keys: naming one drops the other's
        // default.
        if let Some(toml::Value::Table(up)) = user.get("powder")
            && let Some(toml::Value::Table(bp)) = base.get_mut("powder")
            && up.contains_key("grains")
            && !up.contains_key("mass_g")
        {
            bp.remove("mass_g");
        }
        // The cylinder's keys without its kind would be ignored silently.
        if let Some(cv) = user
            .get("measure")
            .and_then(|m| m.get("porosity_cv"))
            .and_then(|c| c.as_table())
            && cv.get("kind").and_then(|k| k.as_str()) != Some("cylinder")
            && let Some(k) = ["radius_mm", "bottom_mm", "height_mm"]
                .iter()
                .find(|k| cv.contains_key(**k))
        {
            return Err(format!(
                "measure.porosity_cv.{k} sets a fixed cylinder, but the control volume is the whole bed (kind = \"bed\", the default); add kind = \"cylinder\" to measure in that cylinder, or remove {k}"
            ));
        }
        file::merge(&mut base, user);
        let s: SceneSettings = toml::Value::Table(base)
            .try_into()
            .map_err(|e: toml::de::Error| e.to_string())?;
        s.validate()?;
        Ok(s)
    }

    /// Mean grain radius, m.
    pub fn grain_radius(&self) -> f64 {
        0.5 * self.powder.diameter_um * 1e-6
    }

    /// Smallest grain radius the packing can produce, m.
    pub fn min_grain_radius(&self) -> f64 {
        self.grain_radius() * (1.0 - 3.0 * self.powder.polydispersity)
    }

    /// Mass of one grain of the mean radius, kg.
    pub fn grain_mass(&self) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.grain_radius().powi(3) * self.powder.density_kg_m3
    }

    /// Powder mass in kg (from `mass_g`, or `grains` times the mean grain mass).
    pub fn powder_mass(&self) -> f64 {
        match (self.powder.mass_g, self.powder.grains) {
            (Some(m), _) => m * 1e-3,
            (None, Some(n)) => n as f64 * self.grain_mass(),
            (None, None) => 0.0,
        }
    }

    /// The cloud a poured fill releases: a cylinder one and a half grain
    /// radii inside the funnel top, `fill.drop_mm` above it, tall enough to
    /// hold the powder at `fill.solid_fraction` (at least two grains tall).
    pub fn pour_cloud(&self) -> PourCloud {
        let g = self.geometry();
        let r = self.grain_radius() * (1.0 + 3.0 * self.powder.polydispersity);
        let radius = g.r_top - 1.5 * r;
        let solid = self.powder_mass() / self.powder.density_kg_m3;
        let height = solid / (self.fill.solid_fraction * std::f64::consts::PI * radius * radius);
        let z_min = g.z_cone_top + 1e-3 * self.fill.drop_mm;
        PourCloud {
            radius,
            z_min,
            z_max: z_min + height.max(4.0 * r),
        }
    }

    /// The slab a fill over time (`fill.insertion_s`) inserts its batches
    /// into above the funnel: the pour cloud's radius, on the cloud's base,
    /// eight of the largest grain radii tall (four diameters), as
    /// (radius, z_min, z_max). repose's fill and the LIGGGHTS template both
    /// use it.
    pub fn stream_slab(&self) -> (f64, f64, f64) {
        let cloud = self.pour_cloud();
        let r_max = self.grain_radius() * (1.0 + 3.0 * self.powder.polydispersity);
        (cloud.radius, cloud.z_min, cloud.z_min + 8.0 * r_max)
    }

    /// The free fall from the outlet to the floor, s: how long the
    /// discharge goes on recording after the funnel is empty with
    /// `stages.record_landing`, in repose's runs and LIGGGHTS' records.
    pub fn landing_fall_s(&self) -> f64 {
        (2.0 * self.geometry().z_outlet / 9.81).sqrt()
    }

    /// The time step (s) and the steps in 1 ms: a fraction of the Rayleigh
    /// time of the smallest grain (times the damping's stability factor
    /// with `time.damped_step`), shortened so that 1 ms is a whole number
    /// of steps (exact sampling). Every simulator of the scene uses it.
    pub fn time_step(&self) -> (f64, u64) {
        let p = &self.powder;
        let tr = crate::dem::rayleigh_time(
            self.min_grain_radius(),
            p.density_kg_m3,
            p.young_pa,
            p.poisson,
        );
        let fraction =
            self.time.fraction_at(self.particle_particle.restitution) * self.wall_step_bound();
        let steps_per_ms = (1e-3 / (fraction * tr)).ceil().max(1.0) as u64;
        (1e-3 / steps_per_ms as f64, steps_per_ms)
    }

    /// With `time.damped_step_walls`, how much the walls' contacts shorten
    /// the grains' damped step (at most 1): the smallest
    /// `dem::wall_damped_step_factor` of the funnel, floor and side wall
    /// over the grains' own `dem::damped_step_factor`. 1 otherwise.
    pub fn wall_step_bound(&self) -> f64 {
        if !(self.time.damped_step && self.time.damped_step_walls) {
            return 1.0;
        }
        let p = &self.powder;
        let grain = crate::dem::Material {
            young: p.young_pa,
            poisson: p.poisson,
            density: p.density_kg_m3,
        };
        let [pp, funnel, floor, wall] = self.contact_pairs();
        let glass = crate::dem::Material {
            young: self.container.young_pa,
            poisson: self.container.poisson,
            density: 2500.0,
        };
        let steel = crate::dem::Material {
            young: self.funnel.young_pa,
            poisson: self.funnel.poisson,
            density: 7800.0,
        };
        let walls = [(funnel, steel), (floor, glass), (wall, glass)]
            .iter()
            .map(|(pair, m)| crate::dem::wall_damped_step_factor(pair.restitution, &grain, m))
            .fold(f64::INFINITY, f64::min);
        (walls / crate::dem::damped_step_factor(pp.restitution)).min(1.0)
    }

    /// The number of grains the powder amount gives (monodisperse count).
    pub fn grain_count(&self) -> usize {
        match self.powder.grains {
            Some(n) => n,
            None => crate::dem::grains_for_mass(
                self.grain_radius(),
                self.powder.density_kg_m3,
                self.powder_mass(),
            ),
        }
    }

    /// The derived geometry (m).
    pub fn geometry(&self) -> Geometry {
        let f = &self.funnel;
        let r_outlet = 0.5e-3 * f.outlet_diameter_mm;
        let r_top = 0.5e-3 * f.top_diameter_mm;
        let z_outlet = 1e-3 * f.outlet_height_mm;
        let z_cone_bottom = z_outlet + 1e-3 * f.pipe_length_mm;
        let cone_h = (r_top - r_outlet) / f.half_angle_deg.to_radians().tan();
        Geometry {
            z_outlet,
            z_cone_bottom,
            z_cone_top: z_cone_bottom + cone_h,
            r_outlet,
            r_top,
            container_radius: 0.5e-3 * self.container.diameter_mm,
            container_wall_height: 1e-3 * self.container.wall_height_mm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_hold_5_g() {
        let s = SceneSettings::default();
        s.validate().unwrap();
        assert_eq!(s.powder_mass(), 5e-3);
        // the book's model chapter: 18 923 grains of 690 µm make 5 g.
        assert_eq!((s.powder_mass() / s.grain_mass()).floor() as usize, 18923);
        let g = s.geometry();
        // Cone height = (20 - 5) mm / tan 30°.
        assert!((g.z_cone_top - g.z_cone_bottom - 0.015 / 30f64.to_radians().tan()).abs() < 1e-12);
        // The floor follows the particle–particle friction (the book's model chapter).
        let fl = s.particle_floor.resolve(&s.particle_particle);
        assert_eq!(fl.sliding_friction, 0.48);
        assert_eq!(fl.rolling_friction, 0.4);
    }

    #[test]
    fn the_damped_step_follows_the_grains_restitution() {
        let mut s = SceneSettings::default();
        s.time.step_fraction = 0.4;
        s.time.damped_step = true;
        let p = &s.powder;
        let tr =
            crate::dem::rayleigh_time(s.grain_radius(), p.density_kg_m3, p.young_pa, p.poisson);
        for e in [0.051, 0.3255, 0.6] {
            s.particle_particle.restitution = e;
            let (dt, per_ms) = s.time_step();
            // The fraction times the factor, shortened to whole steps per ms.
            let want = 0.4 * crate::dem::damped_step_factor(e) * tr;
            assert!(
                dt <= want && dt > want * (1.0 - 1.0 / per_ms as f64),
                "e {e}: {dt} {want}"
            );
            assert!((dt * per_ms as f64 - 1e-3).abs() < 1e-15);
        }
        // The walls' restitution does not enter: the grains' contacts carry
        // the packed bed.
        s.particle_wall.restitution = 0.01;
        s.particle_particle.restitution = 0.6;
        let with_soft_walls = s.time_step().0;
        s.particle_wall.restitution = 0.9;
        assert_eq!(s.time_step().0, with_soft_walls);
    }

    #[test]
    fn the_walls_bound_the_damped_step_of_elastic_grains() {
        let mut s = SceneSettings::default();
        s.time.step_fraction = 0.4;
        s.time.damped_step = true;
        s.particle_particle.restitution = 0.6;
        let grains_only = s.time_step().0;
        s.time.damped_step_walls = true;
        let with_walls = s.time_step().0;
        // The published walls (restitution 0.2, steel and glass) against
        // grains of 0.6: the walls' factor over the grains'.
        let grain = crate::dem::Material {
            young: s.powder.young_pa,
            poisson: s.powder.poisson,
            density: s.powder.density_kg_m3,
        };
        let glass = crate::dem::Material {
            young: s.container.young_pa,
            poisson: s.container.poisson,
            density: 2500.0,
        };
        let steel = crate::dem::Material {
            young: s.funnel.young_pa,
            poisson: s.funnel.poisson,
            density: 7800.0,
        };
        // The stiffer steel binds.
        let want = crate::dem::wall_damped_step_factor(0.2, &grain, &steel)
            / crate::dem::damped_step_factor(0.6);
        assert!(want < crate::dem::wall_damped_step_factor(0.2, &grain, &glass) / 0.76);
        assert!((s.wall_step_bound() - want).abs() < 1e-12);
        assert!(
            (with_walls / grains_only - want).abs() < 2e-3,
            "{with_walls} {grains_only} {want}"
        );
        // Grains of 0.051 are damped more than the walls: unchanged.
        s.particle_particle.restitution = 0.051;
        assert_eq!(s.wall_step_bound(), 1.0);
        // Without the damped step the setting does nothing.
        s.particle_particle.restitution = 0.6;
        s.time.damped_step = false;
        assert_eq!(s.wall_step_bound(), 1.0);
    }

    #[test]
    fn unknown_keys_are_refused_and_defaults_fill_in() {
        let e = SceneSettings::from_toml_table_str("[funnel]\noutlet_diameter = 8\n").unwrap_err();
        assert!(e.contains("outlet_diameter"), "{e}");
        let s = SceneSettings::from_toml_table_str(
            "[funnel]\noutlet_diameter_mm = 8\n[particle_floor]\nsliding_friction = 0.115\n",
        )
        .unwrap();
        assert_eq!(s.funnel.outlet_diameter_mm, 8.0);
        assert_eq!(s.funnel.top_diameter_mm, 40.0);
        assert_eq!(s.particle_floor.sliding_friction, Some(0.115));
    }

    #[test]
    fn cylinder_keys_need_the_cylinder_kind() {
        let e = SceneSettings::from_toml_table_str("[measure.porosity_cv]\nradius_mm = 3.0\n")
            .unwrap_err();
        assert!(e.contains("kind = \"cylinder\""), "{e}");
        let s = SceneSettings::from_toml_table_str(
            "[measure.porosity_cv]\nkind = \"cylinder\"\nradius_mm = 3.0\n",
        )
        .unwrap();
        assert_eq!(s.measure.porosity_cv.kind, ControlVolumeKind::Cylinder);
        assert_eq!(s.fill.method, FillMethod::Poured);
    }

    #[test]
    fn partial_pair_tables_keep_their_defaults() {
        let s = SceneSettings::from_toml_table_str(
            "[particle_particle]\nsliding_friction = 0.3\n[powder]\ngrains = 500\n",
        )
        .unwrap();
        assert_eq!(s.particle_particle.sliding_friction, 0.3);
        assert_eq!(s.particle_particle.rolling_friction, 0.4);
        assert_eq!((s.powder.mass_g, s.powder.grains), (None, Some(500)));
    }
}
