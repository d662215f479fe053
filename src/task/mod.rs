//! Environments: the basic flat-ground environment for pre-training (and, later, the obstacle
//! tasks), all built on `RobotSim`, the one place that resets and steps a robot.

pub mod basic;
pub mod sim;

pub use basic::{BasicEnv, BasicEnvConfig, MotorReward};
pub use sim::{ControlOutcome, RobotSim, SimConfig};
