//! Scratch buffers that each worker thread keeps for the length of one parallel call.
//!
//! The tiled kernels need buffers of megabytes per task (a band of descriptor tiles, their
//! products). Allocated at the start of every task and freed at its end, while the tasks'
//! small results stay alive, they leave glibc's heap in holes that the small allocations
//! pin, and the process grew by tens of megabytes per task: 7 GB for a 410 MB descriptor
//! file (BENCHMARKS.md, "Peak memory"). Instead, a [`PerWorker`] is made for the call,
//! each worker makes its buffers once, on its first task, and reuses them for the others;
//! they are freed together when the call drops the [`PerWorker`]. The memory is then a few
//! buffers per thread, whatever the allocator makes of freed blocks.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

use rayon::prelude::*;

/// One value of `T` per worker thread of the current rayon pool (plus one shared by
/// callers outside it), each made on the worker's first use.
#[derive(Debug)]
pub struct PerWorker<T> {
    /// Each thread's values: one, or more after nested use (see [`PerWorker::with`]).
    slots: Vec<Mutex<Vec<T>>>,
}

impl<T> Default for PerWorker<T> {
    fn default() -> Self {
        PerWorker::new()
    }
}

impl<T> PerWorker<T> {
    /// Empty slots for the threads of the current rayon pool.
    pub fn new() -> Self {
        let slots = (0..=rayon::current_num_threads())
            .map(|_| Mutex::new(Vec::new()))
            .collect();
        PerWorker { slots }
    }

    /// Runs `f` with the calling worker's value, made by `make` on its first use.
    ///
    /// The value is taken out of its slot while `f` runs and put back after, so a task that
    /// the same thread takes up inside `f` (rayon steals work while it waits on a nested
    /// parallel call) makes a value of its own instead of waiting for this one; both are
    /// kept.
    pub fn with<R>(&self, make: impl FnOnce() -> T, f: impl FnOnce(&mut T) -> R) -> R {
        let last = self.slots.len() - 1;
        let k = rayon::current_thread_index().map_or(last, |i| i.min(last));
        let slot = &self.slots[k];
        let mut value = lock(slot).pop().unwrap_or_else(make);
        let result = f(&mut value);
        lock(slot).push(value);
        result
    }

    /// Every value made, by thread (their order says nothing about the tasks).
    pub fn into_values(self) -> Vec<T> {
        let slots = self.slots.into_iter();
        slots
            .flat_map(|s| s.into_inner().unwrap_or_else(|e| e.into_inner()))
            .collect()
    }
}

/// Runs `f` on every item of `items` in parallel, each call with its worker's scratch
/// value (made by `make` once per worker), and gives the error of the first failing item in
/// their order: items after a failed one are skipped, those before it still run, so which
/// error is reported does not depend on the threads.
pub fn try_for_each_in_order<I, S, E>(
    items: I,
    make: impl Fn() -> S + Sync,
    f: impl Fn(I::Item, &mut S) -> Result<(), E> + Sync,
) -> Result<(), E>
where
    I: IndexedParallelIterator,
    S: Send,
    E: Send,
{
    let workers = PerWorker::new();
    let first_failed = AtomicUsize::new(usize::MAX);
    let done: Vec<Result<(), E>> = items
        .enumerate()
        .map(|(i, item)| {
            if i > first_failed.load(Ordering::Relaxed) {
                return Ok(());
            }
            let one = workers.with(&make, |s| f(item, s));
            if one.is_err() {
                first_failed.fetch_min(i, Ordering::Relaxed);
            }
            one
        })
        .collect();
    done.into_iter().collect()
}

/// The slot, also after a panic in another task (the value is still a valid buffer).
fn lock<T>(slot: &Mutex<T>) -> MutexGuard<'_, T> {
    slot.lock().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_worker_makes_its_value_once() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let made = std::sync::atomic::AtomicUsize::new(0);
        let sums: Vec<usize> = pool.install(|| {
            let workers = PerWorker::new();
            (0..200usize)
                .into_par_iter()
                .map(|k| {
                    let make = || {
                        made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        Vec::new()
                    };
                    workers.with(make, |v: &mut Vec<usize>| {
                        v.clear();
                        v.extend(0..k);
                        v.iter().sum()
                    })
                })
                .collect()
        });
        assert_eq!(
            sums,
            (0..200)
                .map(|k: usize| k * k.saturating_sub(1) / 2)
                .collect::<Vec<_>>()
        );
        assert!(made.into_inner() <= 2);
    }

    #[test]
    fn the_first_failing_item_is_reported_whatever_the_threads() {
        for threads in [1, 2, 4] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let got = pool.install(|| {
                let items = (0..500usize).into_par_iter();
                try_for_each_in_order(
                    items,
                    || 0usize,
                    |k, seen| {
                        *seen += 1;
                        if k % 97 == 40 { Err(k) } else { Ok(()) }
                    },
                )
            });
            assert_eq!(got, Err(40), "{threads} threads");
        }
    }

    #[test]
    fn a_nested_use_on_the_same_thread_gets_a_value_of_its_own() {
        let workers: PerWorker<Vec<u8>> = PerWorker::new();
        let inner = workers.with(
            || vec![1],
            |outer| {
                outer.push(2);
                workers.with(|| vec![7], |v| v.clone())
            },
        );
        assert_eq!(inner, vec![7]);
        // Both values are kept.
        let mut values = workers.into_values();
        values.sort();
        assert_eq!(values, vec![vec![1, 2], vec![7]]);
    }
}
