//! The contact coefficients in force, with cohesion stated at a reference
//! stiffness carried over to the scene's.
//!
//! A scene is softened (a lower Young's modulus) to lengthen the stable
//! step. For a cohesive powder that changes the forces, not only the
//! overlaps: SJKR's attraction grows with the contact area, and softer
//! grains press deeper. With the Hertz normal force and the SJKR area
//! written to first order in the overlap δ (A = π κ R* δ, κ = 2 for two
//! spheres and for a sphere on a plane), a quasi-static contact under a
//! compressive load F satisfies
//!
//! ```text
//! (4/3) E* sqrt(R*) δ^(3/2) − c π κ R* δ = F.
//! ```
//!
//! Replace E* by s E* and c by s^(2/3) c: δ' = s^(−2/3) δ solves the same
//! equation, and the cohesive force c' π κ R* δ' equals c π κ R* δ. So with
//! the cohesion energy density scaled by (E*_scene / E*_reference)^(2/3),
//! every quasi-static force of the softened scene (the pull-off force, the
//! net force at any load) is the stiff grains', and the overlaps grow by
//! s^(−2/3), as a non-cohesive Hertz contact's do. Unscaled, the cohesive
//! force at a given load grows by s^(−2/3) (2.9× for grains 5× softer) and
//! the unloaded contact's overlap by s^(−2) (25×): the fast 5 g scene's
//! cohesive runs failed on that overlap. Collisions (duration, damping) are
//! softened as they are without cohesion.
//!
//! E* is the pair's: for the powder against steel or glass the wall's
//! stiffness enters, so each pair gets its own factor. Both simulators of
//! the scene (repose's solver and the LIGGGHTS template) take the
//! coefficients from [`SceneSettings::contact_pairs`].

use crate::scene::settings::{PairSettings, SceneSettings};

/// The contact pairs of the scene, in material order.
pub const PAIR_NAMES: [&str; 4] = [
    "particle_particle",
    "particle_funnel",
    "particle_floor",
    "particle_wall",
];

/// Effective modulus E* of two materials, each (Young's modulus, Poisson's
/// ratio).
fn effective_modulus(a: (f64, f64), b: (f64, f64)) -> f64 {
    1.0 / ((1.0 - a.1 * a.1) / a.0 + (1.0 - b.1 * b.1) / b.0)
}

impl SceneSettings {
    /// The factor the powder's cohesion against a wall material (Young's
    /// modulus, Poisson's ratio), or against itself (`None`), is multiplied
    /// by: (E* / E*_reference)^(2/3) when
    /// `powder.cohesion_reference_young_pa` is set, else 1.
    pub fn cohesion_scale(&self, wall: Option<(f64, f64)>) -> f64 {
        let p = &self.powder;
        let Some(y_ref) = p.cohesion_reference_young_pa else {
            return 1.0;
        };
        let (scene, reference) = ((p.young_pa, p.poisson), (y_ref, p.poisson));
        let ratio = effective_modulus(scene, wall.unwrap_or(scene))
            / effective_modulus(reference, wall.unwrap_or(reference));
        ratio.powf(2.0 / 3.0)
    }

    /// The coefficients in force for the pairs of [`PAIR_NAMES`]: the floor's
    /// frictions resolved, each cohesion scaled by [`Self::cohesion_scale`].
    pub fn contact_pairs(&self) -> [PairSettings; 4] {
        let funnel = Some((self.funnel.young_pa, self.funnel.poisson));
        let container = Some((self.container.young_pa, self.container.poisson));
        let stated = [
            (self.particle_particle.clone(), None),
            (self.particle_funnel.clone(), funnel),
            (
                self.particle_floor.resolve(&self.particle_particle),
                container,
            ),
            (self.particle_wall.clone(), container),
        ];
        stated.map(|(mut pair, other)| {
            if pair.cohesion_j_per_m3 > 0.0 {
                pair.cohesion_j_per_m3 *= self.cohesion_scale(other);
            }
            pair
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::contact::cohesion::pair_area;

    /// The normal force (Hertz, at rest) less SJKR's attraction, two equal
    /// spheres of radius r at overlap δ, with the lens area written exactly.
    fn net_force(young: f64, poisson: f64, c: f64, r: f64, delta: f64) -> (f64, f64) {
        let e_star = effective_modulus((young, poisson), (young, poisson));
        let r_star = r / 2.0;
        let hertz = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
        let cohesion = c * pair_area(2.0 * r - delta, r, r);
        (hertz - cohesion, cohesion)
    }

    /// The overlap at which the net force balances a compressive load
    /// (bisection past the attraction's well), and the cohesive force there.
    fn equilibrium(young: f64, poisson: f64, c: f64, r: f64, load: f64) -> (f64, f64) {
        let (mut lo, mut hi) = (1e-15 * r, 0.5 * r);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if net_force(young, poisson, c, r, mid).0 < load {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let d = 0.5 * (lo + hi);
        (d, net_force(young, poisson, c, r, d).1)
    }

    #[test]
    fn scaled_cohesion_keeps_the_stiff_grains_forces_at_every_load() {
        // InhaLac's published grains (Y 25.7 MPa, 694 µm, C 70 kJ/m³) and the
        // fast scene's 5x softer ones, loaded from nothing to 100 weights.
        let (y_ref, nu, r, c): (f64, f64, f64, f64) = (2.57e7, 0.3, 0.347e-3, 7.0e4);
        let weight = 1539.5 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * 9.81;
        let mut soft = SceneSettings::default();
        soft.powder.young_pa = y_ref / 5.0;
        soft.powder.poisson = nu;
        soft.powder.cohesion_reference_young_pa = Some(y_ref);
        let scale = soft.cohesion_scale(None);
        assert!((scale - 0.2f64.powf(2.0 / 3.0)).abs() < 1e-12, "{scale}");
        for load in [0.0, 0.1, 1.0, 10.0, 100.0].map(|k| k * weight) {
            let (d_stiff, f_stiff) = equilibrium(y_ref, nu, c, r, load);
            let (d_soft, f_soft) = equilibrium(y_ref / 5.0, nu, c * scale, r, load);
            // The cohesive force is the stiff grains' (exact to first order
            // in δ/R; the lens area's δ² term is what is left) ...
            let rel = (f_soft / f_stiff - 1.0).abs();
            assert!(
                rel < 2.0 * d_soft / r,
                "load {load:e}: {f_soft:e} vs {f_stiff:e}"
            );
            // ... and the overlap grows by 5^(2/3), as without cohesion.
            let grow = d_soft / d_stiff;
            assert!(
                (grow / 5f64.powf(2.0 / 3.0) - 1.0).abs() < 2.0 * d_soft / r,
                "{grow}"
            );
            // Unscaled, the softened grains stick harder: 2.9x at a load
            // well above the attraction, far more near none.
            let (_, f_unscaled) = equilibrium(y_ref / 5.0, nu, c, r, load);
            assert!(f_unscaled > 2.5 * f_stiff, "{f_unscaled:e} vs {f_stiff:e}");
        }
    }

    #[test]
    fn each_pair_is_scaled_by_its_own_modulus_and_unset_means_as_written() {
        let mut s = SceneSettings::default();
        s.particle_particle.cohesion_j_per_m3 = 5e4;
        s.particle_funnel.cohesion_j_per_m3 = 1e3;
        s.particle_floor.cohesion_j_per_m3 = 2e3;
        assert_eq!(s.contact_pairs()[0].cohesion_j_per_m3, 5e4);
        assert_eq!(s.contact_pairs()[2].cohesion_j_per_m3, 2e3);
        s.powder.cohesion_reference_young_pa = Some(s.powder.young_pa * 5.0);
        let pairs = s.contact_pairs();
        let pp = 0.2f64.powf(2.0 / 3.0);
        assert!((pairs[0].cohesion_j_per_m3 / 5e4 - pp).abs() < 1e-12);
        // Against steel the powder's compliance is nearly all of E*: close
        // to the particle–particle factor, and not equal to it.
        let pf = pairs[1].cohesion_j_per_m3 / 1e3;
        assert!(pf > pp && (pf - pp) < 1e-3, "{pf} vs {pp}");
        // A pair without cohesion stays at zero; frictions are untouched.
        assert_eq!(pairs[3].cohesion_j_per_m3, 0.0);
        assert_eq!(
            pairs[2].sliding_friction,
            s.particle_particle.sliding_friction
        );
    }

    #[test]
    fn the_reference_is_a_validated_positive_modulus() {
        let mut s = SceneSettings::default();
        s.powder.cohesion_reference_young_pa = Some(-1.0);
        let e = s.validate().unwrap_err();
        assert!(
            e.contains("scene.powder.cohesion_reference_young_pa"),
            "{e}"
        );
        let s =
            SceneSettings::from_toml_table_str("[powder]\ncohesion_reference_young_pa = 2.57e7\n")
                .unwrap();
        assert_eq!(s.powder.cohesion_reference_young_pa, Some(2.57e7));
    }
}
