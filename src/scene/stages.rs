//! The stages of the angle-of-repose run, each ending on a criterion or at
//! its time cap: build the walls particles can reach; fill the closed funnel
//! (poured from above, or packed in place) and settle; measure porosity;
//! open the outlet and
//! discharge (mass every 25 ms, kinetic energy every 1 ms, "blocked" when
//! nothing leaves while powder remains); settle the heap; measure the angle.

use crate::dem::frames::FrameSeries;
use crate::dem::vtp::Compression;
use crate::dem::{
    Guards, InsertTarget, Insertion, Material, PairCoeffs, RadiusDist, Region, SimConfig,
    Simulation, TriMesh, Vec3, Wall, WallId,
};
use crate::scene::end_state::{self, PorosityRecord};
use crate::scene::measure::AorMeasurement;
use crate::scene::settings::{
    FUNNEL_FACETS, FillMethod, FunnelWalls, Geometry, InsertInto, PairSettings, SceneSettings,
};
use crate::scene::{SceneError, SeriesRow, StageRecord};
use std::path::PathBuf;

/// Material ids of the scene.
const POWDER: usize = 0;
const FUNNEL: usize = 1;
const FLOOR: usize = 2;
const WALL: usize = 3;

/// Mass samples for the flow rate are taken every this many 1 ms samples.
const MASS_EVERY_MS: usize = 25;

fn coeffs(p: &PairSettings) -> PairCoeffs {
    PairCoeffs {
        restitution: p.restitution,
        sliding_friction: p.sliding_friction,
        rolling_friction: p.rolling_friction,
        cohesion: p.cohesion_j_per_m3,
    }
}

/// A scene being run: the simulation and what the stages need to know.
pub(crate) struct SceneRun<'a> {
    pub s: &'a SceneSettings,
    pub sim: Simulation,
    pub g: Geometry,
    pub stopper: WallId,
    pub steps_per_ms: u64,
    pub powder_mass: f64,
    pub warnings: Vec<String>,
    pub stages: Vec<StageRecord>,
    pub progress: Option<super::Progress<'a>>,
    vtk_dir: Option<PathBuf>,
    frames: Option<Frames>,
}

/// The time series a run writes when `output.frames_every_ms` is set.
struct Frames {
    series: FrameSeries,
    every_ms: u64,
    /// Milliseconds stepped since the run began (every stage steps whole
    /// milliseconds), and the millisecond of the last frame.
    ms: u64,
    last: Option<u64>,
    /// Time spent writing frames, so a run can say what its series cost.
    spent: std::time::Duration,
}

impl Frames {
    /// Write a frame unless one was written at this millisecond.
    fn take(&mut self, sim: &Simulation) -> Result<(), SceneError> {
        if self.last == Some(self.ms) {
            return Ok(());
        }
        self.last = Some(self.ms);
        let clock = std::time::Instant::now();
        let written = self.series.write(sim).map_err(|e| {
            SceneError::Io(format!(
                "frame at {:.3} s into {}: {e}",
                sim.time(),
                self.series.dir().display()
            ))
        });
        self.spent += clock.elapsed();
        written
    }
}

impl<'a> SceneRun<'a> {
    /// What the time series holds and cost, if the run writes one.
    pub fn frames_written(&self) -> Option<super::FramesWritten> {
        let f = self.frames.as_ref()?;
        let dir = f.series.dir();
        let bytes = std::fs::read_dir(dir)
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok()?.metadata().ok())
                    .filter(|m| m.is_file())
                    .map(|m| m.len())
                    .sum()
            })
            .unwrap_or(0);
        Some(super::FramesWritten {
            frames: f.series.len(),
            bytes,
            seconds: f.spent.as_secs_f64(),
            dir: dir.to_path_buf(),
        })
    }

    /// Record how a stage ended: its name, the time, why, and the run's
    /// contact work so far.
    fn end_stage(&mut self, stage: &str, reason: impl Into<String>) {
        self.stages.push(StageRecord {
            stage: stage.into(),
            end_time_s: self.sim.time(),
            reason: reason.into(),
            work: self.sim.contact_work(),
        });
    }

    /// Materials, pairs, time step and the funnel walls (closed outlet).
    pub fn build(
        s: &'a SceneSettings,
        progress: Option<super::Progress<'a>>,
    ) -> Result<Self, SceneError> {
        let g = s.geometry();
        let p = &s.powder;
        let materials = vec![
            Material {
                young: p.young_pa,
                poisson: p.poisson,
                density: p.density_kg_m3,
            },
            Material {
                young: s.funnel.young_pa,
                poisson: s.funnel.poisson,
                density: 7800.0,
            },
            Material {
                young: s.container.young_pa,
                poisson: s.container.poisson,
                density: 2500.0,
            },
            Material {
                young: s.container.young_pa,
                poisson: s.container.poisson,
                density: 2500.0,
            },
        ];
        let [pp, funnel, floor, wall] = s.contact_pairs();
        let pairs = vec![
            (POWDER, POWDER, coeffs(&pp)),
            (POWDER, FUNNEL, coeffs(&funnel)),
            (POWDER, FLOOR, coeffs(&floor)),
            (POWDER, WALL, coeffs(&wall)),
        ];
        let (dt, steps_per_ms) = s.time_step();
        let d = 2.0 * s.grain_radius();
        let cohesive = pairs.iter().any(|p| p.2.cohesion > 0.0);
        let cfg = SimConfig {
            materials,
            pairs,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            dt,
            skin: s.time.skin_diameters * d,
            guards: Guards {
                max_overlap_ratio: s.time.max_overlap_ratio,
                energy_growth: if cohesive {
                    s.time.energy_growth_cohesive
                } else {
                    s.time.energy_growth
                },
                ..Guards::default()
            },
        };
        let mut sim = Simulation::new(cfg).map_err(SceneError::Dem)?;
        let z = Vec3::z();
        match s.funnel.walls {
            FunnelWalls::Primitive => {
                let cone_h = g.z_cone_top - g.z_cone_bottom;
                sim.add_wall(
                    Wall::cone_frustum(
                        Vec3::new(0.0, 0.0, g.z_cone_bottom),
                        z,
                        0.0,
                        g.r_outlet,
                        cone_h,
                        g.r_top,
                    )
                    .map_err(|e| SceneError::Dem(e.into()))?,
                    FUNNEL,
                )
                .map_err(SceneError::Dem)?;
                if g.z_cone_bottom > g.z_outlet {
                    sim.add_wall(
                        Wall::cylinder(
                            Vec3::new(0.0, 0.0, g.z_outlet),
                            z,
                            g.r_outlet,
                            Some((0.0, g.z_cone_bottom - g.z_outlet)),
                        )
                        .map_err(|e| SceneError::Dem(e.into()))?,
                        FUNNEL,
                    )
                    .map_err(SceneError::Dem)?;
                }
            }
            FunnelWalls::Mesh => {
                let tris: Vec<[Vec3; 3]> = g
                    .funnel_triangles(FUNNEL_FACETS)
                    .iter()
                    .map(|t| t.map(|v| Vec3::new(v[0], v[1], v[2])))
                    .collect();
                let mesh = TriMesh::new(&tris, 1.0).map_err(|e| SceneError::Dem(e.into()))?;
                sim.add_wall(Wall::mesh(mesh), FUNNEL)
                    .map_err(SceneError::Dem)?;
            }
        }
        // The stopper overlaps the pipe wall by a grain so no grain slips
        // through the rim.
        let stopper = sim
            .add_wall(
                Wall::disk(Vec3::new(0.0, 0.0, g.z_outlet), z, g.r_outlet + d)
                    .map_err(|e| SceneError::Dem(e.into()))?,
                FUNNEL,
            )
            .map_err(SceneError::Dem)?;
        // The catching container stands from the start, as in the
        // laboratory: a grain that bounces out of the funnel during the
        // pour lands on its floor instead of falling for ever.
        let floor = Wall::plane(Vec3::zeros(), Vec3::z()).map_err(|e| SceneError::Dem(e.into()))?;
        sim.add_wall(floor, FLOOR).map_err(SceneError::Dem)?;
        // Its wall's top is a rim grains can land on (a grain bouncing
        // off the heap may).
        let wall = Wall::rim(
            Vec3::zeros(),
            Vec3::z(),
            g.container_radius,
            (0.0, g.container_wall_height),
        )
        .map_err(|e| SceneError::Dem(e.into()))?;
        sim.add_wall(wall, WALL).map_err(SceneError::Dem)?;
        let vtk_dir = s.output.vtk_dir.as_ref().map(PathBuf::from);
        if let Some(dir) = &vtk_dir {
            std::fs::create_dir_all(dir)
                .map_err(|e| SceneError::Io(format!("cannot create {}: {e}", dir.display())))?;
        }
        let frames = match s.output.frames() {
            Some((every_ms, dir, zlib)) => Some(Frames {
                series: FrameSeries::create(
                    std::path::Path::new(dir),
                    if zlib {
                        Compression::Zlib
                    } else {
                        Compression::None
                    },
                    g.container_radius,
                )
                .map_err(|e| SceneError::Io(format!("cannot create {dir}: {e}")))?,
                every_ms,
                ms: 0,
                last: None,
                spent: std::time::Duration::ZERO,
            }),
            None => None,
        };
        Ok(SceneRun {
            s,
            sim,
            g,
            stopper,
            steps_per_ms,
            powder_mass: 0.0,
            warnings: Vec::new(),
            stages: Vec::new(),
            progress,
            vtk_dir,
            frames,
        })
    }

    fn tick(&self, stage: &str) {
        if let Some(report) = self.progress {
            report(stage, self.sim.time());
        }
    }

    fn step_ms(&mut self, ms: u64, stage: &str) -> Result<(), SceneError> {
        let solver = |f| SceneError::Solver {
            stage: stage.to_string(),
            failure: f,
        };
        let Some(frames) = &mut self.frames else {
            return self.sim.step(ms * self.steps_per_ms).map_err(solver);
        };
        // With frames: step to each frame's millisecond and take it there
        // (the first before the first step, once the first grains are in).
        let mut left = ms;
        loop {
            if frames.ms.is_multiple_of(frames.every_ms) {
                frames.take(&self.sim)?;
            }
            if left == 0 {
                return Ok(());
            }
            let n = left.min(frames.every_ms - frames.ms % frames.every_ms);
            self.sim.step(n * self.steps_per_ms).map_err(solver)?;
            frames.ms += n;
            left -= n;
        }
    }

    /// Translational kinetic energy per kilogram of powder.
    fn ke_per_kg(&self) -> f64 {
        self.sim.kinetic_energy().translational / self.powder_mass.max(f64::MIN_POSITIVE)
    }

    fn snapshot(&mut self, stage: &str) -> Result<(), SceneError> {
        // Each stage's end state is a frame of the series too.
        if let Some(frames) = &mut self.frames {
            frames.take(&self.sim)?;
        }
        if let Some(dir) = &self.s.output.dump_dir
            && stage != "discharge"
        {
            let dir = PathBuf::from(dir);
            std::fs::create_dir_all(&dir)
                .map_err(|e| SceneError::Io(format!("cannot create {}: {e}", dir.display())))?;
            let (pos, rad) = self.arrays();
            crate::scene::dump::write_dump(
                &dir.join(format!("{stage}.dump")),
                self.sim.steps(),
                self.sim.ids(),
                &pos,
                &rad,
            )
            .map_err(SceneError::Io)?;
        }
        let Some(dir) = &self.vtk_dir else {
            return Ok(());
        };
        let p = dir.join(format!("{stage}_particles.vtk"));
        let w = dir.join(format!("{stage}_walls.vtk"));
        let io = |e: std::io::Error, p: &PathBuf| SceneError::Io(format!("{}: {e}", p.display()));
        self.sim.write_vtk_particles(&p).map_err(|e| io(e, &p))?;
        self.sim
            .write_vtk_walls(&w, self.g.container_radius)
            .map_err(|e| io(e, &w))?;
        Ok(())
    }

    /// Fill the closed funnel (`fill.method`) and let the powder settle.
    pub fn fill(&mut self, seed: u64) -> Result<(), SceneError> {
        let s = self.s;
        let g = self.g;
        let radius = if s.powder.polydispersity > 0.0 {
            RadiusDist::Normal {
                mean: s.grain_radius(),
                std: s.powder.polydispersity * s.grain_radius(),
            }
        } else {
            RadiusDist::Constant {
                radius: s.grain_radius(),
            }
        };
        let top = match s.fill.method {
            FillMethod::Poured if s.fill.insertion_s > 0.0 => self.stream(radius, seed)?,
            FillMethod::Poured => self.pour(radius, seed)?,
            FillMethod::Packed => self.pack(radius, seed)?,
        };
        self.tick("fill");

        let reason = match s.stages.open_at_s {
            // The published timeline: the outlet opens at a fixed time.
            Some(t_open) => {
                let ms = ((t_open - self.sim.time()) * 1e3).round().max(0.0) as u64;
                self.step_ms(ms, "fill")?;
                self.tick("fill");
                format!(
                    "opened at {:.3} s on the fixed timeline (KE {:.2e} J/kg)",
                    self.sim.time(),
                    self.ke_per_kg()
                )
            }
            // Settle: at least the free-fall time from the top of the fill
            // to the outlet plus 50 ms, then until at rest or the cap.
            None => {
                let min_t = (2.0 * (top - g.z_outlet) / 9.81).sqrt() + 0.05;
                self.settle("fill", min_t, s.stages.fill_cap_s)?
            }
        };
        let escaped = self
            .sim
            .positions()
            .iter()
            .filter(|x| x.z < g.z_outlet)
            .count();
        if escaped > 0 {
            self.warnings.push(format!(
                "{escaped} grains bounced out of the funnel during the fill and lie on the container floor (they join the heap)"
            ));
        }
        self.end_stage("fill", reason);
        self.snapshot("fill")
    }

    /// The poured fill: every grain inserted at rest in the cloud above the
    /// funnel top at once (as LIGGGHTS' `insert/pack ... insert_every once`
    /// in the published set-up); they fall in. Returns the cloud's top.
    fn pour(&mut self, radius: RadiusDist, seed: u64) -> Result<f64, SceneError> {
        let s = self.s;
        let cloud = s.pour_cloud();
        let target = match s.powder.grains {
            Some(n) => InsertTarget::Count(n),
            None => InsertTarget::Mass(s.powder_mass()),
        };
        let ins = Insertion::new(
            Region::Cylinder {
                base: [0.0, 0.0, cloud.z_min],
                radius: cloud.radius,
                height: cloud.z_max - cloud.z_min,
            },
            radius,
            POWDER,
            target,
            seed_for(seed, 0),
        );
        let rep = self.sim.insert(&ins).map_err(SceneError::Dem)?;
        self.powder_mass += rep.mass;
        Ok(cloud.z_max)
    }

    /// The poured fill over time (`fill.insertion_s`): a batch of grains
    /// every millisecond, at rest at random places in a slab of the cloud's
    /// radius four grain diameters tall just above the funnel top (as
    /// LIGGGHTS' `insert/rate/region`), so that the powder arrives at a
    /// steady rate. A batch that cannot be placed whole (the slab still
    /// crowded by the grains before it) leaves the rest to the next one.
    /// Returns the slab's top.
    fn stream(&mut self, radius: RadiusDist, seed: u64) -> Result<f64, SceneError> {
        let s = self.s;
        let g = self.g;
        let slab = match s.fill.insert_into {
            InsertInto::Above => {
                let (radius, z_min, z_max) = s.stream_slab();
                Region::Cylinder {
                    base: [0.0, 0.0, z_min],
                    radius,
                    height: z_max - z_min,
                }
            }
            // The cone a grain clear of its wall (measured across: the
            // wall is inclined, so the radius shrinks by more than a grain).
            InsertInto::Funnel => {
                let clear = 2.0 * radius.max()
                    / (g.z_cone_top - g.z_cone_bottom)
                        .atan2(g.r_top - g.r_outlet)
                        .sin();
                Region::Frustum {
                    base: [0.0, 0.0, g.z_cone_bottom],
                    r_bottom: (g.r_outlet - clear).max(radius.max()),
                    r_top: g.r_top - clear,
                    height: g.z_cone_top - g.z_cone_bottom,
                }
            }
        };
        let slab_top = match slab {
            Region::Cylinder { base, height, .. } | Region::Frustum { base, height, .. } => {
                base[2] + height
            }
            Region::Box { max, .. } => max[2],
        };
        let batches = (s.fill.insertion_s * 1e3).round().max(1.0) as u64;
        // A tenth more time for what the last batches could not place.
        let spare = batches / 10 + 10;
        let (count, mass) = (s.powder.grains, s.powder_mass());
        let (mut placed, mut placed_mass) = (0usize, 0.0);
        for k in 1..=batches + spare {
            let f = (k as f64 / batches as f64).min(1.0);
            let target = match count {
                Some(n) => {
                    InsertTarget::Count(((n as f64 * f).round() as usize).saturating_sub(placed))
                }
                None => InsertTarget::Mass((mass * f - placed_mass).max(0.0)),
            };
            let mut ins = Insertion::new(slab, radius, POWDER, target, seed_for(seed, 1000 + k));
            ins.allow_partial = true;
            let rep = self.sim.insert(&ins).map_err(SceneError::Dem)?;
            placed += rep.inserted;
            placed_mass += rep.mass;
            self.powder_mass += rep.mass;
            self.step_ms(1, "fill")?;
            if k % 25 == 0 {
                self.tick("fill");
            }
            let done = match count {
                Some(n) => placed >= n,
                None => mass - placed_mass < s.grain_mass() * (1.0 - 1e-9),
            };
            if k >= batches && done {
                return Ok(slab_top);
            }
        }
        Err(SceneError::Settings(format!(
            "fill: only {placed} grains ({:.3} g) could be inserted in {:.3} s; the slab above the funnel is too crowded at this rate: raise fill.insertion_s or widen funnel.top_diameter_mm",
            placed_mass * 1e3,
            self.sim.time()
        )))
    }

    /// The packed fill: seeded packing of the pipe, the cone and, for what
    /// does not fit loosely, a cylinder above the cone (grains fall in).
    /// Returns the top of the packing.
    fn pack(&mut self, radius: RadiusDist, seed: u64) -> Result<f64, SceneError> {
        let s = self.s;
        let g = self.g;
        let r = s.grain_radius();
        let mut regions = Vec::new();
        if g.z_cone_bottom - g.z_outlet > 2.0 * radius.max() {
            regions.push(Region::Cylinder {
                base: [0.0, 0.0, g.z_outlet],
                radius: g.r_outlet,
                height: g.z_cone_bottom - g.z_outlet,
            });
        }
        regions.push(Region::Frustum {
            base: [0.0, 0.0, g.z_cone_bottom],
            r_bottom: g.r_outlet,
            r_top: g.r_top,
            height: g.z_cone_top - g.z_cone_bottom,
        });
        let target_mass = s.powder_mass();
        let (mut left_count, mut left_mass) = (s.powder.grains, target_mass);
        let mut top = g.z_cone_top;
        for (k, region) in regions.iter().enumerate() {
            let mut ins = Insertion::new(
                *region,
                radius,
                POWDER,
                match left_count {
                    Some(n) => InsertTarget::Count(n),
                    None => InsertTarget::Mass(left_mass),
                },
                seed_for(seed, k as u64),
            );
            ins.allow_partial = true;
            let rep = self.sim.insert(&ins).map_err(SceneError::Dem)?;
            left_mass -= rep.mass;
            if let Some(n) = &mut left_count {
                *n -= rep.inserted;
            }
            self.powder_mass += rep.mass;
        }
        let one = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * s.powder.density_kg_m3;
        let remaining = match left_count {
            Some(n) => n > 0,
            None => left_mass >= one * (1.0 - 1e-9),
        };
        if remaining {
            // A loose column above the cone at 20 % solid fraction.
            let rad = g.r_top - 2.0 * radius.max();
            let vol = match left_count {
                Some(n) => n as f64 * one,
                None => left_mass,
            } / s.powder.density_kg_m3;
            let height = vol / (0.2 * std::f64::consts::PI * rad * rad) + 4.0 * radius.max();
            let ins = Insertion::new(
                Region::Cylinder {
                    base: [0.0, 0.0, g.z_cone_top],
                    radius: rad,
                    height,
                },
                radius,
                POWDER,
                match left_count {
                    Some(n) => InsertTarget::Count(n),
                    None => InsertTarget::Mass(left_mass),
                },
                seed_for(seed, 99),
            );
            let rep = self.sim.insert(&ins).map_err(SceneError::Dem)?;
            self.powder_mass += rep.mass;
            top = g.z_cone_top + height;
        }
        Ok(top)
    }

    /// Step until the powder is at rest (after `min_t` s of this stage) or
    /// `cap` s have passed; returns how the stage ended.
    fn settle(&mut self, stage: &str, min_t: f64, cap: f64) -> Result<String, SceneError> {
        let t0 = self.sim.time();
        let every = ((self.s.stages.check_interval_s * 1e3).round() as u64).max(1);
        loop {
            self.step_ms(every, stage)?;
            self.tick(stage);
            let t = self.sim.time() - t0;
            let ke = self.ke_per_kg();
            if t >= min_t && ke < self.s.stages.settle_ke_j_per_kg {
                return Ok(format!("at rest (KE {ke:.2e} J/kg) after {t:.3} s"));
            }
            if t >= cap {
                let msg = format!(
                    "{stage}: not at rest after its cap of {cap} s (KE {ke:.2e} J/kg > stages.settle_ke_j_per_kg = {:.2e}); raise the cap or the threshold",
                    self.s.stages.settle_ke_j_per_kg
                );
                self.warnings.push(msg.clone());
                return Ok(msg);
            }
        }
    }

    fn arrays(&self) -> (Vec<[f64; 3]>, Vec<f64>) {
        let pos = self
            .sim
            .positions()
            .iter()
            .map(|x| [x.x, x.y, x.z])
            .collect();
        (pos, self.sim.radii().to_vec())
    }

    /// The fill's responses (`end_state::fill_responses`) and the record
    /// of the control volume's porosity.
    pub fn fill_responses(&self) -> (Vec<end_state::Measured>, Option<PorosityRecord>) {
        let (pos, rad) = self.arrays();
        end_state::fill_responses(self.s, &pos, &rad)
    }

    /// Mass (kg) of the grains whose centre is below the outlet plane; the
    /// highest grain top among them in the ring just outside the outlet's
    /// rim (r_outlet to r_outlet + 4 d), which is where a heap that has grown
    /// up to the funnel stands, while grains hanging from an arch in the
    /// outlet stay inside the rim; and the number of grains still above the
    /// plane (counted, so "empty" does not depend on rounding of mass sums).
    fn below_outlet(&self) -> (f64, f64, usize) {
        let z = self.g.z_outlet;
        let ring = (
            self.g.r_outlet,
            self.g.r_outlet + end_state::OUTLET_RING_RADII * self.s.grain_radius(),
        );
        let mut m = 0.0;
        let mut top = 0.0f64;
        let mut above = 0usize;
        for ((x, r), mass) in self
            .sim
            .positions()
            .iter()
            .zip(self.sim.radii())
            .zip(self.sim.masses())
        {
            if x.z < z {
                m += mass;
                let rho = x.x.hypot(x.y);
                if rho >= ring.0 && rho <= ring.1 {
                    top = top.max(x.z + r);
                }
            } else {
                above += 1;
            }
        }
        (m, top, above)
    }

    /// Open the outlet and discharge. Returns the 1 ms series and `Some`
    /// reason if the funnel blocked.
    pub fn discharge(&mut self) -> Result<(Vec<SeriesRow>, Option<String>), SceneError> {
        let g = self.g;
        let s = self.s;
        self.sim.set_wall_enabled(self.stopper, false);

        let t_open = self.sim.time();
        let total = self.powder_mass;
        let (m0, _, _) = self.below_outlet();
        let mut rows = vec![SeriesRow {
            t_s: 0.0,
            discharged_g: m0 * 1e3,
            in_funnel_g: (total - m0) * 1e3,
            ke_translational_j: self.sim.kinetic_energy().translational,
        }];
        let mut last_m = m0;
        let mut last_change = 0.0;
        let blocked_ms = (s.stages.blocked_time_s * 1e3).round() as usize;
        let d = 2.0 * s.grain_radius();
        let outcome: Option<String>;
        let mut k = 0usize;
        // With `record_landing` the record goes on after the funnel is empty
        // for the free fall from the outlet to the floor.
        let fall_s = s.landing_fall_s();
        let mut empty_at: Option<f64> = None;
        loop {
            self.step_ms(1, "discharge")?;
            k += 1;
            let t = self.sim.time() - t_open;
            let (m, heap_top, above) = self.below_outlet();
            let left = (total - m).max(0.0);
            rows.push(SeriesRow {
                t_s: t,
                discharged_g: m * 1e3,
                in_funnel_g: left * 1e3,
                ke_translational_j: self.sim.kinetic_energy().translational,
            });
            if k.is_multiple_of(MASS_EVERY_MS) {
                self.tick("discharge");
            }
            if m > last_m {
                last_m = m;
                last_change = t;
            }
            let idle = t - last_change >= s.stages.blocked_time_s - 1e-9 && k >= blocked_ms;
            if above == 0 {
                let empty = *empty_at.get_or_insert(t);
                if !s.stages.record_landing || t >= empty + fall_s - 1e-9 {
                    let landed = if s.stages.record_landing {
                        format!(", recorded until its last grain landed at {t:.3} s")
                    } else {
                        String::new()
                    };
                    self.end_stage(
                        "discharge",
                        format!("funnel empty after {empty:.3} s{landed}"),
                    );
                    outcome = None;
                    break;
                }
                continue;
            }
            if idle && left <= s.stages.holdup_fraction * total {
                self.warnings.push(format!(
                    "{:.3} g ({:.1} %) stayed on the funnel walls",
                    left * 1e3,
                    100.0 * left / total
                ));
                self.end_stage(
                    "discharge",
                    format!("flow ended after {t:.3} s with {:.3} g held up", left * 1e3),
                );
                outcome = None;
                break;
            }
            if idle && heap_top >= g.z_outlet - end_state::HEAP_AT_OUTLET_DIAMETERS * d {
                // The fixed-height method's end: the heap closed the outlet.
                self.warnings.push(format!(
                    "the heap reached the outlet after {t:.3} s and stopped the flow with {:.3} g in the funnel; raise funnel.outlet_height_mm to let it all out",
                    left * 1e3
                ));
                self.end_stage("discharge", "heap reached the outlet");
                outcome = None;
                break;
            }
            if idle {
                let why = format!(
                    "blocked: no grain left the funnel for {} s with {:.3} g ({:.0} %) still in it, {:.3} s after opening (the powder arched over the outlet)",
                    s.stages.blocked_time_s,
                    left * 1e3,
                    100.0 * left / total,
                    t
                );
                self.end_stage("discharge", why.clone());
                outcome = Some(why);
                break;
            }
            if t >= s.stages.discharge_cap_s {
                let why = format!(
                    "blocked: the discharge was still running at its cap (stages.discharge_cap_s = {} s) with {:.3} g ({:.0} %) in the funnel; raise the cap",
                    s.stages.discharge_cap_s,
                    left * 1e3,
                    100.0 * left / total
                );
                self.end_stage("discharge", why.clone());
                outcome = Some(why);
                break;
            }
        }
        self.snapshot("discharge")?;
        Ok((rows, outcome))
    }

    /// Let the heap come to rest.
    pub fn settle_heap(&mut self) -> Result<(), SceneError> {
        let reason = self.settle("heap", 0.05, self.s.stages.heap_cap_s)?;
        self.end_stage("heap", reason);
        self.snapshot("heap")
    }

    /// The settled heap's responses (`end_state::heap_responses`).
    pub fn heap_responses(
        &self,
    ) -> (
        Vec<end_state::Measured>,
        Vec<String>,
        Option<AorMeasurement>,
    ) {
        let (pos, rad) = self.arrays();
        end_state::heap_responses(self.s, &pos, &rad)
    }
}

/// Seeds of the packing stages, derived from the run's seed, so that
/// neighbouring run seeds give unrelated packings.
fn seed_for(seed: u64, k: u64) -> u64 {
    crate::util::seed::derive(seed, k)
}
