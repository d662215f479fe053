//! [`RandomPrimitives`]: a stand-in for the frozen low-level policy π_θ*(a | s, z^c) the high-level
//! controller drives (the `env::MotorPrimitives` trait), for tests and smoke runs.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::env::{EnvError, MotorPrimitives};
use crate::nn::{Matrix, Mlp, MlpCache};

/// A stand-in module for tests and smoke runs: a randomly initialised MLP `[s, z] → tanh(a)`, so
/// different skills give different, state-dependent torques.
#[derive(Clone, Debug)]
pub struct RandomPrimitives {
    net: Mlp,
    params: Vec<f32>,
    skill_dim: usize,
    input: Matrix,
    cache: MlpCache,
}

impl RandomPrimitives {
    /// `obs_dim + skill_dim → hidden → action_dim`, weights drawn from `seed`.
    pub fn new(
        obs_dim: usize,
        skill_dim: usize,
        action_dim: usize,
        hidden: usize,
        seed: u64,
    ) -> Result<Self, crate::nn::NnError> {
        let net = Mlp::new(obs_dim + skill_dim, &[hidden], action_dim)?;
        let mut params = vec![0.0; net.param_count()];
        net.init(&mut params, &mut ChaCha8Rng::seed_from_u64(seed));
        Ok(Self { net, params, skill_dim, input: Matrix::zeros(1, obs_dim + skill_dim), cache: MlpCache::default() })
    }
}

impl MotorPrimitives for RandomPrimitives {
    fn obs_dim(&self) -> usize {
        self.net.in_dim() - self.skill_dim
    }
    fn skill_dim(&self) -> usize {
        self.skill_dim
    }
    fn action_dim(&self) -> usize {
        self.net.out_dim()
    }
    fn act(&mut self, s: &[f32], z: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        let x = self.input.data_mut();
        x[..s.len()].copy_from_slice(s);
        x[s.len()..].copy_from_slice(z);
        let out = self.net.forward(&self.params, &[&self.input], &mut self.cache, faer::Par::Seq);
        for (a, &o) in action.iter_mut().zip(out.data()) {
            *a = o.tanh();
        }
        Ok(())
    }
}
