//! One step's work, cut into block units for the crew (crew.rs): the pair
//! forces of a block and the particle pass of a block, monomorphised over
//! the contact model's parts.
//!
//! PAIR b zeroes its particles' sums; for each of its particles that earlier
//! blocks' pairs reach, it evaluates those pairs again (the mirrors,
//! neighbor.rs) and adds them; then it adds its own pairs in pair order,
//! into both members when they share the block, else into the first member
//! only. (The law runs on two touching pairs at a time, in lanes; each
//! result is still added in pair order: see `Law`.) PASS b adds, per
//! particle, its wall contacts and gravity, the second half kick and
//! (fused) the next step's first half kick and drift.
//! Every particle thus sums its forces in one order (pairs where it is the
//! second member by increasing first member, then those where it is the
//! first by increasing second, then walls), whatever thread ran which unit
//! and wherever the blocks were cut.
//!
//! Most pairs of the neighbour list are far from touching. A step tests only
//! the near lists: each block's pairs closer than a smaller skin at the
//! last filter, kept in pair order. The leader bounds how far any particle
//! can have moved since (the largest drift speed times dt, summed over the
//! steps) and has the next step filter the whole list again once that
//! bound reaches half the near skin, before a pair left out could touch.
//!
//! The kinematics (x, v, w, vp) come in two sets: step s reads set s % 2 and
//! writes set (s + 1) % 2, so a pass may run while another block's pairs
//! still read its particles, and the units of a step need nothing from each
//! other. Re-evaluating the few cross pairs costs less than handing their
//! shares from core to core: each share was a cache miss on the receiving
//! core, and its pass had to wait for the other block's pairs.
//!
//! The units run concurrently on disjoint parts of the same arrays, so they
//! reach the arrays through raw views ([`Arr`]) taken at the start of a
//! segment; no array is reallocated before the segment ends.

use crate::dem::contact::{
    Coefs, Cohesion, ContactGeom, ContactHistory, ContactOut, F2, Real, Rolling, Springs,
    Tangential, V3, contact_force,
};
use crate::dem::crew::Units;
use crate::dem::material::PairTable;
use crate::dem::particles::Vec3;
use crate::dem::walls::{Feature, Hit, Wall};
use crate::dem::world::{WallContact, WallSlot, World};
use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

/// A raw view of an array shared by the units of a segment.
pub(crate) struct Arr<T>(*mut T, usize);

impl<T> Clone for Arr<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Arr<T> {}
// SAFETY: the units access disjoint elements, or elements no unit writes.
unsafe impl<T: Send> Send for Arr<T> {}
unsafe impl<T: Send> Sync for Arr<T> {}

impl<T> Arr<T> {
    fn rw(v: &mut [T]) -> Self {
        Arr(v.as_mut_ptr(), v.len())
    }
    /// A view that is only ever read.
    fn ro(v: &[T]) -> Self {
        Arr(v.as_ptr() as *mut T, v.len())
    }
    /// # Safety
    /// `i` in bounds, and no unit writes element `i` meanwhile.
    #[inline(always)]
    unsafe fn get(&self, i: usize) -> T
    where
        T: Copy,
    {
        debug_assert!(i < self.1);
        unsafe { *self.0.add(i) }
    }
    /// # Safety
    /// `i` in bounds, and no unit writes element `i` while the reference
    /// lives.
    #[inline(always)]
    unsafe fn get_ref(&self, i: usize) -> &T {
        debug_assert!(i < self.1);
        unsafe { &*self.0.add(i) }
    }
    /// # Safety
    /// `i` in bounds, and no other live reference to element `i`.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    unsafe fn at(&self, i: usize) -> &mut T {
        debug_assert!(i < self.1);
        unsafe { &mut *self.0.add(i) }
    }
    /// # Safety
    /// `r` in bounds, and no unit writes these elements meanwhile.
    #[inline(always)]
    unsafe fn slice(&self, r: Range<usize>) -> &[T] {
        debug_assert!(r.start <= r.end && r.end <= self.1);
        unsafe { std::slice::from_raw_parts(self.0.add(r.start), r.end - r.start) }
    }
    /// # Safety
    /// `r` in bounds, and no other live reference to these elements.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    unsafe fn slice_mut(&self, r: Range<usize>) -> &mut [T] {
        debug_assert!(r.start <= r.end && r.end <= self.1);
        unsafe { std::slice::from_raw_parts_mut(self.0.add(r.start), r.end - r.start) }
    }
}

/// The worst overlap beyond the guard in one evaluation: ratio to the
/// smaller radius (0 when none) and the particle's index.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Worst {
    pub ratio: f64,
    pub particle: u32,
}

impl Default for Worst {
    fn default() -> Self {
        Worst::NONE
    }
}

impl Worst {
    pub const NONE: Worst = Worst {
        ratio: 0.0,
        particle: u32::MAX,
    };
    fn at(ratio: f64, particle: usize) -> Self {
        Worst {
            ratio,
            particle: particle as u32,
        }
    }
    /// Larger ratio, ties to the lower index: a total order, so the result
    /// does not depend on how the blocks were split among threads.
    pub fn max(self, o: Worst) -> Worst {
        if self.ratio > o.ratio || (self.ratio == o.ratio && self.particle <= o.particle) {
            self
        } else {
            o
        }
    }
}

/// Mechanical energy of a block at the end of a step (full-step
/// velocities), for the energy guard.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Energy {
    /// Kinetic (translational and rotational) plus gravitational (zero at
    /// the origin).
    pub mechanical: f64,
    /// Kinetic plus sum m |g| R: the guard's scale.
    pub scale: f64,
    /// The particle of largest translational kinetic energy (its m v^2),
    /// named when the guard trips.
    pub top: (f64, u32),
}

impl Energy {
    /// Blocks' energies in block order (a fixed order of summation).
    pub fn sum(parts: impl IntoIterator<Item = Energy>) -> Energy {
        parts.into_iter().fold(Energy::default(), |a, b| Energy {
            mechanical: a.mechanical + b.mechanical,
            scale: a.scale + b.scale,
            top: if b.top.0 > a.top.0 { b.top } else { a.top },
        })
    }
}

/// What a block's particle pass reports.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PassOut {
    pub worst: Worst,
    /// A particle moved beyond half the skin (fused drift).
    pub need_rebuild: bool,
    /// A position or angular velocity is not finite (fused drift).
    pub bad: bool,
    /// Only on the steps the energy guard reads.
    pub energy: Energy,
    /// Largest squared drift velocity (fused drift): bounds how far any
    /// particle moved, for the near lists.
    pub drift_v2: f64,
}

/// One set of the kinematics.
#[derive(Clone, Copy)]
struct Kin {
    x: Arr<Vec3>,
    v: Arr<Vec3>,
    w: Arr<Vec3>,
    vp: Arr<Vec3>,
}

impl Kin {
    fn rw(x: &mut [Vec3], v: &mut [Vec3], w: &mut [Vec3], vp: &mut [Vec3]) -> Self {
        Kin {
            x: Arr::rw(x),
            v: Arr::rw(v),
            w: Arr::rw(w),
            vp: Arr::rw(vp),
        }
    }
}

/// Raw views of what a step reads and writes.
#[derive(Clone, Copy)]
pub(crate) struct StepArrays {
    /// The particles' set and the spare one.
    kin: [Kin; 2],
    f: Arr<Vec3>,
    t: Arr<Vec3>,
    r: Arr<f64>,
    m: Arr<f64>,
    inv_m: Arr<f64>,
    inv_i: Arr<f64>,
    mat: Arr<u32>,
    x_ref: Arr<Vec3>,
    pairs: Arr<[u32; 2]>,
    first_start: Arr<u32>,
    hist: Arr<ContactHistory>,
    touch: Arr<bool>,
    reduced: Arr<[f64; 2]>,
    block_start: Arr<u32>,
    cross_end: Arr<u32>,
    cross_start: Arr<u32>,
    mirror_pair: Arr<u32>,
    mirror_hist: Arr<ContactHistory>,
    mirror_touch: Arr<bool>,
    near: Arr<u32>,
    near_mirror: Arr<u32>,
    near_len: Arr<[u32; 2]>,
    wc_start: Arr<u32>,
    wc: Arr<WallContact>,
    walls: Arr<WallSlot>,
    table: *const PairTable,
}

// SAFETY: as for `Arr`; the pair table is only read.
unsafe impl Send for StepArrays {}
unsafe impl Sync for StepArrays {}

impl StepArrays {
    pub fn of(w: &mut World) -> Self {
        let (p, nl, q) = (&mut w.p, &mut w.nl, &mut w.kin_spare);
        debug_assert_eq!(q.x.len(), p.x.len());
        // Sized here, before the views are taken, so no unit reallocates.
        nl.near.resize(nl.pairs.len(), 0);
        nl.near_mirror.resize(nl.mirror_pair.len(), 0);
        nl.near_len
            .resize(nl.block_start.len().saturating_sub(1), [0; 2]);
        StepArrays {
            kin: [
                Kin::rw(&mut p.x, &mut p.v, &mut p.w, &mut p.vp),
                Kin::rw(&mut q.x, &mut q.v, &mut q.w, &mut q.vp),
            ],
            f: Arr::rw(&mut p.f),
            t: Arr::rw(&mut p.t),
            r: Arr::ro(&p.r),
            m: Arr::ro(&p.m),
            inv_m: Arr::ro(&p.inv_m),
            inv_i: Arr::ro(&p.inv_i),
            mat: Arr::ro(&p.mat),
            x_ref: Arr::ro(&nl.x_ref),
            pairs: Arr::ro(&nl.pairs),
            first_start: Arr::ro(&nl.first_start),
            hist: Arr::rw(&mut nl.hist),
            touch: Arr::rw(&mut nl.touch),
            reduced: Arr::ro(&nl.reduced),
            block_start: Arr::ro(&nl.block_start),
            cross_end: Arr::ro(&nl.cross_end),
            cross_start: Arr::ro(&nl.cross_start),
            mirror_pair: Arr::ro(&nl.mirror_pair),
            mirror_hist: Arr::rw(&mut nl.mirror_hist),
            mirror_touch: Arr::rw(&mut nl.mirror_touch),
            near: Arr::rw(&mut nl.near),
            near_mirror: Arr::rw(&mut nl.near_mirror),
            near_len: Arr::rw(&mut nl.near_len),
            wc_start: Arr::ro(&w.wc_start),
            wc: Arr::rw(&mut w.wc),
            walls: Arr::ro(&w.walls),
            table: &w.table,
        }
    }

    pub fn blocks(&self) -> usize {
        self.block_start.1 - 1
    }

    fn block(&self, b: usize) -> Range<usize> {
        // SAFETY: block_start has blocks() + 1 entries.
        unsafe { self.block_start.get(b) as usize..self.block_start.get(b + 1) as usize }
    }

    /// The set step `s` of the segment reads, and the one it writes.
    fn kin(&self, s: usize) -> (&Kin, &Kin) {
        (&self.kin[s % 2], &self.kin[(s + 1) % 2])
    }
}

/// One step of the model (T, R, C) over the arrays of a segment.
pub(crate) struct Step<T, R, C> {
    pub a: StepArrays,
    pub dt: f64,
    /// Step of the spring histories (0 in the set-up evaluation).
    pub hist_dt: f64,
    /// Overlap guard (ratio of the smaller radius).
    pub limit: f64,
    pub gravity: Vec3,
    pub half_skin2: f64,
    /// The near lists' skin: a step filters its pairs to those closer
    /// than this when `refilter` is set, and otherwise tests only those.
    pub near_skin: f64,
    /// Set by the leader between steps (crew.rs) when some particle may
    /// have moved half the near skin since the last filter.
    pub refilter: AtomicBool,
    /// Second half kick (false in the set-up evaluation).
    pub kick: bool,
    /// The energy guard reads every this many steps (0: never).
    pub energy_every: u64,
    /// Steps done before the segment's first step.
    pub steps_before: u64,
    pub model: PhantomData<Model<T, R, C>>,
}

/// The contact model's parts, as a marker (Send and Sync whatever they are).
pub(crate) type Model<T, R, C> = fn() -> (T, R, C);

impl<T, R, C> Step<T, R, C> {
    /// Whether step `s` of the segment reports the energy.
    pub fn energy_step(&self, s: usize) -> bool {
        let end = self.steps_before + s as u64 + 1;
        self.kick && self.energy_every > 0 && end.is_multiple_of(self.energy_every)
    }
}

impl<T: Tangential, R: Rolling, C: Cohesion> Units for Step<T, R, C> {
    type PairOut = Worst;
    type PassOut = PassOut;

    fn pair(&self, b: usize, s: usize) -> Worst {
        if self.refilter.load(Ordering::Relaxed) {
            self.pairs::<true>(b, s)
        } else {
            self.pairs::<false>(b, s)
        }
    }

    fn pass(&self, b: usize, s: usize, fuse: bool) -> PassOut {
        let rg = self.a.block(b);
        let (rd, wr) = self.a.kin(s);
        // SAFETY: particle i's entry of the written set, its wall entries
        // and its force sums belong to this unit only; the read set, walls
        // and the pair table are only read.
        unsafe {
            let worst = self.walls(rg.clone(), rd);
            let mut out = match (self.kick, fuse, self.energy_step(s)) {
                (false, _, _) => self.integrate::<false, false, false>(rg, rd, wr),
                (true, false, false) => self.integrate::<true, false, false>(rg, rd, wr),
                (true, false, true) => self.integrate::<true, false, true>(rg, rd, wr),
                (true, true, false) => self.integrate::<true, true, false>(rg, rd, wr),
                (true, true, true) => self.integrate::<true, true, true>(rg, rd, wr),
            };
            out.worst = worst;
            out
        }
    }
}

impl<T: Tangential, R: Rolling, C: Cohesion> Step<T, R, C> {
    /// The pair forces of block `b` in step `s`. FILTER: test every pair of
    /// the neighbour list and write the near lists (the pairs closer than
    /// the near skin); else test only the near lists' pairs. Only touching
    /// pairs give forces, and the near lists keep the pairs' order, so both
    /// sum the same forces in the same order: the filter saves tests, it
    /// changes no bit.
    fn pairs<const FILTER: bool>(&self, b: usize, s: usize) -> Worst {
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
            let mut law = Law::<T, R, C> {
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

    /// The wall contacts of particles `rg`, added to their pair sums (the
    /// order the sums had when the walls were added in the kick loop).
    /// Apart from that loop, which then keeps its values in registers:
    /// with the wall code inside it spilled most of them to the stack.
    /// Only the particles with wall candidates are visited (their entries
    /// are contiguous and name their particle), and the touching ones go
    /// through the law two at a time, like the pairs.
    ///
    /// # Safety
    /// As for `pass`.
    unsafe fn walls(&self, rg: Range<usize>, rd: &Kin) -> Worst {
        let a = &self.a;
        unsafe {
            let walls = a.walls.slice(0..a.walls.1);
            let mut law = WallLaw::<T, R, C> {
                a,
                kin: rd,
                walls,
                table: &*a.table,
                hist_dt: self.hist_dt,
                limit: self.limit,
                wait: None,
                worst: Worst::NONE,
                model: PhantomData,
            };
            let (mut k, e) = (
                a.wc_start.get(rg.start) as usize,
                a.wc_start.get(rg.end) as usize,
            );
            while k < e {
                let i = a.wc.get_ref(k).particle as usize;
                let end = a.wc_start.get(i + 1) as usize;
                let (x, r) = (rd.x.get_ref(i), a.r.get(i));
                // Primitives: contact and force at once. Mesh triangles:
                // all hits first, then the duplicates at shared edges and
                // vertices dropped, then their forces.
                let mut any_mesh = false;
                for c in k..end {
                    let ent = a.wc.at(c);
                    let slot = &walls[ent.wall as usize];
                    if let Wall::Mesh(m) = &slot.wall {
                        ent.hit = if slot.enabled {
                            m.hit(ent.sub, x, r)
                        } else {
                            None
                        };
                        any_mesh = true;
                        continue;
                    }
                    // A primitive's hit goes to the law by value and its
                    // entry's `hit` stays None as the rebuild made it:
                    // only meshes' entries are read back (clearing it
                    // every step was a 56-byte copy that stalled the pass).
                    debug_assert!(ent.hit.is_none());
                    let h = if slot.enabled {
                        slot.wall.hit(ent.sub, x, r)
                    } else {
                        None
                    };
                    law.contact(c, i, h);
                }
                if any_mesh {
                    dedupe_mesh(a.wc.slice_mut(k..end), walls);
                    for c in k..end {
                        let ent = a.wc.get_ref(c);
                        if matches!(walls[ent.wall as usize].wall, Wall::Mesh(_)) {
                            let h = ent.hit;
                            law.contact(c, i, h);
                        }
                    }
                }
                k = end;
            }
            law.flush();
            law.worst
        }
    }
}

impl<T, R, C> Step<T, R, C> {
    /// Gravity, the second half kick (KICK), the next step's first half
    /// kick and drift (FUSE) and the energy (ENERGY) of particles `rg`,
    /// read from `rd` and written to `wr`. The variants are separate loops
    /// so the common one (fused, no energy) carries nothing else.
    ///
    /// # Safety
    /// As for `pass`.
    #[inline(always)]
    unsafe fn integrate<const KICK: bool, const FUSE: bool, const ENERGY: bool>(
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

/// A wall contact found touching, waiting for the law: its entry, its
/// particle and the hit.
#[derive(Clone, Copy)]
struct WallTouch {
    entry: u32,
    i: u32,
    hit: Hit,
}

/// Runs the law on touching wall contacts two at a time, in the lanes of an
/// [`F2`], and adds each result to its particle in the order the contacts
/// were found (each particle's in entry order, as one at a time would).
struct WallLaw<'s, T, R, C> {
    a: &'s StepArrays,
    kin: &'s Kin,
    walls: &'s [WallSlot],
    table: &'s PairTable,
    hist_dt: f64,
    limit: f64,
    wait: Option<WallTouch>,
    /// The worst overlap beyond the guard so far.
    worst: Worst,
    model: PhantomData<Model<T, R, C>>,
}

impl<T: Tangential, R: Rolling, C: Cohesion> WallLaw<'_, T, R, C> {
    /// Wall entry `entry` of particle `i` with this step's hit: its history
    /// cleared when it just came apart, else its force on the way.
    ///
    /// # Safety
    /// As for `Step::pass`; `entry` is particle i's, and no reference to it
    /// is live.
    #[inline(always)]
    unsafe fn contact(&mut self, entry: usize, i: usize, h: Option<Hit>) {
        let ent = unsafe { self.a.wc.at(entry) };
        let Some(hit) = h else {
            if ent.touch {
                ent.touch = false;
                ent.hist = ContactHistory::default();
            }
            return;
        };
        ent.touch = true;
        let c = WallTouch {
            entry: entry as u32,
            i: i as u32,
            hit,
        };
        match self.wait.take() {
            None => self.wait = Some(c),
            Some(w) => unsafe {
                let o = self.eval::<F2>([w, c]);
                self.apply(&w, &o, 0);
                self.apply(&c, &o, 1);
            },
        }
    }

    /// The contact left waiting, alone.
    ///
    /// # Safety
    /// As for `contact`.
    #[inline(always)]
    unsafe fn flush(&mut self) {
        if let Some(w) = self.wait.take() {
            unsafe {
                let o = self.eval::<f64>([w, w]);
                self.apply(&w, &o, 0);
            }
        }
    }

    /// Lane `l` of `o` added to its particle's sums, and its overlap to
    /// the guard's worst.
    ///
    /// # Safety
    /// As for `contact`.
    #[inline(always)]
    unsafe fn apply<S: Real>(&mut self, c: &WallTouch, o: &ContactOut<S>, l: usize) {
        let (a, i) = (self.a, c.i as usize);
        unsafe {
            *a.f.at(i) += o.f.lane(l);
            *a.t.at(i) += o.ti.lane(l);
            let r = a.r.get(i);
            if c.hit.delta > self.limit * r {
                self.worst = self.worst.max(Worst::at(c.hit.delta / r, i));
            }
        }
    }

    /// The law of the first `S::LANES` of `c`, their histories updated.
    ///
    /// # Safety
    /// As for `contact`.
    #[inline(always)]
    unsafe fn eval<S: Real>(&self, c: [WallTouch; 2]) -> ContactOut<S> {
        let (a, kin) = (self.a, self.kin);
        let i = c.map(|t| t.i as usize);
        let e = c.map(|t| t.entry as usize);
        unsafe {
            let r = S::gather(|l| a.r.get(i[l]));
            let delta = S::gather(|l| c[l].hit.delta);
            let geom = ContactGeom {
                en: V3::gather(|l| c[l].hit.en),
                delta,
                reff: r,
                meff: S::gather(|l| a.m.get(i[l])),
                vr: V3::gather(|l| kin.v.get(i[l])),
                wi: V3::gather(|l| kin.w.get(i[l])),
                wj: V3::zeros(),
                vr_p: V3::gather(|l| kin.vp.get(i[l])),
                cri: r - S::splat(0.5) * delta,
                crj: S::splat(0.0),
            };
            let props = |l: usize| {
                let wall = a.wc.get_ref(e[l]).wall as usize;
                self.table
                    .get(a.mat.get(i[l]) as usize, self.walls[wall].material as usize)
            };
            let pp = [props(0), props(1)];
            let fc = S::gather(|l| C::wall(pp[l].cohesion, a.r.get(i[l]), c[l].hit.h));
            let mut springs = Springs::gather(|l| a.wc.get_ref(e[l]).hist);
            let coefs = Coefs::gather(|l| pp[l]);
            let o =
                contact_force::<T, R, S>(&geom, &coefs, &mut springs, fc, S::splat(self.hist_dt));
            for (l, &entry) in e.iter().enumerate().take(S::LANES) {
                a.wc.at(entry).hist = springs.lane(l);
            }
            o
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
struct Law<'s, T, R, C> {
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

impl<T: Tangential, R: Rolling, C: Cohesion> Law<'_, T, R, C> {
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
            };
            let props = |l: usize| {
                self.table
                    .get(a.mat.get(i[l]) as usize, a.mat.get(j[l]) as usize)
            };
            let pp = [props(0), props(1)];
            let fc = C::pair(S::gather(|l| pp[l].cohesion), dist, ri, rj);
            let h = c.map(|t| t.hist as usize);
            let mut springs = Springs::gather(|l| self.hist.get(h[l]));
            let coefs = Coefs::gather(|l| pp[l]);
            let o =
                contact_force::<T, R, S>(&geom, &coefs, &mut springs, fc, S::splat(self.hist_dt));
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

/// Keep each mesh contact once: faces always; an edge unless a face contact
/// on a triangle containing it exists or the same edge was kept; a vertex
/// unless a face or edge contact on a triangle containing it exists or the
/// same vertex was kept.
fn dedupe_mesh(ents: &mut [WallContact], walls: &[WallSlot]) {
    for a in 0..ents.len() {
        let Some(ha) = ents[a].hit else { continue };
        let fa = ha.feature;
        if matches!(fa, Feature::Primitive | Feature::Face) {
            continue;
        }
        let Wall::Mesh(mesh) = &walls[ents[a].wall as usize].wall else {
            continue;
        };
        let mut drop = false;
        for b in 0..ents.len() {
            if b == a || ents[b].wall != ents[a].wall {
                continue;
            }
            let Some(hb) = ents[b].hit else { continue };
            let covers = match (fa, hb.feature) {
                (Feature::Edge(..), Feature::Face) => mesh.touches(ents[b].sub, fa),
                (Feature::Vertex(_), Feature::Face | Feature::Edge(..)) => {
                    mesh.touches(ents[b].sub, fa)
                }
                (x, y) => x == y && b < a,
            };
            if covers {
                drop = true;
                break;
            }
        }
        if drop {
            ents[a].hit = None;
        }
    }
}
