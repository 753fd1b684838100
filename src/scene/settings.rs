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

/// How the powder gets into the closed funnel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FillMethod {
    /// Poured from above, as the laboratory and the published LIGGGHTS
    /// set-up do: grains inserted at rest in a cylinder above the funnel top
    /// fall in and settle. The bed's packing then follows the friction.
    Poured,
    /// Packed in place: seeded random packing of the pipe and the cone (and
    /// a loose column above for what does not fit), then settled. The bed
    /// starts near its final shape, so it jams at a packing that barely
    /// depends on friction: porosity responds several times less than in a
    /// poured bed. Kept to reproduce older runs.
    Packed,
}

/// The fill stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FillSettings {
    pub method: FillMethod,
    /// Solid fraction of the cloud of grains released above the funnel
    /// (poured fill): its height follows from the powder volume. Random
    /// sequential insertion reaches about 0.3; LIGGGHTS' template uses 0.2.
    pub solid_fraction: f64,
    /// Gap between the funnel top and the bottom of the cloud, mm (poured
    /// fill): a longer drop packs the bed harder.
    pub drop_mm: f64,
}

impl Default for FillSettings {
    fn default() -> Self {
        FillSettings {
            method: FillMethod::Poured,
            solid_fraction: 0.2,
            drop_mm: 0.0,
        }
    }
}

/// The cloud a poured fill releases: a vertical cylinder on the funnel axis
/// above the funnel top (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PourCloud {
    pub radius: f64,
    pub z_min: f64,
    pub z_max: f64,
}

/// The funnel: a cone frustum above an outlet pipe, steel by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FunnelSettings {
    /// Inner diameter at the top of the cone, mm.
    pub top_diameter_mm: f64,
    /// Inner diameter of the outlet (and of the outlet pipe), mm.
    pub outlet_diameter_mm: f64,
    /// Cone half-angle measured from the vertical axis, degrees.
    pub half_angle_deg: f64,
    /// Length of the straight outlet pipe below the cone, mm (0: none).
    pub pipe_length_mm: f64,
    /// Height of the outlet (the pipe's lower end) above the floor, mm.
    pub outlet_height_mm: f64,
    /// Young's modulus of the funnel, Pa (steel).
    pub young_pa: f64,
    /// Poisson's ratio of the funnel.
    pub poisson: f64,
    /// How the solver builds the funnel's walls.
    pub walls: FunnelWalls,
}

/// The funnel's walls in repose's solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FunnelWalls {
    /// An exact cone frustum and cylinder.
    Primitive,
    /// The triangle mesh LIGGGHTS gets ([`Geometry::funnel_triangles`],
    /// 64 facets around), as a funnel read from a drawing would be: the
    /// same scene both ways, to measure what a mesh wall costs.
    Mesh,
}

impl Default for FunnelSettings {
    fn default() -> Self {
        FunnelSettings {
            top_diameter_mm: 40.0,
            outlet_diameter_mm: 10.0,
            half_angle_deg: 30.0,
            pipe_length_mm: 10.0,
            outlet_height_mm: 30.0,
            young_pa: 200e9,
            poisson: 0.28,
            walls: FunnelWalls::Primitive,
        }
    }
}

/// The catching container: a flat floor inside a cylindrical wall, glass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContainerSettings {
    /// Inner diameter, mm; wide enough that the heap's toe stays clear.
    pub diameter_mm: f64,
    /// Height of the side wall above the floor, mm.
    pub wall_height_mm: f64,
    /// Young's modulus of floor and wall, Pa (glass).
    pub young_pa: f64,
    /// Poisson's ratio of floor and wall.
    pub poisson: f64,
}

impl Default for ContainerSettings {
    fn default() -> Self {
        ContainerSettings {
            diameter_mm: 100.0,
            wall_height_mm: 10.0,
            young_pa: 67.8e9,
            poisson: 0.21,
        }
    }
}

/// The powder, as coarse-grained spheres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PowderSettings {
    /// Mass of powder in the funnel, g (give this or `grains`). A field
    /// default of none, so that naming `grains` alone does not also bring
    /// the default mass back (the file loader lays tables over the defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_g: Option<f64>,
    /// Number of grains (give this or `mass_g`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grains: Option<usize>,
    /// Coarse-grained (simulated) mean grain diameter, µm.
    pub diameter_um: f64,
    /// Relative standard deviation of the grain radius (normal distribution
    /// truncated at ±3σ); 0 = monodisperse.
    pub polydispersity: f64,
    /// True (particle) density, kg/m³.
    pub density_kg_m3: f64,
    /// Young's modulus of the grains, Pa.
    pub young_pa: f64,
    /// Poisson's ratio of the grains.
    pub poisson: f64,
    /// The Young's modulus (Pa) at which the cohesion energy densities are
    /// stated. When set, each pair's SJKR cohesion is scaled to this scene's
    /// stiffness so that a softened scene keeps the stiff grains' cohesive
    /// forces (`scene::cohesion`); left out, cohesion applies as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion_reference_young_pa: Option<f64>,
}

impl Default for PowderSettings {
    fn default() -> Self {
        PowderSettings {
            mass_g: Some(5.0),
            grains: None,
            diameter_um: 690.0,
            polydispersity: 0.0,
            density_kg_m3: 1536.1,
            young_pa: 2.6e7,
            poisson: 0.3,
            cohesion_reference_young_pa: None,
        }
    }
}

/// Contact coefficients of one pair of materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSettings {
    /// Coefficient of restitution, in (0, 1].
    pub restitution: f64,
    /// Sliding (static) friction coefficient.
    pub sliding_friction: f64,
    /// Rolling friction coefficient (EPSD2).
    pub rolling_friction: f64,
    /// Cohesion energy density (SJKR), J/m³.
    #[serde(default)]
    pub cohesion_j_per_m3: f64,
}

impl PairSettings {
    /// The published particle–particle centre point (free-flowing study).
    pub fn published_particle_particle() -> Self {
        PairSettings {
            restitution: 0.3255,
            sliding_friction: 0.48,
            rolling_friction: 0.4,
            cohesion_j_per_m3: 0.0,
        }
    }
    /// The published particle–wall values (SpheroLac 100, the book's model chapter).
    pub fn published_particle_wall() -> Self {
        PairSettings {
            restitution: 0.2,
            sliding_friction: 0.115,
            rolling_friction: 0.2,
            cohesion_j_per_m3: 0.0,
        }
    }
}

impl Default for PairSettings {
    fn default() -> Self {
        Self::published_particle_wall()
    }
}

/// Particle–floor coefficients: a friction left out follows the
/// particle–particle value (a glass plate dusted by the powder's first layer).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FloorPairSettings {
    pub restitution: f64,
    /// Sliding friction; omit to use the particle–particle value.
    pub sliding_friction: Option<f64>,
    /// Rolling friction; omit to use the particle–particle value.
    pub rolling_friction: Option<f64>,
    pub cohesion_j_per_m3: f64,
}

impl Default for FloorPairSettings {
    fn default() -> Self {
        FloorPairSettings {
            restitution: 0.2,
            sliding_friction: None,
            rolling_friction: None,
            cohesion_j_per_m3: 0.0,
        }
    }
}

impl FloorPairSettings {
    /// The coefficients in force, given the particle–particle ones.
    pub fn resolve(&self, pp: &PairSettings) -> PairSettings {
        PairSettings {
            restitution: self.restitution,
            sliding_friction: self.sliding_friction.unwrap_or(pp.sliding_friction),
            rolling_friction: self.rolling_friction.unwrap_or(pp.rolling_friction),
            cohesion_j_per_m3: self.cohesion_j_per_m3,
        }
    }
}

/// Time step and neighbour search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeSettings {
    /// Time step as a fraction of the Rayleigh time of the smallest grain
    /// (the published study used less than 0.2). The step is then shortened
    /// slightly so that 1 ms is a whole number of steps (exact sampling).
    pub step_fraction: f64,
    /// Scale the step by the stability factor of the grains' contact
    /// damping (`dem::damped_step_factor` of the particle–particle
    /// restitution): `step_fraction` is then the fraction for elastic
    /// contacts, and the step shrinks as the restitution falls (0.37× at
    /// e 0.051, 0.58× at 0.3255, 0.76× at 0.6). A fixed fraction small
    /// enough for the lowest restitution of a study's range is twice too
    /// small at its top. (Written only when set, so that the set-up
    /// fingerprints of the scenes without it, and their stored runs, stay.)
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub damped_step: bool,
    /// Verlet skin as a multiple of the mean grain diameter.
    pub skin_diameters: f64,
    /// Largest overlap allowed as a fraction of the radius before the run
    /// fails as unstable.
    pub max_overlap_ratio: f64,
    /// Energy guard: allowed growth of kinetic + gravitational energy, as a
    /// multiple of the solver's scale (kinetic energy + sum m g R).
    pub energy_growth: f64,
    /// The same when any pair is cohesive: SJKR's attraction turns cohesive
    /// energy, which the guard does not count, into motion as grains snap
    /// together, so a fill of cohesive powder legitimately gains a few
    /// times that scale. Instabilities still grow far beyond it, and the
    /// overlap and NaN guards stay as they are.
    pub energy_growth_cohesive: f64,
}

impl TimeSettings {
    /// The fraction of the Rayleigh time a scene whose grains have
    /// restitution `e` steps at: `step_fraction`, times the damping's
    /// stability factor with `damped_step`.
    pub fn fraction_at(&self, e: f64) -> f64 {
        if self.damped_step {
            self.step_fraction * crate::dem::damped_step_factor(e)
        } else {
            self.step_fraction
        }
    }
}

impl Default for TimeSettings {
    fn default() -> Self {
        TimeSettings {
            step_fraction: 0.2,
            damped_step: false,
            skin_diameters: 0.4,
            max_overlap_ratio: 0.25,
            energy_growth: 1.0,
            energy_growth_cohesive: 100.0,
        }
    }
}

/// When each stage ends: on a criterion, or at its time cap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StageSettings {
    /// "At rest": translational kinetic energy per kilogram of powder below
    /// this, J/kg (the rms speed is sqrt(2 x): 2e-5 J/kg is 6.3 mm/s).
    pub settle_ke_j_per_kg: f64,
    /// How often the rest criterion is checked, s.
    pub check_interval_s: f64,
    /// Cap of the fill-and-settle stage, s of simulated time.
    pub fill_cap_s: f64,
    /// Cap of the discharge, s after opening.
    pub discharge_cap_s: f64,
    /// "Blocked": no grain leaves the funnel for this long while powder is
    /// still in it, s.
    pub blocked_time_s: f64,
    /// Powder left in the funnel below this fraction of the fill is held up
    /// on the walls, not blocked: the discharge is complete.
    pub holdup_fraction: f64,
    /// Cap of the heap settling after the discharge, s.
    pub heap_cap_s: f64,
}

impl Default for StageSettings {
    fn default() -> Self {
        StageSettings {
            settle_ke_j_per_kg: 2e-5,
            check_interval_s: 0.01,
            fill_cap_s: 1.5,
            discharge_cap_s: 10.0,
            blocked_time_s: 0.3,
            holdup_fraction: 0.02,
            heap_cap_s: 1.5,
        }
    }
}

/// Measurement settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasureSettings {
    /// Azimuthal sectors of the angle-of-repose measurement (even, >= 2).
    pub aor_sectors: usize,
    /// Below this heap height, in grain diameters, no heap formed (angle 0).
    pub aor_min_heap_diameters: f64,
    /// Height band of the flank fit, fractions of the heap height.
    pub aor_band: [f64; 2],
    /// The porosity control volume: a vertical cylinder on the funnel axis.
    pub porosity_cv: ControlVolumeSettings,
}

impl Default for MeasureSettings {
    fn default() -> Self {
        MeasureSettings {
            aor_sectors: 8,
            aor_min_heap_diameters: 3.0,
            aor_band: [0.2, 0.8],
            porosity_cv: ControlVolumeSettings::default(),
        }
    }
}

/// Which control volume the porosity is measured in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlVolumeKind {
    /// The whole bed in the funnel: a stack of coaxial slabs that follows
    /// the pipe and the cone, `wall_clearance_diameters` grain diameters
    /// clear of every wall (the stopper included) and
    /// `surface_clearance_diameters` below the lowest point of the bed's
    /// surface above it. Large, so its seed-to-seed spread is small.
    Bed,
    /// A fixed vertical cylinder on the axis: `radius_mm`, `height_mm`,
    /// its bottom `bottom_mm` above the cone's narrow end.
    Cylinder,
}

/// The porosity control volume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlVolumeSettings {
    pub kind: ControlVolumeKind,
    /// Bed: clearance from the funnel walls and the stopper, grain diameters.
    pub wall_clearance_diameters: f64,
    /// Bed: clearance below the bed's surface, grain diameters.
    pub surface_clearance_diameters: f64,
    /// Cylinder: radius, mm.
    pub radius_mm: f64,
    /// Cylinder: height of its bottom above the cone's narrow end (top of
    /// the pipe), mm.
    pub bottom_mm: f64,
    /// Cylinder: height, mm.
    pub height_mm: f64,
}

impl Default for ControlVolumeSettings {
    fn default() -> Self {
        ControlVolumeSettings {
            kind: ControlVolumeKind::Bed,
            wall_clearance_diameters: 1.0,
            surface_clearance_diameters: 2.0,
            radius_mm: 5.0,
            bottom_mm: 3.0,
            height_mm: 9.0,
        }
    }
}

/// Optional output of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSettings {
    /// Write VTK snapshots (particles and walls) at the end of each stage
    /// into this directory (created if missing); none when omitted.
    pub vtk_dir: Option<String>,
    /// Write the 1 ms time series (time, discharged mass, mass in the
    /// funnel, kinetic energy) to this CSV file; none when omitted (the
    /// outcome still holds it, see `SceneOutcome::write_time_series_csv`).
    pub time_series_csv: Option<String>,
    /// Write the end states of the fill and of the heap as `fill.dump` and
    /// `heap.dump` (LIGGGHTS' custom dump format, `scene::dump`) into this
    /// directory, so the run can be measured again without simulating it.
    pub dump_dir: Option<String>,
}

/// Derived geometry in metres, z up, floor at z = 0, axis at x = y = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Outlet (pipe's lower end) height.
    pub z_outlet: f64,
    /// The cone's narrow end (pipe top).
    pub z_cone_bottom: f64,
    /// The cone's wide end.
    pub z_cone_top: f64,
    pub r_outlet: f64,
    pub r_top: f64,
    pub container_radius: f64,
    pub container_wall_height: f64,
}

impl Geometry {
    /// Inner radius of the cone at height z (between its ends).
    pub fn cone_radius_at(&self, z: f64) -> f64 {
        let f = (z - self.z_cone_bottom) / (self.z_cone_top - self.z_cone_bottom);
        self.r_outlet + (self.r_top - self.r_outlet) * f
    }
    /// The funnel (outlet pipe and cone) as triangles, `facets` around
    /// (vertices on the true surface, in metres): the mesh LIGGGHTS is given
    /// and the solver's `walls = "mesh"`.
    pub fn funnel_triangles(&self, facets: usize) -> Vec<[[f64; 3]; 3]> {
        let rings: Vec<(f64, f64)> = if self.z_cone_bottom > self.z_outlet {
            vec![
                (self.z_outlet, self.r_outlet),
                (self.z_cone_bottom, self.r_outlet),
                (self.z_cone_top, self.r_top),
            ]
        } else {
            vec![
                (self.z_cone_bottom, self.r_outlet),
                (self.z_cone_top, self.r_top),
            ]
        };
        let pt = |z: f64, r: f64, k: usize| {
            let a = std::f64::consts::TAU * k as f64 / facets as f64;
            [r * a.cos(), r * a.sin(), z]
        };
        let mut out = Vec::with_capacity(2 * facets * (rings.len() - 1));
        for w in rings.windows(2) {
            let ((z0, r0), (z1, r1)) = (w[0], w[1]);
            for k in 0..facets {
                let (a, b) = (pt(z0, r0, k), pt(z0, r0, k + 1));
                let (c, d) = (pt(z1, r1, k + 1), pt(z1, r1, k));
                out.push([a, b, c]);
                out.push([a, c, d]);
            }
        }
        out
    }
    /// Inner volume of pipe and cone, m³.
    pub fn funnel_volume(&self) -> f64 {
        use std::f64::consts::PI;
        let (a, b) = (self.r_outlet, self.r_top);
        PI * a * a * (self.z_cone_bottom - self.z_outlet)
            + PI * (self.z_cone_top - self.z_cone_bottom) * (a * a + a * b + b * b) / 3.0
    }
}

/// A bulk solid fraction to size the fill (random loose packing of spheres,
/// about 0.55–0.60; the loose end is the safe one for capacity).
const LOOSE_SOLID_FRACTION: f64 = 0.55;

/// Facets around the funnel's triangle mesh (LIGGGHTS' STL and
/// `walls = "mesh"`): the polygon's flats sit 0.12 % of the radius inside
/// the circle, under a tenth of a grain at the quick scene's funnel top.
pub const FUNNEL_FACETS: usize = 64;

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
        let table = load_scene_table(path, 0)?;
        Self::from_value(toml::Value::Table(table))
            .map_err(|e| format!("{}: [scene]: {e}", path.display()))
    }

    /// Build from an already-parsed `[scene]` table (the study loader's
    /// entry point). A `preset` key is resolved against `base_dir`.
    pub fn from_table(table: &toml::Table, base_dir: &Path) -> Result<Self, String> {
        let merged = resolve_preset(table.clone(), base_dir, 0)?;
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
        merge(&mut base, user);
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
        let fraction = self.time.fraction_at(self.particle_particle.restitution);
        let steps_per_ms = (1e-3 / (fraction * tr)).ceil().max(1.0) as u64;
        (1e-3 / steps_per_ms as f64, steps_per_ms)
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

    /// Check every setting; the message lists each problem with its key and
    /// the fix.
    pub fn validate(&self) -> Result<(), String> {
        let mut e: Vec<String> = Vec::new();
        self.check_positive(&mut e);
        self.check_shapes(&mut e);
        self.check_powder(&mut e);
        self.check_contacts(&mut e);
        self.check_time_and_stages(&mut e);
        self.check_measure(&mut e);
        if !e.is_empty() {
            return Err(e.join("\n"));
        }
        // Relations between settings (only meaningful once each is valid).
        self.check_relations(&mut e);
        self.check_porosity_volume(&mut e);
        if e.is_empty() {
            Ok(())
        } else {
            Err(e.join("\n"))
        }
    }

    /// The settings that must be positive numbers.
    fn check_positive(&self, e: &mut Vec<String>) {
        let f = &self.funnel;
        positive(e, "funnel.top_diameter_mm", f.top_diameter_mm);
        positive(e, "funnel.outlet_diameter_mm", f.outlet_diameter_mm);
        positive(e, "funnel.outlet_height_mm", f.outlet_height_mm);
        positive(e, "funnel.young_pa", f.young_pa);
        let c = &self.container;
        positive(e, "container.diameter_mm", c.diameter_mm);
        positive(e, "container.wall_height_mm", c.wall_height_mm);
        positive(e, "container.young_pa", c.young_pa);
        let p = &self.powder;
        positive(e, "powder.diameter_um", p.diameter_um);
        positive(e, "powder.density_kg_m3", p.density_kg_m3);
        positive(e, "powder.young_pa", p.young_pa);
        if let Some(y) = p.cohesion_reference_young_pa {
            positive(e, "powder.cohesion_reference_young_pa", y);
        }
        let t = &self.time;
        positive(e, "time.skin_diameters", t.skin_diameters);
        positive(e, "time.max_overlap_ratio", t.max_overlap_ratio);
        positive(e, "time.energy_growth", t.energy_growth);
        positive(e, "time.energy_growth_cohesive", t.energy_growth_cohesive);
        let s = &self.stages;
        positive(e, "stages.settle_ke_j_per_kg", s.settle_ke_j_per_kg);
        positive(e, "stages.check_interval_s", s.check_interval_s);
        positive(e, "stages.fill_cap_s", s.fill_cap_s);
        positive(e, "stages.discharge_cap_s", s.discharge_cap_s);
        positive(e, "stages.blocked_time_s", s.blocked_time_s);
        positive(e, "stages.heap_cap_s", s.heap_cap_s);
        let cv = &self.measure.porosity_cv;
        if cv.kind == ControlVolumeKind::Cylinder {
            positive(e, "measure.porosity_cv.radius_mm", cv.radius_mm);
            positive(e, "measure.porosity_cv.height_mm", cv.height_mm);
        }
    }

    /// The funnel's shape, the fill's and the measure's clearances, and the
    /// Poisson ratios.
    fn check_shapes(&self, e: &mut Vec<String>) {
        let (f, c, p) = (&self.funnel, &self.container, &self.powder);
        let cv = &self.measure.porosity_cv;
        for (key, v) in [
            (
                "measure.porosity_cv.wall_clearance_diameters",
                cv.wall_clearance_diameters,
            ),
            (
                "measure.porosity_cv.surface_clearance_diameters",
                cv.surface_clearance_diameters,
            ),
            ("fill.drop_mm", self.fill.drop_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                e.push(format!("scene.{key} = {v} must be 0 or more"));
            }
        }
        if !(self.fill.solid_fraction > 0.0 && self.fill.solid_fraction <= 0.35) {
            e.push(format!(
                "scene.fill.solid_fraction = {} must lie in (0, 0.35]: random insertion cannot place grains more densely (0.2 is usual)",
                self.fill.solid_fraction
            ));
        }
        if !(f.pipe_length_mm.is_finite() && f.pipe_length_mm >= 0.0) {
            e.push(format!(
                "scene.funnel.pipe_length_mm = {} must be 0 or more",
                f.pipe_length_mm
            ));
        }
        if !(f.half_angle_deg > 1.0 && f.half_angle_deg < 80.0) {
            e.push(format!(
                "scene.funnel.half_angle_deg = {} must lie between 1 and 80 (measured from the vertical axis)",
                f.half_angle_deg
            ));
        }
        if f.top_diameter_mm <= f.outlet_diameter_mm {
            e.push(format!(
                "scene.funnel.top_diameter_mm = {} must exceed funnel.outlet_diameter_mm = {}",
                f.top_diameter_mm, f.outlet_diameter_mm
            ));
        }
        for (key, nu) in [
            ("funnel.poisson", f.poisson),
            ("container.poisson", c.poisson),
            ("powder.poisson", p.poisson),
        ] {
            if !(-1.0 < nu && nu < 0.5) {
                e.push(format!("scene.{key} = {nu} must lie in (-1, 0.5)"));
            }
        }
    }

    /// How much powder, and its spread of sizes.
    fn check_powder(&self, e: &mut Vec<String>) {
        let p = &self.powder;
        match (p.mass_g, p.grains) {
            (Some(_), Some(_)) => e.push(
                "scene.powder: give mass_g or grains, not both (remove one of them)".to_string(),
            ),
            (None, None) => e.push("scene.powder: give mass_g (g) or grains (a count)".to_string()),
            (Some(m), None) if !(m.is_finite() && m > 0.0) => e.push(format!(
                "scene.powder.mass_g = {m} must be a positive number"
            )),
            (None, Some(0)) => e.push("scene.powder.grains must be at least 1".to_string()),
            _ => {}
        }
        if !(0.0..0.3).contains(&p.polydispersity) {
            e.push(format!(
                "scene.powder.polydispersity = {} must lie in [0, 0.3) (relative std of the radius)",
                p.polydispersity
            ));
        }
    }

    /// The contact coefficients of each pair of materials.
    fn check_contacts(&self, e: &mut Vec<String>) {
        let floor = self.particle_floor.resolve(&self.particle_particle);
        for (key, pair) in [
            ("particle_particle", &self.particle_particle),
            ("particle_funnel", &self.particle_funnel),
            ("particle_floor", &floor),
            ("particle_wall", &self.particle_wall),
        ] {
            if !(pair.restitution > 0.0 && pair.restitution <= 1.0) {
                e.push(format!(
                    "scene.{key}.restitution = {} must lie in (0, 1]",
                    pair.restitution
                ));
            }
            for (k, v) in [
                ("sliding_friction", pair.sliding_friction),
                ("rolling_friction", pair.rolling_friction),
                ("cohesion_j_per_m3", pair.cohesion_j_per_m3),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    e.push(format!("scene.{key}.{k} = {v} must be 0 or more"));
                }
            }
        }
    }

    /// The time step and the stages' criteria.
    fn check_time_and_stages(&self, e: &mut Vec<String>) {
        let (t, s) = (&self.time, &self.stages);
        if !(t.step_fraction > 0.0 && t.step_fraction <= 1.0) {
            e.push(format!(
                "scene.time.step_fraction = {} must lie in (0, 1] (a fraction of the Rayleigh time; 0.2 or less is usual)",
                t.step_fraction
            ));
        }
        if s.blocked_time_s >= s.discharge_cap_s {
            e.push(format!(
                "scene.stages.blocked_time_s = {} must be shorter than stages.discharge_cap_s = {}",
                s.blocked_time_s, s.discharge_cap_s
            ));
        }
        if !(0.0..0.5).contains(&s.holdup_fraction) {
            e.push(format!(
                "scene.stages.holdup_fraction = {} must lie in [0, 0.5)",
                s.holdup_fraction
            ));
        }
    }

    /// The angle-of-repose measurement.
    fn check_measure(&self, e: &mut Vec<String>) {
        let m = &self.measure;
        if m.aor_sectors < 2 || !m.aor_sectors.is_multiple_of(2) {
            e.push(format!(
                "scene.measure.aor_sectors = {} must be even and at least 2 (each sector is paired with its opposite)",
                m.aor_sectors
            ));
        }
        if !(0.0 <= m.aor_band[0] && m.aor_band[0] < m.aor_band[1] && m.aor_band[1] <= 1.0) {
            e.push(format!(
                "scene.measure.aor_band = {:?} must satisfy 0 <= low < high <= 1",
                m.aor_band
            ));
        }
        if m.aor_min_heap_diameters.is_nan() || m.aor_min_heap_diameters < 0.0 {
            e.push("scene.measure.aor_min_heap_diameters must be 0 or more".to_string());
        }
    }

    /// The funnel, container and powder against each other and the grain
    /// size.
    fn check_relations(&self, e: &mut Vec<String>) {
        let (f, c, p) = (&self.funnel, &self.container, &self.powder);
        let g = self.geometry();
        let d = 2.0 * self.grain_radius();
        if 2.0 * g.r_outlet < 3.0 * d {
            e.push(format!(
                "scene.funnel.outlet_diameter_mm = {} is less than 3 grain diameters ({:.2} mm): no grain flow is possible; widen the outlet or lower powder.diameter_um",
                f.outlet_diameter_mm,
                3e3 * d
            ));
        }
        if g.container_radius < g.r_top {
            e.push(format!(
                "scene.container.diameter_mm = {} is narrower than the funnel top ({} mm); widen the container so the heap's toe stays clear of its wall",
                c.diameter_mm, f.top_diameter_mm
            ));
        }
        if g.z_outlet < 3.0 * d {
            e.push(format!(
                "scene.funnel.outlet_height_mm = {} leaves less than 3 grain diameters below the outlet; raise it",
                f.outlet_height_mm
            ));
        }
        let bulk = self.powder_mass() / (p.density_kg_m3 * LOOSE_SOLID_FRACTION);
        if bulk > 0.9 * g.funnel_volume() {
            e.push(format!(
                "scene.powder: {:.2} g of powder fill about {:.1} cm³ loosely, more than 90 % of the funnel ({:.1} cm³); raise funnel.top_diameter_mm or lower powder.mass_g",
                self.powder_mass() * 1e3,
                bulk * 1e6,
                g.funnel_volume() * 1e6
            ));
        }
        if self.fill.method == FillMethod::Poured {
            let cloud = self.pour_cloud();
            if cloud.radius <= 2.0 * d {
                e.push(format!(
                    "scene.funnel.top_diameter_mm = {} leaves no room to pour grains of {:.0} µm from above it; widen the funnel top or use fill.method = \"packed\"",
                    f.top_diameter_mm, p.diameter_um
                ));
            }
        }
    }

    /// The porosity's control volume against the funnel's walls.
    fn check_porosity_volume(&self, e: &mut Vec<String>) {
        let (g, d) = (self.geometry(), 2.0 * self.grain_radius());
        let cv = &self.measure.porosity_cv;
        let z0 = g.z_cone_bottom + 1e-3 * cv.bottom_mm;
        let z1 = z0 + 1e-3 * cv.height_mm;
        if cv.kind == ControlVolumeKind::Bed {
            // The bed volume places itself; nothing to check against the walls.
        } else if !(cv.bottom_mm.is_finite() && z0 >= g.z_outlet) {
            e.push(format!(
                "scene.measure.porosity_cv.bottom_mm = {} puts the control volume below the outlet; it is measured from the cone's narrow end and may be negative only down to -funnel.pipe_length_mm",
                cv.bottom_mm
            ));
        } else if z1 > g.z_cone_top {
            e.push(format!(
                "scene.measure.porosity_cv: its top ({:.1} mm above the cone's narrow end) is above the funnel top ({:.1} mm); lower bottom_mm or height_mm",
                cv.bottom_mm + cv.height_mm,
                (g.z_cone_top - g.z_cone_bottom) * 1e3
            ));
        } else {
            // Narrowest funnel radius over the control volume's height.
            let r_wall = if z0 < g.z_cone_bottom {
                g.r_outlet
            } else {
                g.cone_radius_at(z0)
            };
            if 1e-3 * cv.radius_mm + d > r_wall {
                e.push(format!(
                    "scene.measure.porosity_cv.radius_mm = {} comes within one grain diameter of the funnel wall (radius {:.2} mm at its bottom); lower radius_mm or raise bottom_mm",
                    cv.radius_mm,
                    r_wall * 1e3
                ));
            }
        }
    }
}

/// Add a problem unless `v` is a positive number.
fn positive(e: &mut Vec<String>, key: &str, v: f64) {
    if !(v.is_finite() && v > 0.0) {
        e.push(format!("scene.{key} = {v} must be a positive number"));
    }
}

/// Read `path`, take its `[scene]` table and resolve a `preset` key in it.
fn load_scene_table(path: &Path, depth: usize) -> Result<toml::Table, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("scene.preset: cannot read {}: {e}", path.display()))?;
    // The parser's message, with the line and column, but not its snippet
    // of the file: a preset may name any readable file, and its content is
    // not to be echoed.
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, col) = e.span().map_or((1, 1), |s| {
            let before = &text[..s.start.min(text.len())];
            (
                before.matches('\n').count() + 1,
                before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1,
            )
        });
        format!(
            "scene.preset: {}:{line}:{col}: not a TOML scene file ({})",
            path.display(),
            e.message().trim()
        )
    })?;
    let scene = match doc.get("scene") {
        Some(toml::Value::Table(t)) => t.clone(),
        Some(_) => return Err(format!("{}: `scene` must be a table", path.display())),
        None => {
            return Err(format!(
                "{}: no [scene] table (a scene preset is a [scene] table)",
                path.display()
            ));
        }
    };
    let base = path.parent().unwrap_or(Path::new("."));
    resolve_preset(scene, base, depth)
}

/// If `table` has `preset = "file"`, load that file's scene table and lay
/// `table`'s keys over it (tables merge key by key, other values replace).
fn resolve_preset(
    mut table: toml::Table,
    base: &Path,
    depth: usize,
) -> Result<toml::Table, String> {
    let Some(preset) = table.remove("preset") else {
        return Ok(table);
    };
    let Some(name) = preset.as_str() else {
        return Err("scene.preset must be a file name (a string)".to_string());
    };
    if depth > 4 {
        return Err(format!(
            "scene.preset = {name:?}: presets nested more than 4 deep (a cycle?)"
        ));
    }
    let mut merged = load_scene_table(&base.join(name), depth + 1)?;
    merge(&mut merged, table);
    Ok(merged)
}

fn merge(into: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (into.get_mut(&k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            (_, v) => {
                into.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn funnel_mesh_lies_on_the_pipe_and_cone_and_faces_one_way() {
        let mut s = SceneSettings::default();
        let g = s.geometry();
        let tris = g.funnel_triangles(FUNNEL_FACETS);
        // Two triangles per facet, for the pipe and for the cone.
        assert_eq!(tris.len(), 2 * FUNNEL_FACETS * 2);
        for t in &tris {
            for v in t {
                let (r, z) = ((v[0] * v[0] + v[1] * v[1]).sqrt(), v[2]);
                let want = if z <= g.z_cone_bottom + 1e-12 {
                    g.r_outlet
                } else {
                    g.cone_radius_at(z)
                };
                assert!(
                    (r - want).abs() < 1e-12,
                    "vertex off the surface: r {r} at z {z}"
                );
                assert!(z >= g.z_outlet - 1e-12 && z <= g.z_cone_top + 1e-12);
            }
            // Every normal points the same way across the axis (outwards,
            // by the right-hand rule), so no facet is flipped.
            let [a, b, c] = *t;
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2]];
            let m = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0];
            assert!(n[0] * m[0] + n[1] * m[1] > 0.0, "a facet is flipped");
        }
        // Without a pipe, the cone alone.
        s.funnel.pipe_length_mm = 0.0;
        assert_eq!(s.geometry().funnel_triangles(8).len(), 16);
    }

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
    fn validation_names_keys_and_fixes() {
        let mut s = SceneSettings::default();
        s.funnel.outlet_diameter_mm = 1.0;
        s.powder.grains = Some(10);
        s.time.step_fraction = 3.0;
        s.particle_particle.restitution = 0.0;
        let e = s.validate().unwrap_err();
        assert!(e.contains("not both"), "{e}");
        assert!(e.contains("scene.time.step_fraction"), "{e}");
        assert!(e.contains("scene.particle_particle.restitution"), "{e}");
        let mut s = SceneSettings::default();
        s.funnel.outlet_diameter_mm = 1.5;
        let e = s.validate().unwrap_err();
        assert!(
            e.contains("outlet_diameter_mm") && e.contains("widen"),
            "{e}"
        );
        let mut s = SceneSettings::default();
        s.powder.mass_g = Some(50.0);
        assert!(s.validate().unwrap_err().contains("top_diameter_mm"));
        let mut s = SceneSettings::default();
        s.measure.porosity_cv.kind = ControlVolumeKind::Cylinder;
        s.measure.porosity_cv.radius_mm = 6.5;
        assert!(s.validate().unwrap_err().contains("porosity_cv.radius_mm"));
        let mut s = SceneSettings::default();
        s.fill.solid_fraction = 0.5;
        assert!(s.validate().unwrap_err().contains("fill.solid_fraction"));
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

    #[test]
    fn preset_files_merge() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("base.toml"),
            "[scene.powder]\nmass_g = 2.0\ndiameter_um = 1000\n[scene.funnel]\noutlet_diameter_mm = 12\n",
        )
        .unwrap();
        std::fs::write(
            dir.path().join("study.toml"),
            "[study]\nname = \"x\"\n[scene]\npreset = \"base.toml\"\n[scene.powder]\ndiameter_um = 800\n",
        )
        .unwrap();
        let s = SceneSettings::from_toml_file(&dir.path().join("study.toml")).unwrap();
        assert_eq!(s.powder.mass_g, Some(2.0));
        assert_eq!(s.powder.diameter_um, 800.0);
        assert_eq!(s.funnel.outlet_diameter_mm, 12.0);
        let e = SceneSettings::from_toml_file(&dir.path().join("missing.toml")).unwrap_err();
        assert!(e.contains("cannot read"));
    }
}
