//! Frictionless elastic spheres in a closed box conserve energy: the
//! kinetic plus Hertz elastic energy (W = 8/15 Y* sqrt(R*) delta^5/2 per
//! contact, the integral of F = 4/3 Y* sqrt(R*) delta^3/2; Johnson, Contact
//! Mechanics §4.2) drifts by less than 1e-4 relative over 10^4 collisions.

use crate::common::{OneMaterial, coeffs};
use repose::dem::*;
use std::collections::HashSet;

const R: f64 = 0.0007;
const Y: f64 = 2.6e7;
const NU: f64 = 0.3;
const RHO: f64 = 1536.0;
const L: f64 = 0.012;

fn total_energy(sim: &Simulation) -> f64 {
    let ys = Y / (2.0 * (1.0 - NU * NU));
    let x = sim.positions();
    let mut e = sim.kinetic_energy().total();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let d = 2.0 * R - (x[i] - x[j]).norm();
            if d > 0.0 {
                e += 8.0 / 15.0 * ys * (R / 2.0).sqrt() * d.powf(2.5);
            }
        }
        for c in x[i].iter() {
            for h in [*c, L - *c] {
                let d = R - h;
                if d > 0.0 {
                    e += 8.0 / 15.0 * ys * R.sqrt() * d.powf(2.5);
                }
            }
        }
    }
    e
}

#[test]
fn closed_box_energy_drift_below_1e4_over_10k_collisions() {
    let mut sim = OneMaterial {
        young: Y,
        poisson: NU,
        density: RHO,
        coeffs: coeffs(1.0, 0.0, 0.0, 0.0),
        gravity: Vec3::zeros(),
        radius: R,
        // 5 % of the Rayleigh time: velocity Verlet's energy error per
        // Hertz collision falls as dt^2 (at 20 % the drift over 10^4
        // collisions is about 6e-4).
        dt_fraction: 0.05,
    }
    .simulation(false);
    assert_eq!(
        sim.model(),
        ContactModel {
            friction: false,
            rolling: false,
            cohesion: false
        }
    );
    for (p, n) in [
        (Vec3::zeros(), Vec3::x()),
        (Vec3::zeros(), Vec3::y()),
        (Vec3::zeros(), Vec3::z()),
        (Vec3::repeat(L), -Vec3::x()),
        (Vec3::repeat(L), -Vec3::y()),
        (Vec3::repeat(L), -Vec3::z()),
    ] {
        sim.add_wall(Wall::plane(p, n).unwrap(), 0).unwrap();
    }
    let mut ins = Insertion::new(
        Region::Box {
            min: [0.0; 3],
            max: [L; 3],
        },
        RadiusDist::Constant { radius: R },
        0,
        InsertTarget::Count(120),
        3,
    );
    ins.max_attempts = 100_000;
    sim.insert(&ins).unwrap();
    // random velocities of 0.3 m/s, seeded through the packing of a second
    // region: use positions' fractional parts as a deterministic source.
    for i in 0..sim.len() {
        let x = sim.positions()[i];
        let d = Vec3::new(
            (x.x * 7919.0).sin(),
            (x.y * 7907.0).sin(),
            (x.z * 7901.0).sin(),
        )
        .normalize();
        sim.set_velocity(i, d * 0.3, Vec3::zeros());
    }
    let e0 = total_energy(&sim);
    let mut prev: HashSet<(u64, u64)> = HashSet::new();
    let mut prev_w: HashSet<(u64, usize)> = HashSet::new();
    let mut collisions = 0usize;
    while collisions < 10_000 {
        sim.step(1).unwrap();
        let now: HashSet<(u64, u64)> = sim.touching_pairs().into_iter().collect();
        let now_w: HashSet<(u64, usize)> = sim
            .touching_walls()
            .into_iter()
            .map(|(p, w)| (p, w.0))
            .collect();
        collisions += now.difference(&prev).count() + now_w.difference(&prev_w).count();
        prev = now;
        prev_w = now_w;
        assert!(sim.steps() < 4_000_000, "too few collisions: {collisions}");
    }
    let e1 = total_energy(&sim);
    let drift = (e1 - e0).abs() / e0;
    assert!(
        drift < 1e-4,
        "energy drift {drift:e} over {collisions} collisions ({} steps)",
        sim.steps()
    );
}
