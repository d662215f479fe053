//! The SAC baseline (docs/method.md "SAC baseline"): SAC from scratch on the task's sparse reward, acting on
//! torques from s^+, on the controller's two-tower networks ("all on the same networks"). Training
//! is `rl::train_with` on [`ConcatObs`] with `HrlConfig::sac_baseline` (the same budget and episode
//! length T); this module trains, evaluates and loads such a run the same way as the controller.

use std::path::Path;

use super::adapters::ConcatObs;
use super::config::HrlConfig;
use crate::env::{Capped, Env};
use crate::nn::TwoTower;
use crate::rl::{self, EpisodeRow, EvalReport, Sac, TrainConfig, TrainError};
use crate::run::{RunSummary, Session};

/// Trains the baseline on `env` at `config`'s budget (see [`rl::train`] for checkpoints, resume
/// and `on_episode`).
pub fn train_sac_baseline<E: Env + ?Sized>(
    env: &mut E,
    config: &HrlConfig,
    checkpoint_dir: Option<&Path>,
    resume: bool,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(Sac<TwoTower>, RunSummary), TrainError> {
    train_sac_baseline_session(&Session::detached(checkpoint_dir, resume), env, config, on_episode)
}

/// [`train_sac_baseline`] as `session` runs it: `config.json` records the SAC run's own config
/// (`HrlConfig::sac_baseline`), which is what its checkpoint holds.
pub fn train_sac_baseline_session<E: Env + ?Sized>(
    session: &Session,
    env: &mut E,
    config: &HrlConfig,
    on_episode: &mut dyn FnMut(&EpisodeRow) -> Result<(), TrainError>,
) -> Result<(Sac<TwoTower>, RunSummary), TrainError> {
    config.validate()?;
    config.check_env_horizon(env.horizon())?;
    let train_config = config.sac_baseline(env.task_features_dim());
    rl::train_session(session, &mut ConcatObs { env }, &train_config, on_episode)
}

/// Evaluates the deterministic SAC policy on `episodes` episodes of at most `horizon` control steps,
/// reset with seeds 0..N−1.
pub fn evaluate_sac_baseline<E: Env + ?Sized>(
    env: &mut E,
    sac: &mut Sac<TwoTower>,
    horizon: usize,
    episodes: usize,
) -> Result<EvalReport, TrainError> {
    let mut env = ConcatObs { env };
    let mut env = Capped::new(&mut env, horizon);
    let mut policy = rl::SacPolicy { sac, deterministic: true };
    Ok(rl::evaluate(&mut env, episodes, |i| i as u64, &mut policy)?)
}

/// Loads a SAC baseline run's checkpoint directory: the agent and its config (whose
/// `episode_steps` is the run's T).
pub fn load_sac_baseline(dir: &Path) -> Result<(Sac<TwoTower>, TrainConfig), TrainError> {
    let (sac, config, _, _) = rl::load_with::<TwoTower>(dir)?;
    Ok((sac, config))
}
