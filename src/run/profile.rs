//! Where a run's time goes: wall-clock time per [`Phase`] (updates, physics, sensing, s^e, the
//! policies' forward passes, I/O), summed over every thread while [`enable`] is on. Off by default:
//! a [`span`] then costs one relaxed atomic load, so the hot paths carry it always.
//!
//! Spans nest and count exclusive time: a SAC update inside a pre-training update step counts once,
//! as updates, and a policy's forward pass inside an environment step counts as the policy's, not
//! the step's. Threads add up: with pre-training's collector running beside the learner, the phases
//! sum to more than the wall time (`examples/where_time_goes.rs` reports shares of their sum).

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// What a stretch of a run's time is spent on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Gradient steps: SAC's critics, actor and α, the skill encoder's SD step, the discriminator's
    /// and APS's features' steps, the rewards recomputed for the batch.
    Updates,
    /// The physics steps of a control step, actuation included.
    Physics,
    /// The proprioceptive observation and φ(s′).
    Sensing,
    /// The task features s^e.
    TaskFeatures,
    /// The acting low-level policy's forward pass: the skill policy in pre-training, the frozen
    /// module under the controller, the SAC baseline's policy.
    Policy,
    /// The high-level controller's forward pass.
    Controller,
    /// Checkpoints, modules, metrics rows.
    Io,
}

impl Phase {
    pub const ALL: [Phase; 7] =
        [Phase::Updates, Phase::Physics, Phase::Sensing, Phase::TaskFeatures, Phase::Policy, Phase::Controller, Phase::Io];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Updates => "updates",
            Phase::Physics => "physics",
            Phase::Sensing => "sensing",
            Phase::TaskFeatures => "s^e",
            Phase::Policy => "policy",
            Phase::Controller => "controller",
            Phase::Io => "I/O",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

static ENABLED: AtomicBool = AtomicBool::new(false);
static NANOS: [AtomicU64; 7] = [const { AtomicU64::new(0) }; 7];

thread_local! {
    /// The open spans of this thread: their start and the time their inner spans took.
    static OPEN: RefCell<Vec<(Instant, u64)>> = const { RefCell::new(Vec::new()) };
    /// What this thread's spans counted (its part of [`NANOS`]).
    static THREAD_NANOS: RefCell<[u64; 7]> = const { RefCell::new([0; 7]) };
}

/// Starts counting (from zero).
pub fn enable() {
    reset();
    ENABLED.store(true, Ordering::Relaxed);
}

/// Stops counting; what was counted stays readable.
pub fn disable() {
    ENABLED.store(false, Ordering::Relaxed);
}

pub fn reset() {
    NANOS.iter().for_each(|n| n.store(0, Ordering::Relaxed));
    THREAD_NANOS.with(|t| *t.borrow_mut() = [0; 7]);
}

/// Seconds counted per phase on every thread, in [`Phase::ALL`]'s order.
pub fn seconds() -> [(Phase, f64); 7] {
    Phase::ALL.map(|p| (p, NANOS[p.index()].load(Ordering::Relaxed) as f64 * 1e-9))
}

/// [`seconds`] of the calling thread's spans only (since its last [`reset`]).
pub fn thread_seconds() -> [(Phase, f64); 7] {
    THREAD_NANOS.with(|t| {
        let t = t.borrow();
        Phase::ALL.map(|p| (p, t[p.index()] as f64 * 1e-9))
    })
}

/// A span of `phase`, counted until the guard drops (nothing while counting is off).
pub fn span(phase: Phase) -> Span {
    if !ENABLED.load(Ordering::Relaxed) {
        return Span { phase: None };
    }
    OPEN.with(|open| open.borrow_mut().push((Instant::now(), 0)));
    Span { phase: Some(phase) }
}

/// The guard [`span`] returns.
pub struct Span {
    phase: Option<Phase>,
}

impl Drop for Span {
    fn drop(&mut self) {
        let Some(phase) = self.phase else { return };
        OPEN.with(|open| {
            let mut open = open.borrow_mut();
            let Some((start, inner)) = open.pop() else { return };
            let total = start.elapsed().as_nanos() as u64;
            let exclusive = total.saturating_sub(inner);
            NANOS[phase.index()].fetch_add(exclusive, Ordering::Relaxed);
            THREAD_NANOS.with(|t| t.borrow_mut()[phase.index()] += exclusive);
            if let Some(parent) = open.last_mut() {
                parent.1 += total;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn busy(ms: u64) {
        let t = Instant::now();
        while t.elapsed().as_millis() < ms as u128 {
            std::hint::black_box(0);
        }
    }

    #[test]
    fn nested_spans_count_exclusive_time_and_nothing_counts_while_off() {
        // One test touches the global counters, so the parts run in order here.
        // This thread's counts: other tests' threads may run spans of their own meanwhile.
        reset();
        {
            let _off = span(Phase::Io);
            busy(2);
        }
        assert!(thread_seconds().iter().all(|&(_, s)| s == 0.0));
        enable();
        let started = Instant::now();
        {
            let _outer = span(Phase::Updates);
            busy(20);
            let _inner = span(Phase::Physics);
            busy(30);
        }
        let total = started.elapsed().as_secs_f64();
        disable();
        let s = thread_seconds();
        let (updates, physics) = (s[0].1, s[1].1);
        // The inner span's time is physics only, the outer keeps its own: together no more than
        // the whole, each at least what it waited.
        assert!(physics >= 0.030 && updates >= 0.020, "physics {physics}, updates {updates}");
        assert!(updates + physics <= total + 1e-6 && updates <= total - physics + 1e-6, "{updates} + {physics} > {total}");
        assert!(s[2..].iter().all(|&(_, v)| v == 0.0));
    }
}
