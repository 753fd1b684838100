//! The DEM solver: soft spheres with the LIGGGHTS contact laws
//! (`hertz`, `tangential history`, `rolling_friction epsd2`, `cohesion
//! sjkr`; see the book's model chapter, `book/src/physics.md`), velocity Verlet, cell-grid
//! neighbour lists with a Verlet skin, primitive and mesh walls, seeded
//! packing, guards and VTK output. It knows nothing of studies.
//!
//! # Using it
//!
//! ```no_run
//! use repose::dem::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // 1. Materials (particles and walls) and coefficients per pair of them.
//! let powder = Material { young: 2.6e7, poisson: 0.3, density: 1536.0 };
//! let steel = Material { young: 2.0e11, poisson: 0.28, density: 7800.0 };
//! let pp = PairCoeffs { restitution: 0.5, sliding_friction: 0.5, rolling_friction: 0.4, cohesion: 0.0 };
//! let pw = PairCoeffs { restitution: 0.2, sliding_friction: 0.115, rolling_friction: 0.2, cohesion: 0.0 };
//! let dt = 0.2 * rayleigh_time(0.0007, powder.density, powder.young, powder.poisson);
//! let cfg = SimConfig {
//!     materials: vec![powder, steel],
//!     pairs: vec![(0, 0, pp), (0, 1, pw)],
//!     gravity: Vec3::new(0.0, 0.0, -9.81),
//!     dt,
//!     skin: 0.0007,
//!     guards: Guards::default(),
//! };
//! // The contact parts (friction, rolling, cohesion) present are those
//! // with a non-zero coefficient; each combination is its own compiled loop.
//! let mut sim = Simulation::new(cfg)?;
//!
//! // 2. Walls, each with a material. Only build what particles can reach.
//! sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::z())?, 1)?;
//! sim.add_wall(Wall::cylinder(Vec3::zeros(), Vec3::z(), 0.025, None)?, 1)?;
//! let funnel = sim.add_wall(Wall::cone_frustum(Vec3::new(0.0, 0.0, 0.03), Vec3::z(), 0.0, 0.005, 0.03, 0.022)?, 1)?;
//! let stopper = sim.add_wall(Wall::disk(Vec3::new(0.0, 0.0, 0.03), Vec3::z(), 0.006)?, 1)?;
//! // A CAD funnel: sim.add_wall(Wall::mesh(TriMesh::from_stl(path, 1e-3)?), 1)?;
//! # let _ = funnel;
//!
//! // 3. Particles: a seeded non-overlapping packing, by count or by mass.
//! let ins = Insertion::new(
//!     Region::Frustum { base: [0.0, 0.0, 0.031], r_bottom: 0.005, r_top: 0.02, height: 0.028 },
//!     RadiusDist::Constant { radius: 0.0007 },
//!     0,
//!     InsertTarget::Mass(5e-3),
//!     42,
//! );
//! sim.insert(&ins)?;
//!
//! // 4. Step; an instability is an error naming cause, time and particle.
//! sim.run_for(0.2)?;                    // or sim.step(n)?
//! sim.set_wall_enabled(stopper, false); // open the outlet
//! while sim.time() < 1.0 {
//!     sim.step(1000)?;
//!     // 5. Remove grains that left (ids stay stable; indices do not).
//!     sim.remove_particles(|p| p.position.z < -0.01);
//! }
//!
//! // 6. Observables.
//! let ke = sim.kinetic_energy();
//! println!("t {} steps {} particle-steps {} KE {} overlap {}",
//!     sim.time(), sim.steps(), sim.particle_steps(), ke.total(), sim.max_overlap_ratio());
//! let _heights: Vec<f64> = sim.positions().iter().map(|x| x.z).collect();
//! sim.write_vtk_particles(std::path::Path::new("out.vtk"))?;
//! # Ok(()) }
//! ```
//!
//! Threads: the solver uses the current rayon pool
//! (`pool.install(|| sim.step(n))`); the trajectory is bit-for-bit the same
//! for any number of threads.

pub mod bench;
pub mod contact;
mod crew;
pub mod engine;
pub mod error;
pub mod frames;
pub mod guard;
pub mod insert;
pub mod material;
pub mod neighbor;
pub mod particles;
pub mod setup;
pub mod simulation;
mod step;
pub mod vtk;
pub mod vtp;
pub mod walls;
pub mod world;

pub use guard::{FailureCause, Guards, SimFailure};
pub use insert::{
    CoarseGrain, InsertReport, InsertTarget, Insertion, RadiusDist, Region, coarse_grain,
    grains_for_mass,
};
pub use material::{
    Material, MaterialError, MaterialId, PairCoeffs, PairTable, damped_step_factor, damping_beta,
    rayleigh_time, wall_damped_step_factor, wall_frequency_ratio,
};
pub use particles::Vec3;
pub use simulation::{
    ContactModel, ContactWork, ContactWorkRates, DemError, KineticEnergy, ParticleRef, SimConfig,
    Simulation, WallId,
};
pub use walls::{TriMesh, Wall, WallError};
