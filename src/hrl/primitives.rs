//! [`MotorPrimitives`]: the frozen low-level policy π_θ*(a | s, z^c) the high-level controller
//! drives. Task training only calls it (deterministic mean action, method.md), never trains it, so
//! any pre-training method's artifact plugs in by implementing this trait.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::env::EnvError;
use crate::nn::{Matrix, Mlp, MlpCache};

/// A frozen motor primitive module: torques from the proprioceptive state `s` and a latent skill
/// z^c ∈ [−1, 1]^{d_z}.
pub trait MotorPrimitives {
    /// Dimension of `s` it reads (the environment's `obs_dim`).
    fn obs_dim(&self) -> usize;
    /// d_z, the latent skill dimension (the high-level controller's action dimension).
    fn skill_dim(&self) -> usize;
    /// Dimension of the action it writes (the environment's `action_dim`).
    fn action_dim(&self) -> usize;
    /// The deterministic action for `(s, z)`, written into `action` (`action_dim` values in [−1, 1]).
    /// Callers pass slices of the declared dimensions; a module that cannot act says why.
    fn act(&mut self, s: &[f32], z: &[f32], action: &mut [f32]) -> Result<(), EnvError>;
}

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

/// A pre-trained module from any pre-training method (`skills::pretrain`), acting with its mean.
impl MotorPrimitives for crate::skills::MotorPrimitives {
    fn obs_dim(&self) -> usize {
        crate::skills::MotorPrimitives::obs_dim(self)
    }
    fn skill_dim(&self) -> usize {
        crate::skills::MotorPrimitives::skill_dim(self)
    }
    fn action_dim(&self) -> usize {
        crate::skills::MotorPrimitives::action_dim(self)
    }
    fn act(&mut self, s: &[f32], z: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        // Deterministic: the generator is never drawn from.
        let mut unused = ChaCha8Rng::seed_from_u64(0);
        crate::skills::MotorPrimitives::act(self, s, z, true, &mut unused, action)
            .map_err(|e| EnvError::Primitives(e.to_string()))
    }
}
