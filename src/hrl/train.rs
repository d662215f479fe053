//! Algorithm 2: task training of the high-level controller, its evaluation, and loading a trained
//! run back.
//!
//! The learner is `rl::Sac` on two-tower networks with step conditioning: ψ_ω(z^c | s^+) is its
//! actor, Q_υ(s^+, z^c, i) its twin critics, and the batch's `extra` columns carry one-hot(i) and
//! the sample's discount (`target::sample_extra`), so the critic regresses G′ of eq2344 (eq23) and
//! the actor minimises eq24 with Q(s^+, z, 0).
//!
//! Training is a [`Job`] that a `run::Session` runs: episode `e` is reset with the run's stream
//! `run::Stream::Episode(e)`, updates run after each episode, and checkpoints are taken at episode ends, so a run resumed
//! from a checkpoint with its replay buffer continues bit for bit.

use std::path::Path;
use std::time::Instant;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::adapters::{ConcatObs, SkillEnv};
use super::config::HrlConfig;
use super::target::{EpisodeEnd, EpisodeLog, push_episode};
use crate::env::Env;
use crate::env::{Capped, EnvError, MotorPrimitives, Policy};
use crate::nn::{TowerShape, TwoTower};
use crate::rl::TrainError;
use crate::rl::checkpoint::{self, CheckpointError};
use crate::rl::train::StatsMean;
use crate::rl::{EpisodeRow, ReplayBuffer, Sac, SacError, StepConditioning};
use crate::run::{Cadence, EvalReport, Every, Job, Progress, RunSummary, Session, Stream, evaluate as rl_evaluate};

/// The high-level learner: SAC on two-tower networks with a step-conditioned critic.
pub type HighLevel = Sac<TwoTower>;

/// What a checkpoint's manifest records about a task-training run (its `config` field): the
/// resolved config and the dimensions the networks were built for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HrlRun {
    pub config: HrlConfig,
    /// dim s.
    pub obs_dim: usize,
    /// dim s^e.
    pub task_features_dim: usize,
    /// d_z.
    pub skill_dim: usize,
}

impl HrlRun {
    /// The record in a checkpoint's manifest, also as written before the run-settings block (the
    /// config's run settings at its top level).
    pub fn read(mut value: serde_json::Value) -> Result<Self, String> {
        if let Some(config) = value.get_mut("config") {
            crate::run::settings::lift_json(config, None)?;
        }
        serde_json::from_value(value).map_err(|e| e.to_string())
    }
}

/// Builds ψ_ω and Q_υ: the proprioceptive input (and, for Q, z^c and one-hot(i)) through the
/// `hidden_depth × hidden_width` D2RL tower, s^e through the `task_tower` tower, then the head
/// (`head_depth` hidden layers of `hidden_width`).
pub fn high_level_agent(run: &HrlRun) -> Result<HighLevel, TrainError> {
    let c = &run.config;
    c.validate()?;
    let (s, se, dz, k) = (run.obs_dim, run.task_features_dim, run.skill_dim, c.k);
    // A run record or checkpoint gives these; the towers are sized from them.
    let max = crate::rl::sac::MAX_DIM;
    if s > max || se > max || dz > max {
        let value = format!("{s}/{se}/{dz}");
        let why = "at most 2^20 each";
        return Err(TrainError::Sac(SacError::BadConfig { name: "obs_dim/task_features_dim/skill_dim", value, why }));
    }
    let main = TowerShape { width: c.sac.hidden_width, depth: c.sac.hidden_depth };
    let side = TowerShape { width: c.task_tower_width, depth: c.task_tower_depth };
    let sac_err = |e| TrainError::Sac(SacError::Nn(e));
    let head = vec![c.sac.hidden_width; c.head_depth];
    let actor = TwoTower::new(s + se, s..s + se, main, side, &head, 2 * dz).map_err(sac_err)?;
    let critic = TwoTower::new(s + se + dz + k, s..s + se, main, side, &head, 1).map_err(sac_err)?;
    let mut at_decision = vec![0.0; k];
    at_decision[0] = 1.0;
    let conditioning = StepConditioning { at_decision };
    Ok(Sac::with_networks(
        s + se,
        dz,
        actor,
        critic,
        Some(conditioning),
        c.sac.clone(),
        c.run.stream_seed(Stream::Agent),
    )?)
}

/// The primitives must read the environment's s and write its actions.
pub fn check_primitives<E: Env + ?Sized, M: MotorPrimitives + ?Sized>(
    env: &E,
    primitives: &M,
) -> Result<(), TrainError> {
    let dims = |what, env_dim: usize, primitives_dim: usize| {
        if env_dim == primitives_dim {
            Ok(())
        } else {
            Err(TrainError::PrimitivesMismatch { what, env: env_dim, primitives: primitives_dim })
        }
    };
    dims("observation", env.obs_dim(), primitives.obs_dim())?;
    dims("action", env.action_dim(), primitives.action_dim())?;
    if primitives.skill_dim() == 0 {
        return Err(TrainError::PrimitivesMismatch { what: "skill", env: 1, primitives: 0 });
    }
    Ok(())
}

/// Loads a task-training checkpoint directory: the agent (weights, optimiser state, RNG), the run
/// record, the manifest and the replay buffer when one was saved.
pub fn load_controller(
    dir: &Path,
) -> Result<(HighLevel, HrlRun, checkpoint::Manifest, Option<ReplayBuffer>), TrainError> {
    let manifest = checkpoint::read_manifest(dir)?;
    let run = HrlRun::read(manifest.config.clone())
        .map_err(|e| CheckpointError::BadManifest(format!("task-training config: {e}")))
        .map_err(checkpoint::within(&dir.join(checkpoint::MANIFEST)))?;
    let mut agent = high_level_agent(&run)
        .map_err(|e| CheckpointError::BadManifest(format!("its agent cannot be built: {e}")))
        .map_err(checkpoint::within(&dir.join(checkpoint::MANIFEST)))?;
    let replay = checkpoint::restore(dir, &manifest, &mut agent)?;
    Ok((agent, run, manifest, replay))
}

/// Evaluates the deterministic controller (ψ's mean, then the primitives' mean) on `episodes`
/// episodes reset with seeds 0..N−1; scores are `StepInfo::score` at each episode's end. The
/// report's `lengths` count control steps, as a SAC run's do.
pub fn evaluate_controller<E: Env + ?Sized, M: MotorPrimitives + ?Sized>(
    env: &mut E,
    primitives: &mut M,
    agent: &mut HighLevel,
    config: &HrlConfig,
    episodes: usize,
) -> Result<EvalReport, TrainError> {
    evaluate_on(env, primitives, agent, config, episodes, |i| i as u64)
}

/// [`evaluate_controller`] on the episodes `seeds` gives: the controller as one [`Controller`]
/// policy over s^+ = (s, s^e), in episodes of at most T control steps.
fn evaluate_on<E: Env + ?Sized, M: MotorPrimitives + ?Sized>(
    env: &mut E,
    primitives: &mut M,
    agent: &mut HighLevel,
    config: &HrlConfig,
    episodes: usize,
    seeds: impl Fn(usize) -> u64,
) -> Result<EvalReport, TrainError> {
    check_primitives(env, primitives)?;
    let mut controller = Controller::new(agent, primitives, config.k, env.obs_dim());
    let mut concat = ConcatObs { env };
    let mut env = Capped::new(&mut concat, config.horizon);
    Ok(rl_evaluate(&mut env, episodes, seeds, &mut controller)?)
}

/// The trained high-level controller and its frozen primitives as one `env::Policy` over
/// s^+ = (s, s^e): every k control steps ψ's mean picks z^c from s^+, and in between the primitives'
/// mean action acts on s with it. Evaluation and rendering run it like any other policy.
pub struct Controller<'a, M: MotorPrimitives + ?Sized> {
    agent: &'a mut HighLevel,
    primitives: &'a mut M,
    k: usize,
    /// dim s: the first columns of s^+, which the primitives read.
    s_dim: usize,
    /// Control steps since the episode began.
    step: usize,
    z: Vec<f32>,
}

impl<'a, M: MotorPrimitives + ?Sized> Controller<'a, M> {
    /// `k ≥ 1` control steps per decision; `s_dim` = dim s of the environment.
    pub fn new(agent: &'a mut HighLevel, primitives: &'a mut M, k: usize, s_dim: usize) -> Self {
        let z = vec![0.0; primitives.skill_dim()];
        Self { agent, primitives, k: k.max(1), s_dim, step: 0, z }
    }
}

impl<M: MotorPrimitives + ?Sized> Policy for Controller<'_, M> {
    fn reset(&mut self) {
        self.step = 0;
    }
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        if self.step.is_multiple_of(self.k) {
            let _span = crate::run::profile::span(crate::run::profile::Phase::Controller);
            self.agent.act(obs, true, &mut self.z).map_err(|e| EnvError::Policy(e.to_string()))?;
        }
        self.step += 1;
        let s = obs.get(..self.s_dim).ok_or(EnvError::ActionDim { expected: self.s_dim, got: obs.len() })?;
        self.primitives.act(s, &self.z, action)
    }
}

/// Trains the high-level controller on `env` driving the frozen `primitives` for `config.episodes`
/// episodes (Algorithm 2), calling `on_episode` with each episode's row (write it with
/// `run::MetricsFile`). Rows carry the score, return, mean losses and α of the episode's updates.
///
/// With `checkpoint_dir`, checkpoints are written there; if it already holds one and `resume` is
/// true, the run continues from it (its saved config wins over `config` except for what a resume may
/// change: `episodes`, `total_steps` and `threads`).
pub fn train_controller<E: Env + ?Sized, M: MotorPrimitives + ?Sized>(
    env: &mut E,
    primitives: &mut M,
    config: &HrlConfig,
    checkpoint_dir: Option<&Path>,
    resume: bool,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(HighLevel, RunSummary), TrainError> {
    train_controller_session(&Session::detached(checkpoint_dir, resume), env, primitives, config, on_episode)
}

/// [`train_controller`] as `session` runs it (a claimed run folder: `config.json` records `config`,
/// `metrics.csv` every row).
pub fn train_controller_session<E: Env + ?Sized, M: MotorPrimitives + ?Sized>(
    session: &Session,
    env: &mut E,
    primitives: &mut M,
    config: &HrlConfig,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(HighLevel, RunSummary), TrainError> {
    let (job, summary) = session.run(|from| HrlJob::new(env, primitives, config, from), config, on_episode)?;
    Ok((job.agent, summary))
}

/// Task training as a [`Job`]: one episode of decisions every k steps, then n updates.
pub struct HrlJob<'a, E: Env + ?Sized, M: MotorPrimitives + ?Sized> {
    skill_env: SkillEnv<'a, E, M>,
    run: HrlRun,
    /// The run record as the checkpoint keeps it.
    run_json: serde_json::Value,
    agent: HighLevel,
    replay: ReplayBuffer,
    progress: Progress,
    exact: bool,
    z: Vec<f32>,
    blowups: crate::run::BlowupGuard,
}

impl<'a, E: Env + ?Sized, M: MotorPrimitives + ?Sized> HrlJob<'a, E, M> {
    /// A fresh run of `config`, or the run checkpointed in `resume_from` (its saved config wins over
    /// `config` except for what a resume may change, `run::resumed`: the budget, `episodes` or
    /// `total_steps`, and `threads`).
    pub fn new(
        env: &'a mut E,
        primitives: &'a mut M,
        config: &HrlConfig,
        resume_from: Option<&Path>,
    ) -> Result<Self, TrainError> {
        config.validate()?;
        config.check_env_horizon(env.horizon())?;
        check_primitives(env, primitives)?;
        let mut run = HrlRun {
            config: config.clone(),
            obs_dim: env.obs_dim(),
            task_features_dim: env.task_features_dim(),
            skill_dim: primitives.skill_dim(),
        };
        let fresh_replay = |run: &HrlRun| {
            ReplayBuffer::new(
                run.config.replay_capacity,
                run.obs_dim + run.task_features_dim,
                run.skill_dim,
                run.config.k + 1,
            )
        };
        let (mut agent, replay, progress, exact) = match resume_from {
            Some(dir) => {
                let (agent, saved, manifest, replay) = load_controller(dir)?;
                let dims = |r: &HrlRun| (r.obs_dim, r.task_features_dim, r.skill_dim);
                CheckpointError::unless_same("dimensions (s, s^e, z)", dims(&run), dims(&saved))?;
                run.config = crate::run::resumed(&saved.config, config, dir)?;
                let replay = match replay {
                    Some(r) => r,
                    None => fresh_replay(&run)?,
                };
                (agent, replay, manifest.progress, manifest.exact_resume)
            }
            None => (high_level_agent(&run)?, fresh_replay(&run)?, Progress::default(), true),
        };
        agent.set_threads(run.config.run.threads);
        let run_json = serde_json::to_value(&run).expect("run record serialises");
        let skill_env = SkillEnv::new(env, primitives, run.config.k, run.config.horizon);
        let z = vec![0.0f32; run.skill_dim];
        let blowups = crate::run::BlowupGuard::new(&run.config.run.blowups);
        Ok(Self { skill_env, run, run_json, agent, replay, progress, exact, z, blowups })
    }
}

impl<E: Env + ?Sized, M: MotorPrimitives + ?Sized> Job for HrlJob<'_, E, M> {
    type Row = EpisodeRow;
    type Error = TrainError;

    fn progress(&self) -> Progress {
        self.progress
    }
    /// Evaluations and checkpoints in episodes.
    fn cadence(&self) -> Cadence {
        let c = &self.run.config;
        Cadence {
            eval: (c.run.eval_every > 0).then_some(Every::Episodes(c.run.eval_every)),
            checkpoint: Every::Episodes(c.run.checkpoint_every),
            threads: c.run.threads,
        }
    }
    fn finished(&self) -> bool {
        match self.run.config.total_steps {
            Some(steps) => self.progress.env_steps >= steps,
            None => self.progress.episodes >= self.run.config.episodes,
        }
    }
    fn updates(&self) -> u64 {
        self.agent.updates()
    }
    fn exact(&self) -> bool {
        self.exact
    }

    fn episode(&mut self, pool: &rayon::ThreadPool) -> Result<EpisodeRow, TrainError> {
        let episode_started = Instant::now();
        let Self { skill_env, run, agent, replay, progress, z, blowups, .. } = self;
        let config = &run.config;
        let (k, gamma) = (config.k, config.sac.gamma);
        // A budget in control steps ends where it ends, as the SAC baseline's does (truncated).
        let left = config.total_steps.map_or(u64::MAX, |n| n.saturating_sub(progress.env_steps));
        skill_env.set_control_horizon(config.horizon.min(usize::try_from(left).unwrap_or(usize::MAX)));
        // Rollout (Algorithm 2, lines 6–19): a decision every k steps, the primitives in between.
        let mut obs = skill_env.reset(config.run.stream_seed(Stream::Episode(progress.episodes)))?.obs;
        let mut row = EpisodeRow { episode: progress.episodes, ..EpisodeRow::default() };
        let mut log = EpisodeLog::default();
        let mut diverged = None;
        let end = loop {
            if progress.episodes < config.random_episodes {
                let rng = agent.rng_mut();
                z.iter_mut().for_each(|v| *v = rng.random::<f32>() * 2.0 - 1.0);
            } else {
                let _span = crate::run::profile::span(crate::run::profile::Phase::Controller);
                agent.act(&obs, false, z)?;
            }
            let step = skill_env.step(z)?;
            log.steps.extend_from_slice(skill_env.window());
            log.skills.push(z.clone());
            row.episode_return += step.reward;
            row.forward_velocity += step.info.forward_velocity() * skill_env.window().len() as f64;
            row.score = step.info.score as f64;
            if step.info.diverged.is_some() {
                row.physics_blowups += 1;
                diverged = step.info.diverged;
            }
            obs = step.obs;
            if step.terminated {
                break EpisodeEnd::Terminated;
            }
            if step.truncated {
                break EpisodeEnd::Truncated;
            }
        };
        // Before the updates: a run that blows up too often stops rather than learn from it.
        blowups.record(row.physics_blowups, diverged.as_deref())?;
        log.final_obs = obs;
        row.episode_length = log.steps.len();
        row.forward_velocity /= row.episode_length as f64;
        push_episode(replay, &log, end, k, gamma)?;
        progress.env_steps += row.episode_length as u64;
        progress.episodes += 1;
        row.step = progress.env_steps;

        // n updates (lines 20–24), once the buffer holds a batch; with `updates_per = horizon`, the ones
        // this episode's steps earned (and any owed from episodes before the buffer held a batch).
        let mut stats = StatsMean::default();
        let started = Instant::now();
        if replay.len() >= config.sac.batch_size {
            let due =
                config.updates_per.due(config.updates_per_episode, config.horizon, progress.env_steps, agent.updates());
            crate::nn::install_awake(pool, 0, || -> Result<(), SacError> {
                for _ in 0..due {
                    stats.add(&agent.update(replay)?);
                }
                Ok(())
            })?;
        }
        stats.fill(&mut row);
        let seconds = started.elapsed().as_secs_f64();
        row.updates_per_s = if seconds > 0.0 { stats.n as f64 / seconds } else { 0.0 };
        row.episode_seconds = episode_started.elapsed().as_secs_f64();
        Ok(row)
    }

    fn evaluate(&mut self, row: &mut EpisodeRow) -> Result<Option<EvalReport>, TrainError> {
        // The episodes a SAC run (the baseline) evaluates on during training.
        let config = &self.run.config;
        let (env, primitives) = self.skill_env.parts();
        let seeds = |i| config.run.stream_seed(Stream::Eval(i as u64));
        let report = evaluate_on(env, primitives, &mut self.agent, config, config.run.eval_episodes, seeds)?;
        row.set_eval(&report);
        Ok(Some(report))
    }

    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        let replay = self.run.config.run.checkpoint_replay.then_some(&self.replay);
        checkpoint::save(dir, &self.agent, replay, self.progress, self.run_json.clone())?;
        Ok(())
    }
}
