//! A block's particle pass after its forces: gravity, the second half
//! kick, the next step's first half kick and drift (velocity Verlet, the
//! first half fused into the step before), and the energy for the guard.

use super::views::Kin;
use super::{Energy, PassOut, Step, Worst};
use crate::dem::particles::Vec3;
use std::ops::Range;

impl<T, R, C> Step<T, R, C> {
    /// Gravity, the second half kick (KICK), the next step's first half
    /// kick and drift (FUSE) and the energy (ENERGY) of particles `rg`,
    /// read from `rd` and written to `wr`. The variants are separate loops
    /// so the common one (fused, no energy) carries nothing else.
    ///
    /// # Safety
    /// As for `pass`.
    #[inline(always)]
    pub(super) unsafe fn integrate<const KICK: bool, const FUSE: bool, const ENERGY: bool>(
        &self,
        rg: Range<usize>,
        rd: &Kin,
        wr: &Kin,
    ) -> PassOut {
        let a = &self.a;
        let (dt, dtf, g) = (self.dt, 0.5 * self.dt, self.gravity);
        let gnorm = g.norm();
        let half_skin2 = self.half_skin2;
        let mut en = Energy::default();
        let (mut need, mut bad) = (false, false);
        let mut drift_v2: f64 = 0.0;
        unsafe {
            for i in rg {
                let (mut xi, mut vi) = (rd.x.get(i), rd.v.get(i));
                let (mut wi, mut vpi) = (rd.w.get(i), rd.vp.get(i));
                let mi = a.m.get(i);
                let f = a.f.get(i) + g * mi;
                // A fused step's sums are dead: the next step's PAIR zeroes
                // them before anything reads them. The batch's last step
                // keeps them (the torque is there already) for the next
                // batch's first half kick.
                if !FUSE {
                    *a.f.at(i) = f;
                }
                if KICK {
                    let t = a.t.get(i);
                    let dv = f * (dtf * a.inv_m.get(i));
                    let dw = t * (dtf * a.inv_i.get(i));
                    vi += dv;
                    wi += dw;
                    if ENERGY {
                        let kt = 0.5 * mi * vi.norm_squared();
                        let kin = kt + 0.5 / a.inv_i.get(i) * wi.norm_squared();
                        en.mechanical += kin - mi * g.dot(&xi);
                        en.scale += kin + mi * gnorm * a.r.get(i);
                        if 2.0 * kt > en.top.0 {
                            en.top = (2.0 * kt, i as u32);
                        }
                    }
                    if FUSE {
                        let xr = a.x_ref.get(i);
                        let (nd, bd) = first_half(
                            &mut xi, &mut vi, &mut wi, &mut vpi, dv, dw, dt, &xr, half_skin2,
                        );
                        need |= nd;
                        bad |= bd;
                        // A plain compare (one maxsd): f64::max's NaN
                        // rule costs four more, and a NaN drift fails the
                        // step anyway (`bad`).
                        let v2 = vi.norm_squared();
                        drift_v2 = if v2 > drift_v2 { v2 } else { drift_v2 };
                    }
                }
                *wr.x.at(i) = xi;
                *wr.v.at(i) = vi;
                *wr.w.at(i) = wi;
                *wr.vp.at(i) = vpi;
            }
        }
        PassOut {
            worst: Worst::NONE,
            need_rebuild: need,
            bad,
            energy: en,
            drift_v2,
        }
    }
}

/// First half kick (dv, dw = dt/2 a) and drift of one particle. Returns
/// (moved beyond half the skin, non-finite).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn first_half(
    x: &mut Vec3,
    v: &mut Vec3,
    w: &mut Vec3,
    vp: &mut Vec3,
    dv: Vec3,
    dw: Vec3,
    dt: f64,
    xr: &Vec3,
    half_skin2: f64,
) -> (bool, bool) {
    *v += dv;
    *w += dw;
    *x += *v * dt;
    // The normal dashpot sees the velocity predicted at the end of the step
    // (v_{n+1/2} + dt/2 a_n) rather than the mid-step one: the damping force
    // then lags by O(dt^2), not O(dt), which keeps low restitution accurate
    // (e = 0.051 within 1 % where the mid-step velocity, as in LIGGGHTS, is
    // 5-30 % low). The tangential dashpot keeps the mid-step velocity: its
    // effective mass includes the small rotational inertia (2/7 m), and a
    // predicted velocity there feeds the damping back on itself and blows up
    // dense, strongly damped packings (the e = 0.051 funnel fill did).
    *vp = *v + dv;
    let need = (*x - xr).norm_squared() > half_skin2;
    let bad = !(x.x + x.y + x.z + w.x + w.y + w.z).is_finite();
    (need, bad)
}
