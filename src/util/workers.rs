//! Runs spread over worker threads: each worker takes the next run when it
//! finishes one, so `n` workers keep `n` runs going and never more.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` on every index, `workers` at a time, in any order.
///
/// Parallel runs go on plain threads pulling from a shared counter, one run
/// per thread at a time: a simulator that uses a rayon pool of its own
/// inside a run must not be called from a rayon worker, which would start
/// further runs while it waits and interleave them all.
pub fn run_all<T: Send>(
    indices: &[usize],
    workers: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<(usize, T)> {
    let next = AtomicUsize::new(0);
    let out = Mutex::new(Vec::with_capacity(indices.len()));
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                while let Some(&i) = indices.get(next.fetch_add(1, Ordering::SeqCst)) {
                    let r = f(i);
                    out.lock().expect("no poisoned lock").push((i, r));
                }
            });
        }
    });
    out.into_inner().expect("no poisoned lock")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn no_more_than_the_workers_run_at_once_and_every_index_runs_once() {
        let (now, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let indices: Vec<usize> = (0..7).collect();
        let mut out = run_all(&indices, 2, |i| {
            let n = now.fetch_add(1, Ordering::SeqCst) + 1;
            most.fetch_max(n, Ordering::SeqCst);
            std::thread::sleep(Duration::from_millis(20));
            now.fetch_sub(1, Ordering::SeqCst);
            i * 10
        });
        out.sort();
        assert_eq!(out, (0..7).map(|i| (i, i * 10)).collect::<Vec<_>>());
        let most = most.load(Ordering::SeqCst);
        assert!(
            (1..=2).contains(&most),
            "{most} runs at once on two workers"
        );
    }
}
