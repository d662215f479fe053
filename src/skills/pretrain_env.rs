//! What pre-training asks of an environment ([`PretrainEnv`]), so that CMS-PRL pre-trains skills for
//! any simulator, as `rl::train` and the controller train on any `Env`; and [`RobotPretrainEnv`], our
//! robots' basic environment with their φ, the one `pretrain` builds from a robot name.
//!
//! The contract (docs/method.md "Pre-training over any environment"): the step's reward is the motor
//! reward r^m (eq12 for our robots: forward speed, an action-energy cost and a bonus for not having
//! fallen; whatever the environment's idea of "moving well" is), `StepInfo::forward_velocity` is what the metrics
//! report as speed, a step that blew up says so in `StepInfo::diverged`, and [`PretrainEnv::features`]
//! gives φ(s′), what the discriminator tells skills apart by, right after each step.

use std::sync::Arc;

use super::SkillError;
use super::config::PretrainConfig;
use super::features::{FeatureFn, FeatureKind};
use crate::env::{Env, EnvError, Reset, Step};
use crate::robot::RobotModel;
use crate::task::{BasicEnv, BasicEnvConfig, RobotEnv};

/// An environment CMS-PRL (and DIAYN-C, APS, the ablations) can pre-train skills in.
pub trait PretrainEnv: Env + Send {
    /// The name a module records as its robot (a run resumes only over an environment of that name).
    fn name(&self) -> String;
    /// Which φ [`Self::features`] computes, as a module records it ([`FeatureKind::Env`] for an
    /// environment's own).
    fn feature_kind(&self) -> FeatureKind;
    /// Length of φ(s′).
    fn feature_dim(&self) -> usize;
    /// φ(s′) of the state the last step (or reset) reached, whose observation is `obs`, into `out`
    /// (cleared first; exactly `feature_dim` finite values).
    fn features(&self, obs: &[f32], out: &mut Vec<f32>);
    /// A second environment like this one in its initial state, which the collector rolls out with
    /// on another thread (`PretrainConfig::collect_ahead`).
    fn fork(&self) -> Result<Box<dyn PretrainEnv>, EnvError>;
}

/// One of our robots on flat ground with the pre-training motor reward and the robot's φ
/// (docs/method.md "Feature function φ").
pub struct RobotPretrainEnv {
    /// The robot as `RobotModel::load` took it (a name or a file), which modules record.
    robot: String,
    env: BasicEnv,
    features: FeatureFn,
    model: Arc<RobotModel>,
    config: BasicEnvConfig,
}

impl RobotPretrainEnv {
    /// The robot `robot` (a built-in name or a robot file) in the basic environment `config` asks
    /// for: its horizon T and motor reward.
    pub fn new(robot: &str, config: &PretrainConfig) -> Result<Self, SkillError> {
        let model = Arc::new(RobotModel::load(robot)?);
        let features = FeatureFn::for_robot(&model)?;
        let config = BasicEnvConfig { horizon: config.horizon, reward: config.motor_reward(), ..BasicEnvConfig::default() };
        let env = BasicEnv::new(model.clone(), config.clone())?;
        Ok(Self { robot: robot.to_string(), env, features, model, config })
    }

    pub fn basic_env(&self) -> &BasicEnv {
        &self.env
    }
}

impl Env for RobotPretrainEnv {
    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }
    fn task_features_dim(&self) -> usize {
        self.env.task_features_dim()
    }
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }
    fn horizon(&self) -> usize {
        self.env.horizon()
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        self.env.reset(seed)
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        self.env.step(action)
    }
}

impl PretrainEnv for RobotPretrainEnv {
    fn name(&self) -> String {
        self.robot.clone()
    }
    fn feature_kind(&self) -> FeatureKind {
        self.features.kind()
    }
    fn feature_dim(&self) -> usize {
        self.features.dim()
    }
    fn features(&self, obs: &[f32], out: &mut Vec<f32>) {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Sensing);
        self.features.compute(self.env.sim().world(), obs, out);
    }
    fn fork(&self) -> Result<Box<dyn PretrainEnv>, EnvError> {
        let env = BasicEnv::new(self.model.clone(), self.config.clone())?;
        let (features, model, config) = (self.features.clone(), self.model.clone(), self.config.clone());
        Ok(Box::new(Self { robot: self.robot.clone(), env, features, model, config }))
    }
}
