//! Collecting ahead: the next episode rolled out on a second thread while this one's updates run
//! (its policy one episode stale), and what a checkpoint keeps of it.

use super::*;

/// A [`Collector`] in a checkpoint. The pending episode's transitions are the `pending.*` tensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CollectorState {
    pub(super) rng: RngState,
    pub(super) policy_rng: RngState,
    pub(super) pending: Option<PendingState>,
}

/// What a checkpoint keeps of a pending [`Rollout`] besides its transitions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PendingState {
    pub(super) z: usize,
    pub(super) skill: Vec<f32>,
    pub(super) steps: usize,
    pub(super) motor_return: f64,
    pub(super) forward_velocity: f64,
    /// Absent in checkpoints from before blow-ups were counted: none.
    #[serde(default)]
    pub(super) physics_blowups: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) diverged: Option<String>,
}

/// An episode rolled out and not yet stored: its transitions row by row (row-major), and the sums
/// its metrics row needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Rollout {
    /// The discrete skill z (APS: unused).
    pub(super) z: usize,
    /// The latent skill of the last step (APS: the episode's w).
    pub(super) skill: Vec<f32>,
    pub(super) obs: Vec<f32>,
    pub(super) action: Vec<f32>,
    pub(super) next_obs: Vec<f32>,
    pub(super) extra: Vec<f32>,
    pub(super) terminated: Vec<bool>,
    /// Σ r^m and Σ of the forward velocity over the steps.
    pub(super) motor_return: f64,
    pub(super) forward_velocity: f64,
    /// Physics blow-ups (at reset or in a step), and what diverged in the last.
    pub(super) physics_blowups: u64,
    pub(super) diverged: Option<String>,
    /// Wall-clock seconds the rollout took.
    pub(super) seconds: f64,
}

impl Rollout {
    pub(super) fn len(&self) -> usize {
        self.terminated.len()
    }
}

/// Collecting ahead (`PretrainConfig::collect_ahead`): what the next episode is rolled out with on
/// a second thread while the learner updates. It owns its environment, a copy of the agent whose
/// actor is refreshed before each rollout (its own stream gives the action noise) and a copy of E_ξ;
/// its own stream draws z and the latent-skill noise. No stream is shared with the learner, so
/// neither thread's timing can change a number.
pub(super) struct Collector {
    pub(super) env: Box<dyn PretrainEnv>,
    pub(super) policy: Sac,
    pub(super) encoder: SkillEncoder,
    pub(super) rng: ChaCha8Rng,
    /// The next episode, rolled out during the last episode's updates.
    pub(super) pending: Option<Rollout>,
}

impl Collector {
    /// The policy and E_ξ as `sac` and `encoder` are now.
    pub(super) fn refresh(&mut self, sac: &Sac, encoder: &SkillEncoder) {
        self.policy.copy_policy_from(sac);
        self.encoder.clone_from(encoder);
    }

    pub(super) fn roll_out(&mut self, config: &PretrainConfig, episode: u64) -> Result<Rollout, SkillError> {
        roll_out(self.env.as_mut(), &mut self.policy, &self.encoder, &mut self.rng, config, episode)
    }
}

/// Rolls out episode `episode` (Algorithm 1, lines 5–19): z from `rng` (APS: w on the unit sphere),
/// a fresh z^c from E_ξ each step, actions from `policy`.
pub(super) fn roll_out(
    env: &mut dyn PretrainEnv,
    policy: &mut Sac,
    encoder: &SkillEncoder,
    rng: &mut ChaCha8Rng,
    config: &PretrainConfig,
    episode: u64,
) -> Result<Rollout, SkillError> {
    let started = Instant::now();
    let aps = config.method == Method::Aps;
    let z = rng.random_range(0..config.num_skills);
    let mut skill = vec![0.0f32; config.skill_dim];
    if aps {
        sample_unit_sphere(rng, &mut skill);
    }
    let mut obs = env.reset(config.run.stream_seed(Stream::Episode(episode)))?.obs;
    let mut action = vec![0.0f32; env.action_dim()];
    let mut phi = Vec::new();
    let mut out = Rollout { z, ..Rollout::default() };
    loop {
        if !aps {
            // A fresh latent skill every step (Algorithm 1, lines 9–10).
            encoder.sample(z, rng, &mut skill);
        }
        let start = out.obs.len();
        out.obs.extend_from_slice(&obs);
        out.obs.extend_from_slice(&skill);
        {
            let _span = crate::run::profile::span(crate::run::profile::Phase::Policy);
            policy.act(&out.obs[start..], false, &mut action)?;
        }
        let step = env.step(&action)?;
        env.features(&step.obs, &mut phi);
        out.action.extend_from_slice(&action);
        out.next_obs.extend_from_slice(&step.obs);
        out.next_obs.extend_from_slice(&skill);
        out.extra.extend_from_slice(&[z as f32, step.reward as f32]);
        out.extra.extend_from_slice(&phi);
        out.terminated.push(step.terminated);
        out.motor_return += step.reward;
        out.forward_velocity += step.info.forward_velocity();
        if step.info.diverged.is_some() {
            out.physics_blowups += 1;
            out.diverged = step.info.diverged;
        }
        obs = step.obs;
        if step.terminated || step.truncated || out.len() >= config.horizon {
            break;
        }
    }
    out.skill = skill;
    out.seconds = started.elapsed().as_secs_f64();
    Ok(out)
}
