//! Parallel batches with output in the order of the items, in bounded memory.
//!
//! `jobs` workers (a rayon pool) take items in order from a shared source (a range of
//! indices, or a streamed list of names read as the workers ask for them); the calling
//! thread receives the results and hands them to `emit` in item order, each dropped
//! once emitted. A worker waits before taking item `i` while `i ≥ emitted + window`,
//! so at most `window` results are ever held (done but not yet emitted, or in
//! progress) and at most `window` items have been read from the source ahead of the
//! output: memory does not grow with the number of items. The item due next is always
//! in progress or done (items are taken in order), so the wait cannot deadlock. When
//! `emit` stops the run (a closed pipe), no further item is started and the items in
//! progress are finished and dropped.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Condvar, Mutex};

/// Results held at most per worker (done and waiting for an earlier one, or running).
const WINDOW_PER_JOB: usize = 4;

/// How far the emission has gone, shared by the workers.
struct Progress {
    emitted: Mutex<usize>,
    moved: Condvar,
    stop: AtomicBool,
}

impl Progress {
    /// Waits until item `i` is inside the window; false when the run stopped.
    fn wait_for(&self, i: usize, window: usize) -> bool {
        let mut emitted = self.emitted.lock().unwrap_or_else(|e| e.into_inner());
        while i >= *emitted + window && !self.stop.load(Ordering::Acquire) {
            emitted = self.moved.wait(emitted).unwrap_or_else(|e| e.into_inner());
        }
        !self.stop.load(Ordering::Acquire)
    }

    fn advance(&self, to: usize) {
        *self.emitted.lock().unwrap_or_else(|e| e.into_inner()) = to;
        self.moved.notify_all();
    }

    fn halt(&self) {
        self.stop.store(true, Ordering::Release);
        let _guard = self.emitted.lock().unwrap_or_else(|e| e.into_inner());
        self.moved.notify_all();
    }
}

/// The items not yet taken, and the index of the next one.
struct Source<I> {
    next: usize,
    items: I,
}

impl<I: Iterator> Source<I> {
    /// The next item and its index, once it is inside the window; `None` at the end of
    /// the items or when the run stopped. The source stays locked while its worker
    /// waits: the others would wait for a later item anyway.
    fn take(source: &Mutex<Self>, progress: &Progress, window: usize) -> Option<(usize, I::Item)> {
        let mut s = source.lock().unwrap_or_else(|e| e.into_inner());
        let i = s.next;
        if !progress.wait_for(i, window) {
            return None;
        }
        let item = s.items.next()?;
        s.next += 1;
        Some((i, item))
    }
}

/// Runs `work(i)` for `i` in `0..n` on `jobs` threads and calls `emit(i, result)` on
/// the calling thread in the order of `i`; the first error of `emit` stops the run and
/// is returned. One job runs everything on the calling thread.
pub fn run<T, E>(
    n: usize,
    jobs: usize,
    work: impl Fn(usize) -> T + Sync,
    mut emit: impl FnMut(usize, T) -> Result<(), E>,
) -> Result<(), E>
where
    T: Send,
{
    run_stream(0..n, jobs, |i, _| work(i), |i, _, t| emit(i, t))
}

/// [`run`] over the items of an iterator, read only as the workers take them (at most
/// the window ahead of the output): `work(i, &item)` on the workers, `emit(i, item,
/// result)` on the calling thread in the order of the items.
pub fn run_stream<S, T, E>(
    items: impl Iterator<Item = S> + Send,
    jobs: usize,
    work: impl Fn(usize, &S) -> T + Sync,
    mut emit: impl FnMut(usize, S, T) -> Result<(), E>,
) -> Result<(), E>
where
    S: Send,
    T: Send,
{
    let mut items = items.peekable();
    // One job or one item: in order on this thread, without starting a pool (its
    // threads cost about 1.5 ms of a 4 ms run); no thread to be had: the same.
    let first = items.next();
    let single = jobs <= 1 || items.peek().is_none();
    let pool = match (!single).then(|| rayon::ThreadPoolBuilder::new().num_threads(jobs).build()) {
        Some(Ok(pool)) => pool,
        _ => {
            return first
                .into_iter()
                .chain(items)
                .enumerate()
                .try_for_each(|(i, s)| {
                    let t = work(i, &s);
                    emit(i, s, t)
                })
        }
    };
    let window = jobs * WINDOW_PER_JOB;
    let source = Mutex::new(Source {
        next: 0,
        items: first.into_iter().chain(items).peekable(),
    });
    let progress = Progress {
        emitted: Mutex::new(0),
        moved: Condvar::new(),
        stop: AtomicBool::new(false),
    };
    let (tx, rx) = mpsc::channel::<(usize, S, T)>();
    pool.in_place_scope(|scope| {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (source, progress, work) = (&source, &progress, &work);
            scope.spawn(move |_| loop {
                let Some((i, s)) = Source::take(source, progress, window) else {
                    break;
                };
                let t = work(i, &s);
                if tx.send((i, s, t)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        let result = emit_in_order(rx, &mut emit, &progress);
        progress.halt();
        result
    })
}

/// Receives the results and emits them in order (a reorder buffer of at most `window`).
fn emit_in_order<S, T, E>(
    rx: mpsc::Receiver<(usize, S, T)>,
    emit: &mut impl FnMut(usize, S, T) -> Result<(), E>,
    progress: &Progress,
) -> Result<(), E> {
    let mut pending = BTreeMap::new();
    let mut due = 0;
    for (i, s, t) in rx {
        pending.insert(i, (s, t));
        while let Some((s, t)) = pending.remove(&due) {
            emit(due, s, t)?;
            due += 1;
            progress.advance(due);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn results_come_in_order_whatever_the_finishing_order() {
        for jobs in [1, 2, 3, 8] {
            let mut seen = Vec::new();
            let r: Result<(), ()> = run(
                200,
                jobs,
                |i| {
                    // Early items take longest, so later ones finish first.
                    std::thread::sleep(std::time::Duration::from_micros(
                        ((200 - i) % 7) as u64 * 50,
                    ));
                    i * 2
                },
                |i, t| {
                    assert_eq!(t, i * 2);
                    seen.push(i);
                    Ok(())
                },
            );
            assert!(r.is_ok());
            assert_eq!(seen, (0..200).collect::<Vec<_>>(), "jobs {jobs}");
        }
    }

    #[test]
    fn no_more_than_the_window_is_ever_held() {
        let held = AtomicUsize::new(0);
        let most = AtomicUsize::new(0);
        let r: Result<(), ()> = run(
            500,
            2,
            |i| {
                let now = held.fetch_add(1, Ordering::SeqCst) + 1;
                most.fetch_max(now, Ordering::SeqCst);
                // Item 0 is slow: everything else waits for it.
                if i == 0 {
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
                i
            },
            |_, _| {
                held.fetch_sub(1, Ordering::SeqCst);
                Ok(())
            },
        );
        assert!(r.is_ok());
        assert!(
            most.load(Ordering::SeqCst) <= 2 * WINDOW_PER_JOB,
            "{most:?}"
        );
    }

    #[test]
    fn a_streamed_source_is_read_at_most_the_window_ahead_of_the_output() {
        let read = AtomicUsize::new(0);
        let items = (0..2_000).inspect(|_| {
            read.fetch_add(1, Ordering::SeqCst);
        });
        let mut ahead = 0;
        let r: Result<(), ()> = run_stream(
            items,
            2,
            |i, s| {
                // The first item is slow: the others wait for it within the window.
                if i == 0 {
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
                *s
            },
            |i, s, t| {
                assert_eq!((i, s), (t, t));
                ahead = ahead.max(read.load(Ordering::SeqCst) - i);
                Ok(())
            },
        );
        assert!(r.is_ok());
        assert_eq!(read.load(Ordering::SeqCst), 2_000);
        // At most the window (held results) and the one being taken.
        assert!(ahead <= 2 * WINDOW_PER_JOB + 1, "{ahead} items read ahead");
    }

    #[test]
    fn an_emit_error_stops_the_run_early() {
        let started = AtomicUsize::new(0);
        let r = run(
            10_000,
            2,
            |i| {
                started.fetch_add(1, Ordering::SeqCst);
                i
            },
            |i, _| if i == 3 { Err(i) } else { Ok(()) },
        );
        assert_eq!(r, Err(3));
        assert!(started.load(Ordering::SeqCst) <= 4 + 2 * WINDOW_PER_JOB + 2);
    }
}
