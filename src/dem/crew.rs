//! Work distribution for a segment of steps (the steps between two
//! neighbour rebuilds).
//!
//! A step is one unit per block: the block's pair forces, then its particle
//! pass (walls, kicks and the next drift). The units of a step do not depend
//! on each other: a block's pairs read the kinematics the previous step
//! wrote, and its pass writes the other of two buffers (step/), so only
//! the next step waits for this one (one synchronisation per step).
//!
//! Handing each step to rayon afresh costs a fork, a join and usually a
//! futex wake-up of the sleeping worker: measured at about a fifth of the
//! run on two threads. The crew instead keeps its helpers spinning for the
//! whole segment and gives each thread its own blocks first, so a block's
//! particles stay in one core's cache from step to step; a thread takes
//! another's block only when it has nothing of its own left (a whole block
//! moved to another core costs more than it balances).
//!
//! No thread ever waits for another to *start*: the leader (the caller) can
//! claim every unit itself, so a helper whose pool is busy with other work
//! (several simulations in one pool) costs speed, never a deadlock. Each unit
//! writes only its own block's data and its own result slot, so the outcome
//! does not depend on who did which unit.

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

/// The work of a step, per block.
pub trait Units: Sync {
    type PairOut: Copy + Send + Default;
    type PassOut: Copy + Send + Default;
    /// Pair forces of block `b` in step `s` of the segment.
    fn pair(&self, b: usize, s: usize) -> Self::PairOut;
    /// Particle pass of block `b` in step `s`, after its pairs; `fuse`:
    /// also the next step's first half.
    fn pass(&self, b: usize, s: usize, fuse: bool) -> Self::PassOut;
}

/// Run up to `max_steps` steps of `nb` blocks; every step but the last of
/// the segment is fused. After each step (all its units done, nothing
/// running) the leader calls `after(step, pair results, pass results)`, in
/// block order; it returns whether to go on. Returns, with more than one
/// thread, each block's busy time in nanoseconds (for the next cut), else
/// nothing.
pub fn run_segment<U: Units>(
    units: &U,
    nb: usize,
    max_steps: usize,
    mut after: impl FnMut(usize, &[U::PairOut], &[U::PassOut]) -> bool,
) -> Vec<u64> {
    let threads = rayon::current_num_threads().min(nb);
    let mut pr = vec![U::PairOut::default(); nb];
    let mut qr = vec![U::PassOut::default(); nb];
    if threads < 2 || max_steps == 0 {
        for s in 0..max_steps {
            let fuse = s + 1 < max_steps;
            for b in 0..nb {
                pr[b] = units.pair(b, s);
                qr[b] = units.pass(b, s, fuse);
            }
            if !after(s, &pr, &qr) {
                break;
            }
        }
        return Vec::new();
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
                    idle_pause();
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
    sh.busy
        .iter()
        .map(|b| b.0.load(Ordering::Acquire))
        .collect()
}

/// Between two polls of a waiting thread: a run of pause hints rather than
/// one, so the waiting thread leaves the core's resources to a working
/// thread that may share it (a hyperthread, or a virtual CPU on one) and
/// polls the other threads' lines less often. About a microsecond at most
/// added to a wake-up; measured 0-5 % faster on two threads here (three
/// alternating A/B runs on this noisy two-core VM).
#[inline(always)]
fn idle_pause() {
    for _ in 0..16 {
        std::hint::spin_loop();
    }
}

/// One value alone on its cache lines, so polling it does not slow the
/// writes next to it.
#[repr(align(128))]
struct Line<T>(T);

struct Shared<U: Units> {
    /// Steps published by the leader: the units of step s may start once
    /// go > s.
    go: Line<AtomicUsize>,
    stop: Line<AtomicBool>,
    max_steps: usize,
    /// Steps of each block claimed so far.
    claim: Vec<Line<AtomicUsize>>,
    /// Steps of each block done.
    done: Vec<Line<AtomicUsize>>,
    /// Nanoseconds each block's units took.
    busy: Vec<Line<AtomicU64>>,
    pair_out: Vec<UnsafeCell<U::PairOut>>,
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
            done: lines(),
            busy: (0..nb).map(|_| Line(AtomicU64::new(0))).collect(),
            pair_out: (0..nb)
                .map(|_| UnsafeCell::new(Default::default()))
                .collect(),
            pass_out: (0..nb)
                .map(|_| UnsafeCell::new(Default::default()))
                .collect(),
            poisoned: AtomicBool::new(false),
        }
    }

    fn step_done(&self, s: usize) -> bool {
        self.done.iter().all(|d| d.0.load(Ordering::Acquire) > s)
    }

    /// Run units while any is ready, always the first ready one in `order`
    /// (so a thread finishes its own blocks before it takes another's);
    /// whether one was done.
    fn work(&self, units: &U, order: &[usize]) -> bool {
        let mut did = false;
        while order.iter().any(|&b| self.try_unit(units, b)) {
            did = true;
        }
        did
    }

    /// Claim and run block `b`'s next unit if its step has begun.
    fn try_unit(&self, units: &U, b: usize) -> bool {
        let s = self.claim[b].0.load(Ordering::Acquire);
        if s >= self.max_steps
            || self.go.0.load(Ordering::Acquire) <= s
            || self.claim[b]
                .0
                .compare_exchange(s, s + 1, Ordering::AcqRel, Ordering::Relaxed)
                .is_err()
        {
            return false;
        }
        let t0 = Instant::now();
        let run = std::panic::AssertUnwindSafe(|| {
            let p = units.pair(b, s);
            let q = units.pass(b, s, s + 1 < self.max_steps);
            // SAFETY: this thread claimed the unit; see `Sync` above.
            unsafe {
                *self.pair_out[b].get() = p;
                *self.pass_out[b].get() = q;
            }
        });
        if std::panic::catch_unwind(run).is_err() {
            // Counted done all the same, so the leader stops waiting and
            // re-raises.
            self.poisoned.store(true, Ordering::Release);
        }
        let ns = t0.elapsed().as_nanos() as u64;
        self.busy[b].0.fetch_add(ns, Ordering::Relaxed);
        self.done[b].0.store(s + 1, Ordering::Release);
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
                    idle_pause();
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

    /// Checks the order constraints: each pass that its block's pairs are
    /// done, each pair that every block's pass of the previous step is done.
    struct Check {
        nb: usize,
        pair_steps: Vec<AtomicU64>,
        pass_steps: Vec<AtomicU64>,
    }

    impl Check {
        fn new(nb: usize) -> Self {
            let zeros = || (0..nb).map(|_| AtomicU64::new(0)).collect();
            Check {
                nb,
                pair_steps: zeros(),
                pass_steps: zeros(),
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
                let pass = self.pass_steps[c].load(Ordering::SeqCst);
                assert!(pass == s || pass == s + 1 && c != b, "pair {b}: pass {c}");
            }
            self.pair_steps[b].fetch_add(1, Ordering::SeqCst);
            s * 100 + b as u64
        }
        fn pass(&self, b: usize, step: usize, fuse: bool) -> (u64, bool) {
            let s = self.pass_steps[b].load(Ordering::SeqCst);
            assert_eq!(s, step as u64);
            assert_eq!(self.pair_steps[b].load(Ordering::SeqCst), s + 1, "pass {b}");
            for c in 0..self.nb {
                let pair = self.pair_steps[c].load(Ordering::SeqCst);
                assert!(pair == s + 1 || pair == s && c != b, "pass {b}: pair {c}");
            }
            self.pass_steps[b].fetch_add(1, Ordering::SeqCst);
            (s * 1000 + 10 * b as u64, fuse)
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
