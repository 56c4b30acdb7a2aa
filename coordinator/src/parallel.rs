//! One pool pattern for the in-process commands (`trends`, `bench work-precision`): jobs taken
//! one at a time by whichever thread is free, so cases of very different cost balance.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `f(i)` for every `i` in `0..n` on `threads` threads (at least one); the results in index
/// order. A panic in `f` propagates when the threads are joined.
pub fn map<T: Send, F: Fn(usize) -> T + Sync>(n: usize, threads: usize, f: F) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = f(i);
                if let Ok(mut o) = out.lock() {
                    o[i] = Some(r);
                }
            });
        }
    });
    out.into_inner().unwrap_or_default().into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_index_once_in_order_whatever_the_threads() {
        for threads in [0, 1, 3, 8] {
            assert_eq!(super::map(20, threads, |i| i * i), (0..20).map(|i| i * i).collect::<Vec<_>>());
        }
        assert!(super::map(0, 2, |i| i).is_empty());
    }
}
