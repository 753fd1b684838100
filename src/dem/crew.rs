//! Work distribution for a segment of steps (the steps between two
//! neighbour rebuilds).
//!
//! A step is three units per block: the block's pair forces (PAIR b) and
//! its particle pass (cross shares, walls, kicks and the next drift) in two
//! parts: OWN b, the particles no earlier block's pairs touch, needs only
//! PAIR b; CROSS b, the particles that receive shares of pairs summed by
//! earlier blocks (the first cell layers of the block), needs PAIR a for
//! every a <= b. Every PAIR of the next step needs every pass of this one.
//!
//! Handing each phase to rayon afresh costs a fork, a join and, between
//! phases, usually a futex wake-up of the sleeping worker: measured at about
//! a fifth of the run on two threads, plus the cache traffic of a particle
//! pass done on another core than the block's pairs. The crew
//! instead keeps its helpers spinning for the whole segment, lets a pass
//! start as soon as the pairs it needs are done (one synchronisation per
//! step, not two), and gives each thread its own blocks first, so a block's
//! pair and pass run on the same core.
//!
//! No thread ever waits for another to *start*: the leader (the caller) can
//! claim every unit itself, so a helper whose pool is busy with other work
//! (several simulations in one pool) costs speed, never a deadlock. Each unit
//! writes only its own block's data and its own result slot, so the outcome
//! does not depend on who did which unit.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The two parts of a block's particle pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Particles that only the block's own pairs touch.
    Own,
    /// Particles that receive shares of earlier blocks' pairs.
    Cross,
}

/// The kinds of unit of a step, per block.
pub trait Units: Sync {
    type PairOut: Copy + Send + Default;
    type PassOut: Copy + Send + Default;
    /// Pair forces of block `b` in step `s` of the segment.
    fn pair(&self, b: usize, s: usize) -> Self::PairOut;
    /// Part of the particle pass of block `b` in step `s`; `fuse`: also the
    /// next step's first half.
    fn pass(&self, b: usize, s: usize, part: Part, fuse: bool) -> Self::PassOut;
}

/// Run up to `max_steps` steps of `nb` blocks; every step but the last of
/// the segment is fused. After each step (all its units done, nothing
/// running) the leader calls `after(step, pair results, pass results)`, in
/// block order (the passes as OWN 0, CROSS 0, OWN 1, ...); it returns
/// whether to go on.
pub fn run_segment<U: Units>(
    units: &U,
    nb: usize,
    max_steps: usize,
    mut after: impl FnMut(usize, &[U::PairOut], &[U::PassOut]) -> bool,
) {
    let threads = rayon::current_num_threads().min(nb);
    let mut pr = vec![U::PairOut::default(); nb];
    let mut qr = vec![U::PassOut::default(); 2 * nb];
    if threads < 2 || max_steps == 0 {
        for s in 0..max_steps {
            for (b, r) in pr.iter_mut().enumerate() {
                *r = units.pair(b, s);
            }
            for (k, r) in qr.iter_mut().enumerate() {
                *r = units.pass(k / 2, s, PART[k % 2], s + 1 < max_steps);
            }
            if !after(s, &pr, &qr) {
                return;
            }
        }
        return;
    }
    let sh = Shared::<U>::new(nb, max_steps);
    let sh = &sh;
    rayon::in_place_scope(|scope| {
        for k in 1..threads {
            scope.spawn(move |_| sh.help(units, k, threads));
        }
        // Stop the helpers however the leader leaves (a panic included).
        struct StopOnDrop<'a>(&'a AtomicBool);
        impl Drop for StopOnDrop<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let _stop = StopOnDrop(&sh.stop.0);
        let order = preference(nb, 0, threads);
        for s in 0..max_steps {
            sh.go.0.store(s + 1, Ordering::Release);
            while !sh.step_done(s) {
                if !sh.work(units, &order) {
                    std::hint::spin_loop();
                }
            }
            assert!(
                !sh.poisoned.load(Ordering::Acquire),
                "a block of the step panicked on a helper thread"
            );
            // SAFETY: every unit of step s is done (Acquire above) and none
            // of step s + 1 may start before `go` says so.
            unsafe {
                for (r, o) in pr.iter_mut().zip(&sh.pair_out) {
                    *r = *o.get();
                }
                for (r, o) in qr.iter_mut().zip(&sh.pass_out) {
                    *r = *o.get();
                }
            }
            if !after(s, &pr, &qr) {
                break;
            }
        }
    });
}

/// The pass parts in unit order.
const PART: [Part; 2] = [Part::Own, Part::Cross];

/// One value alone on its cache lines, so polling it does not slow the
/// writes next to it.
#[repr(align(128))]
struct Line<T>(T);

struct Shared<U: Units> {
    /// Steps published by the leader: the PAIR units of step s may start
    /// once go > s.
    go: Line<AtomicUsize>,
    stop: Line<AtomicBool>,
    max_steps: usize,
    /// Units of each block claimed so far: unit u is step u / 3, and PAIR,
    /// OWN or CROSS as u % 3 is 0, 1 or 2.
    claim: Vec<Line<AtomicUsize>>,
    /// Steps whose PAIR of the block is done.
    pair_done: Vec<Line<AtomicUsize>>,
    /// Pass parts of the block done (two per step: OWN and CROSS may finish
    /// in either order on different threads).
    pass_done: Vec<Line<AtomicUsize>>,
    pair_out: Vec<UnsafeCell<U::PairOut>>,
    /// OWN and CROSS results, two per block.
    pass_out: Vec<UnsafeCell<U::PassOut>>,
    poisoned: AtomicBool,
}

// SAFETY: a result slot is written by the one thread that claimed its unit,
// before the Release store of the done counter, and read by the leader after
// the Acquire load of it; it is not written again before the next `go`.
unsafe impl<U: Units> Sync for Shared<U> {}

/// Blocks in the order thread `k` of `threads` tries them: its own share
/// (a contiguous run, so its cells stay in its cache) first, then the rest.
fn preference(nb: usize, k: usize, threads: usize) -> Vec<usize> {
    let first = nb * k / threads;
    (first..nb).chain(0..first).collect()
}

impl<U: Units> Shared<U> {
    fn new(nb: usize, max_steps: usize) -> Self {
        let lines = || (0..nb).map(|_| Line(AtomicUsize::new(0))).collect();
        Shared {
            go: Line(AtomicUsize::new(0)),
            stop: Line(AtomicBool::new(false)),
            max_steps,
            claim: lines(),
            pair_done: lines(),
            pass_done: lines(),
            pair_out: (0..nb)
                .map(|_| UnsafeCell::new(Default::default()))
                .collect(),
            pass_out: (0..2 * nb)
                .map(|_| UnsafeCell::new(Default::default()))
                .collect(),
            poisoned: AtomicBool::new(false),
        }
    }

    fn step_done(&self, s: usize) -> bool {
        self.pass_done
            .iter()
            .all(|d| d.0.load(Ordering::Acquire) >= 2 * (s + 1))
    }

    /// Try the next unit of each block in `order`; whether one was done.
    fn work(&self, units: &U, order: &[usize]) -> bool {
        let mut did = false;
        for &b in order {
            did |= self.try_unit(units, b);
        }
        did
    }

    /// Claim and run block `b`'s next unit if its inputs are ready.
    fn try_unit(&self, units: &U, b: usize) -> bool {
        let u = self.claim[b].0.load(Ordering::Acquire);
        let (s, kind) = (u / 3, u % 3);
        if s >= self.max_steps {
            return false;
        }
        // OWN follows PAIR of the same block in the claim order, and the
        // block's PAIR is done when its OWN is claimable.
        let ready = match kind {
            0 => self.go.0.load(Ordering::Acquire) > s,
            1 => self.pair_done[b].0.load(Ordering::Acquire) > s,
            _ => self.pair_done[..b]
                .iter()
                .all(|d| d.0.load(Ordering::Acquire) > s),
        };
        if !ready
            || self.claim[b]
                .0
                .compare_exchange(u, u + 1, Ordering::AcqRel, Ordering::Relaxed)
                .is_err()
        {
            return false;
        }
        let run = std::panic::AssertUnwindSafe(|| {
            if kind == 0 {
                let r = units.pair(b, s);
                // SAFETY: this thread claimed the unit; see `Sync` above.
                unsafe { *self.pair_out[b].get() = r };
            } else {
                let part = PART[kind - 1];
                let r = units.pass(b, s, part, s + 1 < self.max_steps);
                unsafe { *self.pass_out[2 * b + kind - 1].get() = r };
            }
        });
        if std::panic::catch_unwind(run).is_err() {
            // Counted done all the same, so the leader stops waiting and
            // re-raises.
            self.poisoned.store(true, Ordering::Release);
        }
        if kind == 0 {
            self.pair_done[b].0.store(s + 1, Ordering::Release);
        } else {
            self.pass_done[b].0.fetch_add(1, Ordering::AcqRel);
        }
        true
    }

    /// A helper: work on the segment until the leader stops it. Spins while
    /// the next unit is microseconds away, yields the core when it waits
    /// longer (another simulation may need it).
    fn help(&self, units: &U, k: usize, threads: usize) {
        let order = preference(self.claim.len(), k, threads);
        let mut idle = 0u32;
        while !self.stop.0.load(Ordering::Acquire) {
            if self.work(units, &order) {
                idle = 0;
            } else {
                idle += 1;
                if idle < 20_000 {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    /// Checks the order constraints: each pass part that the PAIRs it needs
    /// are done, each PAIR that the previous step is done and that no part
    /// that needs it has run.
    struct Check {
        nb: usize,
        pair_steps: Vec<AtomicU64>,
        own_steps: Vec<AtomicU64>,
        cross_steps: Vec<AtomicU64>,
    }

    impl Check {
        fn new(nb: usize) -> Self {
            let zeros = || (0..nb).map(|_| AtomicU64::new(0)).collect();
            Check {
                nb,
                pair_steps: zeros(),
                own_steps: zeros(),
                cross_steps: zeros(),
            }
        }
    }

    impl Units for Check {
        type PairOut = u64;
        type PassOut = (u64, bool);
        fn pair(&self, b: usize, step: usize) -> u64 {
            let s = self.pair_steps[b].load(Ordering::SeqCst);
            assert_eq!(s, step as u64);
            for c in 0..self.nb {
                let own = self.own_steps[c].load(Ordering::SeqCst);
                let cross = self.cross_steps[c].load(Ordering::SeqCst);
                assert!(own == s || own == s + 1 && c != b, "pair {b}: own {c}");
                assert!(cross == s || cross == s + 1 && c < b, "pair {b}: cross {c}");
            }
            self.pair_steps[b].fetch_add(1, Ordering::SeqCst);
            s * 100 + b as u64
        }
        fn pass(&self, b: usize, step: usize, part: Part, fuse: bool) -> (u64, bool) {
            let (mine, needs) = match part {
                Part::Own => (&self.own_steps, b..b + 1),
                Part::Cross => (&self.cross_steps, 0..b + 1),
            };
            let s = mine[b].load(Ordering::SeqCst);
            assert_eq!(s, step as u64);
            for a in needs {
                assert_eq!(self.pair_steps[a].load(Ordering::SeqCst), s + 1, "pass {b}");
            }
            mine[b].fetch_add(1, Ordering::SeqCst);
            (
                s * 1000 + 10 * b as u64 + (part == Part::Cross) as u64,
                fuse,
            )
        }
    }

    fn run_with(threads: usize, nb: usize, max: usize, stop_at: usize) -> Vec<String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let units = Check::new(nb);
            let mut log = Vec::new();
            run_segment(&units, nb, max, |s, p, q| {
                log.push(format!("{s}: {p:?} {q:?}"));
                s + 1 < stop_at
            });
            log
        })
    }

    #[test]
    fn every_unit_once_in_dependency_order_for_any_pool() {
        for nb in [1, 2, 3, 5] {
            let serial = run_with(1, nb, 40, usize::MAX);
            assert_eq!(serial.len(), 40);
            assert!(serial[39].ends_with("false)]"), "last step not fused");
            assert!(serial[38].ends_with("true)]"), "other steps fused");
            for threads in [2, 3, 4] {
                for _ in 0..20 {
                    assert_eq!(run_with(threads, nb, 40, usize::MAX), serial);
                }
            }
            // Stopped early by the leader.
            let early = run_with(2, nb, 40, 7);
            assert_eq!(early, serial[..7]);
        }
    }

    #[test]
    fn a_crew_whose_helpers_cannot_start_still_finishes() {
        // Two pool threads, both leading a segment: each helper job waits
        // behind the other leader, so each leader does every unit itself.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let go = |nb: usize| {
                let units = Check::new(nb);
                let mut steps = 0;
                run_segment(&units, nb, 500, |_, _, _| {
                    steps += 1;
                    true
                });
                steps
            };
            let (a, b) = rayon::join(|| go(2), || go(3));
            assert_eq!((a, b), (500, 500));
        });
    }
}
