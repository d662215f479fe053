//! A SAC run on the basic environment's dense motor reward r^m as a folder (`train-sac`): what the
//! run is (its identity and default name) and training it through its session.

use std::path::Path;
use std::sync::Arc;

use super::ExperimentError;
use crate::nn::Mlp;
use crate::rl::{EpisodeRow, SacJob, TrainConfig, TrainError};
use crate::robot::RobotModel;
use crate::run::folder::name_part;
use crate::run::{RunIdentity, RunKind, RunSummary, Session};
use crate::task::{BasicEnv, BasicEnvConfig};

/// The environment such a run trains in, as its record names it.
const ENV: &str = "basic";

/// A SAC run on the basic environment: which robot, with which episode length and config.
#[derive(Clone, Debug, PartialEq)]
pub struct SacRunSpec {
    pub robot: String,
    /// T: control steps per episode.
    pub horizon: usize,
    /// The run's config; `config.run.seed` is its seed.
    pub config: TrainConfig,
}

impl SacRunSpec {
    /// What makes the run the run it is (`run.json`): robot (by name and by the content of its
    /// files), environment, episode length and every setting but the budget and the thread count.
    pub fn identity(&self) -> RunIdentity {
        RunIdentity::of(RunKind::TrainSac)
            .fixed("robot", &self.robot)
            // By content too, so a robot file edited in place is another run.
            .fixed_since("robot_digest", RobotModel::content_digest(&self.robot).ok())
            .fixed("task", ENV)
            .fixed("horizon", self.horizon)
            .fixed_config(&self.config, &[])
            .free("steps", self.config.total_steps)
    }

    /// The run folder's name when none is given: `sac-<robot>-seed<seed>`.
    pub fn default_name(&self) -> String {
        format!("sac-{}-seed{}", name_part(&self.robot), self.config.run.seed)
    }
}

/// Trains `spec` in the run folder `folder` (a `run::Session`: claimed, and with `resume` continued
/// from its checkpoint), handing each episode's row to `on_row` after `metrics.csv`.
pub fn train_sac_run(
    folder: &Path,
    spec: &SacRunSpec,
    resume: bool,
    on_row: &mut dyn FnMut(&EpisodeRow),
) -> Result<RunSummary, ExperimentError> {
    spec.config.validate()?;
    let model = Arc::new(RobotModel::load(&spec.robot)?);
    let mut env = BasicEnv::new(model, BasicEnvConfig { horizon: spec.horizon, ..Default::default() })?;
    let session = Session::claim(folder, &spec.identity(), resume, "trained run")?;
    let resolved = serde_json::json!({
        "command": "train-sac", "robot": spec.robot, "env": ENV, "horizon": spec.horizon, "train": spec.config
    });
    let mut on_episode = |row: &EpisodeRow| -> Result<(), TrainError> {
        on_row(row);
        Ok(())
    };
    let (_, summary) =
        session.run(|from| SacJob::<Mlp, _>::new(&mut env, &spec.config, from), &resolved, &mut on_episode)?;
    Ok(summary)
}
