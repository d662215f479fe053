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

/// The crates our public traits and functions name (`faer::Par` for thread counts, `rand::Rng`
/// for seeded sampling), at the versions we build with: use these rather than adding them at
/// another version.
pub use {faer, rand};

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
