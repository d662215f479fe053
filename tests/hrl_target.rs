//! The step-conditioned critic's target G′ (eq21, eq2344) on hand-built trajectories with k = 3:
//! the reward sums, discounts and bootstrap states of every step, episode ends included, and the
//! full target the learner computes against a hand computation from the public pieces.

mod common;

use cmsprl::hrl::target::{push_episode, sample_extra};
use cmsprl::hrl::{
    ControlStep, CriticSample, EpisodeEnd, EpisodeLog, HrlConfig, HrlRun, high_level_agent, step_conditioned_samples,
};
use cmsprl::nn::{GaussianCache, Matrix, Network, Precision, TanhGaussian, TwoTowerCache};
use cmsprl::rl::{Batch, ReplayBuffer, SacConfig};
use common::{random_vec, rng};
use faer::Par;

const K: usize = 3;
const GAMMA: f64 = 0.5;

fn sample(t: usize, reward_sum: f64, steps: usize, terminal: bool) -> CriticSample {
    CriticSample { t, i: t % K, reward_sum, steps, discount: GAMMA.powi(steps as i32), terminal }
}

#[test]
fn seven_steps_truncated_by_the_horizon() {
    let r = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    let got = step_conditioned_samples(&r, EpisodeEnd::Truncated, K, GAMMA);
    // By hand, γ = ½: windows [0, 1, 2], [3, 4, 5], [6] (cut by T = 7).
    let want = vec![
        sample(0, 1.0 + 0.5 * 2.0 + 0.25 * 3.0, 3, false), // bootstraps at s₃
        sample(1, 2.0 + 0.5 * 3.0, 2, false),              // at s₃
        sample(2, 3.0, 1, false),                          // at s₃
        sample(3, 4.0 + 0.5 * 5.0 + 0.25 * 6.0, 3, false), // at s₆
        sample(4, 5.0 + 0.5 * 6.0, 2, false),
        sample(5, 6.0, 1, false),
        sample(6, 7.0, 1, false), // cut window: γ¹ V(s₇), bootstrapped on truncation
    ];
    assert_eq!(got, want);
}

#[test]
fn termination_in_the_middle_of_a_window_drops_the_bootstrap() {
    // The same course, but the robot falls on step 5 (t = 4, i = 1 of the window [3, 4, 5]).
    let r = [1.0, 2.0, 3.0, 4.0, 5.0];
    let got = step_conditioned_samples(&r, EpisodeEnd::Terminated, K, GAMMA);
    let want = vec![
        sample(0, 2.75, 3, false),
        sample(1, 3.5, 2, false),
        sample(2, 3.0, 1, false),
        sample(3, 4.0 + 0.5 * 5.0, 2, true), // the sum stops at the end, no bootstrap
        sample(4, 5.0, 1, true),
    ];
    assert_eq!(got, want);
    // Terminated on the last step of a 7-step episode: only the cut window is terminal.
    let got = step_conditioned_samples(&[1.0; 7], EpisodeEnd::Terminated, K, GAMMA);
    assert_eq!(got.iter().map(|s| s.terminal).collect::<Vec<_>>(), [false, false, false, false, false, false, true]);
}

#[test]
fn every_step_of_an_episode_is_a_usable_sample() {
    // T control steps give T samples (none dropped): T − (k − 1) of them are full windows or their
    // tails, bootstrapping at a decision point inside the episode, and the rest are the last
    // window's, which bootstrap from s_T (truncation) or not at all (termination).
    for t_max in [1usize, 2, 3, 7, 9, 10, 1000] {
        let s = step_conditioned_samples(&vec![0.0; t_max], EpisodeEnd::Truncated, K, 0.99);
        assert_eq!(s.len(), t_max);
        let inside = s.iter().filter(|c| c.t + c.steps < t_max).count();
        let last_decision = (t_max - 1) / K * K;
        assert_eq!(inside, last_decision, "T = {t_max}");
        assert!(s.iter().all(|c| c.i == c.t % K && (c.t + c.steps) % K == 0 || c.t + c.steps == t_max));
        if t_max % K == 0 {
            assert_eq!(inside, t_max - K);
        }
    }
}

/// A 7-step episode with s^+ = (s₀, s₁, s^e) of distinct values and two decisions' skills.
fn episode() -> EpisodeLog {
    let mut r = rng(5);
    let obs = |r: &mut _| random_vec(r, 3, 1.0);
    EpisodeLog {
        steps: (0..7).map(|t| ControlStep { obs: obs(&mut r), reward: t as f64 + 1.0 }).collect(),
        skills: vec![vec![0.2, -0.4], vec![0.9, 0.1], vec![-0.7, 0.5]],
        final_obs: obs(&mut r),
    }
}

#[test]
fn the_learner_regresses_the_step_conditioned_target() {
    let config = HrlConfig {
        sac: SacConfig {
            gamma: GAMMA,
            hidden_width: 8,
            hidden_depth: 2,
            batch_size: 7,
            init_alpha: 0.3,
            // The hand computation below runs f32 products.
            precision: Precision::F32,
            ..SacConfig::default()
        },
        task_tower_width: 4,
        ..HrlConfig::default()
    };
    let run = HrlRun { config, obs_dim: 2, task_features_dim: 1, skill_dim: 2 };
    let mut agent = high_level_agent(&run).unwrap();
    let log = episode();
    let mut replay = ReplayBuffer::new(7, 3, 2, K + 1).unwrap();
    // A log short of a skill for its last decision, or a k of 0, is an error, not a panic; so are
    // the helpers' edge cases (no samples at k = 0, no one-hot column for an i past k).
    let short = EpisodeLog { skills: log.skills[..log.skills.len() - 1].to_vec(), ..log.clone() };
    let mut spare = ReplayBuffer::new(7, 3, 2, K + 1).unwrap();
    assert!(push_episode(&mut spare, &short, EpisodeEnd::Truncated, K, GAMMA).is_err());
    assert!(push_episode(&mut spare, &log, EpisodeEnd::Truncated, 0, GAMMA).is_err());
    assert!(step_conditioned_samples(&[1.0], EpisodeEnd::Truncated, 0, GAMMA).is_empty());
    assert_eq!(sample_extra(K, K, 0.5), [vec![0.0; K], vec![0.5]].concat());
    assert_eq!(push_episode(&mut replay, &log, EpisodeEnd::Truncated, K, GAMMA).unwrap(), 7);
    let mut batch = Batch::default();
    replay.sample(64, &mut rng(1), &mut batch).unwrap();
    // Stored rows are the steps in order: row t is step t. Check what each sample holds.
    let hand = step_conditioned_samples(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], EpisodeEnd::Truncated, K, GAMMA);
    for (row, &t) in batch.indices.iter().enumerate() {
        let next = log.steps.get(t + hand[t].steps).map_or(&log.final_obs, |s| &s.obs);
        assert_eq!(
            (0..3).map(|j| batch.next_obs.get(row, j)).collect::<Vec<_>>(),
            *next,
            "bootstrap state of step {t}"
        );
        assert_eq!((0..2).map(|j| batch.action.get(row, j)).collect::<Vec<_>>(), log.skills[t / K]);
        assert_eq!(
            (0..K + 1).map(|j| batch.extra.get(row, j)).collect::<Vec<_>>(),
            sample_extra(t % K, K, hand[t].discount)
        );
    }
    let eps = random_vec(&mut rng(2), batch.len() * 2, 1.0);
    agent.set_batch(&batch).unwrap();
    agent.set_noise(&eps);
    agent.compute_critic_target();
    // By hand: z′ = tanh(μ + σε) at s′, V(s′) = min_i Q̄ᵢ(s′, z′, one-hot 0) − α log ψ(z′|s′) (eq22),
    // G′ = Σ_{j<m} γ^j r_{t+j} + γ^m V(s′).
    let mut ac = TwoTowerCache::default();
    let head = agent.actor_net().forward(agent.actor_params(), &[&batch.next_obs], &mut ac, Par::Seq).clone();
    let mut g = GaussianCache::default();
    TanhGaussian::new(2).sample(head.view(), &eps, &mut g);
    let mut i0 = Matrix::zeros(batch.len(), K);
    i0.col_mut(0).fill(1.0);
    let q: Vec<Vec<f32>> = (0..2)
        .map(|c| {
            let mut cache = TwoTowerCache::default();
            agent
                .critic_net()
                .forward(agent.critic_target_params(c), &[&batch.next_obs, g.action(), &i0], &mut cache, Par::Seq)
                .data()
                .to_vec()
        })
        .collect();
    for (row, &t) in batch.indices.iter().enumerate() {
        let v = q[0][row].min(q[1][row]) as f64 - agent.alpha() * g.log_prob()[row] as f64;
        let want = hand[t].reward_sum + hand[t].discount * v;
        let got = agent.critic_targets()[row] as f64;
        assert!((got - want).abs() < 1e-5 * (1.0 + want.abs()), "step {t}: {got} vs {want}");
    }
}
