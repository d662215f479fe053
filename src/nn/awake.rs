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

/// Polls that find nothing between two offers of the core to the OS scheduler.
const IDLE_POLLS_PER_OS_YIELD: u32 = 64;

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
                    let mut idle = 0u32;
                    while !stop.load(Ordering::Acquire) {
                        if rayon::yield_now() == Some(rayon::Yield::Executed) {
                            idle = 0;
                            continue;
                        }
                        idle = idle.wrapping_add(1);
                        // Now and then the core is offered to whatever else is runnable on it
                        // (another process), which a system call costs well under a microsecond.
                        if idle.is_multiple_of(IDLE_POLLS_PER_OS_YIELD) {
                            std::thread::yield_now();
                        } else {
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
    fn joins_inside_give_the_body_value_and_the_workers_stop_after() {
        // Which worker takes which half depends on the machine's load, so only the results and
        // the pool's state afterwards are asserted.
        let pool = pool(2);
        let work = |i: u64| (0..2000u64).fold(i, |s, k| s.wrapping_add(k * k));
        let sum = install_awake(&pool, 0, || {
            (0..2000u64).fold(0u64, |sum, i| {
                let (a, b) = rayon::join(|| i, || work(i));
                sum.wrapping_add(a).wrapping_add(b)
            })
        });
        assert_eq!(sum, (0..2000u64).fold(0u64, |s, i| s.wrapping_add(i).wrapping_add(work(i))));
        // The polling jobs ended: the pool runs a join on its own afterwards, and again awake.
        assert_eq!(pool.install(|| rayon::join(|| 1, || 2)), (1, 2));
        assert_eq!(install_awake(&pool, 0, || rayon::join(|| 3, || 4)), (3, 4));
    }

    #[test]
    fn a_panicking_body_stops_the_polling_workers() {
        let pool = pool(2);
        let caught =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| install_awake(&pool, 0, || panic!("inside"))));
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
