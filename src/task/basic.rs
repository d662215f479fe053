//! The basic environment for pre-training: the robot alone on a flat floor, rewarded by the basic
//! motor reward r^m (docs/method.md "Basic motor reward r^m"), ended by its fall rule, truncated at the horizon T.

use std::sync::Arc;

use crate::env::{Env, EnvError, Reset, Step, check_action};
use crate::physics::Terrain;
use crate::robot::RobotModel;

use super::sim::{Episode, RobotSim, SimConfig};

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
    episode: Episode,
    obs: Vec<f32>,
}

impl BasicEnv {
    pub fn new(model: Arc<RobotModel>, config: BasicEnvConfig) -> Result<Self, EnvError> {
        if config.horizon == 0 {
            return Err(EnvError::Setup("horizon must be at least 1 control step".into()));
        }
        let sim = RobotSim::try_new(model, Terrain::flat(), config.sim.clone())
            .map_err(|e| EnvError::Setup(e.to_string()))?;
        Ok(BasicEnv { sim, config, episode: Episode::default(), obs: Vec::new() })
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
        let diverged = self.sim.reset(seed)?;
        self.sim.observe(&mut self.obs);
        if diverged.is_some() {
            // A diverged state is no observation to act on.
            self.obs.iter_mut().for_each(|o| *o = 0.0);
        }
        self.episode.start(diverged);
        Ok(Reset { obs: self.obs.clone(), task_features: Vec::new() })
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        check_action(action, self.action_dim())?;
        self.episode.begin_step()?;
        if let Some(diverged) = self.episode.reset_blowup.take() {
            return Ok(self.episode.blowup(&mut self.obs, &mut [], diverged));
        }
        let outcome = self.sim.control_step(action)?;
        if outcome.blowup {
            let diverged = self.sim.divergence();
            return Ok(self.episode.blowup(&mut self.obs, &mut [], diverged));
        }
        let torso = self.sim.world().torso_pose().translation.vector;
        let fell = self.sim.has_fallen(torso.z);
        let reward = self.config.reward.reward(outcome.forward_velocity, action, fell);
        self.sim.observe(&mut self.obs);
        Ok(self.episode.record(reward, false, fell, self.config.horizon, &outcome, torso.x, &self.obs, &[]))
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
