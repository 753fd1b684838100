//! Raw views of the arrays a step reads and writes, shared by the units
//! of a segment (crew.rs).
//!
//! The one invariant every access keeps: within a segment, a unit writes
//! only the elements it owns (its block's particles, their pairs, mirrors,
//! near lists and wall entries), and reads elements no unit of the same
//! step writes (the read set of the kinematics, radii, masses, the tables).
//! The views are taken once per segment ([`StepArrays::of`], which sizes
//! every array first), and no array is reallocated until the segment ends.

use crate::dem::contact::ContactHistory;
use crate::dem::material::PairTable;
use crate::dem::particles::Vec3;
use crate::dem::world::{WallContact, WallSlot, World};
use std::ops::Range;

/// A raw view of an array shared by the units of a segment.
pub(crate) struct Arr<T>(*mut T, pub(super) usize);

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
    pub(super) fn rw(v: &mut [T]) -> Self {
        Arr(v.as_mut_ptr(), v.len())
    }
    /// A view that is only ever read.
    pub(super) fn ro(v: &[T]) -> Self {
        Arr(v.as_ptr() as *mut T, v.len())
    }
    /// # Safety
    /// `i` in bounds, and no unit writes element `i` meanwhile.
    #[inline(always)]
    pub(super) unsafe fn get(&self, i: usize) -> T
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
    pub(super) unsafe fn get_ref(&self, i: usize) -> &T {
        debug_assert!(i < self.1);
        unsafe { &*self.0.add(i) }
    }
    /// # Safety
    /// `i` in bounds, and no other live reference to element `i`.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(super) unsafe fn at(&self, i: usize) -> &mut T {
        debug_assert!(i < self.1);
        unsafe { &mut *self.0.add(i) }
    }
    /// # Safety
    /// `r` in bounds, and no unit writes these elements meanwhile.
    #[inline(always)]
    pub(super) unsafe fn slice(&self, r: Range<usize>) -> &[T] {
        debug_assert!(r.start <= r.end && r.end <= self.1);
        unsafe { std::slice::from_raw_parts(self.0.add(r.start), r.end - r.start) }
    }
    /// # Safety
    /// `r` in bounds, and no other live reference to these elements.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(super) unsafe fn slice_mut(&self, r: Range<usize>) -> &mut [T] {
        debug_assert!(r.start <= r.end && r.end <= self.1);
        unsafe { std::slice::from_raw_parts_mut(self.0.add(r.start), r.end - r.start) }
    }
}
/// One set of the kinematics.
#[derive(Clone, Copy)]
pub(super) struct Kin {
    pub(super) x: Arr<Vec3>,
    pub(super) v: Arr<Vec3>,
    pub(super) w: Arr<Vec3>,
    pub(super) vp: Arr<Vec3>,
}

impl Kin {
    pub(super) fn rw(x: &mut [Vec3], v: &mut [Vec3], w: &mut [Vec3], vp: &mut [Vec3]) -> Self {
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
    pub(super) kin: [Kin; 2],
    pub(super) f: Arr<Vec3>,
    pub(super) t: Arr<Vec3>,
    pub(super) r: Arr<f64>,
    pub(super) m: Arr<f64>,
    pub(super) inv_m: Arr<f64>,
    pub(super) inv_i: Arr<f64>,
    pub(super) mat: Arr<u32>,
    pub(super) x_ref: Arr<Vec3>,
    pub(super) pairs: Arr<[u32; 2]>,
    pub(super) first_start: Arr<u32>,
    pub(super) hist: Arr<ContactHistory>,
    pub(super) touch: Arr<bool>,
    pub(super) reduced: Arr<[f64; 2]>,
    pub(super) block_start: Arr<u32>,
    pub(super) cross_end: Arr<u32>,
    pub(super) cross_start: Arr<u32>,
    pub(super) mirror_pair: Arr<u32>,
    pub(super) mirror_hist: Arr<ContactHistory>,
    pub(super) mirror_touch: Arr<bool>,
    pub(super) near: Arr<u32>,
    pub(super) near_mirror: Arr<u32>,
    pub(super) near_len: Arr<[u32; 2]>,
    pub(super) wc_start: Arr<u32>,
    pub(super) wc: Arr<WallContact>,
    pub(super) walls: Arr<WallSlot>,
    pub(super) table: *const PairTable,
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

    pub(super) fn block(&self, b: usize) -> Range<usize> {
        // SAFETY: block_start has blocks() + 1 entries.
        unsafe { self.block_start.get(b) as usize..self.block_start.get(b + 1) as usize }
    }

    /// The set step `s` of the segment reads, and the one it writes.
    pub(super) fn kin(&self, s: usize) -> (&Kin, &Kin) {
        (&self.kin[s % 2], &self.kin[(s + 1) % 2])
    }
}
