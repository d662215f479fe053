//! One SAC update (eq16–eq20): the batch, the critic target, the critic, actor and α losses and
//! their steps, in the order the module comment of `rl::sac` gives; and the test hooks the gradient
//! checks in tests/ use.

use super::*;

impl<N: Network> Sac<N> {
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
            crate::nn::simd::vectorized(|| {
                for (t, &p) in c.target.iter_mut().zip(&c.params) {
                    *t = (1.0 - tau) * *t + tau * p;
                }
            });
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
