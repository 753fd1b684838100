//! SJKR: the cohesive force equals C times the intersection area, for set
//! overlaps particle–particle (area of the lens circle,
//! pi/4 (2R-l)(l)(l)(2R+l)/l^2 for equal spheres = pi (R^2 - l^2/4)) and
//! particle–wall (pi (R^2 - h^2)); checked as the difference of the normal
//! force with and without cohesion, at rest, without gravity.

use crate::common::{OneMaterial, coeffs, with_floor};
use repose::dem::*;

const R: f64 = 0.0007;

fn world(cohesion: f64) -> Simulation {
    let mut cfg = OneMaterial::powder(R, coeffs(0.5, 0.5, 0.4, cohesion)).config();
    // A fixed step: the checks are static.
    cfg.dt = 1e-6;
    with_floor(Simulation::new(cfg).unwrap())
}

#[test]
fn sjkr_force_is_c_times_area_pp_and_pw() {
    let c = 50_000.0;
    for frac in [0.001, 0.01, 0.05] {
        let d = frac * R;
        // pair, far above the wall
        let mut fz = [0.0; 2];
        for (k, coh) in [0.0, c].into_iter().enumerate() {
            let mut s = world(coh);
            s.add_particle(
                Vec3::new(0.0, 0.0, 0.01),
                Vec3::zeros(),
                Vec3::zeros(),
                R,
                0,
            )
            .unwrap();
            s.add_particle(
                Vec3::new(0.0, 0.0, 0.01 + 2.0 * R - d),
                Vec3::zeros(),
                Vec3::zeros(),
                R,
                0,
            )
            .unwrap();
            s.step(0).unwrap();
            let i = s.ids().iter().position(|&id| id == 1).unwrap();
            fz[k] = s.forces()[i].z;
        }
        let l = 2.0 * R - d;
        let area = std::f64::consts::PI * (R * R - l * l / 4.0);
        let got = fz[0] - fz[1];
        assert!(
            (got - c * area).abs() < 1e-9 * c * area,
            "pp d/R {frac}: {got} vs {}",
            c * area
        );
        // wall
        for (k, coh) in [0.0, c].into_iter().enumerate() {
            let mut s = world(coh);
            s.add_particle(
                Vec3::new(0.0, 0.0, R - d),
                Vec3::zeros(),
                Vec3::zeros(),
                R,
                0,
            )
            .unwrap();
            s.step(0).unwrap();
            fz[k] = s.forces()[0].z;
        }
        let h = R - d;
        let area = std::f64::consts::PI * (R * R - h * h);
        let got = fz[0] - fz[1];
        assert!(
            (got - c * area).abs() < 1e-9 * c * area,
            "pw d/R {frac}: {got} vs {}",
            c * area
        );
    }
}
