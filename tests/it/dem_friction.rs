//! Tangential and rolling friction against rigid-body mechanics.
//!
//! Sliding: a sphere launched at v0 without spin on a plane slides with
//! deceleration mu g while friction spins it up (alpha = 5 mu g / 2R); slip
//! ends when v = 5/7 v0, after the distance s = 12 v0^2 / (49 mu g)
//! (e.g. Goldstein; any rigid-body text: v(t) = v0 - mu g t,
//! w R = 5/2 mu g t, equal at t = 2 v0 / (7 mu g)).
//!
//! Rolling: on an incline of angle theta a sphere needs the rolling moment
//! M = R m g sin(theta) to stay; EPSD2 offers at most mu_r R* |F_n| =
//! mu_r R m g cos(theta), so it stays for tan(theta) < mu_r and otherwise
//! rolls with a = 5/7 g (sin(theta) - mu_r cos(theta)).

use crate::common::{OneMaterial, coeffs};
use repose::dem::*;

const R: f64 = 0.001;
const Y: f64 = 2.6e7;
const NU: f64 = 0.3;
const RHO: f64 = 1500.0;
const G: f64 = 9.81;

fn sim(mu_s: f64, mu_r: f64, gravity: Vec3) -> Simulation {
    let mut s = OneMaterial {
        young: Y,
        poisson: NU,
        density: RHO,
        coeffs: coeffs(0.3, mu_s, mu_r, 0.0),
        gravity,
        radius: R,
        dt_fraction: 0.2,
    }
    .simulation(true);
    // Start at the static Hertz overlap delta = (m g / (4/3 Y* sqrt R))^(2/3).
    let mass = 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) * RHO;
    let ys = Y / (2.0 * (1.0 - NU * NU));
    let d = (mass * gravity.norm() * (-gravity.z / gravity.norm()) / (4.0 / 3.0 * ys * R.sqrt()))
        .powf(2.0 / 3.0);
    s.add_particle(
        Vec3::new(0.0, 0.0, R - d),
        Vec3::zeros(),
        Vec3::zeros(),
        R,
        0,
    )
    .unwrap();
    s
}

#[test]
fn sliding_sphere_reaches_five_sevenths_after_predicted_distance() {
    let (v0, mu) = (0.1, 0.3);
    let mut s = sim(mu, 0.0, Vec3::new(0.0, 0.0, -G));
    s.step(2000).unwrap(); // let the normal contact settle
    let x0 = s.positions()[0].x;
    s.set_velocity(0, Vec3::new(v0, 0.0, 0.0), Vec3::zeros());
    let mut s_end = None;
    for _ in 0..100_000 {
        s.step(1).unwrap();
        let v = s.velocities()[0].x;
        let w = s.angular_velocities()[0].y;
        // contact-point slip velocity v - w R (w about +y rolls towards +x)
        if v - w * R <= 0.0 {
            s_end = Some(s.positions()[0].x - x0);
            break;
        }
    }
    let s_end = s_end.expect("slip never ended");
    let s_th = 12.0 * v0 * v0 / (49.0 * mu * G);
    assert!(
        (s_end - s_th).abs() / s_th < 0.02,
        "slip distance {s_end} vs {s_th}"
    );
    s.step(5000).unwrap();
    let v = s.velocities()[0].x;
    assert!(
        (v - 5.0 / 7.0 * v0).abs() / (5.0 / 7.0 * v0) < 0.01,
        "rolling speed {v}"
    );
}

fn incline(theta: f64, mu_r: f64, steps: u64) -> (f64, f64) {
    let g = Vec3::new(G * theta.sin(), 0.0, -G * theta.cos());
    let mut s = sim(1.0, mu_r, g);
    s.step(steps).unwrap();
    (s.positions()[0].x, s.time())
}

#[test]
fn rolling_resistance_holds_below_threshold_and_rolls_above() {
    let mu_r = 0.1;
    // below: tan(theta) = 0.08 < mu_r
    let (x, _) = incline(0.08f64.atan(), mu_r, 30_000);
    assert!(x.abs() < 0.01 * R, "moved {x} m below the threshold");
    // above: tan(theta) = 0.15
    let th = 0.15f64.atan();
    let (x, t) = incline(th, mu_r, 30_000);
    let a = 5.0 / 7.0 * G * (th.sin() - mu_r * th.cos());
    let x_th = 0.5 * a * t * t;
    assert!(
        (x - x_th).abs() / x_th < 0.03,
        "rolled {x} m, expected {x_th} m"
    );
}
