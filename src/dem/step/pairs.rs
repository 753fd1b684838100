//! The pair forces of one block: the mirrors of earlier blocks' pairs,
//! then the block's own, each touching pair through the contact law two at
//! a time in the lanes of an [`F2`] and summed in pair order.

use super::views::{Arr, Kin, StepArrays};
use super::{Model, Step, Worst};
use crate::dem::contact::cohesion::pair_area;
use crate::dem::contact::{
    Coefs, Cohesion, ContactGeom, ContactHistory, ContactOut, F2, HertzLaw, Real, Rolling, Springs,
    Tangential, V3,
};
use crate::dem::material::PairTable;
use crate::dem::particles::Vec3;
use std::marker::PhantomData;

impl<T: Tangential, R: Rolling, C: Cohesion> Step<T, R, C> {
    /// The pair forces of block `b` in step `s`. FILTER: test every pair of
    /// the neighbour list and write the near lists (the pairs closer than
    /// the near skin); else test only the near lists' pairs. Only touching
    /// pairs give forces, and the near lists keep the pairs' order, so both
    /// sum the same forces in the same order: the filter saves tests, it
    /// changes no bit.
    pub(super) fn pairs<const FILTER: bool>(&self, b: usize, s: usize) -> Worst {
        let a = &self.a;
        let (ps, pe) = {
            let r = a.block(b);
            (r.start, r.end)
        };
        let (rd, _) = a.kin(s);
        let mut worst = Worst::NONE;
        let mut note = |ratio: f64, i: usize, j: usize| {
            if ratio > 0.0 {
                // SAFETY: radii are only read.
                let small = unsafe { if a.r.get(i) <= a.r.get(j) { i } else { j } };
                worst = worst.max(Worst::at(ratio, small));
            }
        };
        let near = self.near_skin;
        // SAFETY: the particles ps..pe's sums, their pairs (first member in
        // ps..pe), their mirrors and the block's near lists and counts
        // belong to this unit only; the read set of the kinematics is
        // written by no unit of this step.
        unsafe {
            for i in ps..pe {
                *a.f.at(i) = Vec3::zeros();
                *a.t.at(i) = Vec3::zeros();
            }
            let table = &*a.table;
            // First the pairs earlier blocks share with this one, evaluated
            // with the same arguments as there (so the same bits), summed
            // into their second member by increasing first member; then the
            // block's own pairs in pair order. Each particle thus adds the
            // pairs where it is second by increasing first member, then
            // those where it is first by increasing second: one order,
            // wherever the blocks are cut.
            let mut law = PairBatch::<T, R, C> {
                a,
                kin: rd,
                table,
                hist_dt: self.hist_dt,
                limit: self.limit,
                hist: a.mirror_hist,
                wait: None,
                model: PhantomData,
            };
            let count = a.near_len.at(b);
            {
                let mut mirror = |c: &Touching, (f, _, tj): (Vec3, Vec3, Vec3), ratio: f64| {
                    let (i, j) = (c.i as usize, c.j as usize);
                    note(ratio, i, j);
                    *a.f.at(j) -= f;
                    *a.t.at(j) += tj;
                };
                let (hs, ts) = (&a.mirror_hist, &a.mirror_touch);
                let base = a.cross_start.get(ps) as usize;
                if FILTER {
                    let mut n = 0;
                    for j in ps..a.cross_end.get(b) as usize {
                        let cs = a.cross_start.get(j) as usize..a.cross_start.get(j + 1) as usize;
                        for c in cs {
                            let k = a.mirror_pair.get(c) as usize;
                            let i = a.pairs.get(k)[0] as usize;
                            let (rsq, rs) = separation(rd, a, i, j);
                            // Written always, kept when near (no branch).
                            *a.near_mirror.at(base + n) = c as u32;
                            n += (rsq < (rs + near) * (rs + near)) as usize;
                            if let Some(t) = touching(rsq, rs, k, i, j, hs, ts, c) {
                                law.push(t, &mut mirror);
                            }
                        }
                    }
                    count[1] = n as u32;
                } else {
                    for &c in a.near_mirror.slice(base..base + count[1] as usize) {
                        let c = c as usize;
                        let k = a.mirror_pair.get(c) as usize;
                        let [i, j] = a.pairs.get(k);
                        let (i, j) = (i as usize, j as usize);
                        let (rsq, rs) = separation(rd, a, i, j);
                        if let Some(t) = touching(rsq, rs, k, i, j, hs, ts, c) {
                            law.push(t, &mut mirror);
                        }
                    }
                }
                law.flush(&mut mirror);
            }
            law.hist = a.hist;
            let mut own = |c: &Touching, (f, ti, tj): (Vec3, Vec3, Vec3), ratio: f64| {
                let (i, j) = (c.i as usize, c.j as usize);
                note(ratio, i, j);
                *a.f.at(i) += f;
                *a.t.at(i) += ti;
                if j < pe {
                    *a.f.at(j) -= f;
                    *a.t.at(j) += tj;
                }
            };
            let base = a.first_start.get(ps) as usize;
            if FILTER {
                let ks = base..a.first_start.get(pe) as usize;
                let mut n = 0;
                for (k, &[i, j]) in ks.clone().zip(a.pairs.slice(ks)) {
                    let (i, j) = (i as usize, j as usize);
                    let (rsq, rs) = separation(rd, a, i, j);
                    *a.near.at(base + n) = k as u32;
                    n += (rsq < (rs + near) * (rs + near)) as usize;
                    if let Some(t) = touching(rsq, rs, k, i, j, &a.hist, &a.touch, k) {
                        law.push(t, &mut own);
                    }
                }
                count[0] = n as u32;
            } else {
                for &k in a.near.slice(base..base + count[0] as usize) {
                    let k = k as usize;
                    let [i, j] = a.pairs.get(k);
                    let (i, j) = (i as usize, j as usize);
                    let (rsq, rs) = separation(rd, a, i, j);
                    if let Some(t) = touching(rsq, rs, k, i, j, &a.hist, &a.touch, k) {
                        law.push(t, &mut own);
                    }
                }
            }
            law.flush(&mut own);
        }
        worst
    }
}

/// A pair found touching, waiting for the law: its number, members and
/// history slot.
#[derive(Clone, Copy)]
struct Touching {
    pair: u32,
    i: u32,
    j: u32,
    hist: u32,
}

/// |x_i - x_j|^2 and r_i + r_j: what the distance test and the near
/// filter compare.
///
/// # Safety
/// i and j in bounds; no unit writes their positions meanwhile.
#[inline(always)]
unsafe fn separation(kin: &Kin, a: &StepArrays, i: usize, j: usize) -> (f64, f64) {
    unsafe {
        (
            (kin.x.get(i) - kin.x.get(j)).norm_squared(),
            a.r.get(i) + a.r.get(j),
        )
    }
}

/// The distance test of pair number `pair`, (i, j), from |x_i - x_j|^2 and
/// r_i + r_j, history slot `h` of `hist`: the pair when it touches (its
/// flag then set), else None (its history cleared if it just came apart).
///
/// # Safety
/// h in bounds; no unit writes its state meanwhile.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn touching(
    rsq: f64,
    rs: f64,
    pair: usize,
    i: usize,
    j: usize,
    hist: &Arr<ContactHistory>,
    touch: &Arr<bool>,
    h: usize,
) -> Option<Touching> {
    let tc = unsafe { touch.at(h) };
    if rsq >= rs * rs {
        if *tc {
            *tc = false;
            unsafe { *hist.at(h) = ContactHistory::default() };
        }
        return None;
    }
    *tc = true;
    Some(Touching {
        pair: pair as u32,
        i: i as u32,
        j: j as u32,
        hist: h as u32,
    })
}

/// Applies a contact's force and torques (f on i, t_i, t_j) and its
/// overlap ratio (overlap / smaller radius when beyond the guard, else 0).
trait Apply: FnMut(&Touching, (Vec3, Vec3, Vec3), f64) {}
impl<X: FnMut(&Touching, (Vec3, Vec3, Vec3), f64)> Apply for X {}

/// Runs the law on touching pairs two at a time, in the lanes of an
/// [`F2`], and applies each result in the order the pairs were found, so
/// every particle sums its forces in pair order as one at a time would.
struct PairBatch<'s, T, R, C> {
    a: &'s StepArrays,
    kin: &'s Kin,
    table: &'s PairTable,
    hist_dt: f64,
    limit: f64,
    /// The histories the pairs' slots are in (the mirrors', then the
    /// block's own).
    hist: Arr<ContactHistory>,
    /// A touching pair waiting for a partner.
    wait: Option<Touching>,
    model: PhantomData<Model<T, R, C>>,
}

impl<T: Tangential, R: Rolling, C: Cohesion> PairBatch<'_, T, R, C> {
    /// # Safety
    /// As for [`touching`], for every pair pushed until the next flush.
    #[inline(always)]
    unsafe fn push(&mut self, c: Touching, apply: &mut impl Apply) {
        match self.wait.take() {
            None => self.wait = Some(c),
            Some(w) => {
                let (o, ratio) = unsafe { self.eval::<F2>([w, c]) };
                apply(&w, o.lane(0), ratio[0]);
                apply(&c, o.lane(1), ratio[1]);
            }
        }
    }

    /// The pair left waiting, alone (before the histories change).
    ///
    /// # Safety
    /// As for `push`.
    #[inline(always)]
    unsafe fn flush(&mut self, apply: &mut impl Apply) {
        if let Some(w) = self.wait.take() {
            let (o, ratio) = unsafe { self.eval::<f64>([w, w]) };
            apply(&w, o.lane(0), ratio[0]);
        }
    }

    /// The law of the first `S::LANES` of `c`, their histories updated.
    ///
    /// # Safety
    /// As for `push`.
    #[inline(always)]
    unsafe fn eval<S: Real>(&self, c: [Touching; 2]) -> (ContactOut<S>, [f64; 2]) {
        let (a, kin) = (self.a, self.kin);
        let i = c.map(|t| t.i as usize);
        let j = c.map(|t| t.j as usize);
        let k = c.map(|t| t.pair as usize);
        unsafe {
            let ri = S::gather(|l| a.r.get(i[l]));
            let rj = S::gather(|l| a.r.get(j[l]));
            // The test's difference and square again: the same operations,
            // so the same bits, and cheaper than carrying them.
            let d = V3::<S>::gather(|l| kin.x.get(i[l]) - kin.x.get(j[l]));
            let dist = d.norm_squared().sqrt();
            let en = d * (S::splat(1.0) / dist);
            let delta = (ri + rj) - dist;
            let geom = ContactGeom {
                en,
                delta,
                reff: S::gather(|l| a.reduced.get(k[l])[0]),
                meff: S::gather(|l| a.reduced.get(k[l])[1]),
                vr: V3::gather(|l| kin.v.get(i[l]) - kin.v.get(j[l])),
                wi: V3::gather(|l| kin.w.get(i[l])),
                wj: V3::gather(|l| kin.w.get(j[l])),
                vr_p: V3::gather(|l| kin.vp.get(i[l]) - kin.vp.get(j[l])),
                cri: ri - S::splat(0.5) * delta,
                crj: rj - S::splat(0.5) * delta,
                area: if C::ACTIVE {
                    pair_area(dist, ri, rj)
                } else {
                    S::splat(0.0)
                },
            };
            let props = |l: usize| {
                self.table
                    .get(a.mat.get(i[l]) as usize, a.mat.get(j[l]) as usize)
            };
            let pp = [props(0), props(1)];
            let h = c.map(|t| t.hist as usize);
            let mut springs = Springs::gather(|l| self.hist.get(h[l]));
            let coefs = Coefs::gather(|l| pp[l]);
            let o = HertzLaw::<T, R, C>::force(&geom, &coefs, &mut springs, S::splat(self.hist_dt));
            let mut ratio = [0.0; 2];
            for l in 0..S::LANES {
                *self.hist.at(h[l]) = springs.lane(l);
                let rmin = a.r.get(i[l]).min(a.r.get(j[l]));
                let dl = delta.lane(l);
                if dl > self.limit * rmin {
                    ratio[l] = dl / rmin;
                }
            }
            (o, ratio)
        }
    }
}
