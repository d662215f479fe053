//! Running a stretch of work on a rayon pool whose other workers stay awake.
//!
//! An update hands work to the second core many times (each `rayon::join` of docs/machine-time.md's
//! phase table) with short serial parts in between. A rayon worker that finds nothing to do soon
//! goes to sleep, and waking it again costs 50–90 µs on a small virtual machine: as much as the
//! half of a join it was woken for. [`install_awake`] keeps every other worker of the pool polling
//! for jobs while `body` runs, so a join's second half is picked up in well under a microsecond.
//! It changes where work runs, never how it is split, so results are bit for bit those of
//! [`rayon::ThreadPool::install`].
//!
//! The cost is that those workers use their cores all the while `body` runs, even in its serial
//! parts. So it polls only where the machine has a core for every worker of the pool and for each
//! thread the caller says runs beside it (the rollout thread of collect-ahead pre-training); on a
//! machine with fewer it installs as usual, and the workers sleep when idle.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Cores this process's polling pools hold now (each its threads and the threads beside it), so
/// that two stages side by side in one process (`grid --jobs 2`) do not both poll on a machine that
/// has cores for only one. Other processes are not seen.
static CORES_HELD: AtomicUsize = AtomicUsize::new(0);

/// Holds `n` of [`CORES_HELD`] until dropped.
struct Held(usize);

impl Held {
    /// Takes `n` cores if that leaves the count within `cores`.
    fn take(n: usize, cores: usize) -> Option<Held> {
        CORES_HELD
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |held| held.checked_add(n).filter(|&t| t <= cores))
            .ok()
            .map(|_| Held(n))
    }
}

impl Drop for Held {
    fn drop(&mut self) {
        CORES_HELD.fetch_sub(self.0, Ordering::AcqRel);
    }
}

/// Sets the flag when dropped, so the polling workers stop even when `body` panics (the scope
/// would otherwise wait for them forever).
struct StopOnDrop<'a>(&'a AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Runs `body` inside `pool`, as [`rayon::ThreadPool::install`] does, with the pool's other workers
/// polling for work until `body` returns instead of going to sleep. `beside`: how many threads
/// outside the pool also want a core meanwhile. A pool of one thread, or a machine without a free
/// core for each of them, just installs.
pub fn install_awake<R: Send>(pool: &rayon::ThreadPool, beside: usize, body: impl FnOnce() -> R + Send) -> R {
    let threads = pool.current_num_threads();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let held = if threads < 2 { None } else { Held::take(threads.saturating_add(beside), cores) };
    let Some(_held) = held else {
        return pool.install(body);
    };
    let others = threads - 1;
    pool.install(|| {
        let stop = AtomicBool::new(false);
        let home = rayon::current_thread_index();
        rayon::scope(|scope| {
            for _ in 0..others {
                let stop = &stop;
                scope.spawn(move |_| {
                    // The installing thread may run this itself (when it waits inside a join and
                    // finds it first); it must not poll, or nothing would go on to set `stop`.
                    if rayon::current_thread_index() == home {
                        return;
                    }
                    while !stop.load(Ordering::Acquire) {
                        if rayon::yield_now() != Some(rayon::Yield::Executed) {
                            std::hint::spin_loop();
                        }
                    }
                });
            }
            let _stop = StopOnDrop(&stop);
            body()
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    #[test]
    fn joins_inside_run_on_both_workers_and_return_the_body_value() {
        let pool = pool(2);
        let on_other = AtomicUsize::new(0);
        let home = pool.install(rayon::current_thread_index);
        let sum = install_awake(&pool, 0, || {
            let mut sum = 0u64;
            for i in 0..2000u64 {
                let (a, b) = rayon::join(
                    || i,
                    || {
                        if rayon::current_thread_index() != home {
                            on_other.fetch_add(1, Ordering::Relaxed);
                        }
                        // Long enough that the other worker can take it before `a`'s thread does.
                        (0..2000u64).fold(i, |s, k| s.wrapping_add(k * k))
                    },
                );
                sum = sum.wrapping_add(a).wrapping_add(b);
            }
            sum
        });
        let expected = (0..2000u64)
            .fold(0u64, |s, i| s.wrapping_add(i).wrapping_add((0..2000u64).fold(i, |t, k| t.wrapping_add(k * k))));
        assert_eq!(sum, expected);
        assert!(on_other.load(Ordering::Relaxed) > 0, "the second worker never took a job");
        // The pool is usable afterwards: the polling jobs ended.
        assert_eq!(pool.install(|| rayon::join(|| 1, || 2)), (1, 2));
    }

    #[test]
    fn a_panicking_body_stops_the_polling_workers() {
        let pool = pool(2);
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            install_awake(&pool, 0, || panic!("inside"))
        }));
        assert!(caught.is_err());
        assert_eq!(install_awake(&pool, 0, || 7), 7);
    }

    #[test]
    fn one_thread_just_installs() {
        let one = pool(1);
        assert_eq!(install_awake(&one, 0, rayon::current_thread_index), Some(0));
        // More threads beside it than the machine has cores: also just installs, and still runs.
        let two = pool(2);
        assert_eq!(install_awake(&two, usize::MAX, || rayon::join(|| 1, || 2)), (1, 2));
    }
}
