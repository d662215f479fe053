//! The pre-training loop (Algorithm 1), shared by every method as a configuration.
//!
//! Per episode: sample a discrete skill z ~ U{0, …, C − 1} (APS: a skill w on the unit sphere), roll
//! out T steps of the basic environment drawing a fresh z^c = tanh(μ_z + σ ε) each step, and store
//! (s ⊕ z^c, a, s′ ⊕ z^c) with the extra columns (z, r^m, φ(s′)). Then n update steps, each in the
//! paper's order: SD step on ξ (eq8), discriminator step on φ (eq14), then SAC's critic, actor and α
//! steps (eq19, eq20) on the same batch.
//!
//! The loop is a [`Job`] that a `run::Session` runs, and a checkpoint holds everything the next
//! episode depends on (SAC with its Adam state and RNG, the replay buffer, E_ξ, q_φ or APS's
//! features with their Adam states, the loop's own RNG and the counters), so a resumed run
//! continues exactly as the uninterrupted one would have, bit for bit.
//!
//! Rewards are recomputed at update time: the batch's reward column is overwritten with
//! r^f = β h(z) r^m + (1 − β) r^z (eq15), r^z from the discriminator just updated (eq13), so the
//! critic never learns from a stale discriminator. The policy and critics see the augmented
//! observation s ⊕ z^c, stored as such; s′ is stored with the same z^c (the skill the transition was
//! taken under), so the target V(s′) is evaluated for the same latent skill.
//!
//! The files: this one holds the job ([`Pretrainer`]: episodes, updates, its checkpoint); `collect`
//! the collect-ahead thread and its checkpointed state; `folder` the run as a folder (identity,
//! default name, a bare URDF's companion) and the entry points [`pretrain`] and [`pretrain_in`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::SkillError;
use super::aps::{ApsFeatures, sample_unit_sphere};
use super::artifact::{ARTIFACT_KIND, ARTIFACT_TENSORS, ARTIFACT_VERSION, ArtifactManifest, PretrainedModule};
use super::config::{Method, PretrainConfig};
use super::discriminator::Discriminator;
use super::encoder::SkillEncoder;
use super::pretrain_env::{PretrainEnv, RobotPretrainEnv};
use crate::nn::Matrix;
use crate::rl::checkpoint::{self, CheckpointError, JobState};
use crate::rl::{Batch, ReplayBuffer, Sac, Transition, UpdateStats};
use crate::robot::RobotModel;
use crate::run::folder::name_part;
use crate::run::{
    BlowupGuard, Cadence, Every, Job, Preset, Progress, RngState, RunError, RunIdentity, RunKind, Session, Stream,
    TensorRef,
};

mod collect;
mod folder;

use collect::{Collector, CollectorState, PendingState, Rollout, roll_out};
pub use folder::{pretrain, pretrain_identity, pretrain_in, pretrain_run_name, write_companion};

/// Extra replay columns before φ(s′): the discrete skill z and the motor reward r^m.
const EXTRA_Z: usize = 0;
const EXTRA_RM: usize = 1;
const EXTRA_PHI: usize = 2;

/// One `metrics.csv` row, written after each episode's updates.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PretrainRow {
    pub episode: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Update steps so far.
    pub updates: u64,
    /// The episode's discrete skill (APS: −1).
    pub skill: i64,
    pub episode_length: usize,
    /// Σ r^f over the episode, r^z from the discriminator before this episode's updates (APS: its
    /// intrinsic reward within the episode).
    pub fusion_return: f64,
    /// Σ r^m.
    pub motor_return: f64,
    /// Σ r^z (APS: Σ of the successor-feature reward).
    pub mi_return: f64,
    /// Mean forward velocity, m/s.
    pub forward_velocity: f64,
    /// Means over the episode's update steps: discriminator accuracy and loss on its batches
    /// (APS: the feature objective E[w · f̂] as "accuracy").
    pub discriminator_accuracy: f64,
    pub discriminator_loss: f64,
    /// L(ξ) (eq8) after the episode's updates.
    pub sd_objective: f64,
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub alpha: f64,
    pub entropy: f64,
    /// Wall-clock rates (not part of the deterministic state).
    pub env_steps_per_s: f64,
    pub updates_per_s: f64,
    /// Wall-clock seconds of the episode and its updates.
    pub episode_seconds: f64,
    /// Physics blow-ups in the episode (at its reset or in a step; a blow-up ends the episode).
    /// Last, so that a file from before it is a prefix of this schema and resumes.
    pub physics_blowups: u64,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct PretrainSummary {
    pub episodes: u64,
    pub env_steps: u64,
    pub updates: u64,
    /// Mean discriminator accuracy over the last 10 % of episodes (at least one).
    pub final_discriminator_accuracy: f64,
    /// Totals of wall-clock time spent stepping the environment and updating, and the whole
    /// (this process's part of the run).
    pub env_seconds: f64,
    pub update_seconds: f64,
    pub wall_seconds: f64,
}

/// The pre-training loop's own state in a checkpoint, beside SAC's (`manifest.json`'s `job`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PretrainState {
    rng: RngState,
    /// Adam step counts of E_ξ, and of q_φ or APS's features.
    encoder_adam_steps: u64,
    discriminator_adam_steps: Option<u64>,
    aps_adam_steps: Option<u64>,
    /// Collecting ahead: the collector's streams and the episode it has rolled out.
    #[serde(default)]
    collector: Option<CollectorState>,
}

/// What a pre-training checkpoint's manifest records as its config (read back by [`PretrainRun::read`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
struct PretrainRun {
    robot: String,
    pretrain: PretrainConfig,
}

impl PretrainRun {
    /// The record in a checkpoint's manifest, also as written before the run-settings block, when
    /// the seed sat beside the config and the config's run settings at its top level.
    fn read(mut value: serde_json::Value) -> Result<Self, String> {
        let Some(fields) = value.as_object_mut() else { return Err("not a table".into()) };
        let seed = fields.remove("seed");
        let robot = fields.remove("robot").ok_or("no robot")?;
        let mut pretrain = fields.remove("pretrain").ok_or("no pretrain config")?;
        if let Some(extra) = fields.keys().next() {
            return Err(format!("unknown field `{extra}`"));
        }
        crate::run::settings::lift_json(&mut pretrain, seed)?;
        let robot = serde_json::from_value(robot).map_err(|e| format!("robot: {e}"))?;
        Ok(Self { robot, pretrain: serde_json::from_value(pretrain).map_err(|e| e.to_string())? })
    }
}

/// A pre-training run in progress: the environment, every learner and the replay buffer.
pub struct Pretrainer {
    config: PretrainConfig,
    robot: String,
    env: Box<dyn PretrainEnv>,
    sac: Sac,
    encoder: SkillEncoder,
    discriminator: Option<Discriminator>,
    aps: Option<ApsFeatures>,
    replay: ReplayBuffer,
    /// Skills, latent noise and replay sampling (the agent's own stream drives policy noise);
    /// collecting ahead, replay sampling only.
    rng: ChaCha8Rng,
    progress: Progress,
    batch: Batch,
    /// Collecting ahead: what rolls out the episodes (`None`: the learner's own pieces do).
    collector: Option<Collector>,
    blowups: BlowupGuard,
}

/// Accumulates per-update statistics of one episode.
#[derive(Default)]
struct UpdateMeans {
    n: usize,
    disc_accuracy: f64,
    disc_loss: f64,
    sac: UpdateStats,
}

impl Pretrainer {
    /// Pre-training of `robot` (a built-in name or a robot file) in its basic environment.
    pub fn new(robot: &str, config: &PretrainConfig) -> Result<Self, SkillError> {
        config.validate()?;
        Self::with_env(Box::new(RobotPretrainEnv::new(robot, config)?), config)
    }

    /// Pre-training in any environment that provides the motor reward and φ ([`PretrainEnv`]); its
    /// episodes are cut at `config.horizon` steps (T) if the environment's own horizon is longer.
    pub fn with_env(env: Box<dyn PretrainEnv>, config: &PretrainConfig) -> Result<Self, SkillError> {
        config.validate()?;
        if env.feature_dim() == 0 {
            return Err(SkillError::Features { robot: env.name(), why: "φ has no values (feature_dim 0)".into() });
        }
        let robot = env.name();
        let (obs_dim, action_dim, dz) = (env.obs_dim(), env.action_dim(), config.skill_dim);
        // One seed, split into independent streams: the agent's, the skill modules' and the loop's.
        let stream = |s| config.run.stream_seed(s);
        let mut sac = Sac::new(obs_dim + dz, action_dim, config.sac.clone(), stream(Stream::PretrainAgent))?;
        sac.set_threads(config.run.threads);
        let mut init_rng = ChaCha8Rng::seed_from_u64(stream(Stream::SkillModules));
        let mut encoder =
            SkillEncoder::new(config.num_skills, dz, config.skill_std as f32, config.encoder_lr, &mut init_rng)?;
        encoder.set_sd_form(config.sd_form);
        let (mut discriminator, mut aps) = (None, None);
        if config.method.uses_discriminator() {
            let d = Discriminator::new(
                env.feature_dim(),
                &config.discriminator_hidden,
                config.num_skills,
                config.discriminator_lr,
                &mut init_rng,
            )?;
            discriminator = Some(d);
        } else {
            aps = Some(ApsFeatures::new(obs_dim, &config.aps_feature_hidden, dz, config.aps_lr, &mut init_rng)?);
        }
        let replay =
            ReplayBuffer::new(config.replay_capacity, obs_dim + dz, action_dim, EXTRA_PHI + env.feature_dim())?;
        let collector = match config.collect_ahead {
            true => {
                let mut policy = sac.clone();
                *policy.rng_mut() = ChaCha8Rng::seed_from_u64(stream(Stream::CollectorPolicy));
                Some(Collector {
                    env: env.fork()?,
                    policy,
                    encoder: encoder.clone(),
                    rng: ChaCha8Rng::seed_from_u64(stream(Stream::Collector)),
                    pending: None,
                })
            }
            false => None,
        };
        Ok(Self {
            config: config.clone(),
            robot,
            env,
            sac,
            encoder,
            discriminator,
            aps,
            replay,
            rng: ChaCha8Rng::seed_from_u64(stream(Stream::PretrainLoop)),
            progress: Progress::default(),
            batch: Batch::default(),
            collector,
            blowups: BlowupGuard::new(&config.run.blowups),
        })
    }

    pub fn config(&self) -> &PretrainConfig {
        &self.config
    }
    pub fn sac(&self) -> &Sac {
        &self.sac
    }
    pub fn progress(&self) -> Progress {
        self.progress
    }
    pub fn encoder(&self) -> &SkillEncoder {
        &self.encoder
    }

    fn method(&self) -> Method {
        self.config.method
    }

    /// A fresh run of `config` in `env`, or the run checkpointed in `resume_from`, continued in `env`
    /// (refused when it is not the environment the run recorded) with the checkpoint's settings but
    /// for what a resume may change (`run::resumed`: `episodes` and `threads`).
    pub fn start(
        env: Box<dyn PretrainEnv>,
        config: &PretrainConfig,
        resume_from: Option<&Path>,
    ) -> Result<Self, SkillError> {
        match resume_from {
            Some(dir) => Self::restore(dir, env, config),
            None => Self::with_env(env, config),
        }
    }

    /// The checkpoint in `dir` continued in `env` as `given` asks.
    fn restore(dir: &Path, env: Box<dyn PretrainEnv>, given: &PretrainConfig) -> Result<Self, SkillError> {
        let manifest = checkpoint::read_manifest(dir)?;
        let manifest_path = dir.join(checkpoint::MANIFEST);
        let bad = |what: &str, e: serde_json::Error| {
            CheckpointError::BadManifest(format!("{}: {what}: {e}", manifest_path.display()))
        };
        let run = PretrainRun::read(manifest.config.clone())
            .map_err(|e| CheckpointError::BadManifest(format!("{}: config: {e}", manifest_path.display())))?;
        let state: PretrainState = serde_json::from_value(manifest.job.clone()).map_err(|e| bad("job", e))?;
        let config = crate::run::resumed(&run.pretrain, given, dir)?;
        config.validate()?;
        if env.name() != run.robot {
            let found = format!("{}: robot is {}, not {}", manifest_path.display(), run.robot, env.name());
            return Err(CheckpointError::BadManifest(found).into());
        }
        let mut job = Self::with_env(env, &config)?;
        if state.collector.is_some() != job.collector.is_some() {
            return Err(CheckpointError::BadManifest(format!(
                "{}: job.collector {} while the config's collect_ahead is {}",
                manifest_path.display(),
                if state.collector.is_some() { "given" } else { "missing" },
                config.collect_ahead
            ))
            .into());
        }
        // The pending episode's transitions come back as tensors of the sizes its state gives, so
        // those sizes are checked against the config before anything is allocated.
        let pending = state.collector.as_ref().and_then(|c| c.pending.as_ref());
        if let Some(p) = pending {
            let refuse = |field: &str, value: String, want: String| -> SkillError {
                let at = manifest_path.display();
                CheckpointError::BadManifest(format!("{at}: job.collector.pending.{field} is {value}, {want}")).into()
            };
            if !(1..=config.horizon).contains(&p.steps) {
                return Err(refuse("steps", p.steps.to_string(), format!("not in 1..={}", config.horizon)));
            }
            if p.z >= config.num_skills {
                return Err(refuse("z", p.z.to_string(), format!("not below num_skills = {}", config.num_skills)));
            }
            if p.skill.len() != config.skill_dim {
                let found = format!("{} values long", p.skill.len());
                return Err(refuse("skill", found, format!("not skill_dim = {}", config.skill_dim)));
            }
        }
        let mut terminated = vec![0.0f32; pending.map_or(0, |p| p.steps)];
        let widths = (job.env.obs_dim() + config.skill_dim, job.env.action_dim(), EXTRA_PHI + job.env.feature_dim());
        let mut slots = job.encoder.learner_mut().checkpoint_slots("encoder");
        if let (Some(p), Some(c)) = (pending, job.collector.as_mut()) {
            let n = p.steps;
            let r = c.pending.insert(Rollout {
                z: p.z,
                skill: p.skill.clone(),
                obs: vec![0.0; n * widths.0],
                action: vec![0.0; n * widths.1],
                next_obs: vec![0.0; n * widths.0],
                extra: vec![0.0; n * widths.2],
                terminated: Vec::new(),
                motor_return: p.motor_return,
                forward_velocity: p.forward_velocity,
                physics_blowups: p.physics_blowups,
                diverged: p.diverged.clone(),
                seconds: 0.0,
            });
            let columns = [
                ("obs", &mut r.obs, widths.0),
                ("action", &mut r.action, widths.1),
                ("next_obs", &mut r.next_obs, widths.0),
                ("extra", &mut r.extra, widths.2),
            ];
            for (what, data, width) in columns {
                slots.push((format!("pending.{what}"), vec![n, width], &mut data[..]));
            }
            slots.push(("pending.terminated".into(), vec![n], &mut terminated[..]));
        }
        if let Some(d) = job.discriminator.as_mut() {
            slots.extend(d.learner_mut().checkpoint_slots("discriminator"));
        }
        if let Some(a) = job.aps.as_mut() {
            slots.extend(a.learner_mut().checkpoint_slots("aps_features"));
        }
        let replay = checkpoint::restore_with(dir, &manifest, &mut job.sac, slots)?;
        job.replay = replay.ok_or_else(|| {
            CheckpointError::BadManifest(format!(
                "{}: a pre-training checkpoint needs its replay",
                manifest_path.display()
            ))
        })?;
        // Each stored transition's skill z indexes the discriminator's output: a corrupt one is
        // refused here, not met as an index out of bounds at the next update.
        if job.discriminator.is_some() {
            let pending_extra = job.collector.as_ref().and_then(|c| c.pending.as_ref()).map(|r| &r.extra[..]);
            let sources = [("replay.extra", &job.replay.extra[..]), ("pending.extra", pending_extra.unwrap_or(&[]))];
            for (what, extra) in sources {
                let width = job.replay.extra_dim();
                if let Some((row, z)) = extra
                    .chunks_exact(width)
                    .map(|e| e[EXTRA_Z])
                    .enumerate()
                    .find(|&(_, z)| !(z >= 0.0 && z.fract() == 0.0 && (z as usize) < config.num_skills))
                {
                    return Err(CheckpointError::BadManifest(format!(
                        "{}: {what} row {row} holds skill {z}, not one of the {} skills",
                        dir.display(),
                        config.num_skills
                    ))
                    .into());
                }
            }
        }
        job.encoder.learner_mut().set_adam_steps(state.encoder_adam_steps);
        let steps = |name: &'static str, t: Option<u64>| {
            t.ok_or_else(|| CheckpointError::BadManifest(format!("{}: job.{name} missing", manifest_path.display())))
        };
        if let Some(d) = job.discriminator.as_mut() {
            d.learner_mut().set_adam_steps(steps("discriminator_adam_steps", state.discriminator_adam_steps)?);
        }
        if let Some(a) = job.aps.as_mut() {
            a.learner_mut().set_adam_steps(steps("aps_adam_steps", state.aps_adam_steps)?);
        }
        job.rng = state.rng.restore(&manifest_path)?;
        if let (Some(saved), Some(c)) = (&state.collector, job.collector.as_mut()) {
            c.rng = saved.rng.restore(&manifest_path)?;
            *c.policy.rng_mut() = saved.policy_rng.restore(&manifest_path)?;
            if let Some(r) = c.pending.as_mut() {
                r.terminated = terminated.iter().map(|&t| t != 0.0).collect();
            }
        }
        job.progress = manifest.progress;
        Ok(job)
    }

    /// One episode: the rollout (Algorithm 1, lines 5–19), then n update steps (lines 20–28), the
    /// updates inside `pool` so the critics' `rayon::join` and faer use exactly `threads` threads.
    /// Collecting ahead, the episode stored is the one rolled out during the last episode's updates,
    /// and the next one is rolled out during this one's.
    pub fn run_episode(&mut self, pool: &rayon::ThreadPool) -> Result<PretrainRow, SkillError> {
        let started = Instant::now();
        let episode = self.progress.episodes;
        let rollout = match self.collector.as_mut() {
            None => roll_out(self.env.as_mut(), &mut self.sac, &self.encoder, &mut self.rng, &self.config, episode)?,
            Some(c) => match c.pending.take() {
                Some(r) => r,
                None => {
                    c.refresh(&self.sac, &self.encoder);
                    c.roll_out(&self.config, episode)?
                }
            },
        };
        // Before storing it: a run that blows up too often stops rather than learn from it.
        self.blowups.record(rollout.physics_blowups, rollout.diverged.as_deref())?;
        let mut row = self.store(&rollout)?;
        let updating = Instant::now();
        let mut means = UpdateMeans::default();
        match self.collector.take() {
            None => self.updates(pool, 0, &mut means)?,
            Some(mut c) => {
                c.refresh(&self.sac, &self.encoder);
                let (config, next) = (self.config.clone(), self.progress.episodes);
                let (c, ahead, updated) = std::thread::scope(|scope| {
                    let collecting = scope.spawn(move || {
                        let r = c.roll_out(&config, next);
                        (c, r)
                    });
                    let updated = self.updates(pool, 1, &mut means);
                    let (c, ahead) = collecting.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
                    (c, ahead, updated)
                });
                let c = self.collector.insert(c);
                updated?;
                c.pending = Some(ahead?);
            }
        }
        let update_seconds = updating.elapsed().as_secs_f64();
        let n = means.n.max(1) as f64;
        row.discriminator_accuracy = means.disc_accuracy / n;
        row.discriminator_loss = means.disc_loss / n;
        row.critic_loss = means.sac.critic_loss / n;
        row.actor_loss = means.sac.actor_loss / n;
        row.alpha = if means.n > 0 { means.sac.alpha / n } else { self.sac.alpha() };
        row.entropy = means.sac.entropy / n;
        row.sd_objective = self.encoder.sd_objective();
        row.updates = self.sac.updates();
        row.env_steps_per_s = row.episode_length as f64 / rollout.seconds.max(1e-9);
        row.updates_per_s = if means.n > 0 { means.n as f64 / update_seconds.max(1e-9) } else { 0.0 };
        row.episode_seconds = started.elapsed().as_secs_f64();
        Ok(row)
    }

    /// The episode's n update steps, once the replay buffer holds `learning_starts` transitions.
    /// `beside`: threads that run meanwhile outside `pool` (the rollout thread, collecting ahead).
    fn updates(&mut self, pool: &rayon::ThreadPool, beside: usize, means: &mut UpdateMeans) -> Result<(), SkillError> {
        if self.replay.len() < self.config.learning_starts {
            return Ok(());
        }
        crate::nn::install_awake(pool, beside, || {
            for _ in 0..self.config.updates_per_episode {
                self.update_step(means)?;
            }
            Ok(())
        })
    }

    /// Stores `r` as the next episode: its transitions into the replay buffer (the reward column is
    /// rewritten at every update; 0 here), the counters on, and its row with the returns under the
    /// current discriminator.
    fn store(&mut self, r: &Rollout) -> Result<PretrainRow, SkillError> {
        let n = r.len();
        let (obs_w, action_w, extra_w) = (r.obs.len() / n, r.action.len() / n, r.extra.len() / n);
        for k in 0..n {
            self.replay.push(&Transition {
                obs: &r.obs[k * obs_w..(k + 1) * obs_w],
                action: &r.action[k * action_w..(k + 1) * action_w],
                reward: 0.0,
                next_obs: &r.next_obs[k * obs_w..(k + 1) * obs_w],
                terminated: r.terminated[k],
                extra: &r.extra[k * extra_w..(k + 1) * extra_w],
            })?;
        }
        let aps = self.method() == Method::Aps;
        let mut row = PretrainRow {
            episode: self.progress.episodes,
            skill: if aps { -1 } else { r.z as i64 },
            episode_length: n,
            motor_return: r.motor_return,
            forward_velocity: r.forward_velocity / n as f64,
            physics_blowups: r.physics_blowups,
            ..PretrainRow::default()
        };
        self.progress.episodes += 1;
        self.progress.env_steps += n as u64;
        row.env_steps = self.progress.env_steps;
        // φ(s′) and s′ of each step, row-major.
        let obs_dim = self.env.obs_dim();
        let phi: Vec<f32> = r.extra.chunks_exact(extra_w).flat_map(|e| e[EXTRA_PHI..].iter().copied()).collect();
        let next: Vec<f32> = r.next_obs.chunks_exact(obs_w).flat_map(|o| o[..obs_dim].iter().copied()).collect();
        self.episode_rewards(r.z, &r.skill, &phi, &next, &mut row);
        Ok(row)
    }

    /// The episode's r^z and r^f returns under the current discriminator (APS: its reward).
    fn episode_rewards(&mut self, z: usize, skill: &[f32], phi: &[f32], next: &[f32], row: &mut PretrainRow) {
        let n = row.episode_length;
        let h = self.config.activity.h(z, self.config.num_skills);
        if let Some(d) = self.discriminator.as_mut() {
            let features = row_major_to_matrix(phi, n);
            let mut r_z = Vec::new();
            d.mi_reward(&features, &vec![z; n], &mut r_z);
            row.mi_return = r_z.iter().map(|&r| r as f64).sum();
            let (beta, method) = (self.config.beta, self.config.method);
            // Σ over steps of the method's reward: linear in r^m and r^z, so the sums suffice.
            row.fusion_return = method.reward(beta, h, row.motor_return, row.mi_return);
        } else if let Some(a) = self.aps.as_mut() {
            let next_m = row_major_to_matrix(next, n);
            let w = row_major_to_matrix(&skill.repeat(n), n);
            let (total, _, sf) = a.reward(&next_m, &w, self.config.aps_knn);
            row.fusion_return = total.iter().map(|&r| r as f64).sum();
            row.mi_return = sf.iter().map(|&r| r as f64).sum();
        }
    }

    /// One update step: SD (eq8) → discriminator (eq14) → rewards (eq13, eq15) → SAC (eq19, eq20).
    fn update_step(&mut self, means: &mut UpdateMeans) -> Result<(), SkillError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Updates);
        if self.method().uses_sd() {
            self.encoder.sd_step();
        }
        let c = &self.config;
        let (b, obs_dim, dz, fdim) = (c.sac.batch_size, self.env.obs_dim(), c.skill_dim, self.env.feature_dim());
        let (beta, method, activity, num_skills, knn) = (c.beta, c.method, c.activity, c.num_skills, c.aps_knn);
        self.replay.sample(b, &mut self.rng, &mut self.batch)?;
        let batch = &mut self.batch;
        if let Some(d) = self.discriminator.as_mut() {
            let phi = Matrix::from_col_major(b, fdim, batch.extra.cols_slice(EXTRA_PHI, fdim).to_vec());
            let skills: Vec<usize> = batch.extra.col(EXTRA_Z).iter().map(|&z| z as usize).collect();
            let stats = d.update(&phi, &skills);
            means.disc_accuracy += stats.accuracy;
            means.disc_loss += stats.loss;
            // r^z from the discriminator just updated (eq13), then the method's reward (eq15).
            let mut r_z = Vec::with_capacity(b);
            d.mi_reward(&phi, &skills, &mut r_z);
            let r_m = batch.extra.col(EXTRA_RM);
            for k in 0..b {
                let h = activity.h(skills[k], num_skills);
                batch.reward[k] = method.reward(beta, h, r_m[k] as f64, r_z[k] as f64) as f32;
            }
        } else if let Some(a) = self.aps.as_mut() {
            let s_next = Matrix::from_col_major(b, obs_dim, batch.next_obs.cols_slice(0, obs_dim).to_vec());
            let w = Matrix::from_col_major(b, dz, batch.next_obs.cols_slice(obs_dim, dz).to_vec());
            means.disc_accuracy += a.update(&s_next, &w);
            let (total, _, _) = a.reward(&s_next, &w, knn);
            batch.reward.copy_from_slice(&total);
        }
        let s = self.sac.update_on_batch(&self.batch)?;
        means.sac.critic_loss += s.critic_loss;
        means.sac.actor_loss += s.actor_loss;
        means.sac.alpha += s.alpha;
        means.sac.entropy += s.entropy;
        means.n += 1;
        Ok(())
    }

    /// The motor primitive module as it stands.
    pub fn motor_primitives(&self) -> Result<PretrainedModule, SkillError> {
        let manifest = ArtifactManifest {
            schema_version: ARTIFACT_VERSION,
            kind: ARTIFACT_KIND.into(),
            robot: self.robot.clone(),
            method: self.method(),
            feature: self.env.feature_kind(),
            feature_dim: self.env.feature_dim(),
            obs_dim: self.env.obs_dim(),
            action_dim: self.env.action_dim(),
            skill_dim: self.config.skill_dim,
            num_skills: self.config.num_skills,
            seed: self.config.run.seed,
            episodes: self.progress.episodes,
            env_steps: self.progress.env_steps,
            config: self.config.clone(),
            tensor_file: ARTIFACT_TENSORS.into(),
            run_id: None,
        };
        let uses_disc = self.method().uses_discriminator();
        let encoder = uses_disc.then_some(&self.encoder);
        PretrainedModule::from_parts(manifest, &self.sac, encoder, self.discriminator.as_ref(), self.aps.as_ref())
    }
}

impl Job for Pretrainer {
    type Row = PretrainRow;
    type Error = SkillError;

    fn progress(&self) -> Progress {
        self.progress
    }
    /// Checkpoints only: pre-training has no evaluation of its own.
    fn cadence(&self) -> Cadence {
        Cadence {
            eval: None,
            checkpoint: Every::Episodes(self.config.run.checkpoint_every),
            threads: self.config.run.threads,
        }
    }
    fn finished(&self) -> bool {
        self.progress.episodes >= self.config.episodes
    }
    fn updates(&self) -> u64 {
        self.sac.updates()
    }
    fn episode(&mut self, pool: &rayon::ThreadPool) -> Result<PretrainRow, SkillError> {
        self.run_episode(pool)
    }

    /// SAC (with its replay), the skill learners, the loop's RNG and (collecting ahead) the collector's
    /// streams and pending episode into `dir`.
    fn save(&self, dir: &Path) -> Result<(), SkillError> {
        let run = PretrainRun { robot: self.robot.clone(), pretrain: self.config.clone() };
        let mut tensors = self.encoder.learner().checkpoint_tensors("encoder");
        let d = self.discriminator.as_ref().map(Discriminator::learner);
        let a = self.aps.as_ref().map(ApsFeatures::learner);
        tensors.extend(d.map(|l| l.checkpoint_tensors("discriminator")).unwrap_or_default());
        tensors.extend(a.map(|l| l.checkpoint_tensors("aps_features")).unwrap_or_default());
        let pending = self.collector.as_ref().and_then(|c| c.pending.as_ref());
        let terminated: Vec<f32> =
            pending.map_or(Vec::new(), |r| r.terminated.iter().map(|&t| f32::from(u8::from(t))).collect());
        if let Some(r) = pending {
            let n = r.len();
            for (what, data) in [("obs", &r.obs), ("action", &r.action), ("next_obs", &r.next_obs), ("extra", &r.extra)]
            {
                tensors.push(TensorRef { name: format!("pending.{what}"), shape: vec![n, data.len() / n], data });
            }
            tensors.push(TensorRef { name: "pending.terminated".into(), shape: vec![n], data: &terminated });
        }
        let state = PretrainState {
            rng: RngState::of(&self.rng),
            encoder_adam_steps: self.encoder.learner().adam_steps(),
            discriminator_adam_steps: d.map(|l| l.adam_steps()),
            aps_adam_steps: a.map(|l| l.adam_steps()),
            collector: self.collector.as_ref().map(|c| CollectorState {
                rng: RngState::of(&c.rng),
                policy_rng: RngState::of(&c.policy.rng),
                pending: c.pending.as_ref().map(|r| PendingState {
                    z: r.z,
                    skill: r.skill.clone(),
                    steps: r.len(),
                    motor_return: r.motor_return,
                    forward_velocity: r.forward_velocity,
                    physics_blowups: r.physics_blowups,
                    diverged: r.diverged.clone(),
                }),
            }),
        };
        let job = JobState { tensors, state: serde_json::to_value(state).expect("state serialises") };
        let config = serde_json::to_value(run).expect("config serialises");
        checkpoint::save_with(dir, &self.sac, Some(&self.replay), self.progress, config, job)?;
        Ok(())
    }
}

/// A row-major `n × (len / n)` block as a column-major [`Matrix`].
fn row_major_to_matrix(data: &[f32], n: usize) -> Matrix {
    let w = data.len() / n.max(1);
    let mut m = Matrix::zeros(n, w);
    for (k, r) in data.chunks_exact(w.max(1)).enumerate().take(n) {
        for (j, &v) in r.iter().enumerate() {
            m.set(k, j, v);
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::JobConfig;

    #[test]
    fn a_checkpoint_record_from_before_the_run_settings_block_reads_with_its_seed() {
        let config = PretrainConfig::preset(Preset::Quick, Method::CmsPrl).with_seed(3);
        let written = serde_json::to_value(PretrainRun { robot: "cheetah".into(), pretrain: config.clone() }).unwrap();
        assert_eq!(
            PretrainRun::read(written).unwrap(),
            PretrainRun { robot: "cheetah".into(), pretrain: config.clone() }
        );
        // As that build wrote it: the seed beside the config, the block's fields at its top level.
        let mut flat = serde_json::to_value(&config).unwrap();
        let serde_json::Value::Object(block) = flat.as_object_mut().unwrap().remove("run").unwrap() else {
            panic!("no block")
        };
        for (k, v) in block.into_iter().filter(|(k, _)| k != "seed") {
            flat.as_object_mut().unwrap().insert(k, v);
        }
        let old = serde_json::json!({ "robot": "cheetah", "seed": 3, "pretrain": flat });
        assert_eq!(PretrainRun::read(old.clone()).unwrap().pretrain, config);
        let mut extra = old;
        extra["episodes"] = 5.into();
        assert!(PretrainRun::read(extra).unwrap_err().contains("episodes"));
    }
}
