//! Two `Env` adapters over a task environment, both observing s^+ = (s, s^e) as one vector:
//! - [`ConcatObs`]: the SAC baseline's view (torques from s^+, docs/method.md "SAC baseline").
//! - [`SkillEnv`]: the high-level controller's view. Its action is a latent skill z^c; one step runs
//!   the frozen motor primitives with that z^c for k control steps (fewer when the episode ends), as
//!   Algorithm 2 does between two decisions. The control steps of the last call stay readable
//!   ([`SkillEnv::window`]) for the step-conditioned critic, which learns from every one of them.

use crate::env::{Env, EnvError, Reset, Step, check_action};

use crate::env::MotorPrimitives;

/// s^+ = (s, s^e).
fn concat(s: &[f32], se: &[f32]) -> Vec<f32> {
    let mut v = Vec::with_capacity(s.len() + se.len());
    v.extend_from_slice(s);
    v.extend_from_slice(se);
    v
}

/// An environment whose observation is s^+ and which has no separate task features.
pub struct ConcatObs<'a, E: Env + ?Sized> {
    pub env: &'a mut E,
}

impl<E: Env + ?Sized> Env for ConcatObs<'_, E> {
    fn obs_dim(&self) -> usize {
        self.env.obs_dim() + self.env.task_features_dim()
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }
    fn horizon(&self) -> usize {
        self.env.horizon()
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        let r = self.env.reset(seed)?;
        Ok(Reset { obs: concat(&r.obs, &r.task_features), task_features: Vec::new() })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let step = self.env.step(action)?;
        Ok(Step { obs: concat(&step.obs, &step.task_features), task_features: Vec::new(), ..step })
    }
}

/// One control step inside a high-level decision.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlStep {
    /// s^+_t, before the step.
    pub obs: Vec<f32>,
    /// r^h_t.
    pub reward: f64,
}

/// The high-level controller's environment (see the module comment). Its horizon is ⌈T/k⌉
/// decisions, T = `horizon` control steps (at most the wrapped environment's).
pub struct SkillEnv<'a, E: Env + ?Sized, M: MotorPrimitives + ?Sized> {
    env: &'a mut E,
    primitives: &'a mut M,
    k: usize,
    horizon: usize,
    s: Vec<f32>,
    se: Vec<f32>,
    action: Vec<f32>,
    /// Control steps taken in this episode.
    t: usize,
    window: Vec<ControlStep>,
}

impl<'a, E: Env + ?Sized, M: MotorPrimitives + ?Sized> SkillEnv<'a, E, M> {
    /// `k ≥ 1` and `horizon ≥ 1` (callers validate them; see `HrlConfig::validate`); the primitives'
    /// dimensions must match the environment's (checked by [`super::check_primitives`]).
    pub fn new(env: &'a mut E, primitives: &'a mut M, k: usize, horizon: usize) -> Self {
        let horizon = horizon.min(env.horizon()).max(1);
        let action = vec![0.0; env.action_dim()];
        Self { env, primitives, k: k.max(1), horizon, s: Vec::new(), se: Vec::new(), action, t: 0, window: Vec::new() }
    }

    /// The control steps of the last [`Env::step`] call, in order.
    pub fn window(&self) -> &[ControlStep] {
        &self.window
    }

    /// T: control steps per episode.
    pub fn control_horizon(&self) -> usize {
        self.horizon
    }

    /// Sets T for the episodes that follow (at least 1, at most the wrapped environment's horizon):
    /// a budget in control steps cuts the last episode where the budget ends.
    pub fn set_control_horizon(&mut self, horizon: usize) {
        self.horizon = horizon.min(self.env.horizon()).max(1);
    }

    pub fn k(&self) -> usize {
        self.k
    }

    /// The wrapped environment and primitives (e.g. to evaluate a controller on them).
    pub fn parts(&mut self) -> (&mut E, &mut M) {
        (self.env, self.primitives)
    }
}

impl<E: Env + ?Sized, M: MotorPrimitives + ?Sized> Env for SkillEnv<'_, E, M> {
    fn obs_dim(&self) -> usize {
        self.env.obs_dim() + self.env.task_features_dim()
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        self.primitives.skill_dim()
    }
    fn horizon(&self) -> usize {
        self.horizon.div_ceil(self.k)
    }

    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        let r = self.env.reset(seed)?;
        self.t = 0;
        self.window.clear();
        let obs = concat(&r.obs, &r.task_features);
        (self.s, self.se) = (r.obs, r.task_features);
        Ok(Reset { obs, task_features: Vec::new() })
    }

    /// Runs the primitives with skill `z` for k control steps, or until the episode ends. The
    /// reward is the undiscounted sum over those steps; `truncated` also marks the end of T.
    fn step(&mut self, z: &[f32]) -> Result<Step, EnvError> {
        check_action(z, self.primitives.skill_dim())?;
        self.window.clear();
        let mut reward = 0.0;
        let mut velocity = 0.0;
        loop {
            self.primitives.act(&self.s, z, &mut self.action)?;
            let step = self.env.step(&self.action)?;
            self.window.push(ControlStep { obs: concat(&self.s, &self.se), reward: step.reward });
            self.t += 1;
            reward += step.reward;
            velocity += step.info.forward_velocity();
            (self.s, self.se) = (step.obs, step.task_features);
            let truncated = step.truncated || (self.t >= self.horizon && !step.terminated);
            if step.terminated || truncated || self.window.len() == self.k {
                let mut info = step.info;
                if let Some(robot) = &mut info.robot {
                    robot.forward_velocity = velocity / self.window.len() as f64;
                }
                info.episode_step = self.t;
                return Ok(Step {
                    obs: concat(&self.s, &self.se),
                    task_features: Vec::new(),
                    reward,
                    terminated: step.terminated,
                    truncated,
                    info,
                });
            }
        }
    }
}
