//! Normal impacts: restitution and Hertz contact time, sphere–wall and
//! sphere–sphere, and the instability guard at a too-large step.
//!
//! Expected values: the restitution e given to the damped Hertz law
//! (the book's model chapter: with g_n = -2 sqrt(5/6) beta sqrt(S_n m*) an isolated
//! collision rebounds with exactly e; confirmed by integrating the ODE with
//! scipy at rtol 1e-11, see tests/fixtures/dem/restitution_ode.py), and Hertz's
//! elastic contact time t_c = 2.9432 delta_max / v0 with
//! delta_max = (15 m* v0^2 / (16 Y* sqrt(R*)))^(2/5) (Johnson, Contact
//! Mechanics, 1985, §11.4).

use crate::common::{OneMaterial, coeffs};
use repose::dem::*;

const R: f64 = 0.0007;
const RHO: f64 = 1536.0;
const NU: f64 = 0.3;

fn config(young: f64, e: f64, dt_fraction: f64) -> SimConfig {
    OneMaterial {
        young,
        poisson: NU,
        density: RHO,
        coeffs: coeffs(e, 0.0, 0.0, 0.0),
        gravity: Vec3::zeros(),
        radius: R,
        dt_fraction,
    }
    .config()
}

fn ystar_pp(young: f64) -> f64 {
    young / (2.0 * (1.0 - NU * NU))
}

/// Gap between the surfaces (negative = overlap) and the approach speed
/// component, for the two set-ups.
struct Impact {
    sim: Simulation,
    wall: bool,
}

impl Impact {
    fn new(young: f64, e: f64, fraction: f64, v0: f64, wall: bool) -> Self {
        let mut sim = Simulation::new(config(young, e, fraction)).unwrap();
        let gap = 0.02 * R;
        if wall {
            sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::z()).unwrap(), 0)
                .unwrap();
            sim.add_particle(
                Vec3::new(0.0, 0.0, R + gap),
                Vec3::new(0.0, 0.0, -v0),
                Vec3::zeros(),
                R,
                0,
            )
            .unwrap();
        } else {
            sim.add_particle(
                Vec3::new(0.0, 0.0, R + gap / 2.0),
                Vec3::new(0.0, 0.0, -v0 / 2.0),
                Vec3::zeros(),
                R,
                0,
            )
            .unwrap();
            sim.add_particle(
                Vec3::new(0.0, 0.0, -R - gap / 2.0),
                Vec3::new(0.0, 0.0, v0 / 2.0),
                Vec3::zeros(),
                R,
                0,
            )
            .unwrap();
        }
        Self { sim, wall }
    }

    /// Surface gap and relative normal velocity (positive separating).
    fn state(&self) -> (f64, f64) {
        let x = self.sim.positions();
        let v = self.sim.velocities();
        if self.wall {
            (x[0].z - R, v[0].z)
        } else {
            let (a, b) = if x[0].z > x[1].z { (0, 1) } else { (1, 0) };
            (x[a].z - x[b].z - 2.0 * R, v[a].z - v[b].z)
        }
    }

    /// Run through the collision: (rebound / impact speed, contact time by
    /// linear interpolation of the gap's zero crossings).
    fn collide(&mut self, v0: f64) -> Result<(f64, f64), SimFailure> {
        let dt = self.sim.dt();
        let (mut g_prev, _) = self.state();
        let mut t_in = None;
        let mut t_out = None;
        for _ in 0..200_000 {
            self.sim.step(1)?;
            let (g, _) = self.state();
            let t = self.sim.time();
            if t_in.is_none() && g < 0.0 && g_prev >= 0.0 {
                t_in = Some(t - dt * g / (g - g_prev));
            }
            if t_in.is_some() && g >= 0.0 && g_prev < 0.0 {
                t_out = Some(t - dt * g / (g - g_prev));
            }
            if t_out.is_some() && g > 0.01 * R && self.sim.time() > t_out.unwrap() + 20.0 * dt {
                break;
            }
            g_prev = g;
        }
        let (_, vrel) = self.state();
        Ok((vrel / v0, t_out.unwrap() - t_in.unwrap()))
    }
}

fn hertz_time(young: f64, v0: f64, wall: bool) -> f64 {
    let m = 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) * RHO;
    let (ms, rs, ys) = if wall {
        (m, R, ystar_pp(young))
    } else {
        (m / 2.0, R / 2.0, ystar_pp(young))
    };
    let dmax = (15.0 * ms * v0 * v0 / (16.0 * ys * rs.sqrt())).powf(0.4);
    2.9432 * dmax / v0
}

/// At 20 % of the Rayleigh time a collision at 5 mm/s spans 60–130 steps,
/// enough for the discrete dashpot to reproduce e within 1 %. Faster
/// impacts are shorter (t_c ~ v0^-1/5) and the onset and end of contact,
/// where the Hertz dashpot jumps as delta^1/4, cost accuracy: at 0.5 m/s
/// e = 0.051 comes out 2–8 % low (`explore_speed_dependence` prints the
/// table; plain velocity Verlet, as in LIGGGHTS, is 15–30 % low there).
#[test]
fn restitution_within_one_percent_at_20_percent_rayleigh() {
    let v0 = 0.005;
    for young in [2.6e7, 2.6e9] {
        for e in [0.051, 0.3, 0.6, 0.95] {
            for wall in [true, false] {
                let mut imp = Impact::new(young, e, 0.2, v0, wall);
                let (ratio, _) = imp.collide(v0).unwrap();
                let err = (ratio - e).abs() / e;
                assert!(
                    err < 0.01,
                    "Y {young} e {e} wall {wall}: measured {ratio} ({:.3} %)",
                    100.0 * err
                );
            }
        }
    }
}

#[test]
fn contact_time_matches_hertz_for_nearly_elastic_impacts() {
    let v0 = 0.5;
    for young in [2.6e7, 2.6e9] {
        for wall in [true, false] {
            let mut imp = Impact::new(young, 0.999, 0.2, v0, wall);
            let (_, tc) = imp.collide(v0).unwrap();
            let th = hertz_time(young, v0, wall);
            let err = (tc - th).abs() / th;
            assert!(
                err < 0.02,
                "Y {young} wall {wall}: t_c {tc} vs Hertz {th} ({:.2} %)",
                100.0 * err
            );
        }
    }
}

#[test]
fn step_of_three_rayleigh_times_fails_as_instability() {
    for wall in [true, false] {
        let v0 = 0.5;
        let mut imp = Impact::new(2.6e7, 0.5, 3.0, v0, wall);
        let err = imp
            .collide(v0)
            .expect_err("a 300 % Rayleigh step must fail");
        assert!(err.is_instability());
        assert!(err.to_string().contains("numerical instability"), "{err}");
        assert!(err.particle.is_some());
    }
}

/// Prints measured restitution against impact speed (not a check).
#[test]
#[ignore]
fn explore_speed_dependence() {
    for v0 in [0.5, 0.05, 0.005] {
        for young in [2.6e7, 2.6e9] {
            for e in [0.051, 0.3, 0.6, 0.95] {
                for wall in [true, false] {
                    let mut imp = Impact::new(young, e, 0.2, v0, wall);
                    let (ratio, tc) = imp.collide(v0).unwrap();
                    println!(
                        "v0 {v0} Y {young} e {e} wall {wall}: {ratio:.5} err {:.2}% steps {:.1}",
                        100.0 * (ratio - e) / e,
                        tc / imp.sim.dt()
                    );
                }
            }
        }
    }
}

/// Two spheres placed overlapping by half a radius break the overlap guard
/// (limit 0.25 R by default) on the first step, naming a particle.
#[test]
fn overlap_beyond_the_limit_fails_naming_the_particle() {
    let mut sim = Simulation::new(config(2.6e7, 0.5, 0.2)).unwrap();
    sim.add_particle(Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), R, 0)
        .unwrap();
    sim.add_particle(
        Vec3::new(0.0, 0.0, 1.5 * R),
        Vec3::zeros(),
        Vec3::zeros(),
        R,
        0,
    )
    .unwrap();
    let err = sim.step(1).expect_err("a 50 % overlap must fail");
    let FailureCause::Overlap { ratio, limit } = err.cause else {
        panic!("not an overlap failure: {err}");
    };
    // The ratio reported is the one the guard saw (0.5 R, less the first
    // step's push apart: 0.448 R), never one read after the particles had
    // moved on.
    assert!(ratio > limit && (0.4..=0.5).contains(&ratio), "{err}");
    assert!(err.particle.is_some());
}

/// A sphere placed half a radius into a wall breaks the guard on the first
/// step with the wall overlap it has (0.5 R), naming the sphere.
#[test]
fn wall_overlap_beyond_the_limit_reports_its_own_ratio() {
    let mut sim = Simulation::new(config(2.6e7, 0.5, 0.2)).unwrap();
    sim.add_wall(Wall::plane(Vec3::zeros(), Vec3::z()).unwrap(), 0)
        .unwrap();
    let id = sim
        .add_particle(
            Vec3::new(0.0, 0.0, 0.5 * R),
            Vec3::zeros(),
            Vec3::zeros(),
            R,
            0,
        )
        .unwrap();
    let err = sim.step(1).expect_err("a 50 % wall overlap must fail");
    let FailureCause::Overlap { ratio, limit } = err.cause else {
        panic!("not an overlap failure: {err}");
    };
    assert!(ratio > limit && (0.45..=0.5).contains(&ratio), "{err}");
    assert_eq!(err.particle, Some(id));
}
