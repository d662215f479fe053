//! `hrl`: task training (docs/method.md "High-level controller", the paper's Algorithm 2, eq21–eq24).
//!
//! Owns the high-level controller ψ_ω(z^c | s, s^e), which picks a latent skill every k control
//! steps, and its step-conditioned critic Q_υ(s^+, z^c, i), which drives any frozen low-level module
//! through `env::MotorPrimitives` (it never trains one); the task-training loop, its
//! configuration and presets; evaluation of a trained controller; and the [`ConcatObs`] adapter on
//! which the SAC baseline trains from scratch with `rl::train`.
//!
//! - `primitives`: a random stand-in for a frozen low-level module, for tests.
//! - `adapters`: the environments the two learners see (s^+ observations; a skill per k steps).
//! - `target`: every control step as a critic sample of eq21/eq23, episode ends included.
//! - `config`: [`HrlConfig`] (Params2) and its presets.
//! - `baseline`: evaluating and loading the SAC baseline.
//! - `train`: the learner (`rl::Sac` on `nn::TwoTower` with `rl::StepConditioning`), Algorithm 2,
//!   evaluation, loading.

mod adapters;
mod baseline;
mod config;
mod primitives;
pub mod target;
mod train;

pub use crate::env::MotorPrimitives;
pub use adapters::{ConcatObs, ControlStep, SkillEnv};
pub use baseline::{evaluate_sac_baseline, load_sac_baseline, train_sac_baseline, train_sac_baseline_session};
pub use config::{HrlConfig, UpdatesPer};
pub use primitives::RandomPrimitives;
pub use target::{CriticSample, EpisodeEnd, EpisodeLog, step_conditioned_samples};
pub use train::{
    Controller, HighLevel, HrlJob, HrlRun, check_primitives, evaluate_controller, high_level_agent, load_controller,
    train_controller, train_controller_session,
};

