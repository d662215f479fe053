//! `skills`: CMS-PRL pre-training of a motor primitive module π_θ(a | s, z^c) in the basic
//! environment of one of our robots or in any environment that provides the motor reward and φ
//! ([`pretrain_env::PretrainEnv`]) (Algorithm 1), and the baselines that share its loop.
//!
//! Owns the skill encoder E_ξ and its SD objective (eq7, eq8: [`encoder`]), the discriminator q_φ and
//! the mutual-information reward (eq13, eq14: [`discriminator`]), the feature function φ per robot
//! ([`features`]), the skill activity function h(z) (eq11: [`activity`]), the fusion reward (eq15:
//! [`config::fusion_reward`]), APS's features and rewards ([`aps`]), the pre-training loop with its
//! metrics and checkpoints ([`pretrain`]), the saved motor primitive module ([`artifact`]) and the
//! skill report ([`report`]). SAC itself, the replay buffer and the networks come from `rl` and `nn`.

pub mod activity;
pub mod aps;
pub mod artifact;
pub mod config;
pub mod discriminator;
pub mod encoder;
pub mod features;
pub mod learner;
pub mod pretrain;
pub mod pretrain_env;
pub mod report;
pub mod stats;

use std::path::PathBuf;

use thiserror::Error;

pub use activity::ActivityParams;
pub use artifact::PretrainedModule;
pub use config::{Method, PretrainConfig, fusion_reward};
pub use discriminator::Discriminator;
pub use encoder::{SdForm, SkillEncoder};
pub use features::{FeatureFn, FeatureKind};
pub use learner::Learner;
pub use pretrain::{
    PretrainRow, PretrainSummary, Pretrainer, pretrain, pretrain_identity, pretrain_in, pretrain_run_name, write_companion,
};
pub use pretrain_env::{PretrainEnv, RobotPretrainEnv};
pub use report::{SkillReport, SkillReportConfig, SkillRow, SkillSummary, basic_env_for, skill_report, skill_report_for_run};
pub use stats::spearman;

/// Everything pre-training and its artifacts can get wrong, each naming what was given.
#[derive(Debug, Error)]
pub enum SkillError {
    #[error("pre-training setting {field} = {value} is invalid: {why}")]
    BadConfig { field: &'static str, value: String, why: &'static str },
    #[error("unknown method {0:?} (cms-prl, diayn-c, no-sd, no-activity-reward, aps)")]
    UnknownMethod(String),
    #[error("feature function for robot {robot}: {why}")]
    Features { robot: String, why: String },
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error(transparent)]
    Sac(#[from] crate::rl::SacError),
    #[error(transparent)]
    Nn(#[from] crate::nn::NnError),
    #[error(transparent)]
    Replay(#[from] crate::rl::ReplayError),
    #[error(transparent)]
    Checkpoint(#[from] crate::rl::CheckpointError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("motor primitive module is for {what} {found}, expected {expected}")]
    Mismatch { what: &'static str, expected: String, found: String },
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    #[error("stopped by the caller: {0}")]
    Stopped(String),
}

impl SkillError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> SkillError {
        let path = path.into();
        move |source| SkillError::Io { path, source }
    }
}
