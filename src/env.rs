//! The `Env` trait every environment implements (Gymnasium-like), and the step record it returns.
//!
//! Observations are split in two: the proprioceptive state `s` (what a low-level policy sees) and the
//! task features `s^e` (what only a high-level controller or a task-aware baseline sees). The basic
//! environment has no task features.

use thiserror::Error;

/// What an environment reports about one step beyond the reward.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// The robot met its fall rule on this step (see `models/<robot>.toml`, `[fall]`).
    pub fell: bool,
    /// The physics produced a non-finite state or an implausible speed; the episode was ended.
    pub physics_blowup: bool,
    /// Forward (x) velocity of the torso, m/s, over the control step.
    pub forward_velocity: f64,
    /// Torso x position, m.
    pub torso_x: f64,
    /// Control steps taken in this episode, this one included.
    pub episode_step: usize,
    /// Count of +1 events so far in the episode (sparse tasks; 0 for the basic environment).
    pub score: u32,
    /// Undiscounted return so far in the episode.
    pub episode_return: f64,
}

/// The result of one control step.
#[derive(Clone, Debug, PartialEq)]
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
#[derive(Clone, Debug, PartialEq)]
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
    #[error("the motor primitives failed: {0}")]
    Primitives(String),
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

/// Checks an action's length and finiteness: the shared guard at the top of every `Env::step`.
pub fn check_action(action: &[f32], expected: usize) -> Result<(), EnvError> {
    if action.len() != expected {
        return Err(EnvError::ActionDim { expected, got: action.len() });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
        return Err(EnvError::NonFiniteAction { index, value });
    }
    Ok(())
}
