//! [`Learner`]: a network with its parameters, gradient, Adam state and forward cache, the one shape
//! every learned piece of `skills` has (encoder E_ξ, discriminator q_φ, APS's features).


use crate::nn::{Adam, AdamConfig, Compute, Matrix, Mlp, MlpCache, NnError, Precision};
use crate::run::TensorRef;

#[derive(Clone, Debug)]
pub struct Learner {
    net: Mlp,
    params: Vec<f32>,
    grad: Vec<f32>,
    adam: Adam,
    cache: MlpCache,
}

impl Learner {
    /// `net` initialised PyTorch-style from `rng`, optimised by Adam at `lr`.
    pub fn new(net: Mlp, lr: f64, rng: &mut impl rand::Rng) -> Result<Self, NnError> {
        let mut params = vec![0.0; net.param_count()];
        net.init(&mut params, rng);
        let adam = Adam::new(params.len(), AdamConfig::with_lr(lr))?;
        Ok(Self { grad: vec![0.0; params.len()], params, net, adam, cache: MlpCache::default() })
    }

    pub fn net(&self) -> &Mlp {
        &self.net
    }
    pub fn params(&self) -> &[f32] {
        &self.params
    }
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }
    pub fn adam(&self) -> &Adam {
        &self.adam
    }

    /// What a checkpoint keeps of it, as tensors `{prefix}.params`, `{prefix}.adam_m`, `{prefix}.adam_v`
    /// (the Adam step count is [`Self::adam_steps`]; gradient and cache are scratch).
    pub fn checkpoint_tensors(&self, prefix: &str) -> Vec<TensorRef<'_>> {
        let n = self.params.len();
        [("params", &self.params), ("adam_m", &self.adam.m), ("adam_v", &self.adam.v)]
            .into_iter()
            .map(|(what, data)| TensorRef { name: format!("{prefix}.{what}"), shape: vec![n], data })
            .collect()
    }

    /// Where each of [`Self::checkpoint_tensors`] is restored to: name, shape, slot.
    pub fn checkpoint_slots(&mut self, prefix: &str) -> Vec<(String, Vec<usize>, &mut [f32])> {
        let n = self.params.len();
        let (params, adam) = (&mut self.params, &mut self.adam);
        [("params", &mut params[..]), ("adam_m", &mut adam.m[..]), ("adam_v", &mut adam.v[..])]
            .into_iter()
            .map(|(what, slot)| (format!("{prefix}.{what}"), vec![n], slot))
            .collect()
    }

    pub fn adam_steps(&self) -> u64 {
        self.adam.t
    }
    pub fn set_adam_steps(&mut self, t: u64) {
        self.adam.t = t;
    }

    /// The network's output for the rows of `x`.
    pub fn forward(&mut self, x: &Matrix) -> &Matrix {
        // f32 in every run, whatever SAC's precision (docs/method.md "What runs in f32 in every run").
        self.net.forward(&self.params, &[x], &mut self.cache, Compute::seq(Precision::F32))
    }

    /// Backward through the last [`Self::forward`] for `d_out = ∂L/∂output`, then one Adam step
    /// descending L.
    pub fn backward_step(&mut self, d_out: &[f32]) {
        self.grad.fill(0.0);
        self.net.backward(&self.params, &mut self.cache, d_out, Some(&mut self.grad), None, Compute::seq(Precision::F32));
        self.adam.step(&mut self.params, &self.grad);
    }

    /// One Adam step descending along a gradient computed elsewhere (laid out like the parameters).
    pub fn step_with(&mut self, grad: &[f32]) {
        self.adam.step(&mut self.params, grad);
    }
}
