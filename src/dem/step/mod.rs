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
//! reach the arrays through raw views taken at the start of a segment
//! (views.rs, with the invariant they keep).
//!
//! The files follow the step's work: `pairs` (the pair forces of a block,
//! batched two at a time into the law's lanes), `walls` (a block's wall
//! contacts), `integrate` (gravity, kicks and drift) and `views`.

mod integrate;
mod pairs;
mod views;
mod walls;

pub(crate) use integrate::first_half;
pub(crate) use views::StepArrays;

use crate::dem::contact::{Cohesion, Rolling, Tangential};
use crate::dem::crew::Units;
use crate::dem::particles::Vec3;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};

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
