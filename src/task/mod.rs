//! Environments: the basic flat-ground environment for pre-training and the six obstacle tasks
//! (Hurdles, Limbos, Gaps, Stairs, V-track, Goals), all built on `RobotSim`, the one place that
//! resets and steps a robot. Task geometry comes from `tasks/*.toml` (`config`), courses are
//! generated from the episode seed (`course`), and `TaskEnv` pays the sparse reward.

pub mod basic;
pub mod config;
pub mod course;
pub mod sim;
pub mod task_env;

pub use basic::{BasicEnv, BasicEnvConfig, MotorReward};
pub use config::{
    BUILTIN_TASKS, MAX_EPISODE_STEPS, MAX_MAGNITUDE, MAX_OBSTACLES, MIN_SIZE, TaskError, TaskKind, TaskSpec,
};
pub use course::{Course, Layout, TerrainKind};
pub use sim::{ControlOutcome, Episode, RobotSim, SimConfig};
pub use task_env::{Target, TaskEnv, make_env};

/// An environment with a robot simulation inside: what tools that look at or place the robot need
/// (rendering, teleporting in tests) beyond the `Env` trait.
pub trait RobotEnv: crate::env::Env {
    fn sim(&self) -> &RobotSim;
    /// Direct access to the simulation (placing the robot by hand in tests and tools).
    fn sim_mut(&mut self) -> &mut RobotSim;
}
