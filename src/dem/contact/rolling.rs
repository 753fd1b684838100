//! Rolling resistance: EPSD2 elastic–plastic spring without dashpot
//! (LIGGGHTS `rolling_friction epsd2`), or absent.
//!
//! ```text
//! k_r = k_t R*^2,  M^r = M^r + k_r w_r dt (twist along n removed),
//! |M^r| <= mu_r R* |F^n|;  torque -M^r on i, +M^r on j.
//! ```

use super::Loaded;
use super::lanes::{Real, V3};

pub trait Rolling: Copy + Send + Sync + 'static {
    const ACTIVE: bool;
    /// Update the rolling moment history `mr` and return it (the torque on i
    /// is minus the result).
    fn moment<S: Real>(mr: &mut V3<S>, wrel: &V3<S>, c: &Loaded<S>, mu_r: S) -> V3<S>;
}

#[derive(Clone, Copy, Debug, Default)]
pub struct NoRolling;

impl Rolling for NoRolling {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn moment<S: Real>(_: &mut V3<S>, _: &V3<S>, _: &Loaded<S>, _: S) -> V3<S> {
        V3::zeros()
    }
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Epsd2;

impl Rolling for Epsd2 {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn moment<S: Real>(mr: &mut V3<S>, wrel: &V3<S>, c: &Loaded<S>, mu_r: S) -> V3<S> {
        let (en, kt, reff, fn_abs, dt) = (&c.en, c.kt, c.reff, c.fn_abs, c.dt);
        let wr = *wrel - *en * wrel.dot(en);
        let kr = kt * reff * reff;
        let mut m = *mr + wr * (kr * dt);
        let mn = m.dot(en);
        m -= *en * mn;
        let mmax = mu_r * reff * fn_abs;
        let msq = m.norm_squared();
        let over = msq.gt(mmax * mmax);
        if S::any(over) {
            m = V3::select(over, m * (mmax / msq.sqrt()), m);
        }
        *mr = m;
        m
    }
}
