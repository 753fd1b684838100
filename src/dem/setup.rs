//! A generic DEM set-up file (TOML) for `repose sim`: materials, pair
//! coefficients, walls, insertions, duration, step and output. It describes
//! one simulation and knows nothing of studies.
//!
//! ```toml
//! [simulation]
//! duration = 0.3          # s
//! step_fraction = 0.2     # of the Rayleigh time of the smallest particle (or dt = ...)
//! skin = 0.0007           # m (default: the smallest particle radius)
//! gravity = [0, 0, -9.81]
//!
//! [[materials]]
//! name = "powder"
//! young = 2.6e7
//! poisson = 0.3
//! density = 1536
//!
//! [[pairs]]
//! a = "powder"
//! b = "powder"
//! restitution = 0.5
//! sliding_friction = 0.5
//! rolling_friction = 0.4
//! cohesion = 0            # J/m3
//!
//! [[walls]]
//! type = "plane"          # plane | cylinder | cone | disk | mesh
//! point = [0, 0, 0]
//! normal = [0, 0, 1]
//! material = "powder"
//! # disable_at = 0.1      # s: remove the wall then (a stopper)
//!
//! [[insert]]
//! material = "powder"
//! region = { shape = "cylinder", base = [0, 0, 0.01], radius = 0.008, height = 0.09 }
//! radius = { kind = "constant", radius = 0.0007 }
//! count = 2000            # or mass = 0.005 (kg)
//! seed = 1
//! at = 0.0                # s
//!
//! [output]
//! dir = "out"             # VTK snapshots go here
//! vtk_every = 0.05        # s
//! remove_below = -0.01    # m: delete grains that fall below
//! ```

use crate::dem::*;

/// What is wrong with a set-up file, or what building it ran into.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("reading {path}: {inner}")]
    Read {
        path: String,
        inner: crate::util::input::InputError,
    },
    #[error("in {path}: {inner}")]
    In {
        path: String,
        inner: Box<SetupError>,
    },
    #[error("{0}")]
    Parse(String),
    #[error("unknown material '{0}'")]
    UnknownMaterial(String),
    #[error("{0}")]
    Setting(String),
    #[error("wall {wall}: {inner}")]
    Wall { wall: usize, inner: DemError },
    #[error(transparent)]
    Dem(#[from] DemError),
}

fn setting(why: &str) -> SetupError {
    SetupError::Setting(why.to_string())
}
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    pub simulation: SimSection,
    pub materials: Vec<NamedMaterial>,
    pub pairs: Vec<PairSpec>,
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub insert: Vec<InsertSpec>,
    #[serde(default)]
    pub output: OutputSpec,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSection {
    pub duration: f64,
    pub step_fraction: Option<f64>,
    pub dt: Option<f64>,
    pub skin: Option<f64>,
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    #[serde(default)]
    pub guards: Guards,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NamedMaterial {
    pub name: String,
    pub young: f64,
    pub poisson: f64,
    pub density: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    pub a: String,
    pub b: String,
    pub restitution: f64,
    pub sliding_friction: f64,
    pub rolling_friction: f64,
    #[serde(default)]
    pub cohesion: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallShape {
    Plane {
        point: [f64; 3],
        normal: [f64; 3],
    },
    Cylinder {
        point: [f64; 3],
        axis: [f64; 3],
        radius: f64,
        span: Option<[f64; 2]>,
    },
    Cone {
        point: [f64; 3],
        axis: [f64; 3],
        s0: f64,
        r0: f64,
        s1: f64,
        r1: f64,
    },
    Disk {
        centre: [f64; 3],
        normal: [f64; 3],
        radius: f64,
    },
    Mesh {
        file: PathBuf,
        #[serde(default = "one")]
        scale: f64,
    },
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, Deserialize)]
pub struct WallSpec {
    #[serde(flatten)]
    pub shape: WallShape,
    pub material: String,
    pub disable_at: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertSpec {
    pub material: String,
    pub region: Region,
    pub radius: RadiusDist,
    pub count: Option<usize>,
    pub mass: Option<f64>,
    #[serde(default = "one_u64")]
    pub seed: u64,
    #[serde(default)]
    pub at: f64,
    #[serde(default)]
    pub velocity: [f64; 3],
    #[serde(default = "attempts")]
    pub max_attempts: usize,
}

fn one_u64() -> u64 {
    1
}
fn attempts() -> usize {
    1000
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    pub dir: Option<PathBuf>,
    pub vtk_every: Option<f64>,
    pub remove_below: Option<f64>,
}

/// Something to do at a time during the run.
#[derive(Clone, Debug)]
pub enum Event {
    Insert(Insertion),
    DisableWall(WallId),
}

/// A built simulation and its timed events (sorted by time).
pub struct Prepared {
    pub sim: Simulation,
    pub events: Vec<(f64, Event)>,
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

impl Setup {
    pub fn from_toml(text: &str) -> Result<Self, SetupError> {
        toml::from_str(text).map_err(|e| SetupError::Parse(e.to_string()))
    }

    pub fn load(path: &Path) -> Result<Self, SetupError> {
        let at = path.display().to_string();
        let text = crate::util::input::read_text(path).map_err(|inner| SetupError::Read {
            path: at.clone(),
            inner,
        })?;
        Self::from_toml(&text).map_err(|inner| SetupError::In {
            path: at,
            inner: Box::new(inner),
        })
    }

    fn material(&self, name: &str) -> Result<MaterialId, SetupError> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .ok_or_else(|| SetupError::UnknownMaterial(name.to_string()))
    }

    /// Build the simulation; mesh files are read relative to `base`.
    pub fn build(&self, base: &Path) -> Result<Prepared, SetupError> {
        let materials: Vec<Material> = self
            .materials
            .iter()
            .map(|m| Material {
                young: m.young,
                poisson: m.poisson,
                density: m.density,
            })
            .collect();
        let mut pairs = Vec::new();
        for p in &self.pairs {
            pairs.push((
                self.material(&p.a)?,
                self.material(&p.b)?,
                PairCoeffs {
                    restitution: p.restitution,
                    sliding_friction: p.sliding_friction,
                    rolling_friction: p.rolling_friction,
                    cohesion: p.cohesion,
                },
            ));
        }
        // Smallest particle: sets the default step and skin.
        let mut rmin = f64::INFINITY;
        let mut tr = f64::INFINITY;
        for ins in &self.insert {
            let m = &materials[self.material(&ins.material)?];
            let r = ins.radius.min();
            rmin = rmin.min(r);
            tr = tr.min(rayleigh_time(r, m.density, m.young, m.poisson));
        }
        let dt = match (self.simulation.dt, self.simulation.step_fraction) {
            (Some(dt), None) => dt,
            (None, f) => {
                if !tr.is_finite() {
                    return Err(setting(
                        "no insertion to take the Rayleigh time from: give simulation.dt",
                    ));
                }
                f.unwrap_or(0.2) * tr
            }
            (Some(_), Some(_)) => {
                return Err(setting(
                    "give either simulation.dt or simulation.step_fraction, not both",
                ));
            }
        };
        let skin = match self.simulation.skin {
            Some(s) => s,
            None if rmin.is_finite() => rmin,
            None => return Err(setting("give simulation.skin")),
        };
        let mut sim = Simulation::new(SimConfig {
            materials,
            pairs,
            gravity: v3(self.simulation.gravity),
            dt,
            skin,
            guards: self.simulation.guards,
        })?;
        let mut events = Vec::new();
        for (k, w) in self.walls.iter().enumerate() {
            let at_wall = |inner: DemError| SetupError::Wall { wall: k, inner };
            let wall = match &w.shape {
                WallShape::Plane { point, normal } => {
                    Wall::plane(v3(*point), v3(*normal)).map_err(|e| at_wall(e.into()))?
                }
                WallShape::Cylinder {
                    point,
                    axis,
                    radius,
                    span,
                } => Wall::cylinder(v3(*point), v3(*axis), *radius, span.map(|s| (s[0], s[1])))
                    .map_err(|e| at_wall(e.into()))?,
                WallShape::Cone {
                    point,
                    axis,
                    s0,
                    r0,
                    s1,
                    r1,
                } => Wall::cone_frustum(v3(*point), v3(*axis), *s0, *r0, *s1, *r1)
                    .map_err(|e| at_wall(e.into()))?,
                WallShape::Disk {
                    centre,
                    normal,
                    radius,
                } => {
                    Wall::disk(v3(*centre), v3(*normal), *radius).map_err(|e| at_wall(e.into()))?
                }
                WallShape::Mesh { file, scale } => {
                    let path = base.join(file);
                    Wall::mesh(TriMesh::from_stl(&path, *scale).map_err(at_wall)?)
                }
            };
            let id = sim
                .add_wall(wall, self.material(&w.material)?)
                .map_err(at_wall)?;
            if let Some(t) = w.disable_at {
                events.push((t, Event::DisableWall(id)));
            }
        }
        for (k, ins) in self.insert.iter().enumerate() {
            let target = match (ins.count, ins.mass) {
                (Some(c), None) => InsertTarget::Count(c),
                (None, Some(m)) => InsertTarget::Mass(m),
                _ => {
                    return Err(SetupError::Setting(format!(
                        "insert {k}: give exactly one of count and mass"
                    )));
                }
            };
            let mut i = Insertion::new(
                ins.region,
                ins.radius,
                self.material(&ins.material)?,
                target,
                ins.seed,
            );
            i.velocity = v3(ins.velocity);
            i.max_attempts = ins.max_attempts;
            events.push((ins.at, Event::Insert(i)));
        }
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Prepared { sim, events })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn module_example_parses_and_builds() {
        let doc: String = include_str!("setup.rs")
            .lines()
            .skip_while(|l| !l.starts_with("//! ```toml"))
            .skip(1)
            .take_while(|l| !l.starts_with("//! ```"))
            .map(|l| l.trim_start_matches("//!").trim_start().to_string() + "\n")
            .collect();
        let s = Setup::from_toml(&doc).unwrap();
        let p = s.build(Path::new(".")).unwrap();
        // dt = 0.2 T_R of the 0.7 mm grain = 5.88956e-6 s (bench README)
        assert!((p.sim.dt() - 5.88956e-6).abs() < 1e-11);
        assert_eq!(p.events.len(), 1);
        assert!(Setup::from_toml("[simulation]\nduration = 1\nbogus = 2\n").is_err());
    }
}
