//! Bit-identity guard: the benchmark heap (benches/liggghts, 2000 grains),
//! with and without cohesion, stepped 20 000 times, hashed over every
//! grain's position, velocity and spin in id order (FNV-1a over the f64
//! bits). Any change to the solver that is meant to keep the trajectory
//! bit for bit (a refactor, a faster kernel) must keep these digests; a
//! change of the physics changes them and says so here.

use repose::dem::bench::heap_scene;

fn digest(cohesion: bool) -> u64 {
    let mut sim = heap_scene(cohesion, 1).unwrap();
    sim.step(20_000).unwrap();
    let mut order: Vec<usize> = (0..sim.len()).collect();
    order.sort_by_key(|&i| sim.ids()[i]);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for i in order {
        for v in [
            sim.positions()[i],
            sim.velocities()[i],
            sim.angular_velocities()[i],
        ] {
            for k in 0..3 {
                eat(v[k]);
            }
        }
    }
    h
}

#[test]
fn heap_trajectories_are_bit_identical_to_the_recorded_ones() {
    let (hm, sjkr) = (digest(false), digest(true));
    println!("heap digests: hm {hm:016x}, sjkr {sjkr:016x}");
    assert_eq!(hm, HM, "the HM + EPSD2 heap changed (digest {hm:016x})");
    assert_eq!(sjkr, SJKR, "the SJKR heap changed (digest {sjkr:016x})");
}

/// Recorded with the solver of this repository at the session that split
/// the layers (and checked against the build before it).
const HM: u64 = 0x6e49_8b13_60fd_6ee7;
const SJKR: u64 = 0x72d6_81d3_ad45_952f;
