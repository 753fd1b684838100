//! Cohesion: simplified JKR (LIGGGHTS `cohesion sjkr`), or absent.
//!
//! ```text
//! F_coh = C a (attractive, along -n on i)
//! a = pi/4 (Ri+Rj-l)(l+Ri-Rj)(l-Ri+Rj)(l+Ri+Rj) / l^2   (two spheres)
//! a = pi (R^2 - h^2)                                    (sphere–wall)
//! ```

use super::lanes::Real;

/// The cohesive part of the law: its force from the pair's cohesion
/// energy density and the contact's area (the geometry's: [`pair_area`],
/// [`wall_area`], computed only when the part is active).
pub trait Cohesion: Copy + Send + Sync + 'static {
    const ACTIVE: bool;
    /// Magnitude of the attraction, along -n on i.
    fn force<S: Real>(c: S, area: S) -> S;
}

#[derive(Clone, Copy, Debug, Default)]
pub struct NoCohesion;

impl Cohesion for NoCohesion {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force<S: Real>(_: S, _: S) -> S {
        S::splat(0.0)
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Sjkr;

/// Area of the circle in which two spheres at distance `l` intersect.
#[inline(always)]
pub fn pair_area<S: Real>(l: S, ri: S, rj: S) -> S {
    S::splat(std::f64::consts::FRAC_PI_4)
        * ((ri + rj - l) * (l + ri - rj) * (l - ri + rj) * (l + ri + rj))
        / (l * l)
}

/// Area of the circle in which a sphere cuts a plane at distance `h`.
#[inline(always)]
pub fn wall_area(r: f64, h: f64) -> f64 {
    std::f64::consts::PI * (r * r - h * h)
}

impl Cohesion for Sjkr {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn force<S: Real>(c: S, area: S) -> S {
        c * area
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_area_is_the_lens_circle() {
        // Equal spheres R at distance l: the intersection circle has radius
        // sqrt(R^2 - (l/2)^2) (Pythagoras), area pi (R^2 - l^2/4).
        let (r, l) = (1.0e-3, 1.9e-3);
        let expect = std::f64::consts::PI * (r * r - l * l / 4.0);
        assert!((pair_area(l, r, r) - expect).abs() < 1e-12 * expect.abs().max(1e-12));
        // Unequal: circle radius a with a^2 = Ri^2 - x^2, x = (l^2+Ri^2-Rj^2)/(2l).
        let (ri, rj, l) = (1.0e-3, 0.5e-3, 1.4e-3);
        let x = (l * l + ri * ri - rj * rj) / (2.0 * l);
        let expect = std::f64::consts::PI * (ri * ri - x * x);
        assert!((pair_area(l, ri, rj) - expect).abs() < 1e-9 * expect);
    }
}
