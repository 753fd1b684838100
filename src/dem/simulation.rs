//! The type-erased front: [`Simulation`] owns the state and a function
//! pointer to the step loop monomorphised for the contact parts the scene
//! needs, chosen once at construction from which coefficients are non-zero.
//! The indirect call happens once per `step(n)`, never per contact.

// Validation is written `!(x > 0.0)` on purpose: NaN must fail it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::dem::contact::{Epsd2, Mindlin, NoCohesion, NoFriction, NoRolling, Sjkr};
pub use crate::dem::error::DemError;
use crate::dem::guard::{Guards, SimFailure};
use crate::dem::insert::{InsertReport, Insertion};
use crate::dem::material::{Material, MaterialError, MaterialId, PairCoeffs, PairTable};
use crate::dem::particles::Vec3;
use crate::dem::walls::Wall;
use crate::dem::world::{WallSlot, World};

/// Everything fixed for the life of a simulation.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Materials of particles and walls; a [`MaterialId`] indexes this list.
    pub materials: Vec<Material>,
    /// Coefficients per pair of materials (either order). Every pair that
    /// can touch (particle–particle, particle–wall) must be given.
    pub pairs: Vec<(MaterialId, MaterialId, PairCoeffs)>,
    /// Gravity (m/s²), e.g. (0, 0, -9.81).
    pub gravity: Vec3,
    /// Time step (s); see [`crate::dem::rayleigh_time`].
    pub dt: f64,
    /// Verlet skin (m), e.g. half a particle diameter.
    pub skin: f64,
    pub guards: Guards,
}

/// Which parts of the contact law are present (Hertz normal always is).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct ContactModel {
    /// Tangential Mindlin spring with Coulomb limit.
    pub friction: bool,
    /// EPSD2 rolling resistance.
    pub rolling: bool,
    /// SJKR cohesion.
    pub cohesion: bool,
}

impl std::fmt::Display for ContactModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "hertz")?;
        if self.friction {
            write!(f, "+mindlin")?;
        }
        if self.rolling {
            write!(f, "+epsd2")?;
        }
        if self.cohesion {
            write!(f, "+sjkr")?;
        }
        Ok(())
    }
}

/// Handle of a wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct WallId(pub usize);

/// Kinetic energy split (J).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KineticEnergy {
    pub translational: f64,
    pub rotational: f64,
}

impl KineticEnergy {
    pub fn total(&self) -> f64 {
        self.translational + self.rotational
    }
}

/// A read-only view of one particle (for [`Simulation::remove_particles`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleRef {
    pub id: u64,
    pub position: Vec3,
    pub velocity: Vec3,
    pub angular_velocity: Vec3,
    pub radius: f64,
    pub mass: f64,
    pub material: MaterialId,
}

type StepFn = fn(&mut World, u64) -> Result<(), SimFailure>;

pub struct Simulation {
    world: World,
    model: ContactModel,
    stepper: StepFn,
}

fn stepper_for(m: ContactModel) -> StepFn {
    match (m.friction, m.rolling, m.cohesion) {
        (false, false, false) => World::run::<NoFriction, NoRolling, NoCohesion>,
        (false, false, true) => World::run::<NoFriction, NoRolling, Sjkr>,
        (false, true, false) => World::run::<NoFriction, Epsd2, NoCohesion>,
        (false, true, true) => World::run::<NoFriction, Epsd2, Sjkr>,
        (true, false, false) => World::run::<Mindlin, NoRolling, NoCohesion>,
        (true, false, true) => World::run::<Mindlin, NoRolling, Sjkr>,
        (true, true, false) => World::run::<Mindlin, Epsd2, NoCohesion>,
        (true, true, true) => World::run::<Mindlin, Epsd2, Sjkr>,
    }
}

/// Steps between two samples of the touching contacts, at least.
const SAMPLE_STEPS: u64 = 64;

/// Contact work summed over steps: the neighbour list's pairs, the near
/// lists' pairs (those the contact law is evaluated on), the steps that
/// filtered one into the other, the neighbour rebuilds, the wall
/// candidates, and, sampled, the touching pairs and wall contacts: they are
/// counted at the end of a [`Simulation::step`] call once 64 or more steps
/// have passed since the last count, and stand for all of those steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactWork {
    pub particle_steps: u64,
    pub steps: u64,
    pub pair_steps: u64,
    pub near_pair_steps: u64,
    pub filter_steps: u64,
    pub rebuilds: u64,
    pub wall_candidate_steps: u64,
    pub contact_steps_sampled: u64,
    pub wall_contact_steps_sampled: u64,
}

impl ContactWork {
    /// The work between `earlier` and `self`.
    pub fn since(&self, earlier: &ContactWork) -> ContactWork {
        ContactWork {
            particle_steps: self.particle_steps - earlier.particle_steps,
            steps: self.steps - earlier.steps,
            pair_steps: self.pair_steps - earlier.pair_steps,
            near_pair_steps: self.near_pair_steps - earlier.near_pair_steps,
            filter_steps: self.filter_steps - earlier.filter_steps,
            rebuilds: self.rebuilds - earlier.rebuilds,
            wall_candidate_steps: self.wall_candidate_steps - earlier.wall_candidate_steps,
            contact_steps_sampled: self.contact_steps_sampled - earlier.contact_steps_sampled,
            wall_contact_steps_sampled: self.wall_contact_steps_sampled
                - earlier.wall_contact_steps_sampled,
        }
    }

    /// Per particle-step: (near-list pairs, near pairs evaluated, touching
    /// pairs, wall candidates, touching wall contacts), and the share of
    /// steps that filtered.
    pub fn per_particle_step(&self) -> ContactWorkRates {
        let ps = self.particle_steps.max(1) as f64;
        ContactWorkRates {
            pairs: self.pair_steps as f64 / ps,
            near_pairs: self.near_pair_steps as f64 / ps,
            touching_pairs: self.contact_steps_sampled as f64 / ps,
            wall_candidates: self.wall_candidate_steps as f64 / ps,
            touching_walls: self.wall_contact_steps_sampled as f64 / ps,
            filter_share: self.filter_steps as f64 / self.steps.max(1) as f64,
            rebuild_share: self.rebuilds as f64 / self.steps.max(1) as f64,
        }
    }
}

/// [`ContactWork`] per particle-step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactWorkRates {
    pub pairs: f64,
    pub near_pairs: f64,
    pub touching_pairs: f64,
    pub wall_candidates: f64,
    pub touching_walls: f64,
    pub filter_share: f64,
    pub rebuild_share: f64,
}

impl Simulation {
    /// Build a simulation; the contact parts are those with a non-zero
    /// coefficient in some pair.
    pub fn new(cfg: SimConfig) -> Result<Self, DemError> {
        let table = PairTable::new(&cfg.materials, &cfg.pairs)?;
        let model = ContactModel {
            friction: table.any(|p| p.mu_s > 0.0),
            rolling: table.any(|p| p.mu_r > 0.0),
            cohesion: table.any(|p| p.cohesion > 0.0),
        };
        Self::build(cfg, table, model)
    }

    /// Build with the contact parts given explicitly (a part present with
    /// zero coefficients computes zero; useful to compare costs).
    pub fn with_model(cfg: SimConfig, model: ContactModel) -> Result<Self, DemError> {
        let table = PairTable::new(&cfg.materials, &cfg.pairs)?;
        Self::build(cfg, table, model)
    }

    fn build(cfg: SimConfig, table: PairTable, model: ContactModel) -> Result<Self, DemError> {
        if !(cfg.dt > 0.0 && cfg.dt.is_finite()) {
            return Err(DemError::Config(format!(
                "time step must be positive, got {}",
                cfg.dt
            )));
        }
        if !(cfg.skin > 0.0 && cfg.skin.is_finite()) {
            return Err(DemError::Config(format!(
                "skin must be positive, got {}",
                cfg.skin
            )));
        }
        if !cfg.gravity.iter().all(|g| g.is_finite()) {
            return Err(DemError::Config("gravity must be finite".into()));
        }
        if !(cfg.guards.max_overlap_ratio > 0.0) || !(cfg.guards.energy_growth > 0.0) {
            return Err(DemError::Config("guard limits must be positive".into()));
        }
        let densities = cfg.materials.iter().map(|m| m.density).collect();
        Ok(Self {
            world: World::new(table, densities, cfg.gravity, cfg.dt, cfg.skin, cfg.guards),
            model,
            stepper: stepper_for(model),
        })
    }

    pub fn model(&self) -> ContactModel {
        self.model
    }

    /// Add a wall of `material`; returns its handle. Walls start enabled.
    pub fn add_wall(&mut self, wall: Wall, material: MaterialId) -> Result<WallId, DemError> {
        if material >= self.world.table.len() {
            return Err(MaterialError::UnknownMaterial(material).into());
        }
        for &pm in &self.particle_materials() {
            self.world.table.require(pm, material)?;
        }
        self.world.walls.push(WallSlot {
            wall,
            material: material as u32,
            enabled: true,
        });
        self.world.need_rebuild = true;
        Ok(WallId(self.world.walls.len() - 1))
    }

    /// Enable or disable a wall (e.g. open the funnel's stopper). Takes
    /// effect at the next step; contact history with it is dropped when
    /// disabled.
    pub fn set_wall_enabled(&mut self, id: WallId, enabled: bool) {
        if let Some(w) = self.world.walls.get_mut(id.0)
            && w.enabled != enabled
        {
            w.enabled = enabled;
            self.world.need_rebuild = true;
            self.world.energy_ref = None;
        }
    }

    pub fn wall_enabled(&self, id: WallId) -> bool {
        self.world.walls.get(id.0).is_some_and(|w| w.enabled)
    }

    /// Walls: (geometry, material, enabled), in handle order.
    pub fn walls(&self) -> impl Iterator<Item = (&Wall, MaterialId, bool)> {
        self.world
            .walls
            .iter()
            .map(|w| (&w.wall, w.material as usize, w.enabled))
    }

    fn particle_materials(&self) -> Vec<MaterialId> {
        let mut m: Vec<MaterialId> = self.world.p.mat.iter().map(|&m| m as usize).collect();
        m.sort_unstable();
        m.dedup();
        m
    }

    fn check_particle_material(&self, material: MaterialId) -> Result<(), DemError> {
        if material >= self.world.table.len() {
            return Err(MaterialError::UnknownMaterial(material).into());
        }
        if !self.world.p.mat.contains(&(material as u32)) {
            self.world.table.require(material, material)?;
            for pm in self.particle_materials() {
                self.world.table.require(pm, material)?;
            }
            for w in &self.world.walls {
                self.world.table.require(material, w.material as usize)?;
            }
        }
        Ok(())
    }

    /// Add one particle; returns its id (stable for the particle's life).
    pub fn add_particle(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        angular_velocity: Vec3,
        radius: f64,
        material: MaterialId,
    ) -> Result<u64, DemError> {
        self.check_particle_material(material)?;
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(DemError::Config(format!(
                "particle radius must be positive, got {radius}"
            )));
        }
        if !(position
            .iter()
            .chain(velocity.iter())
            .chain(angular_velocity.iter()))
        .all(|c| c.is_finite())
        {
            return Err(DemError::Config("particle state must be finite".into()));
        }
        Ok(self.world.add_particle(
            position,
            velocity,
            angular_velocity,
            radius,
            material as u32,
        ))
    }

    /// Seeded random non-overlapping packing of a region
    /// (see [`Insertion`]).
    pub fn insert(&mut self, ins: &Insertion) -> Result<InsertReport, DemError> {
        self.check_particle_material(ins.material)?;
        let density = self.world.densities[ins.material];
        let reach = 2.0 * ins.radius.max();
        let existing: Vec<(Vec3, f64)> = if ins.avoid_existing {
            self.world
                .p
                .x
                .iter()
                .copied()
                .zip(self.world.p.r.iter().copied())
                .filter(|(x, r)| ins.region.may_touch(x, *r, reach))
                .collect()
        } else {
            Vec::new()
        };
        let placed = crate::dem::insert::pack(ins, density, &existing)?;
        let mut mass = 0.0;
        for &(x, r) in &placed {
            self.world
                .add_particle(x, ins.velocity, Vec3::zeros(), r, ins.material as u32);
            mass += 4.0 / 3.0 * std::f64::consts::PI * r * r * r * density;
        }
        Ok(InsertReport {
            inserted: placed.len(),
            mass,
        })
    }

    /// Advance `n` steps. On an instability the state is left as it was at
    /// the failure and the error names cause, time and particle.
    pub fn step(&mut self, n: u64) -> Result<(), SimFailure> {
        (self.stepper)(&mut self.world, n)?;
        // Counting the touching pairs is a pass over the near list: do it
        // at most once per SAMPLE_STEPS steps, so that a caller stepping one
        // step at a time does not pay it every step.
        self.world.steps_unsampled += n;
        if self.world.steps_unsampled >= SAMPLE_STEPS {
            let k = std::mem::take(&mut self.world.steps_unsampled);
            self.world.contact_steps_sampled += self.contact_count() as u64 * k;
            self.world.wall_contact_steps_sampled += self.wall_contact_count() as u64 * k;
        }
        Ok(())
    }

    /// Advance by `duration` seconds (rounded up to whole steps).
    pub fn run_for(&mut self, duration: f64) -> Result<(), SimFailure> {
        let n = (duration / self.world.dt - 1e-9).ceil().max(0.0) as u64;
        self.step(n)
    }

    /// Remove every particle for which `pred` is true; returns how many.
    pub fn remove_particles(&mut self, mut pred: impl FnMut(ParticleRef) -> bool) -> usize {
        let p = &self.world.p;
        let flags: Vec<bool> = (0..p.len())
            .map(|i| {
                pred(ParticleRef {
                    id: p.id[i],
                    position: p.x[i],
                    velocity: p.v[i],
                    angular_velocity: p.w[i],
                    radius: p.r[i],
                    mass: p.m[i],
                    material: p.mat[i] as usize,
                })
            })
            .collect();
        self.world.remove(&flags)
    }

    /// Set the velocity and angular velocity of the particle at `index`
    /// (an index into the accessor slices, valid until the next step).
    pub fn set_velocity(&mut self, index: usize, velocity: Vec3, angular_velocity: Vec3) {
        self.world.p.v[index] = velocity;
        self.world.p.w[index] = angular_velocity;
        self.world.energy_ref = None;
    }

    pub fn dt(&self) -> f64 {
        self.world.dt
    }
    pub fn gravity(&self) -> Vec3 {
        self.world.gravity
    }
    pub fn time(&self) -> f64 {
        self.world.time
    }
    pub fn steps(&self) -> u64 {
        self.world.step
    }
    /// Sum over steps of the particle count: a machine-independent cost.
    pub fn particle_steps(&self) -> u64 {
        self.world.particle_steps
    }
    /// Neighbour-list rebuilds so far.
    pub fn rebuilds(&self) -> u64 {
        self.world.rebuilds
    }
    pub fn len(&self) -> usize {
        self.world.p.len()
    }
    pub fn is_empty(&self) -> bool {
        self.world.p.is_empty()
    }
    pub fn kinetic_energy(&self) -> KineticEnergy {
        let (t, r) = self.world.kinetic();
        KineticEnergy {
            translational: t,
            rotational: r,
        }
    }
    /// Largest overlap / radius over the current contacts.
    pub fn max_overlap_ratio(&self) -> f64 {
        self.world.max_overlap_ratio()
    }
    /// Particle–particle contacts (touching pairs) in the last evaluation.
    pub fn contact_count(&self) -> usize {
        self.world.nl.touch.iter().filter(|&&t| t).count()
    }
    /// Touching particle pairs (ids, lower first) in the last evaluation.
    pub fn touching_pairs(&self) -> Vec<(u64, u64)> {
        let nl = &self.world.nl;
        let id = &self.world.p.id;
        (0..nl.pairs.len())
            .filter(|&k| nl.touch[k])
            .map(|k| {
                let (a, b) = (id[nl.pairs[k][0] as usize], id[nl.pairs[k][1] as usize]);
                (a.min(b), a.max(b))
            })
            .collect()
    }
    /// Touching contacts of each particle in the last evaluation, in
    /// particle order: with other grains, and with walls. Counted from the
    /// pair lists when asked (a frame of a time series), not kept by the
    /// step.
    pub fn contacts_per_particle(&self) -> (Vec<u32>, Vec<u32>) {
        let w = &self.world;
        let mut grains = vec![0u32; w.p.len()];
        for (pair, _) in w.nl.pairs.iter().zip(&w.nl.touch).filter(|(_, t)| **t) {
            grains[pair[0] as usize] += 1;
            grains[pair[1] as usize] += 1;
        }
        let walls = (0..w.p.len())
            .map(|i| {
                w.wc[w.wc_start[i] as usize..w.wc_start[i + 1] as usize]
                    .iter()
                    .filter(|c| c.touch)
                    .count() as u32
            })
            .collect();
        (grains, walls)
    }
    /// Touching (particle id, wall) contacts in the last evaluation.
    pub fn touching_walls(&self) -> Vec<(u64, WallId)> {
        let w = &self.world;
        let mut out = Vec::new();
        for i in 0..w.p.len() {
            for c in &w.wc[w.wc_start[i] as usize..w.wc_start[i + 1] as usize] {
                if c.touch {
                    out.push((w.p.id[i], WallId(c.wall as usize)));
                }
            }
        }
        out
    }
    /// The contact work of the steps taken so far (what a particle-step
    /// costs, and why).
    pub fn contact_work(&self) -> ContactWork {
        let w = &self.world;
        ContactWork {
            particle_steps: w.particle_steps,
            pair_steps: w.pair_steps,
            near_pair_steps: w.near_pair_steps,
            filter_steps: w.filter_steps,
            rebuilds: w.rebuilds,
            steps: w.step,
            wall_candidate_steps: w.wall_candidate_steps,
            contact_steps_sampled: w.contact_steps_sampled,
            wall_contact_steps_sampled: w.wall_contact_steps_sampled,
        }
    }
    /// Pairs in the neighbour list.
    pub fn neighbor_pairs(&self) -> usize {
        self.world.nl.pairs.len()
    }
    /// Particle–wall contacts in the last evaluation.
    pub fn wall_contact_count(&self) -> usize {
        self.world.wc.iter().filter(|c| c.touch).count()
    }

    // Per-particle arrays, in the current internal order (which changes at
    // neighbour rebuilds: use `ids()` to follow particles).
    pub fn ids(&self) -> &[u64] {
        &self.world.p.id
    }
    pub fn positions(&self) -> &[Vec3] {
        &self.world.p.x
    }
    pub fn velocities(&self) -> &[Vec3] {
        &self.world.p.v
    }
    pub fn angular_velocities(&self) -> &[Vec3] {
        &self.world.p.w
    }
    /// Force on each particle at the last evaluation (gravity included).
    pub fn forces(&self) -> &[Vec3] {
        &self.world.p.f
    }
    pub fn torques(&self) -> &[Vec3] {
        &self.world.p.t
    }
    pub fn radii(&self) -> &[f64] {
        &self.world.p.r
    }
    pub fn masses(&self) -> &[f64] {
        &self.world.p.m
    }
    pub fn materials(&self) -> &[u32] {
        &self.world.p.mat
    }
    /// Blocks the particles are cut into for the force sum (depends on the
    /// particle count only, never on the thread count).
    pub fn block_count(&self) -> usize {
        self.world.nl.block_start.len().saturating_sub(1)
    }

    /// Bytes of per-particle and per-contact state now held.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let p = &self.world.p;
        let nl = &self.world.nl;
        // x, v, w, vp, f, t; r, m, 1/m, 1/I; material; id
        p.len() * (6 * size_of::<Vec3>() + 4 * 8 + 4 + 8)
            + self.world.kin_spare.capacity_bytes()
            + nl.pairs.capacity() * size_of::<[u32; 2]>()
            + (nl.hist.capacity() + nl.mirror_hist.capacity())
                * size_of::<crate::dem::contact::ContactHistory>()
            + nl.touch.capacity()
            + nl.reduced.capacity() * size_of::<[f64; 2]>()
            + nl.mirror_touch.capacity()
            + (nl.first_start.capacity()
                + nl.block_start.capacity()
                + nl.cross_end.capacity()
                + nl.cross_start.capacity()
                + nl.mirror_pair.capacity()
                + nl.near.capacity()
                + nl.near_mirror.capacity()
                + 2 * nl.near_len.capacity())
                * 4
            + nl.x_ref.capacity() * size_of::<Vec3>()
            + self.world.wc.capacity() * size_of::<crate::dem::world::WallContact>()
            + self.world.wc_start.capacity() * 4
    }

    /// Write particles (radius, velocity, angular velocity, id) as a legacy
    /// VTK file.
    pub fn write_vtk_particles(&self, path: &std::path::Path) -> std::io::Result<()> {
        let p = &self.world.p;
        crate::dem::vtk::write_particles(path, &p.x, &p.r, &p.v, &p.w, &p.id)
    }

    /// Write the enabled walls as a legacy VTK polydata file; infinite walls
    /// are drawn within `extent` of their reference point.
    pub fn write_vtk_walls(&self, path: &std::path::Path, extent: f64) -> std::io::Result<()> {
        let tris: Vec<[Vec3; 3]> = self
            .world
            .walls
            .iter()
            .filter(|w| w.enabled)
            .flat_map(|w| w.wall.triangles(extent))
            .collect();
        crate::dem::vtk::write_triangles(path, &tris)
    }
}

#[cfg(test)]
mod tests {
    use crate::dem::bench::heap_scene;

    /// Positions, velocities and spins, bit for bit.
    fn state_bits(sim: &super::Simulation) -> Vec<u64> {
        let p = &sim.world.p;
        p.x.iter()
            .chain(&p.v)
            .chain(&p.w)
            .flat_map(|v| [v.x, v.y, v.z])
            .map(f64::to_bits)
            .collect()
    }

    #[test]
    fn near_lists_save_tests_and_change_no_bit() {
        // Grains falling from the insertion region onto the floor: pairs
        // close in and come apart in every segment. With a near skin beyond
        // any pair's gap nothing is ever filtered out; with the default the
        // filtered run must still be the same bit for bit, which fails if a
        // pair that came to touch had been left out of a near list.
        let run = |fraction: f64| {
            let mut sim = heap_scene(true, 3).unwrap();
            sim.world.near_fraction = fraction;
            sim.step(15_000).unwrap();
            let near: u32 = sim.world.nl.near_len.iter().map(|c| c[0] + c[1]).sum();
            let all = sim.world.nl.pairs.len() + sim.world.nl.mirror_pair.len();
            (state_bits(&sim), near as usize, all, sim.contact_count())
        };
        let (unfiltered, near_all, all, contacts) = run(100.0);
        assert_eq!(
            near_all, all,
            "a near skin beyond every gap keeps every pair"
        );
        assert!(contacts > 100, "the scene has contacts: {contacts}");
        let (filtered, near, all, _) = run(0.125);
        assert!(
            near < all / 2,
            "the near lists filter: {near} of {all} pairs"
        );
        assert!(
            filtered == unfiltered,
            "the near lists changed the trajectory"
        );
    }
}
