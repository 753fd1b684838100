//! Benchmark scenes: the heap of `benches/liggghts/in.heap_hm` /
//! `in.heap_sjkr` rebuilt with this solver (same particles, materials, walls,
//! step and skin), and a settled bed of 20 000 spheres.

use crate::dem::*;

/// The LIGGGHTS bench: 2000 spheres d 1.4 mm (rho 1536, Y 2.6e7, nu 0.3),
/// e 0.5, mu_s 0.5, mu_r 0.4 (EPSD2), optionally SJKR 50 kJ/m³, packed into
/// a cylinder r 8 mm, z 10–100 mm, falling onto the floor (z = 0) inside a
/// cylinder r 25 mm; walls of the particle material (type 1 in the script);
/// step 20 % of the Rayleigh time (5.88956e-6 s), skin 0.7 mm.
pub fn heap_scene(cohesion: bool, seed: u64) -> Result<Simulation, DemError> {
    let rp = 0.0007;
    let mut sim = Simulation::new(heap_config(rp, if cohesion { 50_000.0 } else { 0.0 }))?;
    sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::z())?, 0)?;
    sim.add_wall(Wall::cylinder(Vec3::zeros(), Vec3::z(), 0.025, None)?, 0)?;
    let mut ins = Insertion::new(
        Region::Cylinder {
            base: [0.0, 0.0, 0.01],
            radius: 0.008,
            height: 0.09,
        },
        RadiusDist::Constant { radius: rp },
        0,
        InsertTarget::Count(2000),
        seed,
    );
    ins.max_attempts = 200_000;
    sim.insert(&ins)?;
    Ok(sim)
}

/// A bed of `n` spheres (the heap's material, with cohesion off) placed on a
/// square lattice in a box with a floor and four side walls, slightly
/// jittered, and settled for `settle_steps` steps; returns the settled
/// simulation (its counters start from the settling).
pub fn bed_scene(n: usize, settle_steps: u64, seed: u64) -> Result<Simulation, DemError> {
    use rand::{RngExt, SeedableRng};
    let rp = 0.0007;
    let mut sim = Simulation::new(heap_config(rp, 0.0))?;
    let side = (n as f64 / 20.0).sqrt().ceil() as usize;
    let pitch = 2.0 * rp * 1.02;
    let l = side as f64 * pitch;
    sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::z())?, 0)?;
    sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::x())?, 0)?;
    sim.add_wall(Wall::plane(Vec3::new(l, 0.0, 0.0), -Vec3::x())?, 0)?;
    sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::y())?, 0)?;
    sim.add_wall(Wall::plane(Vec3::new(0.0, l, 0.0), -Vec3::y())?, 0)?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut k = 0;
    'fill: for iz in 0.. {
        for iy in 0..side {
            for ix in 0..side {
                if k == n {
                    break 'fill;
                }
                let j = 0.005 * rp;
                let x = Vec3::new(
                    (ix as f64 + 0.5) * pitch + j * (rng.random::<f64>() - 0.5),
                    (iy as f64 + 0.5) * pitch + j * (rng.random::<f64>() - 0.5),
                    (iz as f64 + 0.5) * pitch,
                );
                sim.add_particle(x, Vec3::zeros(), Vec3::zeros(), rp, 0)?;
                k += 1;
            }
        }
    }
    sim.step(settle_steps)
        .map_err(|e| DemError::Config(format!("settling the bed failed: {e}")))?;
    Ok(sim)
}

/// The heap's materials, pair coefficients (cohesion `c` J/m³), gravity,
/// step (20 % of the Rayleigh time) and skin.
fn heap_config(rp: f64, c: f64) -> SimConfig {
    let mat = Material {
        young: 2.6e7,
        poisson: 0.3,
        density: 1536.0,
    };
    let coeffs = PairCoeffs {
        restitution: 0.5,
        sliding_friction: 0.5,
        rolling_friction: 0.4,
        cohesion: c,
    };
    SimConfig {
        materials: vec![mat],
        pairs: vec![(0, 0, coeffs)],
        gravity: Vec3::new(0.0, 0.0, -9.81),
        dt: 0.2 * rayleigh_time(rp, mat.density, mat.young, mat.poisson),
        skin: 0.0007,
        guards: Guards::default(),
    }
}
