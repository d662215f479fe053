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
