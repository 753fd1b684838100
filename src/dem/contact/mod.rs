//! The contact model, composed from independent parts: normal (Hertz with
//! damping), tangential (Mindlin history + Coulomb, or absent), rolling
//! (EPSD2, or absent) and cohesion (SJKR, or absent). The parts are type
//! parameters, so an absent part is a zero-sized type whose code vanishes.

pub mod cohesion;
pub mod normal;
pub mod rolling;
pub mod tangential;

use crate::dem::material::PairProps;
use crate::dem::particles::Vec3;
pub use cohesion::{Cohesion, NoCohesion, Sjkr};
pub use rolling::{Epsd2, NoRolling, Rolling};
pub use tangential::{Mindlin, NoFriction, Tangential};

/// History of one contact: tangential spring displacement and rolling moment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactHistory {
    pub xi: Vec3,
    pub mr: Vec3,
}

impl ContactHistory {
    /// The same history seen from the other particle of the pair.
    #[inline]
    pub fn flipped(self) -> Self {
        Self {
            xi: -self.xi,
            mr: -self.mr,
        }
    }
}

/// Geometry and kinematics of one contact, i against j (j may be a wall:
/// then `wj` = 0 and `crj` = 0 and `vr` = v_i).
#[derive(Clone, Copy, Debug)]
pub struct ContactGeom {
    /// Unit normal from j to i.
    pub en: Vec3,
    /// Overlap (> 0).
    pub delta: f64,
    pub reff: f64,
    pub meff: f64,
    /// v_i - v_j at mid-step (drives the spring histories).
    pub vr: Vec3,
    pub wi: Vec3,
    pub wj: Vec3,
    /// The same predicted at the end of the step (drives the normal dashpot).
    pub vr_p: Vec3,
    /// Levers R - delta/2.
    pub cri: f64,
    pub crj: f64,
}

/// Force on i and torques on i and j.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOut {
    pub f: Vec3,
    pub ti: Vec3,
    pub tj: Vec3,
}

/// The composed law. `fcoh` is the cohesive force magnitude (0 when absent).
#[inline(always)]
pub fn contact_force<T: Tangential, R: Rolling>(
    g: &ContactGeom,
    pp: &PairProps,
    hist: &mut ContactHistory,
    fcoh: f64,
    dt: f64,
) -> ContactOut {
    let en = g.en;
    let sqrt_rd = (g.reff * g.delta).sqrt();
    let vn_p = g.vr_p.dot(&en);
    let n = normal::hertz(pp, sqrt_rd, g.delta, vn_p, g.meff);
    let fn_abs = n.fn_.abs();
    let mut out = ContactOut {
        f: en * (n.fn_ - fcoh),
        ti: Vec3::zeros(),
        tj: Vec3::zeros(),
    };
    let kt = pp.st_coef * sqrt_rd;
    if T::ACTIVE {
        let wr = g.wi * g.cri + g.wj * g.crj;
        let vt = g.vr - en * g.vr.dot(&en) + en.cross(&wr);
        let gt = n.gn * pp.t_over_n;
        let ft = T::force(&mut hist.xi, &vt, &en, kt, gt, pp.mu_s, fn_abs, dt);
        out.f += ft;
        let ec = en.cross(&ft);
        out.ti = -ec * g.cri;
        out.tj = -ec * g.crj;
    }
    if R::ACTIVE {
        let wrel = g.wi - g.wj;
        let m = R::moment(&mut hist.mr, &wrel, &en, kt, g.reff, pp.mu_r, fn_abs, dt);
        out.ti -= m;
        out.tj += m;
    }
    out
}
