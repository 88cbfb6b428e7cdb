//! Splitting planner work over threads: contiguous chunks on scoped threads,
//! results in the items' order, so a plan is the same on any thread count.

use std::sync::Mutex;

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
    fn chunks_without_a_thread_run_inline_in_order() {
        let items: Vec<usize> = (0..50).collect();
        for pattern in [|_: usize| false, |k: usize| k % 2 == 0] {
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
