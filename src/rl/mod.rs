//! `rl`: reinforcement learning on top of `nn`: the replay buffer, Soft Actor-Critic, evaluation,
//! checkpoints (safetensors + JSON manifest) and a training loop generic over [`crate::env::Env`].

pub mod replay;
pub mod sac;

pub use replay::{Batch, ReplayBuffer, ReplayError, Transition};
pub use sac::{Sac, SacConfig, SacError, UpdateStats};
