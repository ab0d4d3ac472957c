//! Scoped threads for the frequency-axis computations: results in the items' order, so a
//! computation gives the same result whatever the number of cores.

/// `f` of every item, one scoped thread per item (the callers pass at most one item per core).
pub(crate) fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    if items.len() <= 1 {
        return items.iter().map(&f).collect();
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = items.iter().map(|item| scope.spawn(|| f(item))).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    })
}

/// `f` of every item, the items cut into one contiguous chunk per core.
pub(crate) fn chunked_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, items.len().max(1));
    let chunk = items.len().div_ceil(threads).max(1);
    let chunks: Vec<&[T]> = items.chunks(chunk).collect();
    parallel_map(&chunks, |c| c.iter().map(&f).collect::<Vec<R>>()).into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both keep the items' order, for any number of items.
    #[test]
    fn maps_keep_the_order() {
        for n in [0, 1, 2, 3, 7, 100] {
            let items: Vec<usize> = (0..n).collect();
            let squares: Vec<usize> = items.iter().map(|i| i * i).collect();
            assert_eq!(chunked_map(&items, |i| i * i), squares, "{n} items");
            assert_eq!(parallel_map(&items[..n.min(4)], |i| i * i), squares[..n.min(4)], "{n} items");
        }
    }
}
