//! [`SacPolicy`]: a SAC agent's actor as an `env::Policy`, for evaluation and rendering.

use super::sac::{Sac, SacError};
use crate::env::{EnvError, Policy};
use crate::nn::Network;

/// The actor of `sac`: its mean action tanh(μ) when `deterministic`, else a sample from its own RNG.
pub struct SacPolicy<'a, N: Network> {
    pub sac: &'a mut Sac<N>,
    pub deterministic: bool,
}

impl<N: Network> Policy for SacPolicy<'_, N> {
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Policy);
        self.sac.act(obs, self.deterministic, action).map_err(|e: SacError| EnvError::Policy(e.to_string()))
    }
}
