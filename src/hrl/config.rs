//! [`HrlConfig`]: every task-training hyperparameter, defaults = the paper's Table "Params2", and
//! the presets `quick | default | paper`.

use serde::{Deserialize, Serialize};

use crate::rl::TrainError;
use crate::rl::{SacConfig, TaskTowers, TrainConfig, UpdateSchedule};
use crate::run::{EvalUnit, Preset, RunSettings};

/// Task training of the high-level controller ψ_ω(z^c | s, s^e) (Algorithm 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HrlConfig {
    /// SAC's hyperparameters for ψ_ω and Q_υ: B = `batch_size` (Params2: 256), η₂ = the learning
    /// rates (3·10⁻⁴), γ (0.99), τ, α (automatic, target entropy −d_z). `hidden_width ×
    /// hidden_depth` is the proprioceptive D2RL tower (4 × 256).
    pub sac: SacConfig,
    /// The s^e tower: `task_tower_depth × task_tower_width` (2 × 64).
    pub task_tower_width: usize,
    pub task_tower_depth: usize,
    /// Hidden layers (of `sac.hidden_width`) in the head after the concatenated towers. Ours: 1 (the
    /// paper does not size the head; it must mix z^c with s^e, so it is not a single linear layer).
    pub head_depth: usize,
    /// N₂: training episodes. Params2: 10⁴.
    pub episodes: u64,
    /// A budget in control steps instead (not the paper's): training ends at exactly this many
    /// steps (the episode running then is cut, as at a time limit), however many episodes that
    /// takes, so a task whose episodes end early (a fall into a gap after 50 steps) is not starved.
    /// A resume to a larger budget continues from the cut, so it is not bit for bit the run trained
    /// to the larger budget from the start. `None`: N₂ episodes.
    pub total_steps: Option<u64>,
    /// T: control steps per episode (at most the environment's own horizon). Params2: 1000.
    pub horizon: usize,
    /// k: control steps per high-level decision. Params2: 3.
    pub k: usize,
    /// n: updates after each episode. Params2: 50.
    pub updates_per_episode: u64,
    /// What n is counted against: `episode` (Algorithm 2: n after every episode, however long), or
    /// `horizon` (not the paper's): n per T control steps, so an episode that ends after t steps earns
    /// n · t / T updates (the fraction carried over). With a budget in control steps, `horizon` buys
    /// every task the same updates per step; `episode` makes a task whose episodes end after 50 steps
    /// twenty times as costly per step as one that runs its 1000 (docs/method.md "Update schedule").
    pub updates_per: UpdatesPer,
    /// Episodes whose skills are drawn uniformly from [−1, 1]^{d_z} instead of from ψ (exploration
    /// warm-up; not in the paper, 0 there).
    pub random_episodes: u64,
    /// Replay capacity in critic samples (one per control step).
    pub replay_capacity: usize,
    /// Seed, threads, checkpoints (every `checkpoint_every` episodes, with the replay buffer when
    /// `checkpoint_replay`), evaluations of the deterministic controller (every `eval_every`
    /// episodes, N = `eval_episodes` with reset seeds `run::Stream::Eval`, as the SAC
    /// baseline's; the `eval` command uses 0..N−1) and the blow-up limit: the settings every job's
    /// run shares (`run::RunSettings`).
    pub run: RunSettings,
}

/// The most control steps per high-level decision: the critic's input holds a one-hot of k (the
/// paper's k is 3).
pub const MAX_K: usize = 1000;

impl Default for HrlConfig {
    fn default() -> Self {
        Self {
            sac: SacConfig::default(),
            task_tower_width: 64,
            task_tower_depth: 2,
            head_depth: 1,
            episodes: 10_000,
            total_steps: None,
            horizon: 1000,
            k: 3,
            updates_per_episode: 50,
            updates_per: UpdatesPer::Episode,
            random_episodes: 0,
            replay_capacity: 1_000_000,
            run: RunSettings { checkpoint_every: 50, eval_every: 100, eval_episodes: 10, ..RunSettings::default() },
        }
    }
}

/// What the controller's n updates are counted against ([`HrlConfig::updates_per`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum UpdatesPer {
    /// n after every episode (the paper).
    #[default]
    Episode,
    /// n per T control steps, earned by the steps each episode ran.
    Horizon,
}

impl UpdatesPer {
    /// The updates due after an episode that brought the run to `env_steps` steps, for a learner that
    /// has made `done` updates so far: n, or what n · env_steps / T leaves owed.
    pub fn due(self, n: u64, horizon: usize, env_steps: u64, done: u64) -> u64 {
        match self {
            Self::Episode => n,
            Self::Horizon => {
                let earned = u128::from(n) * u128::from(env_steps) / horizon.max(1) as u128;
                u64::try_from(earned).unwrap_or(u64::MAX).saturating_sub(done)
            }
        }
    }
}

impl HrlConfig {
    pub fn preset(preset: Preset) -> Self {
        match preset {
            Preset::Paper => Self::default(),
            // 300 episodes of 1000 steps: 3 % of Params2, about an hour on two cores.
            Preset::Default => {
                let run = RunSettings { eval_every: 25, checkpoint_every: 25, ..Self::default().run };
                Self { episodes: 300, random_episodes: 5, run, ..Self::default() }
            }
            // Seconds: tiny networks, short episodes.
            Preset::Quick => Self {
                sac: SacConfig { batch_size: 32, hidden_width: 32, hidden_depth: 2, ..SacConfig::default() },
                task_tower_width: 16,
                episodes: 4,
                horizon: 60,
                updates_per_episode: 5,
                random_episodes: 1,
                replay_capacity: 10_000,
                run: RunSettings { eval_every: 2, eval_episodes: 2, checkpoint_every: 2, ..Self::default().run },
                ..Self::default()
            },
        }
    }

    pub fn validate(&self) -> Result<(), TrainError> {
        self.sac.validate()?;
        let bad = |name, value: &dyn std::fmt::Display, why| {
            Err(TrainError::BadConfig { name, value: value.to_string(), why })
        };
        if !self.sac.d2rl {
            return bad(
                "sac.d2rl",
                &false,
                "the controller's two-tower networks are D2RL (a plain MLP is for SAC alone)",
            );
        }
        if self.episodes == 0 {
            return bad("episodes", &0, "must be > 0");
        }
        if self.total_steps == Some(0) {
            return bad("total_steps", &0, "must be > 0 (or absent: a budget in episodes)");
        }
        if self.k == 0 {
            return bad("k", &self.k, "must be > 0");
        }
        if self.horizon == 0 {
            return bad("horizon", &self.horizon, "must be > 0");
        }
        if self.task_tower_width == 0 || self.task_tower_depth == 0 {
            return bad("task_tower", &format!("{}x{}", self.task_tower_depth, self.task_tower_width), "must be > 0");
        }
        if self.head_depth == 0 {
            return bad("head_depth", &0, "must be > 0 (a linear head cannot mix z^c with s^e)");
        }
        // The critic reads i as a one-hot of k columns, and each replay sample keeps k + 1 values:
        // a k past the episode is one decision per episode, and a huge one no memory holds.
        if self.k > self.horizon {
            return bad("k", &self.k, "must be at most the horizon T (one decision per episode)");
        }
        let bounded = [
            ("horizon", self.horizon, 1_000_000),
            ("k", self.k, MAX_K),
            ("task_tower_width", self.task_tower_width, crate::rl::sac::MAX_WIDTH),
            ("task_tower_depth", self.task_tower_depth, crate::rl::sac::MAX_DEPTH),
            ("head_depth", self.head_depth, crate::rl::sac::MAX_DEPTH),
            ("replay_capacity", self.replay_capacity, crate::rl::train::MAX_REPLAY),
        ];
        for (name, v, max) in bounded {
            if v > max {
                return bad(name, &v, "is larger than this project allows (see HrlConfig::validate)");
            }
        }
        if self.replay_capacity < self.sac.batch_size {
            return bad("replay_capacity", &self.replay_capacity, "must hold at least one batch (sac.batch_size)");
        }
        if let Some((name, value, why)) = self.run.check(EvalUnit::Episodes, false) {
            return bad(name, &value, why);
        }
        // Counts a typo could make endless (an evaluation of 2⁶³ episodes hangs where it starts).
        use crate::run::{MAX_BUDGET, MAX_PER_EPISODE};
        let counts = [
            ("episodes", self.episodes, MAX_BUDGET),
            ("total_steps", self.total_steps.unwrap_or(0), MAX_BUDGET),
            ("updates_per_episode", self.updates_per_episode, MAX_PER_EPISODE),
            ("random_episodes", self.random_episodes, MAX_BUDGET),
        ];
        for (name, v, max) in counts {
            if v > max {
                return bad(name, &v, "is larger than this project allows (see HrlConfig::validate)");
            }
        }
        Ok(())
    }

    /// Refuses a T longer than the environment's episodes (`env_horizon` control steps): the run
    /// would be cut at the environment's end while its update schedule (n per T) and the SAC
    /// baseline's budget (N₂ · T) counted T.
    pub fn check_env_horizon(&self, env_horizon: usize) -> Result<(), TrainError> {
        if self.horizon > env_horizon {
            return Err(TrainError::BadConfig {
                name: "horizon",
                value: format!("{} (the environment's episodes are {env_horizon} control steps)", self.horizon),
                why: "must be at most the environment's episode length (give the config that `horizon`)",
            });
        }
        Ok(())
    }

    /// The SAC baseline at the same budget: SAC from scratch on torques with s^+ (through
    /// [`super::ConcatObs`]) on the controller's networks (docs/method.md "Baselines and ablations":
    /// "all on the same networks"; the last `task_features` columns of s^+ through the side tower),
    /// `total_steps` (or N₂ · T) environment steps in episodes of T, the same γ, B and learning
    /// rates, updated as the reference implementation does (Spinning Up: 50 updates every 50 steps
    /// after a random warm-up) because Params2's n = 50 per episode is a high-level schedule.
    pub fn sac_baseline(&self, task_features: usize) -> TrainConfig {
        let total_steps = self.total_steps.unwrap_or(self.episodes.saturating_mul(self.horizon as u64));
        let warmup = (total_steps / 10).min(10_000);
        TrainConfig {
            sac: self.sac.clone(),
            total_steps,
            random_steps: warmup,
            learning_starts: warmup.min(1000),
            schedule: UpdateSchedule::EverySteps { every: 50, updates: 50 },
            replay_capacity: self.replay_capacity,
            // The controller evaluates every `eval_every` episodes of T steps; SAC counts in steps.
            run: RunSettings {
                eval_every: self.run.eval_every.saturating_mul(self.horizon as u64),
                ..self.run.clone()
            },
            episode_steps: Some(self.horizon),
            towers: Some(TaskTowers {
                task_features,
                side_width: self.task_tower_width,
                side_depth: self.task_tower_depth,
                head_depth: self.head_depth,
            }),
        }
    }
}

impl crate::run::JobConfig for HrlConfig {
    const MAY_CHANGE: &'static [&'static str] = &["episodes", "total_steps", "run.threads"];
    fn settings_mut(&mut self) -> &mut RunSettings {
        &mut self.run
    }
}

impl crate::run::Validate for HrlConfig {
    fn check(&self) -> Result<(), String> {
        self.validate().map_err(|e| e.to_string())
    }
}
