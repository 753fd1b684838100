//! Rolling resistance: EPSD2 elastic–plastic spring without dashpot
//! (LIGGGHTS `rolling_friction epsd2`), or absent.
//!
//!     k_r = k_t R*^2,  M^r = M^r + k_r w_r dt (twist along n removed),
//!     |M^r| <= mu_r R* |F^n|;  torque -M^r on i, +M^r on j.

// The laws take their inputs as scalars so the absent parts inline to nothing.
#![allow(clippy::too_many_arguments)]

use crate::dem::particles::Vec3;

pub trait Rolling: Copy + Send + Sync + 'static {
    const ACTIVE: bool;
    /// Update the rolling moment history `mr` and return it (the torque on i
    /// is minus the result).
    fn moment(
        mr: &mut Vec3,
        wrel: &Vec3,
        en: &Vec3,
        kt: f64,
        reff: f64,
        mu_r: f64,
        fn_abs: f64,
        dt: f64,
    ) -> Vec3;
}

#[derive(Clone, Copy, Debug, Default)]
pub struct NoRolling;

impl Rolling for NoRolling {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn moment(_: &mut Vec3, _: &Vec3, _: &Vec3, _: f64, _: f64, _: f64, _: f64, _: f64) -> Vec3 {
        Vec3::zeros()
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Epsd2;

impl Rolling for Epsd2 {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn moment(
        mr: &mut Vec3,
        wrel: &Vec3,
        en: &Vec3,
        kt: f64,
        reff: f64,
        mu_r: f64,
        fn_abs: f64,
        dt: f64,
    ) -> Vec3 {
        let wr = wrel - en * wrel.dot(en);
        let kr = kt * reff * reff;
        let mut m = *mr + wr * (kr * dt);
        let mn = m.dot(en);
        m -= en * mn;
        let mmax = mu_r * reff * fn_abs;
        let msq = m.norm_squared();
        if msq > mmax * mmax {
            m *= mmax / msq.sqrt();
        }
        *mr = m;
        m
    }
}
