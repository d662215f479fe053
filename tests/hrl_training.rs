//! Task training end to end: the high-level controller learns a toy task through fixed synthetic
//! motor primitives (past what a random controller can reach), a resumed run equals the
//! uninterrupted one bit for bit, and `quick` runs of the controller and of the SAC baseline work
//! on a real robot × task.

mod common;

use std::path::PathBuf;
use std::sync::Arc;

use cmsprl::env::{Env, EnvError, FnPolicy, Reset, RobotStep, Step, StepInfo, check_action};
use cmsprl::hrl::{self, HighLevel, HrlConfig, MotorPrimitives, RandomPrimitives, SkillEnv};
use cmsprl::rl::{self, EpisodeRow, SacConfig};
use cmsprl::robot::RobotModel;
use cmsprl::run::Preset;
use cmsprl::task::TaskEnv;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A toy task: s = (t / T, 1), s^e = (σ) with σ = ±1 drawn from the seed; +1 on every step whose
/// first torque points along σ by more than ½. T = 30 steps; the forward velocity of step t is t.
struct Sign {
    sign: f32,
    t: usize,
    score: u32,
}

impl Sign {
    const T: usize = 30;
    fn obs(&self) -> Vec<f32> {
        vec![self.t as f32 / Self::T as f32, 1.0]
    }
}

impl Env for Sign {
    fn obs_dim(&self) -> usize {
        2
    }
    fn task_features_dim(&self) -> usize {
        1
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn horizon(&self) -> usize {
        Self::T
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        self.sign = if ChaCha8Rng::seed_from_u64(seed).random::<bool>() { 1.0 } else { -1.0 };
        (self.t, self.score) = (0, 0);
        Ok(Reset { obs: self.obs(), task_features: vec![self.sign] })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        check_action(action, 2)?;
        let reward = if action[0] * self.sign > 0.5 { 1.0 } else { 0.0 };
        self.t += 1;
        self.score += reward as u32;
        let info = StepInfo {
            episode_step: self.t,
            score: self.score,
            robot: Some(RobotStep { forward_velocity: self.t as f64, ..RobotStep::default() }),
            ..StepInfo::default()
        };
        Ok(Step {
            obs: self.obs(),
            task_features: vec![self.sign],
            reward,
            terminated: false,
            truncated: self.t >= Self::T,
            info,
        })
    }
}

/// Fixed synthetic primitives: torques a = (z₀, (z₁ − z₂)/2), whatever the state. Only the first
/// latent direction is rewarded (along σ).
struct Fixed;

impl MotorPrimitives for Fixed {
    fn obs_dim(&self) -> usize {
        2
    }
    fn skill_dim(&self) -> usize {
        3
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn act(&mut self, _s: &[f32], z: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        action[0] = z[0];
        action[1] = 0.5 * (z[1] - z[2]);
        Ok(())
    }
}

fn toy_config(episodes: u64) -> HrlConfig {
    HrlConfig {
        sac: SacConfig {
            hidden_width: 32,
            hidden_depth: 2,
            batch_size: 64,
            critic_lr: 1e-3,
            actor_lr: 1e-3,
            alpha_lr: 1e-3,
            init_alpha: 0.05,
            ..SacConfig::default()
        },
        task_tower_width: 16,
        episodes,
        horizon: Sign::T,
        updates_per_episode: 20,
        random_episodes: 4,
        replay_capacity: 5_000,
        run: cmsprl::run::RunSettings {
            eval_every: 0,
            eval_episodes: 20,
            checkpoint_every: 5,
            seed: 1,
            ..HrlConfig::default().run
        },
        ..HrlConfig::default()
    }
}

fn new_sign() -> Sign {
    Sign { sign: 1.0, t: 0, score: 0 }
}

/// The mean score of a controller drawing z ~ U(−1, 1)^3 at each decision, on seeds 0..N−1.
fn random_controller_score(episodes: usize) -> f64 {
    let (mut env, mut prim) = (new_sign(), Fixed);
    let mut skill_env = SkillEnv::new(&mut env, &mut prim, 3, Sign::T);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut random = FnPolicy(|_: &[f32], z: &mut [f32]| {
        z.iter_mut().for_each(|v| *v = rng.random::<f32>() * 2.0 - 1.0);
        Ok(())
    });
    let report = rl::evaluate(&mut skill_env, episodes, |i| i as u64, &mut random).unwrap();
    report.mean_score
}

#[test]
fn the_controller_learns_the_rewarded_skill_direction() {
    let random = random_controller_score(200);
    // P(z₀ σ > ½) = ¼: about 7.5 of 30.
    assert!((5.0..10.0).contains(&random), "random controller scores {random}");
    let config = toy_config(40);
    let (mut agent, _) =
        hrl::train_controller(&mut new_sign(), &mut Fixed, &config, None, false, &mut |_| Ok(())).unwrap();
    let report = hrl::evaluate_controller(&mut new_sign(), &mut Fixed, &mut agent, &config, 20).unwrap();
    assert!(report.lengths.iter().all(|&l| l == Sign::T), "lengths {:?}", report.lengths);
    println!(
        "toy task: random controller {random:.2} / 30, trained controller {:.2} ± {:.2}",
        report.mean_score, report.std_score
    );
    // 24 of 30 needs z₀ σ > ½ on 8 of 10 decisions: a random controller gets there with
    // probability below 10⁻⁴ per episode.
    assert!(report.mean_score >= 24.0, "trained controller scores {} (random {random})", report.mean_score);
}

#[test]
fn evaluation_counts_control_steps_not_decisions() {
    // T = 7, k = 3: decisions over steps (1, 2, 3), (4, 5, 6), (7). Per control step the mean velocity
    // is 28 / 7 = 4; the mean of the three decisions' means would be (2 + 5 + 7) / 3.
    let (mut env, mut prim) = (new_sign(), Fixed);
    let mut skill_env = SkillEnv::new(&mut env, &mut prim, 3, 7);
    let report = rl::evaluate(&mut skill_env, 2, |i| i as u64, &mut cmsprl::env::ZeroPolicy).unwrap();
    assert_eq!(report.lengths, vec![7, 7]);
    assert_eq!(report.forward_velocities, vec![4.0, 4.0]);
}

/// Primitives that cannot act: their error ends the episode as an error, not as zero torques.
struct Broken;

impl MotorPrimitives for Broken {
    fn obs_dim(&self) -> usize {
        2
    }
    fn skill_dim(&self) -> usize {
        3
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn act(&mut self, _s: &[f32], _z: &[f32], _action: &mut [f32]) -> Result<(), EnvError> {
        Err(EnvError::Primitives("weights missing".into()))
    }
}

#[test]
fn a_failing_module_is_an_error() {
    let config = toy_config(1);
    let err = hrl::train_controller(&mut new_sign(), &mut Broken, &config, None, false, &mut |_| Ok(())).err().unwrap();
    assert!(err.to_string().contains("weights missing"), "{err}");
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-test-hrl-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn run(config: &HrlConfig, dir: &std::path::Path, resume: bool) -> (HighLevel, Vec<EpisodeRow>) {
    let mut rows = Vec::new();
    let (agent, _) = hrl::train_controller(&mut new_sign(), &mut Fixed, config, Some(dir), resume, &mut |r| {
        rows.push(EpisodeRow { updates_per_s: 0.0, episode_seconds: 0.0, ..r.clone() });
        Ok(())
    })
    .unwrap();
    (agent, rows)
}

#[test]
fn a_resumed_run_equals_the_uninterrupted_run() {
    let (whole_dir, part_dir) = (scratch("whole"), scratch("part"));
    let (whole, whole_rows) = run(&toy_config(10), &whole_dir, false);
    let (_, first) = run(&toy_config(5), &part_dir, false);
    let (resumed, rest) = run(&toy_config(10), &part_dir, true);
    assert_eq!(bits(whole.actor_params()), bits(resumed.actor_params()));
    for i in 0..2 {
        assert_eq!(bits(whole.critic_params(i)), bits(resumed.critic_params(i)));
        assert_eq!(bits(whole.critic_target_params(i)), bits(resumed.critic_target_params(i)));
    }
    assert_eq!(whole.log_alpha().to_bits(), resumed.log_alpha().to_bits());
    assert_eq!(first.into_iter().chain(rest).collect::<Vec<_>>(), whole_rows);
    // Loading the finished run gives the same controller back.
    let (mut loaded, saved, _, _) = hrl::load_controller(&whole_dir).unwrap();
    assert_eq!(bits(loaded.actor_params()), bits(whole.actor_params()));
    assert_eq!((saved.obs_dim, saved.task_features_dim, saved.skill_dim), (2, 1, 3));
    let a = hrl::evaluate_controller(&mut new_sign(), &mut Fixed, &mut loaded, &saved.config, 3).unwrap();
    let b = hrl::evaluate_controller(&mut new_sign(), &mut Fixed, &mut whole.clone(), &saved.config, 3).unwrap();
    assert_eq!(a, b);
    // Primitives of the wrong shape are a typed error.
    let mut wrong = RandomPrimitives::new(5, 3, 2, 8, 0).unwrap();
    let err =
        hrl::train_controller(&mut new_sign(), &mut wrong, &toy_config(1), None, false, &mut |_| Ok(())).err().unwrap();
    assert!(matches!(err, cmsprl::rl::TrainError::PrimitivesMismatch { what: "observation", .. }), "{err}");
    let bad = HrlConfig { k: 0, ..toy_config(1) };
    assert!(matches!(
        hrl::train_controller(&mut new_sign(), &mut Fixed, &bad, None, false, &mut |_| Ok(())),
        Err(cmsprl::rl::TrainError::BadConfig { .. })
    ));
    // A k past the episode, or one whose one-hot no memory holds, and a T past the environment's
    // episodes (n per T and the baseline's N₂ · T would count steps that never run) are refused,
    // as is a baseline budget that overflows, before anything is allocated.
    let refused = |config: &HrlConfig, name: &str| {
        let controller = hrl::train_controller(&mut new_sign(), &mut Fixed, config, None, false, &mut |_| Ok(()));
        let baseline = hrl::train_sac_baseline(&mut new_sign(), config, None, false, &mut |_| Ok(()));
        for err in [controller.err().unwrap(), baseline.err().unwrap()] {
            assert!(matches!(&err, cmsprl::rl::TrainError::BadConfig { name: n, .. } if *n == name), "{name}: {err}");
        }
    };
    refused(&HrlConfig { k: Sign::T + 1, ..toy_config(1) }, "k");
    refused(&HrlConfig { k: 5_000, horizon: 1_000_000, ..toy_config(1) }, "k");
    refused(&HrlConfig { horizon: Sign::T + 1, ..toy_config(1) }, "horizon");
    refused(&HrlConfig { episodes: 1 << 62, horizon: 8, k: 3, ..toy_config(1) }, "episodes");
    assert!("fast".parse::<Preset>().is_err());
    std::fs::remove_dir_all(&whole_dir).unwrap();
    std::fs::remove_dir_all(&part_dir).unwrap();
}

#[test]
fn quick_runs_on_walker_hurdles() {
    let model = Arc::new(RobotModel::load("walker").unwrap());
    let mut env = TaskEnv::new(model, "hurdles").unwrap();
    let (s, a) = (env.obs_dim(), env.action_dim());
    let mut prim = RandomPrimitives::new(s, 7, a, 32, 0).unwrap();
    let config = HrlConfig::preset(Preset::Quick);
    let dir = scratch("walker");
    let mut rows = Vec::new();
    let (mut agent, summary) = hrl::train_controller(&mut env, &mut prim, &config, Some(&dir), false, &mut |r| {
        rows.push(r.clone());
        Ok(())
    })
    .unwrap();
    assert_eq!(rows.len() as u64, config.episodes);
    assert!(rows.iter().all(|r| r.episode_length > 0 && r.episode_length <= config.horizon));
    assert!(rows.last().unwrap().updates > 0 && rows.last().unwrap().alpha > 0.0);
    assert_eq!(summary.progress.episodes, config.episodes);
    let report = hrl::evaluate_controller(&mut env, &mut prim, &mut agent, &config, 2).unwrap();
    assert_eq!(report.scores.len(), 2);
    assert!(dir.join("manifest.json").exists());
    // The SAC baseline at the quick budget: torques from s^+.
    let mut baseline_lengths = Vec::new();
    let base_dir = scratch("walker-sac");
    let (mut sac, _) = hrl::train_sac_baseline(&mut env, &config, Some(&base_dir), false, &mut |row| {
        baseline_lengths.push(row.episode_length);
        Ok(())
    })
    .unwrap();
    // The controller's budget in the controller's episodes: N₂ episodes of at most T steps.
    assert!(baseline_lengths.len() as u64 >= config.episodes, "baseline episodes {baseline_lengths:?}");
    assert!(baseline_lengths.iter().all(|&l| l <= config.horizon), "baseline episodes {baseline_lengths:?}");
    assert_eq!(sac.obs_dim(), s + 3);
    // On the controller's networks: s^e through the side tower.
    assert_eq!(sac.actor_net().side_cols(), s..s + 3);
    let base = hrl::evaluate_sac_baseline(&mut env, &mut sac, config.horizon, 2).unwrap();
    assert_eq!(base.scores.len(), 2);
    assert!(base.lengths.iter().all(|&l| l <= config.horizon));
    // The checkpoint loads back as the same two-tower agent; as plain D2RL networks it is refused.
    let (mut loaded, _) = hrl::load_sac_baseline(&base_dir).unwrap();
    assert_eq!(hrl::evaluate_sac_baseline(&mut env, &mut loaded, config.horizon, 2).unwrap(), base);
    let err = rl::load(&base_dir).err().expect("a two-tower run is not a D2RL run").to_string();
    assert!(err.contains("towers"), "{err}");
    // The controller's checkpoint is not a baseline's.
    assert!(hrl::load_sac_baseline(&dir).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&base_dir).unwrap();
}

#[test]
fn a_budget_in_control_steps_ends_exactly_where_it_ends() {
    // 75 control steps of 30-step episodes: two whole episodes and a last one cut at 15 steps, as the
    // SAC baseline's budget is cut; the episode count no longer matters.
    let config = HrlConfig { total_steps: Some(75), ..toy_config(1_000) };
    let mut lengths = Vec::new();
    let (_, summary) = hrl::train_controller(&mut new_sign(), &mut Fixed, &config, None, false, &mut |r| {
        lengths.push(r.episode_length);
        Ok(())
    })
    .unwrap();
    assert_eq!(lengths, vec![Sign::T, Sign::T, 15]);
    assert_eq!((summary.progress.env_steps, summary.progress.episodes), (75, 3));
}

#[test]
fn updates_per_horizon_are_earned_by_the_steps_an_episode_ran() {
    // 165 steps of 30-step episodes (T = 30, n = 20): five whole episodes and one cut at 15. The buffer
    // first holds a batch of 64 after the third episode (3 × 28 step-conditioned samples).
    let per_episode = |updates_per| {
        let config = HrlConfig { total_steps: Some(165), updates_per, ..toy_config(1_000) };
        let mut updates = Vec::new();
        hrl::train_controller(&mut new_sign(), &mut Fixed, &config, None, false, &mut |r| {
            updates.push(r.updates);
            Ok(())
        })
        .unwrap();
        updates
    };
    // The paper's n after every episode, the cut one included.
    assert_eq!(per_episode(hrl::UpdatesPer::Episode), vec![0, 0, 20, 20, 20, 20]);
    // n per T steps: the third episode makes up the two before it (3 × 20), the cut one earns 10.
    assert_eq!(per_episode(hrl::UpdatesPer::Horizon), vec![0, 0, 60, 20, 20, 10]);
    // What each schedule owes, by hand: 20 · 165 / 30 = 110 in all, less what was done.
    assert_eq!(hrl::UpdatesPer::Horizon.due(20, 30, 165, 100), 10);
    assert_eq!(hrl::UpdatesPer::Horizon.due(20, 30, 40, 30), 0);
    assert_eq!(hrl::UpdatesPer::Episode.due(20, 30, 165, 100), 20);
}
