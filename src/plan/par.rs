//! Splitting planner work over threads: contiguous chunks on scoped threads,
//! results in the items' order, so a plan is the same on any thread count.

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
    let mut chunks = items.chunks(chunk_len(items.len(), threads));
    let first = chunks.next().unwrap_or(&[]);
    std::thread::scope(|s| {
        let rest: Vec<_> = chunks.map(|c| s.spawn(|| f(c))).collect();
        let mut out = vec![f(first)];
        out.extend(rest.into_iter().map(join));
        out
    })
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
    let mut chunks = items.chunks_mut(len);
    let first = chunks.next().unwrap_or_default();
    std::thread::scope(|s| {
        let rest: Vec<_> = chunks.map(|c| s.spawn(|| f(c))).collect();
        let mut out = vec![f(first)];
        out.extend(rest.into_iter().map(join));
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
}
