//! How the process runs its work: the threads a parallel section may use (`--jobs`)
//! and whether the process solves a single file.
//!
//! A parallel section ([`split`], [`each`], [`map`], [`join`]) runs on the pool of the
//! calling thread: inside a batch's pool, that pool; outside one, rayon's global pool,
//! sized once from [`set_threads`]. With one thread everything runs on the calling
//! thread, in order. The pieces of a section are computed by the same operations
//! whichever thread runs them and their results come back in the order of the pieces,
//! so a section's result does not depend on the threads.

use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Once;

/// The threads of the process outside a batch's pool (`--jobs`; 0: not set).
static THREADS: AtomicUsize = AtomicUsize::new(0);

/// Whether the work of this process is one file, its output printed right before the
/// process ends ([`set_single_run`]).
static SINGLE_RUN: AtomicBool = AtomicBool::new(false);

/// Sizes rayon's global pool the first time a parallel section runs outside a pool.
static GLOBAL_POOL: Once = Once::new();

/// Sets the threads a parallel section may use outside a batch's pool (the binary:
/// `--jobs N`, or the cores). One thread: every section runs on the calling thread.
pub fn set_threads(n: usize) {
    THREADS.store(n.max(1), Ordering::Relaxed);
}

/// The threads a parallel section started here may use: the size of the pool this
/// thread belongs to, else [`set_threads`]'s count (default: the cores).
pub fn threads() -> usize {
    if rayon::current_thread_index().is_some() {
        return rayon::current_num_threads();
    }
    match THREADS.load(Ordering::Relaxed) {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
}

/// Marks the process as one file's run (no batch): its results may be left to the
/// end of the process instead of being freed one by one.
pub fn set_single_run(on: bool) {
    SINGLE_RUN.store(on, Ordering::Relaxed);
}

/// Whether the process solves one file ([`set_single_run`]).
pub fn single_run() -> bool {
    SINGLE_RUN.load(Ordering::Relaxed)
}

/// Whether work of `size` units (at least `min` of them) is split across threads:
/// more than one thread is available ([`threads`]). Outside a pool, the first split
/// builds rayon's global pool with that many threads.
pub fn split(size: usize, min: usize) -> bool {
    if size < min {
        return false;
    }
    let n = threads();
    if n > 1 && rayon::current_thread_index().is_none() {
        GLOBAL_POOL.call_once(|| {
            // Already built (by an earlier caller of rayon): its size stands.
            let _ = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global();
        });
    }
    n > 1
}

/// `f(i)` for `i` in `0..n`, on the pool's threads when `parallel` (one piece per
/// task: the pieces are coarse), else in order on this thread; the results in the
/// order of `i` either way.
pub fn each<T: Send>(n: usize, parallel: bool, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if !parallel {
        return (0..n).map(f).collect();
    }
    (0..n).into_par_iter().with_max_len(1).map(f).collect()
}

/// [`each`] of fallible pieces: the results in order, or the error of the first
/// failing `i` (in parallel every piece runs to its end or its own error: a piece
/// after a failure meets the same used-up budget at its next spend).
pub fn map<T, E>(
    n: usize,
    parallel: bool,
    f: impl Fn(usize) -> Result<T, E> + Sync + Send,
) -> Result<Vec<T>, E>
where
    T: Send,
    E: Send,
{
    if !parallel {
        return (0..n).map(f).collect();
    }
    each(n, true, f).into_iter().collect()
}

/// `(a(), b())`, the two at once when `parallel`.
pub fn join<A, B>(
    parallel: bool,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B)
where
    A: Send,
    B: Send,
{
    if parallel {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(n: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    }

    /// In a pool of one thread (a `--jobs 1` batch's) nothing is split; in a pool of
    /// two, large work is split and runs on that pool's threads, its results in order.
    #[test]
    fn the_pool_a_section_starts_in_decides_its_threads() {
        pool(1).install(|| {
            assert_eq!(threads(), 1);
            assert!(!split(1 << 30, 1));
        });
        pool(2).install(|| {
            assert_eq!(threads(), 2);
            assert!(split(10, 10));
            assert!(!split(9, 10), "below the threshold");
            let ran = each(40, true, |i| (i, rayon::current_thread_index()));
            for (k, (i, worker)) in ran.into_iter().enumerate() {
                assert_eq!(i, k, "in order");
                assert!(worker.is_some_and(|w| w < 2), "piece {k} on {worker:?}");
            }
        });
    }

    /// Outside a pool, `--jobs 1` keeps every section on the calling thread.
    #[test]
    fn one_job_splits_nothing_outside_a_pool() {
        let before = THREADS.load(Ordering::Relaxed);
        set_threads(1);
        assert_eq!(threads(), 1);
        assert!(!split(1 << 30, 1));
        THREADS.store(before, Ordering::Relaxed);
    }

    /// `map` returns the error of the first failing piece on either route.
    #[test]
    fn map_returns_the_first_error_in_the_order_of_the_pieces() {
        let f = |i: usize| if i % 7 == 3 { Err(i) } else { Ok(i) };
        assert_eq!(map(20, false, f), Err(3));
        assert_eq!(pool(2).install(|| map(20, true, f)), Err(3));
        assert_eq!(pool(2).install(|| map(3, true, f)), Ok(vec![0, 1, 2]));
    }
}
