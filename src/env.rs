//! The `Env` trait every environment implements (Gymnasium-like), the step record it returns, and
//! the [`MotorPrimitives`] trait of a frozen low-level policy that a high-level controller drives.
//!
//! Observations are split in two: the proprioceptive state `s` (what a low-level policy sees) and the
//! task features `s^e` (what only a high-level controller or a task-aware baseline sees). The basic
//! environment has no task features.

use thiserror::Error;

/// What an environment reports about one step beyond the reward.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// Control steps taken in this episode, this one included.
    pub episode_step: usize,
    /// Count of +1 events so far in the episode (sparse tasks; 0 for the basic environment and for
    /// an environment without such events).
    pub score: u32,
    /// Undiscounted return so far in the episode.
    pub episode_return: f64,
    /// What a simulated robot reports; `None` for an environment without one (a pendulum).
    pub robot: Option<RobotStep>,
    /// On a physics blow-up (of this step, or of the reset before an episode's first step): what
    /// diverged, naming the robot and the joint, for the error that stops a run blowing up too often.
    pub diverged: Option<String>,
}

impl StepInfo {
    /// The robot's forward velocity over the step, m/s (0 without a robot): what the speed columns
    /// of metrics and evaluations average.
    pub fn forward_velocity(&self) -> f64 {
        self.robot.map_or(0.0, |r| r.forward_velocity)
    }
}

/// A simulated robot's part of [`StepInfo`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotStep {
    /// The robot met its fall rule on this step (see `models/<robot>.toml`, `[fall]`).
    pub fell: bool,
    /// The physics produced a non-finite state or an implausible speed; the episode was ended.
    pub physics_blowup: bool,
    /// Forward (x) velocity of the torso, m/s, over the control step.
    pub forward_velocity: f64,
    /// Torso x position, m.
    pub torso_x: f64,
}

/// The result of one control step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Step {
    /// Proprioceptive observation `s` after the step.
    pub obs: Vec<f32>,
    /// Task features `s^e` after the step (empty when the environment has none).
    pub task_features: Vec<f32>,
    pub reward: f64,
    /// The episode ended in a terminal state (fall, lava, blow-up): do not bootstrap.
    pub terminated: bool,
    /// The episode was cut at its horizon: bootstrap from `obs`.
    pub truncated: bool,
    pub info: StepInfo,
}

/// The observation an episode starts from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reset {
    pub obs: Vec<f32>,
    pub task_features: Vec<f32>,
}

/// Errors an environment returns for input a caller can give.
#[derive(Debug, Error)]
pub enum EnvError {
    #[error("action has {got} entries, the environment expects {expected}")]
    ActionDim { expected: usize, got: usize },
    #[error("action entry {index} is not finite ({value})")]
    NonFiniteAction { index: usize, value: f32 },
    #[error("step called before reset, or after the episode ended; call reset first")]
    NeedsReset,
    #[error("environment setup failed: {0}")]
    Setup(String),
    /// The environment's own failure while running (its simulator, a resource it reads): what an
    /// environment outside the crate returns for what is neither a bad action nor a bad setup.
    #[error("the environment failed: {0}")]
    Failed(String),
    #[error("the motor primitives failed: {0}")]
    Primitives(String),
    #[error("the policy failed: {0}")]
    Policy(String),
    #[error(transparent)]
    State(#[from] crate::physics::StateError),
}

/// A reinforcement-learning environment: `reset(seed)` then `step(action)` until `terminated` or
/// `truncated`. Actions are in [-1, 1] per entry (values outside are clamped by the actuators).
pub trait Env {
    /// Dimension of the proprioceptive observation `s`.
    fn obs_dim(&self) -> usize;
    /// Dimension of the task features `s^e` (0 if none).
    fn task_features_dim(&self) -> usize;
    /// Dimension of the action.
    fn action_dim(&self) -> usize;
    /// Control steps after which an episode is truncated.
    fn horizon(&self) -> usize;
    /// Starts a new episode; the same seed gives the same episode, bit for bit.
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError>;
    /// Advances one control step.
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError>;
}

/// Checks an action's length and finiteness (`physics::check_action`): the shared guard at the
/// top of every `Env::step`, before the step touches the episode.
pub fn check_action(action: &[f32], expected: usize) -> Result<(), EnvError> {
    Ok(crate::physics::check_action(action, expected)?)
}

impl From<crate::physics::ActionError> for EnvError {
    fn from(e: crate::physics::ActionError) -> Self {
        match e {
            crate::physics::ActionError::Dim { expected, got } => EnvError::ActionDim { expected, got },
            crate::physics::ActionError::NonFinite { index, value } => EnvError::NonFiniteAction { index, value },
        }
    }
}

/// `env` with its episodes cut after `steps` control steps (or at its own horizon, if sooner):
/// [`Env::horizon`] says so, and the step that reaches it is `truncated` (unless it terminated).
pub struct Capped<'a, E: Env + ?Sized> {
    env: &'a mut E,
    horizon: usize,
    /// Control steps taken in this episode.
    t: usize,
}

impl<'a, E: Env + ?Sized> Capped<'a, E> {
    pub fn new(env: &'a mut E, steps: usize) -> Self {
        let horizon = steps.min(env.horizon()).max(1);
        Self { env, horizon, t: 0 }
    }
}

impl<E: Env + ?Sized> Env for Capped<'_, E> {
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
        self.horizon
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        self.t = 0;
        self.env.reset(seed)
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let mut step = self.env.step(action)?;
        self.t += 1;
        step.truncated |= self.t >= self.horizon && !step.terminated;
        Ok(step)
    }
}

/// The frozen low-level policy π_θ*(a | s, z^c) a high-level controller drives: torques from the
/// proprioceptive state `s` and a latent skill z^c ∈ [−1, 1]^{d_z}. Task training only calls it (the
/// deterministic mean action, docs/method.md "High-level controller"), never trains it, so any
/// pre-training method's module plugs in by implementing it.
pub trait MotorPrimitives {
    /// Dimension of `s` it reads (the environment's `obs_dim`).
    fn obs_dim(&self) -> usize;
    /// d_z, the latent skill dimension (the high-level controller's action dimension).
    fn skill_dim(&self) -> usize;
    /// Dimension of the action it writes (the environment's `action_dim`).
    fn action_dim(&self) -> usize;
    /// The deterministic action for `(s, z)`, written into `action` (`action_dim` values in [−1, 1]).
    /// Callers pass slices of the declared dimensions; a module that cannot act says why.
    fn act(&mut self, s: &[f32], z: &[f32], action: &mut [f32]) -> Result<(), EnvError>;
}

/// What picks an environment's actions, one step at a time: a trained agent, a hierarchical
/// controller, a scripted or random policy. Evaluation and rendering run any of them the same way.
pub trait Policy {
    /// A new episode begins (e.g. a controller's decision clock restarts).
    fn reset(&mut self) {}
    /// The action for observation `obs` (the environment's `s`, followed by its task features `s^e`
    /// when it has any), written into `action`.
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), EnvError>;
}

/// A closure `(obs, action)` as a policy with no per-episode state.
pub struct FnPolicy<F>(pub F);

impl<F: FnMut(&[f32], &mut [f32]) -> Result<(), EnvError>> Policy for FnPolicy<F> {
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        (self.0)(obs, action)
    }
}

/// Zero actions (the robot's passive dynamics).
#[derive(Clone, Copy, Debug, Default)]
pub struct ZeroPolicy;

impl Policy for ZeroPolicy {
    fn act(&mut self, _obs: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        action.fill(0.0);
        Ok(())
    }
}

/// Actions drawn uniformly from [−1, 1], from its own seeded generator.
#[derive(Clone, Debug)]
pub struct RandomPolicy {
    rng: rand_chacha::ChaCha8Rng,
}

impl RandomPolicy {
    pub fn new(seed: u64) -> Self {
        use rand::SeedableRng;
        Self { rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed) }
    }
}

impl Policy for RandomPolicy {
    fn act(&mut self, _obs: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        use rand::RngExt;
        action.iter_mut().for_each(|a| *a = self.rng.random_range(-1.0..=1.0));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts its steps; never terminates; its own horizon is 10.
    struct Counter(usize);

    impl Env for Counter {
        fn obs_dim(&self) -> usize {
            1
        }
        fn task_features_dim(&self) -> usize {
            0
        }
        fn action_dim(&self) -> usize {
            1
        }
        fn horizon(&self) -> usize {
            10
        }
        fn reset(&mut self, _seed: u64) -> Result<Reset, EnvError> {
            self.0 = 0;
            Ok(Reset { obs: vec![0.0], task_features: Vec::new() })
        }
        fn step(&mut self, _action: &[f32]) -> Result<Step, EnvError> {
            self.0 += 1;
            let info = StepInfo::default(); // does not count its steps
            Ok(Step {
                obs: vec![self.0 as f32],
                task_features: Vec::new(),
                reward: 0.0,
                terminated: false,
                truncated: false,
                info,
            })
        }
    }

    fn truncations(env: &mut impl Env, steps: usize) -> Vec<bool> {
        env.reset(0).unwrap();
        (0..steps).map(|_| env.step(&[0.0]).unwrap().truncated).collect()
    }

    #[test]
    fn a_capped_episode_is_truncated_at_its_cap_and_again_after_reset() {
        let mut inner = Counter(0);
        let mut env = Capped::new(&mut inner, 3);
        assert_eq!(env.horizon(), 3);
        assert_eq!(truncations(&mut env, 3), vec![false, false, true]);
        assert_eq!(truncations(&mut env, 3), vec![false, false, true], "reset starts the count again");
        let mut inner = Counter(0);
        assert_eq!(Capped::new(&mut inner, 50).horizon(), 10, "never past the environment's own horizon");
    }
}
