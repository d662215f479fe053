//! The agent's state as named tensors (what a checkpoint saves and restores) and the counters a
//! resume sets back.

use super::*;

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
