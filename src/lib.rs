//! cmsprl: pure-Rust robot learning on rapier.
//!
//! Data flows one way, from physics up to learning:
//!
//! ```text
//! robot (URDF + companion TOML → RobotDescription)
//!   → physics (robots inserted into rapier sets; World around one: actuation, sensing)
//!     → env (the Env trait) ← task (basic environment, obstacle tasks)
//!       → nn (faer layers) → run (the run loop, run folders, metrics, tensor files)
//!         → rl (SAC, replay, checkpoints)
//!           → skills (CMS-PRL pre-training) | hrl (high-level controller), siblings
//!             → report (metrics, plots, rendering)
//!               → experiment (a task run as a folder, the results grid, the tables)
//! ```
//!
//! No module reaches upward: `physics` knows nothing of learning, `nn` nothing of robots.

/// The crates our public traits and functions name, at the versions we build with: `faer::Par` for
/// thread counts, `rand::Rng` and `rand_chacha::ChaCha8Rng` for seeded sampling, `nalgebra` for the
/// poses and vectors `physics::World` returns, `rapier3d` for embedding a robot in your own rapier
/// pipeline (`physics::Robot::insert`). Use these rather than adding them at another version.
pub use {faer, nalgebra, rand, rand_chacha, rapier3d};

pub mod env;
pub mod experiment;
pub mod hrl;
pub mod nn;
pub mod physics;
pub mod report;
pub mod rl;
pub mod robot;
pub mod run;
pub mod skills;
pub mod task;

/// The names an embedding program needs first, one per type: `use cmsprl::prelude::*;`.
/// Your environment (`Env`, its `Reset` / `Step` / `StepInfo`), a robot in your rapier pipeline or
/// ours (`RobotModel`, `Robot`, `World`), SAC on any environment (`train`), skills pre-trained for
/// any environment (`PretrainEnv`, `pretrain_in`) and a controller on them (`train_controller`).
pub mod prelude {
    pub use crate::env::{Env, EnvError, MotorPrimitives, Policy, Reset, RobotStep, Step, StepInfo, check_action};
    pub use crate::hrl::{HrlConfig, evaluate_controller, train_controller};
    pub use crate::nn::Precision;
    pub use crate::physics::{Robot, RobotOptions, World, WorldOptions};
    pub use crate::rl::{Sac, SacConfig, SacPolicy, TrainConfig, train};
    pub use crate::robot::{PackagePath, RobotModel, RootKind};
    pub use crate::run::{EvalReport, JobConfig, Preset, RunSettings, evaluate};
    pub use crate::skills::{
        FeatureKind, Method, PretrainConfig, PretrainEnv, PretrainedModule, pretrain, pretrain_in,
    };
    pub use crate::task::make_env;
}
