//! The contact model, composed from independent parts as LIGGGHTS composes
//! its pair styles: [`Law`]`<Normal, Tangential, Rolling, Cohesion>` with
//! normal (Hertz with damping), tangential (Mindlin history + Coulomb, or
//! absent), rolling (EPSD2, or absent) and cohesion (SJKR, or absent). The
//! parts are type parameters, so an absent part is a zero-sized type whose
//! code vanishes. Each part reads what it needs of one contact from
//! [`ContactGeom`], [`Coefs`] and, once the normal force is known,
//! [`Loaded`]. The law is also generic over its numbers (lanes.rs): one
//! contact in `f64`, or two at once in the lanes of an [`F2`], with the
//! same bits.

pub mod cohesion;
pub mod lanes;
pub mod normal;
pub mod rolling;
pub mod tangential;

use crate::dem::material::PairProps;
use crate::dem::particles::Vec3;
pub use cohesion::{Cohesion, NoCohesion, Sjkr};
pub use lanes::{F2, Real, V3};
pub use normal::{Hertz, Normal};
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

/// The law's coefficients of a pair of materials (from [`PairProps`]), in
/// lanes.
#[derive(Clone, Copy, Debug)]
pub struct Coefs<S> {
    pub kn_coef: S,
    pub sn_coef: S,
    pub st_coef: S,
    pub damp: S,
    pub t_over_n: S,
    pub mu_s: S,
    pub mu_r: S,
    /// Cohesion energy density (J/m³).
    pub cohesion: S,
}

impl<S: Real> Coefs<S> {
    /// Lane `l` holds the coefficients of `f(l)`.
    #[inline(always)]
    pub fn gather<'a>(f: impl Fn(usize) -> &'a PairProps) -> Self {
        Coefs {
            kn_coef: S::gather(|l| f(l).kn_coef),
            sn_coef: S::gather(|l| f(l).sn_coef),
            st_coef: S::gather(|l| f(l).st_coef),
            damp: S::gather(|l| f(l).damp),
            t_over_n: S::gather(|l| f(l).t_over_n),
            mu_s: S::gather(|l| f(l).mu_s),
            mu_r: S::gather(|l| f(l).mu_r),
            cohesion: S::gather(|l| f(l).cohesion),
        }
    }
}

/// The history of one contact (or of one per lane) while the law runs.
#[derive(Clone, Copy, Debug)]
pub struct Springs<S> {
    pub xi: V3<S>,
    pub mr: V3<S>,
}

impl<S: Real> Springs<S> {
    #[inline(always)]
    pub fn gather(f: impl Fn(usize) -> ContactHistory) -> Self {
        Springs {
            xi: V3::gather(|l| f(l).xi),
            mr: V3::gather(|l| f(l).mr),
        }
    }
    #[inline(always)]
    pub fn lane(&self, l: usize) -> ContactHistory {
        ContactHistory {
            xi: self.xi.lane(l),
            mr: self.mr.lane(l),
        }
    }
}

/// Geometry and kinematics of one contact, i against j (j may be a wall:
/// then `wj` = 0 and `crj` = 0 and `vr` = v_i).
#[derive(Clone, Copy, Debug)]
pub struct ContactGeom<S> {
    /// Unit normal from j to i.
    pub en: V3<S>,
    /// Overlap (> 0).
    pub delta: S,
    pub reff: S,
    pub meff: S,
    /// v_i - v_j at mid-step (drives the spring histories).
    pub vr: V3<S>,
    pub wi: V3<S>,
    pub wj: V3<S>,
    /// The same predicted at the end of the step (drives the normal dashpot).
    pub vr_p: V3<S>,
    /// Levers R - delta/2.
    pub cri: S,
    pub crj: S,
    /// The area cohesion acts on (0 when the law has no cohesion).
    pub area: S,
}

/// What the tangential and rolling parts read of a contact once its normal
/// force is known.
#[derive(Clone, Copy, Debug)]
pub struct Loaded<S> {
    /// Unit normal from j to i.
    pub en: V3<S>,
    /// |F^n|, the Coulomb limits' load.
    pub fn_abs: S,
    /// Tangential stiffness 8 G* sqrt(R* delta).
    pub kt: S,
    /// Tangential damping coefficient.
    pub gt: S,
    pub reff: S,
    /// Step of the spring histories.
    pub dt: S,
}

/// Force on i and torques on i and j.
#[derive(Clone, Copy, Debug)]
pub struct ContactOut<S> {
    pub f: V3<S>,
    pub ti: V3<S>,
    pub tj: V3<S>,
}

impl<S: Real> ContactOut<S> {
    /// Lane `l`'s force on i and torques on i and j.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> (Vec3, Vec3, Vec3) {
        (self.f.lane(l), self.ti.lane(l), self.tj.lane(l))
    }
}

/// The contact law composed of its parts (zero-sized: the composition is
/// the type).
pub struct Law<N, T, R, C>(std::marker::PhantomData<Parts<N, T, R, C>>);

/// The parts as a marker (Send and Sync whatever they are).
type Parts<N, T, R, C> = fn() -> (N, T, R, C);

/// The law of the scene's model: Hertz normal force with the parts present.
pub type HertzLaw<T, R, C> = Law<Hertz, T, R, C>;

impl<N: Normal, T: Tangential, R: Rolling, C: Cohesion> Law<N, T, R, C> {
    /// Force on i and torques on i and j of one contact (or one per lane),
    /// its spring histories advanced by `dt`.
    #[inline(always)]
    pub fn force<S: Real>(
        g: &ContactGeom<S>,
        pp: &Coefs<S>,
        hist: &mut Springs<S>,
        dt: S,
    ) -> ContactOut<S> {
        let en = g.en;
        let sqrt_rd = (g.reff * g.delta).sqrt();
        let n = N::force(pp, sqrt_rd, g.delta, g.vr_p.dot(&en), g.meff);
        let fcoh = C::force(pp.cohesion, g.area);
        let mut out = ContactOut {
            f: en * (n.fn_ - fcoh),
            ti: V3::zeros(),
            tj: V3::zeros(),
        };
        let loaded = Loaded {
            en,
            fn_abs: n.fn_.abs(),
            kt: pp.st_coef * sqrt_rd,
            gt: n.gn * pp.t_over_n,
            reff: g.reff,
            dt,
        };
        if T::ACTIVE {
            let wr = g.wi * g.cri + g.wj * g.crj;
            let vt = g.vr - en * g.vr.dot(&en) + en.cross(&wr);
            let ft = T::force(&mut hist.xi, &vt, &loaded, pp.mu_s);
            out.f += ft;
            let ec = en.cross(&ft);
            out.ti = -ec * g.cri;
            out.tj = -ec * g.crj;
        }
        if R::ACTIVE {
            let wrel = g.wi - g.wj;
            let m = R::moment(&mut hist.mr, &wrel, &loaded, pp.mu_r);
            out.ti -= m;
            out.tj += m;
        }
        out
    }
}
