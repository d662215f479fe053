//! `rl`: reinforcement learning on top of `nn`: the replay buffer, Soft Actor-Critic, checkpoints
//! (tensor files + JSON manifest) and the SAC job, which a `run::Session` runs over any [`crate::env::Env`].

pub mod checkpoint;
pub mod policy;
pub mod replay;
pub mod sac;
pub mod train;

pub use crate::run::{EvalReport, Progress, evaluate};
pub use checkpoint::{CheckpointError, Manifest};
pub use policy::SacPolicy;
pub use replay::{Batch, ReplayBuffer, ReplayError, Transition};
pub use sac::{Sac, SacConfig, SacError, StepConditioning, UpdateStats};
pub use train::{
    AgentNetworks, EpisodeRow, SacJob, TaskTowers, TrainConfig, TrainError, UpdateSchedule, load, load_with,
    progress_lines, train, train_session, train_with,
};
