//! [`train`]: SAC on any [`Env`], as a [`Job`] that a `run::Session` runs (episodes, evaluation,
//! checkpoints and resume are the run loop's). [`train_with`] is the same on other networks
//! ([`AgentNetworks`]: D2RL [`Mlp`]s, or [`TwoTower`]s for an observation that ends in task features).

use std::path::Path;
use std::time::Instant;

use rand::RngExt;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::checkpoint::{self, CheckpointError};
use super::policy::SacPolicy;
use super::replay::{ReplayBuffer, ReplayError, Transition};
use super::sac::{MAX_DEPTH, MAX_WIDTH, Sac, SacConfig, SacError, UpdateStats};
use crate::env::{Capped, Env, EnvError};
use crate::nn::{Mlp, Network, TowerShape, TwoTower};
use crate::run::{
    BlowupGuard, Cadence, EvalReport, EvalUnit, Every, Job, MAX_BUDGET, MAX_PER_EPISODE, Progress, RunError,
    RunSettings, Stream, evaluate,
};
use crate::run::{JobConfig, RunSummary, Session};
pub use crate::run::{episode_seed, eval_seed};

/// What a training job can fail with: SAC here, and the task stage's controller and SAC baseline
/// (`hrl`), which train the same agent through the same run loop.
#[derive(Debug, Error)]
pub enum TrainError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Sac(#[from] SacError),
    #[error(transparent)]
    Replay(#[from] ReplayError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("training setting {name} = {value} is invalid: {why}")]
    BadConfig { name: &'static str, value: String, why: &'static str },
    /// A task controller's frozen low-level module does not fit the environment it is to drive.
    #[error("the motor primitives' {what} dimension is {primitives}, the environment's is {env}")]
    PrimitivesMismatch { what: &'static str, env: usize, primitives: usize },
    #[error(transparent)]
    Run(#[from] RunError),
}

/// A network error in a training function is the agent's (so `?` works on `nn` results).
impl From<crate::nn::NnError> for TrainError {
    fn from(e: crate::nn::NnError) -> Self {
        TrainError::Sac(SacError::Nn(e))
    }
}

/// Largest replay buffer a config may ask for, in transitions.
pub const MAX_REPLAY: usize = 100_000_000;

/// When updates happen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpdateSchedule {
    /// `updates` updates after every `every` environment steps (standard SAC: 1 after every 1).
    EverySteps { every: u64, updates: u64 },
    /// n updates at the end of each episode (the paper's pre-training: n = 50 per episode).
    PerEpisode { updates: u64 },
}

/// Everything a training run needs; defaults are the paper's where it gives them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// SAC's own hyperparameters (γ, τ, learning rates, B, network sizes, α).
    pub sac: SacConfig,
    /// Environment steps to train for.
    pub total_steps: u64,
    /// Steps with uniform random actions before the policy acts (exploration warm-up).
    pub random_steps: u64,
    /// Transitions collected before the first update.
    pub learning_starts: u64,
    pub schedule: UpdateSchedule,
    /// Replay capacity in transitions.
    pub replay_capacity: usize,
    /// Seed, threads, checkpoints (every `checkpoint_every` episodes), evaluations (when an episode
    /// ends past a multiple of `eval_every` environment steps, N = `eval_episodes`) and the blow-up
    /// limit: the settings every job's run shares (`run::RunSettings`).
    pub run: RunSettings,
    /// Two-tower networks for an observation whose last columns are task features s^e (the task
    /// baseline's s^+); `None` (the default): D2RL networks over the whole observation.
    pub towers: Option<TaskTowers>,
    /// T: control steps per episode, at most the environment's horizon (`None`: the horizon).
    pub episode_steps: Option<usize>,
}

/// The two-tower layout of docs/method.md "Two-tower networks", for an agent observing s^+ = (s, s^e):
/// s (and, for the critics, the action) through the `sac.hidden_depth × sac.hidden_width` D2RL tower,
/// the last `task_features` columns through a `side_depth × side_width` tower, then a head of
/// `head_depth` hidden layers of `sac.hidden_width`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskTowers {
    /// dim s^e: the observation's trailing columns the side tower reads.
    pub task_features: usize,
    pub side_width: usize,
    pub side_depth: usize,
    pub head_depth: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            sac: SacConfig::default(),
            total_steps: 300_000,
            random_steps: 5_000,
            learning_starts: 5_000,
            schedule: UpdateSchedule::EverySteps { every: 1, updates: 1 },
            replay_capacity: 1_000_000,
            run: RunSettings { checkpoint_every: 10, eval_every: 10_000, eval_episodes: 10, ..RunSettings::default() },
            towers: None,
            episode_steps: None,
        }
    }
}

impl TrainConfig {
    pub fn validate(&self) -> Result<(), TrainError> {
        self.sac.validate()?;
        let bad = |name, value: String, why| Err(TrainError::BadConfig { name, value, why });
        if self.replay_capacity == 0 || self.replay_capacity > MAX_REPLAY {
            return bad("replay_capacity", self.replay_capacity.to_string(), "must be in 1..=100000000");
        }
        if self.total_steps == 0 {
            return bad("total_steps", "0".into(), "must be > 0");
        }
        if let Some((name, value, why)) = self.run.check(EvalUnit::Steps, false) {
            return bad(name, value, why);
        }
        if let UpdateSchedule::EverySteps { every: 0, .. } = self.schedule {
            return bad("schedule.every", "0".into(), "must be > 0");
        }
        if self.towers.is_some() && !self.sac.d2rl {
            return bad("sac.d2rl", "false".into(), "two-tower networks are D2RL (a plain MLP needs towers unset)");
        }
        if let Some(t) = &self.towers
            && (t.task_features == 0 || t.side_width == 0 || t.side_depth == 0 || t.head_depth == 0)
        {
            let value =
                format!("{} features, side {}x{}, head {}", t.task_features, t.side_depth, t.side_width, t.head_depth);
            return bad("towers", value, "task features, the side tower and the head must be > 0");
        }
        if self.episode_steps == Some(0) {
            return bad("episode_steps", "0".into(), "must be > 0");
        }
        // Upper bounds: a typo must be an error, not a run that never ends (an evaluation of 2⁶³
        // episodes hangs where it starts).
        let (every, updates) = match self.schedule {
            UpdateSchedule::EverySteps { every, updates } => (every, updates),
            UpdateSchedule::PerEpisode { updates } => (1, updates),
        };
        let bounded = [
            ("total_steps", self.total_steps, MAX_BUDGET, "must be at most 1e12"),
            ("random_steps", self.random_steps, MAX_BUDGET, "must be at most 1e12"),
            ("learning_starts", self.learning_starts, MAX_BUDGET, "must be at most 1e12"),
            ("schedule.every", every, MAX_BUDGET, "must be at most 1e12"),
            ("schedule.updates", updates, MAX_PER_EPISODE, "must be at most 1000000"),
            ("episode_steps", self.episode_steps.unwrap_or(0) as u64, MAX_PER_EPISODE, "must be at most 1000000"),
        ];
        for (name, v, max, why) in bounded {
            if v > max {
                return bad(name, v.to_string(), why);
            }
        }
        if let Some(t) = &self.towers
            && (t.side_width > MAX_WIDTH || t.side_depth > MAX_DEPTH || t.head_depth > MAX_DEPTH)
        {
            let value = format!("side {}x{}, head {}", t.side_depth, t.side_width, t.head_depth);
            return bad("towers", value, "at most 64 layers of 8192 units");
        }
        Ok(())
    }
}

/// The networks an agent of [`train_with`] is built on, from the run's config.
pub trait AgentNetworks: Network + Sized {
    /// A fresh agent for `obs_dim` observations and `action_dim` actions, seeded by the run's
    /// `Stream::Agent`.
    fn agent(obs_dim: usize, action_dim: usize, config: &TrainConfig) -> Result<Sac<Self>, TrainError>;
}

impl AgentNetworks for Mlp {
    fn agent(obs_dim: usize, action_dim: usize, config: &TrainConfig) -> Result<Sac<Self>, TrainError> {
        if let Some(t) = &config.towers {
            let value = format!("{} task features", t.task_features);
            return Err(TrainError::BadConfig { name: "towers", value, why: "a two-tower run: load it with TwoTower" });
        }
        Ok(Sac::new(obs_dim, action_dim, config.sac.clone(), config.run.stream_seed(Stream::Agent))?)
    }
}

impl AgentNetworks for TwoTower {
    fn agent(obs_dim: usize, action_dim: usize, config: &TrainConfig) -> Result<Sac<Self>, TrainError> {
        let t = config.towers.as_ref().ok_or(TrainError::BadConfig {
            name: "towers",
            value: "none".into(),
            why: "two-tower networks need the task-feature layout (a run of plain D2RL networks?)",
        })?;
        let s = obs_dim.checked_sub(t.task_features).filter(|&s| s > 0).ok_or_else(|| TrainError::BadConfig {
            name: "towers.task_features",
            value: t.task_features.to_string(),
            why: "must be smaller than the observation",
        })?;
        let c = &config.sac;
        let main = TowerShape { width: c.hidden_width, depth: c.hidden_depth };
        let side = TowerShape { width: t.side_width, depth: t.side_depth };
        let head = vec![c.hidden_width; t.head_depth];
        let sac_err = |e| TrainError::Sac(SacError::Nn(e));
        let actor = TwoTower::new(obs_dim, s..obs_dim, main, side, &head, 2 * action_dim).map_err(sac_err)?;
        let critic = TwoTower::new(obs_dim + action_dim, s..obs_dim, main, side, &head, 1).map_err(sac_err)?;
        Ok(Sac::with_networks(
            obs_dim,
            action_dim,
            actor,
            critic,
            None,
            c.clone(),
            config.run.stream_seed(Stream::Agent),
        )?)
    }
}

/// One `metrics.csv` row, written at the end of every training episode (`run::MetricsFile`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EpisodeRow {
    /// Environment steps so far.
    pub step: u64,
    pub episode: u64,
    pub episode_return: f64,
    pub episode_length: usize,
    /// Mean forward velocity over the episode, m/s.
    pub forward_velocity: f64,
    /// Means over this episode's updates (0 before learning starts).
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub alpha_loss: f64,
    pub alpha: f64,
    pub entropy: f64,
    pub updates: u64,
    /// Wall-clock rate of this episode's updates (not part of the deterministic state).
    pub updates_per_s: f64,
    /// Deterministic-policy evaluation, when one ran after this episode.
    pub eval_mean_return: Option<f64>,
    pub eval_std_return: Option<f64>,
    pub eval_forward_velocity: Option<f64>,
    /// The task score (`StepInfo::score`, count of +1 events) at the episode's end.
    pub score: f64,
    pub eval_mean_score: Option<f64>,
    pub eval_std_score: Option<f64>,
    /// Wall-clock seconds of the episode and its updates (not part of the deterministic state).
    pub episode_seconds: f64,
    /// Physics blow-ups in the episode (at its reset or in a step; a blow-up ends the episode).
    /// Last, so that a file from before it is a prefix of this schema and resumes.
    pub physics_blowups: u64,
}

impl EpisodeRow {
    /// Fills the evaluation columns from an evaluation run after this episode.
    pub fn set_eval(&mut self, report: &EvalReport) {
        self.eval_mean_return = Some(report.mean_return);
        self.eval_std_return = Some(report.std_return);
        self.eval_forward_velocity = Some(report.mean_forward_velocity);
        self.eval_mean_score = Some(report.mean_score);
        self.eval_std_score = Some(report.std_score);
    }
}

/// Running means of update statistics within an episode.
#[derive(Default)]
pub(crate) struct StatsMean {
    sum: UpdateStats,
    pub(crate) n: u64,
}

impl StatsMean {
    pub(crate) fn add(&mut self, s: &UpdateStats) {
        self.sum.critic_loss += s.critic_loss;
        self.sum.actor_loss += s.actor_loss;
        self.sum.alpha_loss += s.alpha_loss;
        self.sum.alpha += s.alpha;
        self.sum.entropy += s.entropy;
        self.n += 1;
    }
    pub(crate) fn fill(&self, row: &mut EpisodeRow) {
        let n = self.n.max(1) as f64;
        row.critic_loss = self.sum.critic_loss / n;
        row.actor_loss = self.sum.actor_loss / n;
        row.alpha_loss = self.sum.alpha_loss / n;
        row.alpha = self.sum.alpha / n;
        row.entropy = self.sum.entropy / n;
        row.updates = self.n;
    }
}

/// Loads a checkpoint directory written by [`train`]: the agent (weights, optimiser state, RNG), its
/// run's config, the manifest, and the replay buffer when one was saved.
pub fn load(dir: &Path) -> Result<(Sac, TrainConfig, checkpoint::Manifest, Option<ReplayBuffer>), TrainError> {
    load_with(dir)
}

/// [`load`] for a run on networks `N`.
pub fn load_with<N: AgentNetworks>(
    dir: &Path,
) -> Result<(Sac<N>, TrainConfig, checkpoint::Manifest, Option<ReplayBuffer>), TrainError> {
    let manifest = checkpoint::read_manifest(dir)?;
    let manifest_path = dir.join(checkpoint::MANIFEST);
    let config: TrainConfig = crate::run::settings::read_config(manifest.config.clone())
        .map_err(|e| CheckpointError::BadManifest(format!("config: {e}")))
        .and_then(|c: TrainConfig| {
            c.validate().map(|_| c).map_err(|e| CheckpointError::BadManifest(format!("config: {e}")))
        })
        .map_err(checkpoint::within(&manifest_path))?;
    let mut sac = N::agent(manifest.obs_dim, manifest.action_dim, &config)
        .map_err(|e| CheckpointError::BadManifest(format!("its agent cannot be built: {e}")))
        .map_err(checkpoint::within(&manifest_path))?;
    let replay = checkpoint::restore(dir, &manifest, &mut sac)?;
    Ok((sac, config, manifest, replay))
}

/// Trains SAC on `env` for `config.total_steps` steps and returns the trained agent, calling
/// `on_episode` with each episode's row (write it to `metrics.csv` with [`crate::run::MetricsFile`], drive a progress bar…).
///
/// With `checkpoint_dir`, checkpoints are written there; if it already holds a checkpoint and
/// `resume` is true, the run continues from it (its saved config wins over `config` except for
/// `total_steps` and `threads`, which may be changed to extend or re-thread a run).
pub fn train<E: Env + ?Sized>(
    env: &mut E,
    config: &TrainConfig,
    checkpoint_dir: Option<&Path>,
    resume: bool,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(Sac, RunSummary), TrainError> {
    train_with(env, config, checkpoint_dir, resume, on_episode)
}

/// An `on_episode` for [`train`] that says how a run goes, for a program that writes none of its
/// own: a line on stderr at most every `every` (and after the last step): steps done of `total_steps`,
/// episodes, the last episode's return and forward speed, the last evaluation, steps per second.
pub fn progress_lines(
    total_steps: u64,
    every: std::time::Duration,
) -> impl FnMut(&EpisodeRow) -> Result<(), TrainError> {
    let started = std::time::Instant::now();
    let mut last: Option<std::time::Instant> = None;
    move |row: &EpisodeRow| {
        let done = row.step >= total_steps;
        if done || last.is_none_or(|t| t.elapsed() >= every) {
            last = Some(std::time::Instant::now());
            let rate = row.step as f64 / started.elapsed().as_secs_f64().max(1e-9);
            let eval = row.eval_mean_return.map_or(String::new(), |r| format!(", evaluation return {r:.1}"));
            eprintln!(
                "{}/{total_steps} steps ({:.1} %), {} episodes, return {:.1}, speed {:.2} m/s{eval}, {rate:.0} steps/s",
                row.step,
                100.0 * row.step as f64 / total_steps.max(1) as f64,
                row.episode + 1,
                row.episode_return,
                row.forward_velocity
            );
        }
        Ok(())
    }
}

/// [`train`] on networks `N` (`config.towers` says their layout for [`TwoTower`]).
pub fn train_with<N: AgentNetworks, E: Env + ?Sized>(
    env: &mut E,
    config: &TrainConfig,
    checkpoint_dir: Option<&Path>,
    resume: bool,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(Sac<N>, RunSummary), TrainError> {
    train_session(&Session::detached(checkpoint_dir, resume), env, config, on_episode)
}

/// [`train_with`] as `session` runs it (a claimed run folder: `config.json` records `config`,
/// `metrics.csv` every row).
pub fn train_session<N: AgentNetworks, E: Env + ?Sized>(
    session: &Session,
    env: &mut E,
    config: &TrainConfig,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(Sac<N>, RunSummary), TrainError> {
    let (job, summary) = session.run(|from| SacJob::<N, E>::new(env, config, from), config, on_episode)?;
    Ok((job.sac, summary))
}

/// SAC training as a [`Job`]: one episode of environment steps with the schedule's updates.
pub struct SacJob<'e, N: AgentNetworks, E: Env + ?Sized> {
    env: Capped<'e, E>,
    config: TrainConfig,
    /// The resolved config as the checkpoint records it.
    config_json: serde_json::Value,
    sac: Sac<N>,
    replay: ReplayBuffer,
    progress: Progress,
    exact: bool,
    action: Vec<f32>,
    blowups: BlowupGuard,
}

impl<'e, N: AgentNetworks, E: Env + ?Sized> SacJob<'e, N, E> {
    /// A fresh run of `config` on `env`, or the run checkpointed in `resume_from` (its saved config
    /// wins over `config` except for what a resume may change, `run::resumed`: `total_steps` and
    /// `threads`).
    pub fn new(env: &'e mut E, config: &TrainConfig, resume_from: Option<&Path>) -> Result<Self, TrainError> {
        config.validate()?;
        let (obs_dim, action_dim) = (env.obs_dim(), env.action_dim());
        let mut config = config.clone();
        let (mut sac, replay, progress, exact) = match resume_from {
            Some(dir) => {
                let (sac, saved, manifest, replay) = load_with::<N>(dir)?;
                let found = (manifest.obs_dim, manifest.action_dim);
                let what = "environment dimensions (observation, action)";
                CheckpointError::unless_same(what, (obs_dim, action_dim), found)?;
                config = crate::run::resumed(&saved, &config, dir)?;
                config.validate()?;
                let replay = match replay {
                    Some(r) => r,
                    None => ReplayBuffer::new(config.replay_capacity, obs_dim, action_dim, 0)?,
                };
                (sac, replay, manifest.progress, manifest.exact_resume)
            }
            None => (
                N::agent(obs_dim, action_dim, &config)?,
                ReplayBuffer::new(config.replay_capacity, obs_dim, action_dim, 0)?,
                Progress::default(),
                true,
            ),
        };
        sac.set_threads(config.run.threads);
        // Episodes of the run's own T (a resumed run's saved one).
        let env = Capped::new(env, config.episode_steps.unwrap_or(usize::MAX));
        let config_json = serde_json::to_value(&config).expect("config serialises");
        let blowups = BlowupGuard::new(&config.run.blowups);
        let action = vec![0.0; action_dim];
        Ok(Self { env, config_json, sac, replay, progress, exact, action, blowups, config })
    }

    pub fn sac(&self) -> &Sac<N> {
        &self.sac
    }
}

impl<N: AgentNetworks, E: Env + ?Sized> Job for SacJob<'_, N, E> {
    type Row = EpisodeRow;
    type Error = TrainError;

    fn progress(&self) -> Progress {
        self.progress
    }
    fn cadence(&self) -> Cadence {
        let c = &self.config;
        Cadence {
            eval: (c.run.eval_every > 0).then_some(Every::Steps(c.run.eval_every)),
            checkpoint: Every::Episodes(c.run.checkpoint_every),
            threads: c.run.threads,
        }
    }
    fn finished(&self) -> bool {
        self.progress.env_steps >= self.config.total_steps
    }
    fn updates(&self) -> u64 {
        self.sac.updates()
    }
    fn exact(&self) -> bool {
        self.exact
    }

    fn episode(&mut self, pool: &rayon::ThreadPool) -> Result<EpisodeRow, TrainError> {
        let started = Instant::now();
        let Self { env, config, sac, replay, progress, action, blowups, .. } = self;
        let mut obs = env.reset(config.run.stream_seed(Stream::Episode(progress.episodes)))?.obs;
        let mut row = EpisodeRow { episode: progress.episodes, ..EpisodeRow::default() };
        let mut diverged = None;
        let mut stats = StatsMean::default();
        let mut update_time = 0.0;
        let mut run_updates = |sac: &mut Sac<N>, replay: &ReplayBuffer, n: u64| -> Result<(), TrainError> {
            let t = Instant::now();
            crate::nn::install_awake(pool, 0, || -> Result<(), SacError> {
                for _ in 0..n {
                    stats.add(&sac.update(replay)?);
                }
                Ok(())
            })?;
            update_time += t.elapsed().as_secs_f64();
            Ok(())
        };
        loop {
            if progress.env_steps < config.random_steps {
                let rng = sac.rng_mut();
                action.iter_mut().for_each(|a| *a = rng.random::<f32>() * 2.0 - 1.0);
            } else {
                let _span = crate::run::profile::span(crate::run::profile::Phase::Policy);
                sac.act(&obs, false, action)?;
            }
            let step = env.step(action)?;
            replay.push(&Transition {
                obs: &obs,
                action,
                reward: step.reward as f32,
                next_obs: &step.obs,
                terminated: step.terminated,
                extra: &[],
            })?;
            progress.env_steps += 1;
            row.episode_length += 1;
            row.episode_return += step.reward;
            row.forward_velocity += step.info.forward_velocity();
            row.score = step.info.score as f64;
            if step.info.diverged.is_some() {
                row.physics_blowups += 1;
                diverged = step.info.diverged.clone();
            }
            if let UpdateSchedule::EverySteps { every, updates } = config.schedule
                && progress.env_steps >= config.learning_starts
                && progress.env_steps % every == 0
            {
                run_updates(sac, replay, updates)?;
            }
            obs = step.obs;
            let out_of_steps = progress.env_steps >= config.total_steps;
            if step.terminated || step.truncated || row.episode_length >= env.horizon() || out_of_steps {
                break;
            }
        }
        // Before the episode's updates: a run that blows up too often stops rather than learn from it.
        blowups.record(row.physics_blowups, diverged.as_deref())?;
        if let UpdateSchedule::PerEpisode { updates } = config.schedule
            && progress.env_steps >= config.learning_starts
        {
            run_updates(sac, replay, updates)?;
        }
        progress.episodes += 1;
        row.step = progress.env_steps;
        row.forward_velocity /= row.episode_length as f64;
        stats.fill(&mut row);
        row.updates_per_s = if update_time > 0.0 { stats.n as f64 / update_time } else { 0.0 };
        row.episode_seconds = started.elapsed().as_secs_f64();
        Ok(row)
    }

    fn evaluate(&mut self, row: &mut EpisodeRow) -> Result<Option<EvalReport>, TrainError> {
        let run = &self.config.run;
        let mut policy = SacPolicy { sac: &mut self.sac, deterministic: true };
        let seeds = |i| run.stream_seed(Stream::Eval(i as u64));
        let report = evaluate(&mut self.env, run.eval_episodes, seeds, &mut policy)?;
        row.set_eval(&report);
        Ok(Some(report))
    }

    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        let kept = self.config.run.checkpoint_replay.then_some(&self.replay);
        checkpoint::save(dir, &self.sac, kept, self.progress, self.config_json.clone())?;
        Ok(())
    }
}

impl JobConfig for TrainConfig {
    const MAY_CHANGE: &'static [&'static str] = &["total_steps", "run.threads"];
    fn settings_mut(&mut self) -> &mut RunSettings {
        &mut self.run
    }
}

impl crate::run::Validate for TrainConfig {
    fn check(&self) -> Result<(), String> {
        self.validate().map_err(|e| e.to_string())
    }
}
