//! The basic environment for pre-training: the robot alone on a flat floor, rewarded by the basic
//! motor reward r^m (method.md), ended by its fall rule, truncated at the horizon T.

use std::sync::Arc;

use crate::env::{Env, EnvError, Reset, Step, StepInfo, check_action};
use crate::physics::Terrain;
use crate::robot::RobotModel;

use super::sim::{RobotSim, SimConfig};

/// Weights of the basic motor reward r^m_t = w_v · v_x − w_c · ‖a_t‖² + w_f · 𝟙[not fallen].
#[derive(Clone, Debug, PartialEq)]
pub struct MotorReward {
    /// w_v: weight of the forward velocity.
    pub w_v: f64,
    /// w_c: weight of the control cost ‖a‖².
    pub w_c: f64,
    /// w_f: reward for not being in a fallen state.
    pub w_f: f64,
}

impl Default for MotorReward {
    /// The paper's Table "Params1": w_v = 1.0, w_c = 0.1, w_f = 0.1.
    fn default() -> Self {
        MotorReward { w_v: 1.0, w_c: 0.1, w_f: 0.1 }
    }
}

impl MotorReward {
    /// r^m for one step (eq12): forward velocity `v_x`, the action taken and whether the robot fell.
    pub fn reward(&self, v_x: f64, action: &[f32], fell: bool) -> f64 {
        let effort: f64 = action.iter().map(|&a| (a as f64) * (a as f64)).sum();
        self.w_v * v_x - self.w_c * effort + if fell { 0.0 } else { self.w_f }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct BasicEnvConfig {
    /// T: control steps per episode (the pre-training horizon; 100 in the paper).
    pub horizon: usize,
    pub reward: MotorReward,
    pub sim: SimConfig,
}

impl Default for BasicEnvConfig {
    fn default() -> Self {
        BasicEnvConfig { horizon: 100, reward: MotorReward::default(), sim: SimConfig::default() }
    }
}

pub struct BasicEnv {
    sim: RobotSim,
    config: BasicEnvConfig,
    step: usize,
    episode_return: f64,
    needs_reset: bool,
    obs: Vec<f32>,
}

impl BasicEnv {
    pub fn new(model: Arc<RobotModel>, config: BasicEnvConfig) -> Result<Self, EnvError> {
        if config.horizon == 0 {
            return Err(EnvError::Setup("horizon must be at least 1 control step".into()));
        }
        let sim = RobotSim::new(model, Terrain::flat(), config.sim.clone());
        Ok(BasicEnv { sim, config, step: 0, episode_return: 0.0, needs_reset: true, obs: Vec::new() })
    }

}

impl Env for BasicEnv {
    fn obs_dim(&self) -> usize {
        self.sim.model().obs_dim()
    }

    fn task_features_dim(&self) -> usize {
        0
    }

    fn action_dim(&self) -> usize {
        self.sim.model().action_dim()
    }

    fn horizon(&self) -> usize {
        self.config.horizon
    }

    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        self.sim.reset(seed).map_err(EnvError::Setup)?;
        self.step = 0;
        self.episode_return = 0.0;
        self.needs_reset = false;
        self.sim.observe(&mut self.obs);
        Ok(Reset { obs: self.obs.clone(), task_features: Vec::new() })
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        if self.needs_reset {
            return Err(EnvError::NeedsReset);
        }
        check_action(action, self.action_dim())?;
        let outcome = self.sim.control_step(action);
        self.step += 1;
        let torso_x = self.sim.world().torso_pose().translation.x;
        if outcome.blowup {
            self.needs_reset = true;
            self.obs.iter_mut().for_each(|o| *o = 0.0);
            let info = StepInfo {
                physics_blowup: true,
                episode_step: self.step,
                episode_return: self.episode_return,
                torso_x: if torso_x.is_finite() { torso_x } else { 0.0 },
                ..StepInfo::default()
            };
            return Ok(Step { obs: self.obs.clone(), task_features: Vec::new(), reward: 0.0, terminated: true, truncated: false, info });
        }
        let torso_z = self.sim.world().torso_pose().translation.z;
        let fell = self.sim.has_fallen(torso_z);
        let reward = self.config.reward.reward(outcome.forward_velocity, action, fell);
        self.episode_return += reward;
        self.sim.observe(&mut self.obs);
        let truncated = !fell && self.step >= self.config.horizon;
        self.needs_reset = fell || truncated;
        Ok(Step {
            obs: self.obs.clone(),
            task_features: Vec::new(),
            reward,
            terminated: fell,
            truncated,
            info: StepInfo {
                fell,
                physics_blowup: false,
                forward_velocity: outcome.forward_velocity,
                torso_x,
                episode_step: self.step,
                score: 0,
                episode_return: self.episode_return,
            },
        })
    }
}

impl super::RobotEnv for BasicEnv {
    fn sim(&self) -> &RobotSim {
        &self.sim
    }

    fn sim_mut(&mut self) -> &mut RobotSim {
        &mut self.sim
    }
}
