//! Tangential force: Mindlin spring with history and a Coulomb limit
//! (LIGGGHTS `tangential history`), or absent.
//!
//! ```text
//! xi = xi + v_t dt, projected onto the tangent plane
//! F^t = -k_t xi - g_t v_t; if k_t |xi| > mu_s |F^n|: F^t scaled to
//! mu_s |F^n|, xi = -F^t / k_t, no damping in that step.
//! ```

// The laws take their inputs as scalars so the absent parts inline to nothing.
#![allow(clippy::too_many_arguments)]

use crate::dem::particles::Vec3;

pub trait Tangential: Copy + Send + Sync + 'static {
    /// Whether the model exists (false: no tangential force, history unused).
    const ACTIVE: bool;
    /// Update `xi` with the mid-step velocity `vt` and return F^t on i,
    /// damped with the same velocity (see `first_half` in step.rs on why not the
    /// predicted one).
    fn force(
        xi: &mut Vec3,
        vt: &Vec3,
        en: &Vec3,
        kt: f64,
        gt: f64,
        mu: f64,
        fn_abs: f64,
        dt: f64,
    ) -> Vec3;
}

/// No tangential force (all sliding frictions zero).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoFriction;

impl Tangential for NoFriction {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force(_: &mut Vec3, _: &Vec3, _: &Vec3, _: f64, _: f64, _: f64, _: f64, _: f64) -> Vec3 {
        Vec3::zeros()
    }
}

/// Mindlin spring with history and Coulomb limit.
#[derive(Clone, Copy, Debug, Default)]
pub struct Mindlin;

impl Tangential for Mindlin {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn force(
        xi: &mut Vec3,
        vt: &Vec3,
        en: &Vec3,
        kt: f64,
        gt: f64,
        mu: f64,
        fn_abs: f64,
        dt: f64,
    ) -> Vec3 {
        let mut s = *xi + vt * dt;
        let rsht = s.dot(en);
        s -= en * rsht;
        let mut ft = -s * kt;
        let ft_sq = ft.norm_squared();
        let fmax = mu * fn_abs;
        if ft_sq > fmax * fmax {
            if ft_sq > 0.0 {
                ft *= fmax / ft_sq.sqrt();
                s = -ft / kt;
            } else {
                ft = Vec3::zeros();
            }
        } else {
            ft -= vt * gt;
        }
        *xi = s;
        ft
    }
}
