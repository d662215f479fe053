//! [`Sac`]: Soft Actor-Critic (Haarnoja et al. 2018) as the paper uses it (eq16–eq20).
//!
//! - Twin critics Q_ρ₁, Q_ρ₂ regress the soft Bellman target (eq19, with eq17–eq18)
//!   G = r + γ (1 − d) [min_i Q_ρ̄ᵢ(s′, a′) − α log π_θ(a′|s′)],  a′ ~ π_θ(·|s′),
//!   from Polyak-averaged target critics ρ̄ᵢ ← τ ρᵢ + (1 − τ) ρ̄ᵢ.
//! - The actor minimises (eq20) J(θ) = E[α log π_θ(ã|s) − min_i Q_ρᵢ(s, ã)], ã = tanh(μ + σ ε).
//! - α is learned (automatic temperature): J(α) = −E[log α · (log π_θ(ã|s) + H̄)], H̄ = −|A|.
//!
//! One update, in order: sample a batch; critic step (then the target critics' Polyak step); actor
//! step with the updated critics; α step. Policy and critics read the observation as one vector, so a
//! caller that conditions on a skill z^c appends it to `s` (the paper's π_θ(a|s, z^c)).
//!
//! Two threads (`threads ≥ 2`, `rayon::join`): the twin critics are independent, so each runs on
//! its own core, forward, backward, Adam and Polyak alike; the actor's passes at s′ (critic target)
//! and at s (actor loss) run side by side before the critic step, since the actor does not change
//! until its own step; and the actor's backward runs each layer's weight gradient beside the
//! gradient it sends down ([`Mlp::backward`]). No product is split, so the numbers are bit-identical
//! whatever the thread count.
//!
//! The files: this one holds the agent (its networks, optimisers and scratch), its construction and
//! accessors and acting; `config` its hyperparameters; `update` one update and its losses; `state` the
//! named tensors a checkpoint saves.

use faer::Par;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use thiserror::Error;

mod config;
mod state;
mod update;

pub use config::{MAX_BATCH, MAX_DEPTH, MAX_WIDTH, SacConfig};
pub use state::StateTensor;

use super::replay::{Batch, ReplayBuffer, ReplayError};
use crate::nn::{
    Adam, AdamConfig, Compute, GaussianCache, Matrix, Mlp, Network, NetworkCache, NnError, Precision, TanhGaussian,
    TensorSpec,
};

#[derive(Debug, Error)]
pub enum SacError {
    #[error("SAC setting {name} = {value} is invalid: {why}")]
    BadConfig { name: &'static str, value: String, why: &'static str },
    #[error(transparent)]
    Nn(#[from] NnError),
    #[error(transparent)]
    Replay(#[from] ReplayError),
    #[error("{what} has {got} entries, the agent expects {expected}")]
    Dim { what: &'static str, expected: usize, got: usize },
    #[error("the update produced a non-finite {what} ({value}): training diverged")]
    NonFinite { what: &'static str, value: f64 },
}

/// Losses and statistics of one update (for `metrics.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// J(ρ₁) + J(ρ₂) (eq19).
    pub critic_loss: f64,
    /// J(θ) (eq20).
    pub actor_loss: f64,
    /// J(α).
    pub alpha_loss: f64,
    /// α after the update.
    pub alpha: f64,
    /// −E[log π(ã|s)], a sample estimate of the policy's entropy.
    pub entropy: f64,
    /// Mean of Q₁ on the batch (a divergence indicator).
    pub q_mean: f64,
}

/// Transitions that span several steps of one decision, for a critic conditioned on the step within
/// the decision: the step-conditioned critic Q(s, a, i) of task training (eq21–eq23).
///
/// With it, the batch's `extra` columns are `[c | δ]`: `c` (as wide as `at_decision`) is the
/// critic's extra input for the stored sample, and `δ` is the sample's bootstrap discount, so that
/// the critic target is G = r + δ (1 − d) V(s′) with `r` the (already discounted) reward sum up to
/// the bootstrap state s′. s′ is always a decision point, so V(s′) reads the critics with
/// `at_decision`, and so does the actor loss (eq22, eq24). Without it, the critic reads (s, a) and
/// δ = γ: standard one-step SAC.
#[derive(Clone, Debug, PartialEq)]
pub struct StepConditioning {
    /// The critic's extra input at a decision point (for task training: the one-hot of i = 0).
    pub at_decision: Vec<f32>,
}

/// One critic: its parameters, Polyak target, gradient, optimiser and scratch.
#[derive(Clone, Debug)]
pub(crate) struct Critic<C> {
    pub(crate) params: Vec<f32>,
    pub(crate) target: Vec<f32>,
    grad: Vec<f32>,
    pub(crate) adam: Adam,
    cache: C,
    /// ∂L/∂Q per sample.
    d_q: Vec<f32>,
    /// ∂J(θ)/∂ã through this critic.
    d_action: Matrix,
}

/// The actor's parameters, gradient and optimiser.
#[derive(Clone, Debug)]
pub(crate) struct Actor {
    pub(crate) params: Vec<f32>,
    grad: Vec<f32>,
    pub(crate) adam: Adam,
}

/// Scratch reused by every update (no allocation after the first).
#[derive(Clone, Debug, Default)]
struct Workspace<C> {
    batch: Batch,
    /// The batch's critic condition (`extra` columns `0..c`) and `at_decision` repeated per row.
    condition: Matrix,
    at_decision: Matrix,
    /// The policy at s′ for the critic target: noise, forward pass, sampled a′.
    next_eps: Vec<f32>,
    next_cache: C,
    next_gauss: GaussianCache,
    /// The policy at s for the actor loss: noise, forward pass (kept for its backward), sampled ã.
    eps: Vec<f32>,
    actor_cache: C,
    gauss: GaussianCache,
    /// Critic targets G.
    target: Vec<f32>,
    d_head: Vec<f32>,
    d_action: Vec<f32>,
    d_log_prob: Vec<f32>,
    /// Single-observation acting.
    act_obs: Matrix,
    act_cache: C,
    act_gauss: GaussianCache,
}

/// The agent, generic over its networks: [`Mlp`] (D2RL, [`Sac::new`]) unless built with
/// [`Sac::with_networks`].
#[derive(Clone, Debug)]
pub struct Sac<N: Network = Mlp> {
    config: SacConfig,
    obs_dim: usize,
    action_dim: usize,
    actor_net: N,
    head: TanhGaussian,
    critic_net: N,
    conditioning: Option<StepConditioning>,
    pub(crate) actor: Actor,
    pub(crate) critics: [Critic<N::Cache>; 2],
    pub(crate) log_alpha: f32,
    pub(crate) alpha_adam: Adam,
    /// All randomness of the agent: replay sampling and policy noise.
    pub(crate) rng: ChaCha8Rng,
    pub(crate) updates: u64,
    threads: usize,
    ws: Workspace<N::Cache>,
}

/// Runs `a` and `b`, side by side on two threads when `parallel`.
fn join<A: Send, B: Send>(parallel: bool, a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    if parallel { rayon::join(a, b) } else { (a(), b()) }
}

/// One forward pass of the policy on `obs` and a tanh-Gaussian sample with noise `eps`.
#[allow(clippy::too_many_arguments)] // the pieces of `Sac` a pass borrows apart, so two can run side by side
fn sample_policy<N: Network>(
    net: &N,
    params: &[f32],
    head: &TanhGaussian,
    obs: &Matrix,
    eps: &[f32],
    cache: &mut N::Cache,
    gauss: &mut GaussianCache,
    compute: Compute,
) {
    let out = net.forward(params, &[obs], cache, compute);
    head.sample(out.view(), eps, gauss);
}

/// Runs `f` on both critics, side by side on two threads when `parallel`.
fn both<T: Send, C: Send>(
    critics: &mut [Critic<C>; 2],
    parallel: bool,
    f: impl Fn(&mut Critic<C>) -> T + Sync,
) -> [T; 2] {
    let [c0, c1] = critics;
    let (a, b) = join(parallel, || f(c0), || f(c1));
    [a, b]
}

fn fill_normal(rng: &mut ChaCha8Rng, out: &mut Vec<f32>, n: usize) {
    use rand::RngExt;
    out.clear();
    out.extend((0..n).map(|_| rng.sample::<f32, _>(StandardNormal)));
}

fn check_finite(what: &'static str, value: f64) -> Result<f64, SacError> {
    if value.is_finite() { Ok(value) } else { Err(SacError::NonFinite { what, value }) }
}

fn check_dims(obs_dim: usize, action_dim: usize) -> Result<(), SacError> {
    let value = format!("{obs_dim}/{action_dim}");
    if obs_dim == 0 || action_dim == 0 {
        return Err(SacError::BadConfig { name: "obs_dim/action_dim", value, why: "must be > 0" });
    }
    // A checkpoint's manifest gives these before they are compared with an environment.
    if obs_dim > MAX_DIM || action_dim > MAX_DIM {
        return Err(SacError::BadConfig { name: "obs_dim/action_dim", value, why: "at most 2^20 each" });
    }
    Ok(())
}

/// The widest observation or action an agent is built for (far past any robot's).
pub const MAX_DIM: usize = 1 << 20;

impl Sac<Mlp> {
    /// A fresh agent with networks of `config.hidden_depth × config.hidden_width` (D2RL, or plain
    /// with `config.d2rl = false`): initialised PyTorch-style from `seed`, targets equal to the critics.
    pub fn new(obs_dim: usize, action_dim: usize, config: SacConfig, seed: u64) -> Result<Self, SacError> {
        config.validate()?;
        check_dims(obs_dim, action_dim)?;
        let actor_net = config.network(obs_dim, 2 * action_dim)?;
        let critic_net = config.network(obs_dim + action_dim, 1)?;
        Self::with_networks(obs_dim, action_dim, actor_net, critic_net, None, config, seed)
    }
}

impl<N: Network> Sac<N> {
    /// A fresh agent on given networks: the actor reads `obs_dim` columns and emits `[μ, log σ]`
    /// (`2 |A|`); the critics read `[s, a]`, plus the condition columns with `conditioning`, and
    /// emit Q. `config`'s network sizes are not used.
    pub fn with_networks(
        obs_dim: usize,
        action_dim: usize,
        actor_net: N,
        critic_net: N,
        conditioning: Option<StepConditioning>,
        config: SacConfig,
        seed: u64,
    ) -> Result<Self, SacError> {
        config.validate()?;
        check_dims(obs_dim, action_dim)?;
        let head = TanhGaussian::new(action_dim);
        let cond_dim = conditioning.as_ref().map_or(0, |c| c.at_decision.len());
        let shape = |what, expected: usize, got: usize| {
            if expected == got { Ok(()) } else { Err(SacError::Dim { what, expected, got }) }
        };
        shape("actor network input", obs_dim, actor_net.in_dim())?;
        shape("actor network output", head.input_dim(), actor_net.out_dim())?;
        shape("critic network input", obs_dim + action_dim + cond_dim, critic_net.in_dim())?;
        shape("critic network output", 1, critic_net.out_dim())?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut actor_params = vec![0.0; actor_net.param_count()];
        actor_net.init(&mut actor_params, &mut rng);
        let mut critic = || -> Result<Critic<N::Cache>, SacError> {
            let mut params = vec![0.0; critic_net.param_count()];
            critic_net.init(&mut params, &mut rng);
            Ok(Critic {
                target: params.clone(),
                grad: vec![0.0; params.len()],
                adam: Adam::new(params.len(), AdamConfig::with_lr(config.critic_lr))?,
                params,
                cache: N::Cache::default(),
                d_q: Vec::new(),
                d_action: Matrix::default(),
            })
        };
        let critics = [critic()?, critic()?];
        Ok(Self {
            obs_dim,
            action_dim,
            actor: Actor {
                grad: vec![0.0; actor_params.len()],
                adam: Adam::new(actor_params.len(), AdamConfig::with_lr(config.actor_lr))?,
                params: actor_params,
            },
            critics,
            log_alpha: (config.init_alpha as f32).ln(),
            alpha_adam: Adam::new(1, AdamConfig::with_lr(config.alpha_lr))?,
            rng,
            updates: 0,
            threads: 1,
            ws: Workspace::default(),
            actor_net,
            head,
            critic_net,
            conditioning,
            config,
        })
    }

    pub fn config(&self) -> &SacConfig {
        &self.config
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }
    pub fn actor_net(&self) -> &N {
        &self.actor_net
    }
    pub fn critic_net(&self) -> &N {
        &self.critic_net
    }
    pub fn conditioning(&self) -> Option<&StepConditioning> {
        self.conditioning.as_ref()
    }
    /// Width of the critic's condition input (0 without step conditioning).
    fn cond_dim(&self) -> usize {
        self.conditioning.as_ref().map_or(0, |c| c.at_decision.len())
    }
    /// `extra` columns a batch needs: the condition and the discount with step conditioning.
    pub fn extra_dim(&self) -> usize {
        self.conditioning.as_ref().map_or(0, |c| c.at_decision.len() + 1)
    }
    /// Updates taken so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }
    pub fn alpha(&self) -> f64 {
        (self.log_alpha as f64).exp()
    }
    /// H̄ in use.
    pub fn target_entropy(&self) -> f64 {
        self.config.target_entropy.unwrap_or(-(self.action_dim as f64))
    }
    /// The agent's random stream (replay sampling, policy noise); also drives random warm-up actions.
    pub fn rng_mut(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Makes this agent act as `other` does now: copies the actor's parameters, the only state
    /// [`Self::act`] reads besides the agent's own random stream, which stays this agent's. For a
    /// copy that rolls out episodes elsewhere while `other` learns. The two must have the same shape.
    pub fn copy_policy_from(&mut self, other: &Self) {
        assert_eq!(self.actor.params.len(), other.actor.params.len(), "copy_policy_from: another actor shape");
        self.actor.params.copy_from_slice(&other.actor.params);
    }

    /// Threads one update may use: 1 runs everything on the calling thread; 2 or more puts the
    /// critics side by side, the actor's two forward passes side by side, each actor layer's two
    /// backward products side by side and Adam's halves side by side (`rayon::join` on the current
    /// rayon pool, which the caller sizes, e.g. with `ThreadPool::install`). No product is split,
    /// so the numbers do not depend on the thread count.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    fn par(&self) -> Par {
        if self.threads > 1 { Par::rayon(self.threads) } else { Par::Seq }
    }

    /// The whole pass's threads, in the config's arithmetic.
    fn compute(&self) -> Compute {
        Compute { par: self.par(), precision: self.config.precision }
    }

    /// One thread, in the config's arithmetic (a pass the update runs beside another).
    fn seq(&self) -> Compute {
        Compute::seq(self.config.precision)
    }

    /// The actor's parameters (flat, see [`Mlp::tensors`]); `_mut` for tests and tools.
    pub fn actor_params(&self) -> &[f32] {
        &self.actor.params
    }
    pub fn actor_params_mut(&mut self) -> &mut [f32] {
        &mut self.actor.params
    }
    pub fn actor_grad(&self) -> &[f32] {
        &self.actor.grad
    }
    pub fn critic_params(&self, i: usize) -> &[f32] {
        &self.critics[i].params
    }
    pub fn critic_params_mut(&mut self, i: usize) -> &mut [f32] {
        &mut self.critics[i].params
    }
    pub fn critic_target_params(&self, i: usize) -> &[f32] {
        &self.critics[i].target
    }
    pub fn critic_grad(&self, i: usize) -> &[f32] {
        &self.critics[i].grad
    }
    pub fn log_alpha(&self) -> f32 {
        self.log_alpha
    }
    pub fn set_log_alpha(&mut self, v: f32) {
        self.log_alpha = v;
    }

    /// Chooses an action for one observation: `tanh(μ)` when `deterministic`, else a sample drawn
    /// with the agent's random stream. Writes `|A|` values in (−1, 1) into `action`.
    ///
    /// In f32 whatever the config's precision: a one-row product gains nothing from bf16 (its
    /// packing costs more than its sums), and an agent then acts alike on every CPU
    /// (docs/method.md "What runs in f32 in every run").
    pub fn act(&mut self, obs: &[f32], deterministic: bool, action: &mut [f32]) -> Result<(), SacError> {
        self.check_dim("observation", self.obs_dim, obs.len())?;
        self.check_dim("action buffer", self.action_dim, action.len())?;
        let ws = &mut self.ws;
        ws.act_obs.resize(1, self.obs_dim);
        ws.act_obs.data_mut().copy_from_slice(obs);
        let f32_seq = Compute::seq(Precision::F32);
        let head = self.actor_net.forward(&self.actor.params, &[&ws.act_obs], &mut ws.act_cache, f32_seq);
        if deterministic {
            self.head.mean_action(head.view(), action);
        } else {
            fill_normal(&mut self.rng, &mut ws.eps, self.action_dim);
            self.head.sample(head.view(), &ws.eps, &mut ws.act_gauss);
            action.copy_from_slice(ws.act_gauss.action().data());
        }
        Ok(())
    }

    fn check_dim(&self, what: &'static str, expected: usize, got: usize) -> Result<(), SacError> {
        if expected == got { Ok(()) } else { Err(SacError::Dim { what, expected, got }) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_config_chooses_a_plain_mlp_or_d2rl() {
        let config = |d2rl| SacConfig { hidden_width: 4, hidden_depth: 2, d2rl, ..SacConfig::default() };
        // Actor 3 → 4 → 4 → 2 (mean and log-std of one action): (3·4 + 4) + (4·4 + 4) + (4·2 + 2).
        let plain = Sac::new(3, 1, config(false), 0).unwrap();
        assert_eq!(plain.actor_params().len(), 16 + 20 + 10);
        // D2RL joins the 3 inputs to the second hidden layer: 3 · 4 more weights there.
        let d2rl = Sac::new(3, 1, config(true), 0).unwrap();
        assert_eq!(d2rl.actor_params().len(), 16 + 20 + 10 + 12);
    }

    #[test]
    fn a_bf16_agent_acts_as_an_f32_agent_with_its_parameters() {
        if let Err(why) = Precision::Bf16.check_available() {
            eprintln!("skipped: bf16 {why}");
            return;
        }
        let config = |precision| SacConfig { hidden_width: 64, precision, ..SacConfig::default() };
        let (obs_dim, action_dim) = (23, 6);
        let mut bf16 = Sac::new(obs_dim, action_dim, config(Precision::Bf16), 7).unwrap();
        let mut f32 = Sac::new(obs_dim, action_dim, config(Precision::F32), 7).unwrap();
        f32.actor_params_mut().copy_from_slice(bf16.actor_params());
        let obs: Vec<f32> = (0..obs_dim).map(|i| (i as f32 * 0.37).sin()).collect();
        // The same network in bf16 gives other numbers, so acting alike is the f32 pass, not chance.
        let mut input = Matrix::zeros(1, obs_dim);
        input.data_mut().copy_from_slice(&obs);
        let head = |p| {
            let mut cache = crate::nn::MlpCache::default();
            bf16.actor_net().forward(bf16.actor_params(), &[&input], &mut cache, Compute::seq(p)).data().to_vec()
        };
        assert_ne!(head(Precision::Bf16), head(Precision::F32));
        for deterministic in [true, false, false] {
            let (mut a, mut b) = (vec![0.0; action_dim], vec![0.0; action_dim]);
            bf16.act(&obs, deterministic, &mut a).unwrap();
            f32.act(&obs, deterministic, &mut b).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b));
        }
    }
}
