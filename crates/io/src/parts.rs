//! Work over the frames (or rows) of a file split into consecutive parts, each on a thread
//! of its own (crate-private): the TSV reader's data rows, the writers' frame rows. The one
//! way handpose-io splits work over the cores.
//!
//! Scoped `std` threads, not a pool: a caller may itself be a pool's worker (a batch), and
//! a part is milliseconds of work, against tens of microseconds to start a thread.

use std::ops::Range;
use std::sync::OnceLock;

/// The threads the machine offers (`available_parallelism`, read once: it reads the
/// cgroup's quota files).
pub(crate) fn threads() -> usize {
    static THREADS: OnceLock<usize> = OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, usize::from))
}

/// How many parts `n` items of which `min_per_part` are worth a thread are split into: two
/// per thread (a thread busy elsewhere leaves its second part to the others), up to 16,
/// and 1 (no thread) when there are fewer than `2 * min_per_part` items or one thread.
pub(crate) fn count(n: usize, min_per_part: usize) -> usize {
    let t = threads();
    if t < 2 || n < 2 * min_per_part.max(1) {
        1
    } else {
        (2 * t.min(8)).min(n / min_per_part.max(1))
    }
}

/// `0..n` split into `parts` consecutive ranges of about equal length (the first ones one
/// longer), none empty unless `n` is 0.
pub(crate) fn ranges(n: usize, parts: usize) -> Vec<Range<usize>> {
    let parts = parts.clamp(1, n.max(1));
    let (len, extra) = (n / parts, n % parts);
    let mut start = 0;
    (0..parts)
        .map(|i| {
            let end = start + len + usize::from(i < extra);
            let r = start..end;
            start = end;
            r
        })
        .collect()
}

/// `f` of each of the ranges [`count`]`(n, min_per_part)` splits `0..n` into, in order
/// ([`map_ranges`]).
pub(crate) fn map<T: Send>(
    n: usize,
    min_per_part: usize,
    f: impl Fn(Range<usize>) -> T + Sync,
) -> Vec<T> {
    map_ranges(ranges(n, count(n, min_per_part)), f)
}

/// `f` of each of `items`, in order, each on a thread of its own but the last (in this
/// thread): [`map_ranges`] over one-item ranges.
pub(crate) fn map_items<S: Sync, T: Send>(items: &[S], f: impl Fn(&S) -> T + Sync) -> Vec<T> {
    if items.is_empty() {
        return Vec::new();
    }
    map_ranges((0..items.len()).map(|i| i..i + 1).collect(), |r| {
        f(&items[r.start])
    })
}

/// `f` of each range of `ranges`, in order: the last range in this thread, the others on
/// scoped threads. The results are those of `f` over the ranges one after another, whatever
/// the split, when `f` of a range depends on nothing but its range. A panic of `f` is
/// resumed here; a range whose thread cannot be started is mapped in this thread.
pub(crate) fn map_ranges<T: Send>(
    mut ranges: Vec<Range<usize>>,
    f: impl Fn(Range<usize>) -> T + Sync,
) -> Vec<T> {
    let last = ranges.pop().unwrap_or(0..0);
    if ranges.is_empty() {
        return vec![f(last)];
    }
    let f = &f;
    std::thread::scope(|s| {
        // A part whose thread the system cannot start is done here, after the last one.
        let handles: Vec<_> = ranges
            .into_iter()
            .map(|r| {
                std::thread::Builder::new()
                    .spawn_scoped(s, {
                        let r = r.clone();
                        move || f(r)
                    })
                    .map_err(|_| r)
            })
            .collect();
        let tail = f(last);
        let mut out: Vec<T> = handles
            .into_iter()
            .map(|h| match h {
                Ok(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
                Err(r) => f(r),
            })
            .collect();
        out.push(tail);
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_everything_in_order() {
        for n in [0, 1, 2, 7, 100, 6000] {
            for parts in 1..20 {
                let r = ranges(n, parts);
                assert_eq!(r.first().map(|r| r.start), Some(0));
                assert_eq!(r.last().map(|r| r.end), Some(n));
                for w in r.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                    assert!(w[0].len() >= w[1].len() && w[0].len() <= w[1].len() + 1);
                }
                assert!(n == 0 || r.iter().all(|r| !r.is_empty()), "{n} {parts}");
            }
        }
    }

    #[test]
    fn any_split_maps_as_the_serial_loop() {
        for n in [0, 1, 5, 64, 1000, 6001] {
            for parts in [1, 2, 3, 4, 7, 16] {
                let out = map_ranges(ranges(n, parts), |r| r.map(|i| i * 3).collect::<Vec<_>>());
                assert_eq!(out.len(), parts.clamp(1, n.max(1)));
                let joined: Vec<usize> = out.into_iter().flatten().collect();
                assert_eq!(joined, (0..n).map(|i| i * 3).collect::<Vec<_>>());
            }
        }
        for n in [0, 1, 2, 9] {
            let items: Vec<usize> = (0..n).collect();
            assert_eq!(
                map_items(&items, |i| i * 3),
                (0..n).map(|i| i * 3).collect::<Vec<_>>()
            );
        }
        assert_eq!(count(10, 16), 1);
        assert!(count(6000, 256) <= 16);
    }
}
