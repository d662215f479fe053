//! The step-conditioned critic's samples (eq21, eq23, eq2344): every control step t of an episode,
//! with i = t mod k steps of its decision already executed, becomes one critic sample
//!
//!   G′_t = Σ_{j=0}^{m−1} γ^j r_{t+j} + γ^m V(s^+_{t+m}),   m = k − i,
//!
//! which bootstraps at the next decision point t + m = t + k − i (where V reads Q(·, ·, 0), eq22).
//!
//! Episode ends, for an episode of L control steps with final state s^+_L:
//! - a window the end cuts short (t + k − i > L) has m = L − t: the sum stops at the end;
//! - on termination the last window has no bootstrap (the terminal flag is set);
//! - on truncation (the horizon T, or the environment's own cut) it bootstraps from s^+_L with
//!   γ^{L−t}, as if a decision were taken there (docs/method.md "Episode ends": "the sum stops at the
//!   episode's end, and a terminated episode has no bootstrap").
//!
//! So every one of the L steps yields a usable sample; none is dropped. (The paper's count
//! T − (k − 1) is the number of full length-k windows; with the step index as an input each step's
//! window is only k − i long, and the cut windows at the end are kept with their truncated sums.)

use crate::rl::{ReplayBuffer, ReplayError, Transition};

use super::adapters::ControlStep;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EpisodeEnd {
    /// A terminal state (fall, lava): no bootstrap.
    Terminated,
    /// Cut at a horizon: bootstrap from the last state.
    Truncated,
}

/// One critic sample for control step `t`, with indices into the episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticSample {
    pub t: usize,
    /// i = t mod k: steps of the current decision already executed.
    pub i: usize,
    /// Σ_{j=0}^{m−1} γ^j r_{t+j}.
    pub reward_sum: f64,
    /// m: the bootstrap state is s^+_{t+m}.
    pub steps: usize,
    /// γ^m.
    pub discount: f64,
    /// s^+_{t+m} is terminal: no bootstrap.
    pub terminal: bool,
}

/// The critic samples of an episode with rewards `rewards` (r_0 … r_{L−1}), in step order. A k of
/// 0 (no decision ever) has none.
pub fn step_conditioned_samples(rewards: &[f64], end: EpisodeEnd, k: usize, gamma: f64) -> Vec<CriticSample> {
    if k == 0 {
        return Vec::new();
    }
    let len = rewards.len();
    (0..len)
        .map(|t| {
            let i = t % k;
            let steps = (k - i).min(len - t);
            let reward_sum = rewards[t..t + steps].iter().rev().fold(0.0, |acc, r| r + gamma * acc);
            CriticSample {
                t,
                i,
                reward_sum,
                steps,
                discount: gamma.powi(steps as i32),
                terminal: t + steps == len && end == EpisodeEnd::Terminated,
            }
        })
        .collect()
}

/// One finished episode as the high-level controller saw it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeLog {
    /// s^+_t and r^h_t of every control step.
    pub steps: Vec<ControlStep>,
    /// z^c of every decision: step t ran `skills[t / k]`.
    pub skills: Vec<Vec<f32>>,
    /// s^+_L, the state after the last step.
    pub final_obs: Vec<f32>,
}

/// The `extra` columns of a sample: the one-hot of i (k values), then the discount γ^m (the layout
/// `rl::StepConditioning` reads). An i past k (no step of a decision) sets no one-hot column.
pub fn sample_extra(i: usize, k: usize, discount: f64) -> Vec<f32> {
    let mut extra = vec![0.0; k + 1];
    if i < k {
        extra[i] = 1.0;
    }
    extra[k] = discount as f32;
    extra
}

/// Pushes an episode's critic samples into `replay` (obs s^+, action z^c, the reward sum, the
/// bootstrap state and `sample_extra`). Returns the number of samples pushed.
pub fn push_episode(
    replay: &mut ReplayBuffer,
    log: &EpisodeLog,
    end: EpisodeEnd,
    k: usize,
    gamma: f64,
) -> Result<usize, ReplayError> {
    // An episode log that does not hold a skill for each decision (or no decision at all) is refused.
    let decisions = if k == 0 { usize::MAX } else { log.steps.len().div_ceil(k) };
    if k == 0 || log.skills.len() < decisions {
        let why =
            format!("{} steps at k = {k} need {decisions} skills, the log holds {}", log.steps.len(), log.skills.len());
        return Err(ReplayError::BadState(why));
    }
    let rewards: Vec<f64> = log.steps.iter().map(|s| s.reward).collect();
    let samples = step_conditioned_samples(&rewards, end, k, gamma);
    for s in &samples {
        let next = log.steps.get(s.t + s.steps).map_or(&log.final_obs, |n| &n.obs);
        replay.push(&Transition {
            obs: &log.steps[s.t].obs,
            action: &log.skills[s.t / k],
            reward: s.reward_sum as f32,
            next_obs: next,
            terminated: s.terminal,
            extra: &sample_extra(s.i, k, s.discount),
        })?;
    }
    Ok(samples.len())
}
