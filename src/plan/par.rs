//! Splitting planner work over threads: contiguous chunks on scoped threads,
//! results in the items' order, so a plan is the same on any thread count.

use std::sync::{Condvar, Mutex};

/// The threads [`super::run`] uses: the machine's parallelism, at most 8.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(8))
}

/// The chunk length that splits `n` items over `threads`.
fn chunk_len(n: usize, threads: usize) -> usize {
    n.div_ceil(threads.max(1)).max(1)
}

/// `f` on up to `threads` contiguous chunks of `items`, in order; the first
/// chunk runs on the calling thread.
pub fn map_chunks<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&[T]) -> R + Sync,
) -> Vec<R> {
    if threads <= 1 || items.len() <= 1 {
        return vec![f(items)];
    }
    run_chunks(items.chunks(chunk_len(items.len(), threads)), &f, &|_| true)
}

/// `f` on up to `threads` contiguous mutable chunks of `items`, in order.
pub fn for_chunks_mut<T: Send, R: Send>(
    items: &mut [T],
    threads: usize,
    f: impl Fn(&mut [T]) -> R + Sync,
) -> Vec<R> {
    if threads <= 1 || items.len() <= 1 {
        return vec![f(items)];
    }
    let len = chunk_len(items.len(), threads);
    run_chunks(items.chunks_mut(len), &f, &|_| true)
}

/// Items made one by one on the calling thread by `produce` (it hands each
/// to its argument) are taken by `f` on up to `threads − 1` scoped threads
/// while the next are made, and on the calling thread too once `produce`
/// returns. `f`'s results come back in the order the items were made, so
/// the outcome is the same on any thread count; with one thread (or none to
/// be had) every item is taken on the calling thread after `produce`.
pub fn pipeline<T: Send, R: Send, P>(
    threads: usize,
    produce: impl FnOnce(&mut dyn FnMut(T)) -> P,
    f: impl Fn(T) -> R + Sync,
) -> (P, Vec<R>) {
    if threads <= 1 {
        let mut items = Vec::new();
        let p = produce(&mut |t| items.push(t));
        return (p, items.into_iter().map(f).collect());
    }
    // The queue: items waiting (with their place in order), and whether
    // production has ended.
    let queue = Mutex::new((std::collections::VecDeque::<(usize, T)>::new(), false));
    let ready = Condvar::new();
    let lock = || queue.lock().unwrap_or_else(|e| e.into_inner());
    // Takes items until the queue is empty and closed; (place, result) pairs.
    let work = || {
        let mut out = Vec::new();
        loop {
            let mut q = lock();
            let item = loop {
                if let Some(it) = q.0.pop_front() {
                    break Some(it);
                }
                if q.1 {
                    break None;
                }
                q = ready.wait(q).unwrap_or_else(|e| e.into_inner());
            };
            drop(q);
            let Some((k, t)) = item else {
                return out;
            };
            out.push((k, f(t)));
        }
    };
    std::thread::scope(|s| {
        let workers: Vec<_> = (1..threads)
            .filter_map(|_| std::thread::Builder::new().spawn_scoped(s, work).ok())
            .collect();
        let mut made = 0usize;
        let p = produce(&mut |t| {
            lock().0.push_back((made, t));
            made += 1;
            ready.notify_one();
        });
        lock().1 = true;
        ready.notify_all();
        let mut all = work();
        for h in workers {
            all.extend(join(h));
        }
        all.sort_by_key(|(k, _)| *k);
        (p, all.into_iter().map(|(_, r)| r).collect())
    })
}

/// `f` on every chunk, results in order: the first chunk on the calling
/// thread, the others on scoped threads. A chunk whose thread cannot start
/// (the system is out of threads) runs on the calling thread instead, so a
/// plan never fails for want of threads. `try_thread(k)` says whether to try
/// a thread for chunk k at all (tests use it to take the inline path).
fn run_chunks<C: Send, R: Send>(
    chunks: impl Iterator<Item = C>,
    f: &(impl Fn(C) -> R + Sync),
    try_thread: &dyn Fn(usize) -> bool,
) -> Vec<R> {
    // Each chunk waits in a slot, so one whose thread did not start is still
    // here to run inline.
    let slots: Vec<Mutex<Option<C>>> = chunks.map(|c| Mutex::new(Some(c))).collect();
    let take = |slot: &Mutex<Option<C>>| slot.lock().unwrap_or_else(|e| e.into_inner()).take();
    std::thread::scope(|s| {
        let spawned: Vec<_> = slots
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, slot)| {
                try_thread(k)
                    .then(|| {
                        std::thread::Builder::new()
                            .spawn_scoped(s, || take(slot).map(f))
                            .ok()
                    })
                    .flatten()
            })
            .collect();
        let mut out = Vec::with_capacity(slots.len());
        out.extend(slots.first().and_then(take).map(f));
        for (slot, handle) in slots.iter().skip(1).zip(spawned) {
            out.extend(match handle {
                Some(h) => join(h),
                None => take(slot).map(f),
            });
        }
        out
    })
}

/// A scoped thread's result; its panic goes on in the caller.
fn join<R>(h: std::thread::ScopedJoinHandle<'_, R>) -> R {
    h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_keep_order_on_any_thread_count() {
        let items: Vec<usize> = (0..103).collect();
        for threads in [0, 1, 2, 3, 8, 200] {
            let sums: Vec<usize> = map_chunks(&items, threads, |c| c.to_vec())
                .into_iter()
                .flatten()
                .collect();
            assert_eq!(sums, items, "threads {threads}");
            let mut v = items.clone();
            for_chunks_mut(&mut v, threads, |c| c.iter_mut().for_each(|x| *x *= 2));
            assert!(v.iter().enumerate().all(|(i, x)| *x == 2 * i));
        }
        assert_eq!(map_chunks(&[] as &[u8], 4, |c| c.len()), vec![0]);
    }

    #[test]
    fn pipeline_keeps_the_order_of_production_on_any_thread_count() {
        for threads in [0, 1, 2, 3, 8] {
            let (made, out) = pipeline(
                threads,
                |push| {
                    for k in 0..200u64 {
                        push(k);
                    }
                    200
                },
                |k| {
                    // Uneven work, so that the threads finish out of order.
                    let mut x = k;
                    for _ in 0..(k % 7) * 1000 {
                        x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                    }
                    (k, x)
                },
            );
            assert_eq!(made, 200);
            let order: Vec<u64> = out.iter().map(|r| r.0).collect();
            assert_eq!(order, (0..200).collect::<Vec<_>>(), "threads {threads}");
        }
        let (_, none) = pipeline(2, |_| (), |k: u8| k);
        assert!(none.is_empty());
    }

    #[test]
    fn chunks_without_a_thread_run_inline_in_order() {
        let items: Vec<usize> = (0..50).collect();
        for pattern in [|_: usize| false, |k: usize| k.is_multiple_of(2)] {
            let out = run_chunks(
                items.chunks(7),
                &|c: &[usize]| c.iter().sum::<usize>(),
                &pattern,
            );
            let want: Vec<usize> = items.chunks(7).map(|c| c.iter().sum()).collect();
            assert_eq!(out, want);
        }
    }
}
