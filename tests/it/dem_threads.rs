//! Same seed, 1, 2 and 3 threads: the final state is identical bit for bit
//! (forces per pair in parallel, summed per particle in one order that does
//! not depend on where the blocks are cut: here one block on one thread,
//! against two and three blocks, whose pairs cross between them, their
//! boundaries moved by the threads' measured speed).

use crate::common::{OneMaterial, coeffs, with_floor};
use repose::dem::*;

/// 2600 grains packed low in a container so that contacts (pairs, floor,
/// side wall, a disk stopper) form at once; with two and three threads the
/// force sum is cut into as many blocks, so pairs that cross between
/// blocks are exercised against the uncut sum of one thread.
fn scene(cohesion: bool, seed: u64) -> Simulation {
    let world = OneMaterial {
        gravity: Vec3::new(0.0, 0.0, -9.81),
        ..OneMaterial::powder(
            0.0007,
            coeffs(0.5, 0.5, 0.4, if cohesion { 50_000.0 } else { 0.0 }),
        )
    };
    let mut cfg = world.config();
    cfg.skin = 0.0007;
    let mut sim = with_floor(Simulation::new(cfg).unwrap());
    sim.add_wall(
        Wall::cylinder(Vec3::zeros(), Vec3::z(), 0.009, None).unwrap(),
        0,
    )
    .unwrap();
    sim.add_wall(
        Wall::disk(Vec3::new(0.0, 0.0, 0.004), Vec3::z(), 0.003).unwrap(),
        0,
    )
    .unwrap();
    let mut ins = Insertion::new(
        Region::Cylinder {
            base: [0.0, 0.0, 0.005],
            radius: 0.009,
            height: 0.065,
        },
        RadiusDist::Uniform {
            min: 0.0006,
            max: 0.0008,
        },
        0,
        InsertTarget::Count(2600),
        seed,
    );
    ins.velocity = Vec3::new(0.0, 0.0, -0.3);
    ins.max_attempts = 100_000;
    sim.insert(&ins).unwrap();
    sim
}

fn run(threads: usize, cohesion: bool) -> (Vec<u64>, Vec<Vec3>, Vec<Vec3>, Vec<Vec3>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = scene(cohesion, 11);
        // remove some grains and open the stopper mid-run to exercise
        // those paths too
        sim.step(1500).unwrap();
        sim.remove_particles(|p| p.id % 17 == 0);
        sim.set_wall_enabled(WallId(2), false);
        sim.step(1500).unwrap();
        assert!(sim.contact_count() > 0 && sim.wall_contact_count() > 0);
        assert_eq!(sim.block_count(), threads, "one block per thread");
        let mut order: Vec<usize> = (0..sim.len()).collect();
        order.sort_by_key(|&i| sim.ids()[i]);
        (
            order.iter().map(|&i| sim.ids()[i]).collect(),
            order.iter().map(|&i| sim.positions()[i]).collect(),
            order.iter().map(|&i| sim.velocities()[i]).collect(),
            order.iter().map(|&i| sim.angular_velocities()[i]).collect(),
        )
    })
}

#[test]
fn one_and_two_threads_are_bit_identical() {
    for cohesion in [false, true] {
        let a = run(1, cohesion);
        for threads in [2, 3] {
            let b = run(threads, cohesion);
            assert_eq!(a.0, b.0);
            let bits = |v: &Vec<Vec3>| {
                v.iter()
                    .flat_map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
                    .collect::<Vec<u64>>()
            };
            assert!(
                bits(&a.1) == bits(&b.1),
                "{threads} threads: positions differ"
            );
            assert!(
                bits(&a.2) == bits(&b.2),
                "{threads} threads: velocities differ"
            );
            assert!(
                bits(&a.3) == bits(&b.3),
                "{threads} threads: angular velocities differ"
            );
        }
    }
}
