//! `rl`: reinforcement learning on top of `nn`: the replay buffer, Soft Actor-Critic, evaluation,
//! checkpoints (safetensors + JSON manifest) and a training loop generic over [`crate::env::Env`].

pub mod checkpoint;
pub mod eval;
pub mod replay;
pub mod sac;
pub(crate) mod safetensors;
pub mod train;

pub use checkpoint::{CheckpointError, Manifest, Progress};
pub use eval::{EvalReport, evaluate};
pub use replay::{Batch, ReplayBuffer, ReplayError, Transition};
pub use sac::{Sac, SacConfig, SacError, StepConditioning, UpdateStats};
pub use train::{
    AgentNetworks, EpisodeRow, MetricsCsv, RunMetrics, TaskTowers, TrainConfig, TrainError, TrainSummary,
    UpdateSchedule, load, load_with, train, train_with,
};
