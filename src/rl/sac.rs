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

use faer::Par;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use thiserror::Error;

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

/// Every SAC hyperparameter, with the paper's symbol and default (Table "Params1").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SacConfig {
    /// γ: discount of the soft Bellman target (eq17, eq19). Paper: 0.99.
    pub gamma: f64,
    /// τ: Polyak rate of the target critics, ρ̄ ← τ ρ + (1 − τ) ρ̄. Standard SAC: 0.005.
    pub tau: f64,
    /// Learning rate of the critics ρ (eq19). Paper: 3·10⁻⁴.
    pub critic_lr: f64,
    /// Learning rate of the actor θ (eq20). Paper: 3·10⁻⁴.
    pub actor_lr: f64,
    /// Learning rate of log α. Paper: 3·10⁻⁴.
    pub alpha_lr: f64,
    /// B: transitions per update. Paper: 256.
    pub batch_size: usize,
    /// Units per D2RL hidden layer (actor and critics). Paper: 256.
    pub hidden_width: usize,
    /// D2RL hidden layers (actor and critics). Paper: 4.
    pub hidden_depth: usize,
    /// D2RL networks (the input joined to every hidden layer; the paper's) or, when false, a plain
    /// MLP of the same depth and width. Paper: true.
    pub d2rl: bool,
    /// α at the start, the entropy weight of eq16. SAC reference code: 1.0.
    pub init_alpha: f64,
    /// Learn α so that the policy's entropy tracks H̄ (automatic temperature). Default: true.
    pub learn_alpha: bool,
    /// H̄: target entropy; `None` means −|A|.
    pub target_entropy: Option<f64>,
    /// The arithmetic of the networks' products: `f32`, or `bf16` on the CPU's matrix tiles (bf16
    /// operands, f32 sums; weights, gradients and Adam stay f32). Not the paper's concern. Default:
    /// the fastest this CPU has ([`Precision::fastest`]); the two learn alike (docs/method.md
    /// "Arithmetic"). A record that names none was written before bf16 existed, so it reads as f32.
    #[serde(default)]
    pub precision: Precision,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            tau: 0.005,
            critic_lr: 3e-4,
            actor_lr: 3e-4,
            alpha_lr: 3e-4,
            batch_size: 256,
            hidden_width: 256,
            hidden_depth: 4,
            d2rl: true,
            init_alpha: 1.0,
            learn_alpha: true,
            target_entropy: None,
            precision: Precision::fastest(),
        }
    }
}

impl SacConfig {
    /// A hidden network of this config's shape (D2RL or plain) from `in_dim` inputs to `out_dim`.
    pub fn network(&self, in_dim: usize, out_dim: usize) -> Result<Mlp, crate::nn::NnError> {
        let (w, d) = (self.hidden_width, self.hidden_depth);
        if self.d2rl { Mlp::d2rl(in_dim, w, d, out_dim) } else { Mlp::new(in_dim, &vec![w; d], out_dim) }
    }

    pub fn validate(&self) -> Result<(), SacError> {
        let bad =
            |name, value: &dyn std::fmt::Display, why| Err(SacError::BadConfig { name, value: value.to_string(), why });
        if let Err(why) = self.precision.check_available() {
            return bad("precision", &self.precision, why);
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", &self.gamma, "must be in [0, 1]");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau", &self.tau, "must be in (0, 1]");
        }
        for (name, lr) in [("critic_lr", self.critic_lr), ("actor_lr", self.actor_lr), ("alpha_lr", self.alpha_lr)] {
            if !(lr > 0.0 && lr <= crate::run::MAX_LEARNING_RATE) {
                return bad(name, &lr, "must be in (0, 1]");
            }
        }
        // Upper bounds keep a typo from asking for more memory than a machine has (an abort, not
        // an error, once the allocation is attempted).
        if self.batch_size == 0 || self.batch_size > MAX_BATCH {
            return bad("batch_size", &self.batch_size, "must be in 1..=65536");
        }
        if self.hidden_width == 0
            || self.hidden_depth == 0
            || self.hidden_width > MAX_WIDTH
            || self.hidden_depth > MAX_DEPTH
        {
            return bad(
                "hidden_width/hidden_depth",
                &format!("{}x{}", self.hidden_depth, self.hidden_width),
                "must be in 1..=64 layers of 1..=8192 units",
            );
        }
        // α weighs an entropy of a few nats against returns of at most thousands: 10⁶ is far past any use.
        if !(self.init_alpha > 0.0 && self.init_alpha <= 1e6) {
            return bad("init_alpha", &self.init_alpha, "must be in (0, 1e6]");
        }
        if let Some(h) = self.target_entropy.filter(|h| !(h.abs() <= 1e6)) {
            return bad("target_entropy", &h, "must be finite, within ±1e6");
        }
        Ok(())
    }
}

/// Largest batch, hidden width and depth a config may ask for.
pub const MAX_BATCH: usize = 65_536;
pub const MAX_WIDTH: usize = 8_192;
pub const MAX_DEPTH: usize = 64;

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
    if obs_dim == 0 || action_dim == 0 {
        return Err(SacError::BadConfig {
            name: "obs_dim/action_dim",
            value: format!("{obs_dim}/{action_dim}"),
            why: "must be > 0",
        });
    }
    Ok(())
}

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
    pub fn act(&mut self, obs: &[f32], deterministic: bool, action: &mut [f32]) -> Result<(), SacError> {
        self.check_dim("observation", self.obs_dim, obs.len())?;
        self.check_dim("action buffer", self.action_dim, action.len())?;
        let seq = self.seq();
        let ws = &mut self.ws;
        ws.act_obs.resize(1, self.obs_dim);
        ws.act_obs.data_mut().copy_from_slice(obs);
        let head = self.actor_net.forward(&self.actor.params, &[&ws.act_obs], &mut ws.act_cache, seq);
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

    /// One full update (critic, targets, actor, α) on a batch of `batch_size` drawn from `replay`.
    pub fn update(&mut self, replay: &ReplayBuffer) -> Result<UpdateStats, SacError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Updates);
        self.check_dim("replay observation", self.obs_dim, replay.obs_dim())?;
        self.check_dim("replay action", self.action_dim, replay.action_dim())?;
        self.check_extra("replay extra columns", replay.extra_dim())?;
        replay.sample(self.config.batch_size, &mut self.rng, &mut self.ws.batch)?;
        self.load_condition();
        self.update_on_sampled_batch()
    }

    /// One full update on a given batch (tests, or callers that build batches themselves).
    pub fn update_on_batch(&mut self, batch: &Batch) -> Result<UpdateStats, SacError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Updates);
        self.set_batch(batch)?;
        self.update_on_sampled_batch()
    }

    /// Makes `batch` the current batch for the `*_loss_and_grad` functions.
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn set_batch(&mut self, batch: &Batch) -> Result<(), SacError> {
        self.check_dim("batch observation", self.obs_dim, batch.obs.cols())?;
        self.check_dim("batch action", self.action_dim, batch.action.cols())?;
        self.check_extra("batch extra columns", batch.extra.cols())?;
        if batch.is_empty() {
            return Err(ReplayError::ZeroBatch.into());
        }
        self.ws.batch.clone_from(batch);
        self.load_condition();
        Ok(())
    }

    /// Step conditioning reads the condition and discount from `extra`, which must hold them.
    fn check_extra(&self, what: &'static str, got: usize) -> Result<(), SacError> {
        let need = self.extra_dim();
        if got >= need { Ok(()) } else { Err(SacError::Dim { what, expected: need, got }) }
    }

    /// Copies the current batch's condition columns out of `extra` and lays `at_decision` out per
    /// row, so that both are matrices the critics can read as input blocks.
    fn load_condition(&mut self) {
        let Some(cond) = &self.conditioning else { return };
        let (ws, c) = (&mut self.ws, cond.at_decision.len());
        let b = ws.batch.len();
        ws.condition.resize(b, c);
        ws.condition.data_mut().copy_from_slice(ws.batch.extra.cols_slice(0, c));
        ws.at_decision.resize(b, c);
        for (j, &v) in cond.at_decision.iter().enumerate() {
            ws.at_decision.col_mut(j).fill(v);
        }
    }

    fn update_on_sampled_batch(&mut self) -> Result<UpdateStats, SacError> {
        let n = self.ws.batch.len() * self.action_dim;
        // Noise is drawn up front, in a fixed order, so results never depend on the thread count.
        fill_normal(&mut self.rng, &mut self.ws.next_eps, n);
        fill_normal(&mut self.rng, &mut self.ws.eps, n);
        // The actor does not change before its own step, so its passes at s′ (for the critic
        // target) and at s (for the actor loss) can both run now, one on each core.
        self.sample_policy_at_next_and_current();
        self.critic_target_from_sample();
        let (critic_loss, q_mean) = self.critic_loss_and_grad();
        check_finite("critic loss", critic_loss)?;
        self.critic_step();
        let (actor_loss, mean_log_prob) = self.actor_loss_and_grad_from_sample();
        check_finite("actor loss", actor_loss)?;
        let par = self.par();
        self.actor.adam.step_par(&mut self.actor.params, &self.actor.grad, par);
        let (alpha_loss, alpha_grad) = self.alpha_loss_and_grad(mean_log_prob);
        if self.config.learn_alpha {
            let mut la = [self.log_alpha];
            self.alpha_adam.step(&mut la, &[alpha_grad as f32]);
            self.log_alpha = la[0];
        }
        self.updates += 1;
        Ok(UpdateStats { critic_loss, actor_loss, alpha_loss, alpha: self.alpha(), entropy: -mean_log_prob, q_mean })
    }

    /// Fills the critic targets G (eq19) for the current batch with the current noise:
    /// a′ ~ π_θ(·|s′), G = r + γ (1 − d) [min_i Q_ρ̄ᵢ(s′, a′) − α log π_θ(a′|s′)] (eq17–eq18).
    /// With step conditioning γ is the sample's own discount δ and the critics read `at_decision`:
    /// G′ = r + δ (1 − d) V(s′) with V of eq22 (eq21, eq2344).
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn compute_critic_target(&mut self) {
        let seq = self.seq();
        let ws = &mut self.ws;
        let obs = &ws.batch.next_obs;
        sample_policy(
            &self.actor_net,
            &self.actor.params,
            &self.head,
            obs,
            &ws.next_eps,
            &mut ws.next_cache,
            &mut ws.next_gauss,
            seq,
        );
        self.critic_target_from_sample();
    }

    /// The policy's samples a′ at s′ and ã at s, side by side with two threads.
    fn sample_policy_at_next_and_current(&mut self) {
        let seq = self.seq();
        let (net, params, head, ws) = (&self.actor_net, &self.actor.params, &self.head, &mut self.ws);
        let (batch, next_eps, eps) = (&ws.batch, &ws.next_eps, &ws.eps);
        let (next_cache, next_gauss) = (&mut ws.next_cache, &mut ws.next_gauss);
        let (cache, gauss) = (&mut ws.actor_cache, &mut ws.gauss);
        join(
            self.threads > 1,
            || sample_policy(net, params, head, &batch.next_obs, next_eps, next_cache, next_gauss, seq),
            || sample_policy(net, params, head, &batch.obs, eps, cache, gauss, seq),
        );
    }

    /// The critic target G from the current sample a′ at s′.
    fn critic_target_from_sample(&mut self) {
        let (parallel, alpha, seq) = (self.threads > 1, self.alpha() as f32, self.seq());
        let cond_dim = self.cond_dim();
        let ws = &mut self.ws;
        let (net, batch, next_action) = (&self.critic_net, &ws.batch, ws.next_gauss.action());
        let parts = critic_input(&batch.next_obs, next_action, self.conditioning.is_some().then_some(&ws.at_decision));
        both(&mut self.critics, parallel, |c| {
            net.forward(&c.target, parts.as_slice(), &mut c.cache, seq);
        });
        let (q0, q1) = (self.critics[0].cache.output().data(), self.critics[1].cache.output().data());
        let gamma = self.config.gamma as f32;
        let discount = |k| if self.conditioning.is_some() { batch.extra.get(k, cond_dim) } else { gamma };
        ws.target.clear();
        ws.target.extend((0..batch.len()).map(|k| {
            let v_next = q0[k].min(q1[k]) - alpha * ws.next_gauss.log_prob()[k];
            batch.reward[k] + discount(k) * (1.0 - batch.terminated[k]) * v_next
        }));
    }

    /// Critic loss J(ρ₁) + J(ρ₂) with J(ρᵢ) = E[½ (Q_ρᵢ(s, a) − G)²] (eq19) on the current batch and
    /// targets; leaves ∂J/∂ρᵢ in each critic's gradient. Returns the loss and the mean of Q₁.
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn critic_loss_and_grad(&mut self) -> (f64, f64) {
        let seq = self.seq();
        let (net, ws) = (&self.critic_net, &self.ws);
        let parts = critic_input(&ws.batch.obs, &ws.batch.action, self.conditioning.is_some().then_some(&ws.condition));
        let losses = both(&mut self.critics, self.threads > 1, |c| {
            let q = net.forward(&c.params, parts.as_slice(), &mut c.cache, seq);
            let b = q.rows() as f32;
            c.d_q.clear();
            c.d_q.extend(q.data().iter().zip(&ws.target).map(|(q, g)| (q - g) / b));
            let loss: f64 = q.data().iter().zip(&ws.target).map(|(&q, &g)| 0.5 * ((q - g) as f64).powi(2)).sum();
            let q_mean = q.data().iter().map(|&q| q as f64).sum::<f64>() / b as f64;
            c.grad.fill(0.0);
            net.backward(&c.params, &mut c.cache, &c.d_q, Some(&mut c.grad), None, seq);
            (loss / b as f64, q_mean)
        });
        (losses[0].0 + losses[1].0, losses[0].1)
    }

    /// Adam on each critic, then its target's Polyak step ρ̄ ← τ ρ + (1 − τ) ρ̄.
    fn critic_step(&mut self) {
        let tau = self.config.tau as f32;
        both(&mut self.critics, self.threads > 1, |c| {
            c.adam.step(&mut c.params, &c.grad);
            for (t, &p) in c.target.iter_mut().zip(&c.params) {
                *t = (1.0 - tau) * *t + tau * p;
            }
        });
    }

    /// Actor loss J(θ) = E[α log π_θ(ã|s) − min_i Q_ρᵢ(s, ã)] (eq20) with the current noise; leaves
    /// ∂J/∂θ in the actor's gradient. Returns the loss and E[log π_θ(ã|s)].
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn actor_loss_and_grad(&mut self) -> (f64, f64) {
        let seq = self.seq();
        let ws = &mut self.ws;
        sample_policy(
            &self.actor_net,
            &self.actor.params,
            &self.head,
            &ws.batch.obs,
            &ws.eps,
            &mut ws.actor_cache,
            &mut ws.gauss,
            seq,
        );
        self.actor_loss_and_grad_from_sample()
    }

    /// The actor loss and gradient from the current sample ã at s (its forward pass in the cache).
    fn actor_loss_and_grad_from_sample(&mut self) -> (f64, f64) {
        let (compute, seq, parallel, alpha) = (self.compute(), self.seq(), self.threads > 1, self.alpha() as f32);
        let ws = &mut self.ws;
        let (net, obs, action) = (&self.critic_net, &ws.batch.obs, ws.gauss.action());
        let parts = critic_input(obs, action, self.conditioning.is_some().then_some(&ws.at_decision));
        both(&mut self.critics, parallel, |c| {
            net.forward(&c.params, parts.as_slice(), &mut c.cache, seq);
        });
        // The min routes each sample's gradient to the critic that gave the smaller value.
        let b = obs.rows();
        let [c0, c1] = &mut self.critics;
        let (q0, q1) = (c0.cache.output().data(), c1.cache.output().data());
        let log_prob = ws.gauss.log_prob();
        let mut loss = 0.0f64;
        c0.d_q.clear();
        c1.d_q.clear();
        for k in 0..b {
            let first = q0[k] <= q1[k];
            loss += (alpha * log_prob[k] - q0[k].min(q1[k])) as f64;
            c0.d_q.push(if first { -1.0 / b as f32 } else { 0.0 });
            c1.d_q.push(if first { 0.0 } else { -1.0 / b as f32 });
        }
        let mean_log_prob = log_prob.iter().map(|&l| l as f64).sum::<f64>() / b as f64;
        let obs_dim = self.obs_dim;
        both(&mut self.critics, parallel, |c| {
            c.d_action.resize(b, action.cols());
            net.backward(&c.params, &mut c.cache, &c.d_q, None, Some((obs_dim, &mut c.d_action)), seq);
        });
        ws.d_action.clear();
        ws.d_action
            .extend(self.critics[0].d_action.data().iter().zip(self.critics[1].d_action.data()).map(|(a, b)| a + b));
        ws.d_log_prob.clear();
        ws.d_log_prob.resize(b, alpha / b as f32);
        ws.d_head.resize(b * self.head.input_dim(), 0.0);
        self.head.backward(&ws.gauss, &ws.d_action, &ws.d_log_prob, &mut ws.d_head);
        self.actor.grad.fill(0.0);
        self.actor_net.backward(
            &self.actor.params,
            &mut ws.actor_cache,
            &ws.d_head,
            Some(&mut self.actor.grad),
            None,
            compute,
        );
        (loss / b as f64, mean_log_prob)
    }

    /// J(α) = −log α · (E[log π] + H̄) and its gradient with respect to log α (the parameter
    /// Adam moves, which keeps α positive).
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn alpha_loss_and_grad(&self, mean_log_prob: f64) -> (f64, f64) {
        let gap = mean_log_prob + self.target_entropy();
        (-(self.log_alpha as f64) * gap, -gap)
    }

    /// The per-sample critic targets of the last [`Self::compute_critic_target`].
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn critic_targets(&self) -> &[f32] {
        &self.ws.target
    }

    /// Replaces the policy noise used by the next [`Self::compute_critic_target`] and
    /// [`Self::actor_loss_and_grad`] calls, the same for both (tests: fixed noise).
    #[doc(hidden)] // a test hook (the gradient checks in tests/), not the API
    pub fn set_noise(&mut self, eps: &[f32]) {
        self.ws.eps.clear();
        self.ws.eps.extend_from_slice(eps);
        self.ws.next_eps.clone_from(&self.ws.eps);
    }
}

/// The critic's input blocks: `[s, a]`, then the condition when there is one.
struct CriticInput<'a> {
    parts: [&'a Matrix; 3],
    len: usize,
}

impl<'a> CriticInput<'a> {
    fn as_slice(&self) -> &[&'a Matrix] {
        &self.parts[..self.len]
    }
}

fn critic_input<'a>(obs: &'a Matrix, action: &'a Matrix, condition: Option<&'a Matrix>) -> CriticInput<'a> {
    CriticInput { parts: [obs, action, condition.unwrap_or(obs)], len: if condition.is_some() { 3 } else { 2 } }
}

/// Splits a flat parameter-shaped buffer into its tensors' slices (specs tile it in order).
fn split_specs<'a>(mut flat: &'a mut [f32], specs: &[TensorSpec]) -> Vec<&'a mut [f32]> {
    let mut out = Vec::with_capacity(specs.len());
    for s in specs {
        let (head, rest) = std::mem::take(&mut flat).split_at_mut(s.range.len());
        out.push(head);
        flat = rest;
    }
    out
}

/// A named tensor of the agent's state: name, shape (PyTorch convention), values.
pub type StateTensor<'a, S> = (String, Vec<usize>, S);

impl<N: Network> Sac<N> {
    /// The groups of flat buffers that make up the agent's state, each shaped like a network.
    fn state_groups(&self) -> Vec<(String, &N, &[f32])> {
        let (a, [c1, c2]) = (&self.actor, &self.critics);
        let mut g = vec![
            ("actor".to_string(), &self.actor_net, &a.params[..]),
            ("actor.adam_m".to_string(), &self.actor_net, &a.adam.m[..]),
            ("actor.adam_v".to_string(), &self.actor_net, &a.adam.v[..]),
        ];
        for (i, c) in [(1, c1), (2, c2)] {
            g.push((format!("critic{i}"), &self.critic_net, &c.params[..]));
            g.push((format!("critic{i}.target"), &self.critic_net, &c.target[..]));
            g.push((format!("critic{i}.adam_m"), &self.critic_net, &c.adam.m[..]));
            g.push((format!("critic{i}.adam_v"), &self.critic_net, &c.adam.v[..]));
        }
        g
    }

    /// Every tensor of the agent's state (weights, targets, Adam moments, log α) as (name, shape,
    /// data): what a checkpoint saves.
    pub fn state_tensors(&self) -> Vec<StateTensor<'_, &[f32]>> {
        let mut out = Vec::new();
        for (prefix, net, flat) in self.state_groups() {
            for s in net.tensors(&prefix) {
                out.push((s.name, s.shape, &flat[s.range]));
            }
        }
        out.push(("log_alpha".into(), vec![1], std::slice::from_ref(&self.log_alpha)));
        out.push(("log_alpha.adam_m".into(), vec![1], &self.alpha_adam.m[..]));
        out.push(("log_alpha.adam_v".into(), vec![1], &self.alpha_adam.v[..]));
        out
    }

    /// The same tensors as [`Self::state_tensors`], in the same order, writable (checkpoint load).
    pub(crate) fn state_tensors_mut(&mut self) -> Vec<StateTensor<'_, &mut [f32]>> {
        let names: Vec<(String, Vec<usize>)> = self.state_tensors().into_iter().map(|(n, s, _)| (n, s)).collect();
        let (actor_specs, critic_specs) = (self.actor_net.tensors(""), self.critic_net.tensors(""));
        let (a, [c1, c2]) = (&mut self.actor, &mut self.critics);
        let mut slices = Vec::new();
        for flat in [&mut a.params, &mut a.adam.m, &mut a.adam.v] {
            slices.extend(split_specs(flat, &actor_specs));
        }
        for c in [c1, c2] {
            for flat in [&mut c.params, &mut c.target, &mut c.adam.m, &mut c.adam.v] {
                slices.extend(split_specs(flat, &critic_specs));
            }
        }
        slices.push(std::slice::from_mut(&mut self.log_alpha));
        slices.push(&mut self.alpha_adam.m[..]);
        slices.push(&mut self.alpha_adam.v[..]);
        names.into_iter().zip(slices).map(|((n, s), v)| (n, s, v)).collect()
    }

    /// Adam step counts: actor, critic 1, critic 2, α.
    pub fn adam_steps(&self) -> [u64; 4] {
        [self.actor.adam.t, self.critics[0].adam.t, self.critics[1].adam.t, self.alpha_adam.t]
    }

    pub(crate) fn set_adam_steps(&mut self, t: [u64; 4]) {
        self.actor.adam.t = t[0];
        self.critics[0].adam.t = t[1];
        self.critics[1].adam.t = t[2];
        self.alpha_adam.t = t[3];
    }

    pub(crate) fn set_updates(&mut self, n: u64) {
        self.updates = n;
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
    fn a_new_config_takes_the_fastest_arithmetic_and_an_old_record_reads_as_f32() {
        let config = SacConfig::default();
        assert_eq!(config.precision, Precision::fastest());
        assert_eq!(Precision::fastest() == Precision::Bf16, crate::nn::tile::available());
        // A record from before bf16 existed: every field but `precision`.
        let mut record = serde_json::to_value(&config).unwrap();
        record.as_object_mut().unwrap().remove("precision");
        let read: SacConfig = serde_json::from_value(record).unwrap();
        assert_eq!(read, SacConfig { precision: Precision::F32, ..config.clone() });
        // A record that names its arithmetic keeps it.
        for p in [Precision::F32, Precision::Bf16] {
            let named = SacConfig { precision: p, ..config.clone() };
            assert_eq!(serde_json::from_value::<SacConfig>(serde_json::to_value(&named).unwrap()).unwrap(), named);
        }
    }
}
