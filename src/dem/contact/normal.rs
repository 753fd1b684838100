//! Normal force: Hertz spring with viscoelastic damping (LIGGGHTS `hertz`).
//!
//! ```text
//! S_n = 2 Y* sqrt(R* delta),  k_n = 4/3 Y* sqrt(R* delta)
//! g_n = -2 sqrt(5/6) beta sqrt(S_n m*)
//! F^n = k_n delta - g_n v_n      (scalar along n, j -> i)
//! ```

use super::Coefs;
use super::lanes::Real;

/// Result of the normal law: the scalar normal force and the damping
/// coefficient (the tangential damping reuses sqrt(S_n m*)).
#[derive(Clone, Copy, Debug)]
pub struct NormalOut<S> {
    pub fn_: S,
    /// sqrt(S_n m*) * damp = g_n.
    pub gn: S,
}

/// The normal part of the law: always present (a contact is one because
/// the grains overlap).
pub trait Normal: Copy + Send + Sync + 'static {
    /// `sqrt_rd` = sqrt(R* delta); `vn` = (v_i - v_j) . n (negative
    /// approaching).
    fn force<S: Real>(pp: &Coefs<S>, sqrt_rd: S, delta: S, vn: S, meff: S) -> NormalOut<S>;
}

/// Hertz spring with viscoelastic damping.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hertz;

impl Normal for Hertz {
    #[inline(always)]
    fn force<S: Real>(pp: &Coefs<S>, sqrt_rd: S, delta: S, vn: S, meff: S) -> NormalOut<S> {
        let kn = pp.kn_coef * sqrt_rd;
        let sn = pp.sn_coef * sqrt_rd;
        let gn = pp.damp * (sn * meff).sqrt();
        NormalOut {
            fn_: kn * delta - gn * vn,
            gn,
        }
    }
}
