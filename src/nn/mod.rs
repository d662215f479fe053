//! `nn`: small dense networks on faer (f32) with hand-written backward passes.
//!
//! Owns the building blocks every learner in the crate uses: [`Matrix`] (a batch of rows),
//! [`Linear`], ReLU, [`Mlp`] (plain or D2RL), the tanh-squashed Gaussian policy head
//! [`TanhGaussian`], [`Adam`], and the [`Network`] trait with the two-tower network [`TwoTower`] of
//! task training. Every product goes through [`gemm`], in the arithmetic a [`Compute`] names: f32,
//! or bf16 on the CPU's matrix tiles ([`tile`]). Knows nothing of robots or of reinforcement
//! learning.
//!
//! Conventions, shared by every piece:
//! - A batch is a column-major `batch × features` matrix: one sample per row. Concatenating
//!   features (D2RL) is then appending columns, which is a contiguous copy.
//! - A network's parameters live in one flat `&[f32]` (a layer's weight then its bias, layer after
//!   layer), so that Adam, Polyak averaging and checkpoints are single loops over slices. A layer is
//!   a *shape* that reads its slice; it holds no numbers itself.
//! - Forward passes write into caller-owned caches ([`MlpCache`], [`GaussianCache`]) sized once, so an
//!   update allocates nothing after the first one.
//! - Backward passes *add* into gradient buffers; the caller zeroes them before a step.

mod activation;
mod adam;
mod awake;
mod gaussian;
mod linear;
mod matrix;
mod mlp;
mod network;
pub mod simd;
pub mod tile;

pub use activation::{relu_backward, relu_forward};
pub use adam::{Adam, AdamConfig};
pub use awake::install_awake;
pub use gaussian::{GaussianCache, LOG_STD_MAX, LOG_STD_MIN, TanhGaussian};
pub use linear::Linear;
pub use matrix::{Compute, Matrix, Precision, gemm};
pub use mlp::{Mlp, MlpCache, TensorSpec};
pub use network::{Network, NetworkCache, TowerShape, TwoTower, TwoTowerCache};

use thiserror::Error;

/// Errors for network shapes and optimiser settings a caller can give.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum NnError {
    #[error("layer sizes must be positive (got {what} = 0)")]
    ZeroSize { what: &'static str },
    #[error("Adam {name} = {value} is out of range ({why})")]
    BadAdam { name: &'static str, value: f64, why: &'static str },
}
