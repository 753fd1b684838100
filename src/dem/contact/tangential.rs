//! Tangential force: Mindlin spring with history and a Coulomb limit
//! (LIGGGHTS `tangential history`), or absent.
//!
//! ```text
//! xi = xi + v_t dt, projected onto the tangent plane
//! F^t = -k_t xi - g_t v_t; if k_t |xi| > mu_s |F^n|: F^t scaled to
//! mu_s |F^n|, xi = -F^t / k_t, no damping in that step.
//! ```

use super::Loaded;
use super::lanes::{Real, V3};

pub trait Tangential: Copy + Send + Sync + 'static {
    /// Whether the model exists (false: no tangential force, history unused).
    const ACTIVE: bool;
    /// Update `xi` with the mid-step velocity `vt` and return F^t on i,
    /// damped with the same velocity (see `first_half` in step/integrate.rs on why not the
    /// predicted one).
    fn force<S: Real>(xi: &mut V3<S>, vt: &V3<S>, c: &Loaded<S>, mu: S) -> V3<S>;
}

/// No tangential force (all sliding frictions zero).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoFriction;

impl Tangential for NoFriction {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force<S: Real>(_: &mut V3<S>, _: &V3<S>, _: &Loaded<S>, _: S) -> V3<S> {
        V3::zeros()
    }
}

/// Mindlin spring with history and Coulomb limit.
#[derive(Clone, Copy, Debug, Default)]
pub struct Mindlin;

impl Tangential for Mindlin {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn force<S: Real>(xi: &mut V3<S>, vt: &V3<S>, c: &Loaded<S>, mu: S) -> V3<S> {
        let (en, kt, gt) = (&c.en, c.kt, c.gt);
        let mut s = *xi + *vt * c.dt;
        let rsht = s.dot(en);
        s -= *en * rsht;
        let ft = -s * kt;
        let ft_sq = ft.norm_squared();
        let fmax = mu * c.fn_abs;
        let damped = ft - *vt * gt;
        // Sliding: F^t scaled onto the cone, the spring stretched to match,
        // no damping. (ft_sq > fmax^2 >= 0 there, so the root is not 0; a
        // lane that does not slide may divide by 0, and `select` drops it.)
        let slide = ft_sq.gt(fmax * fmax);
        if !S::any(slide) {
            *xi = s;
            return damped;
        }
        let limited = ft * (fmax / ft_sq.sqrt());
        *xi = V3::select(slide, -limited / kt, s);
        V3::select(slide, limited, damped)
    }
}
