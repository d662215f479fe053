//! The SAC baseline (method.md "Baselines"): SAC from scratch on the task's sparse reward, acting on
//! torques from s^+. Training is `rl::train` on [`ConcatObs`] (with `HrlConfig::sac_baseline` for
//! the same budget); this module evaluates and loads such a run the same way as the controller.

use std::path::Path;

use super::HrlError;
use super::adapters::ConcatObs;
use crate::env::Env;
use crate::rl::{self, EvalReport, Sac, TrainConfig};

/// Evaluates the deterministic SAC policy on `episodes` episodes reset with seeds 0..N−1.
pub fn evaluate_sac_baseline<E: Env + ?Sized>(
    env: &mut E,
    sac: &mut Sac,
    episodes: usize,
) -> Result<EvalReport, HrlError> {
    rl::evaluate(&mut ConcatObs { env }, episodes, |i| i as u64, |obs, a| sac.act(obs, true, a).map_err(HrlError::from))
}

/// Loads a SAC baseline run's checkpoint directory: the agent and its config.
pub fn load_sac_baseline(dir: &Path) -> Result<(Sac, TrainConfig), HrlError> {
    let (sac, config, _, _) = rl::load(dir).map_err(|e| match e {
        rl::TrainError::Checkpoint(c) => HrlError::Checkpoint(c),
        rl::TrainError::Sac(s) => HrlError::Sac(s),
        other => HrlError::Baseline(Box::new(other)),
    })?;
    Ok((sac, config))
}
