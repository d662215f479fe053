//! [`SacConfig`]: every SAC hyperparameter with the paper's symbol and default, and its checks.

use super::*;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_config_takes_the_fastest_arithmetic_and_an_old_record_reads_as_f32() {
        let config = SacConfig::default();
        assert_eq!(config.precision, Precision::fastest());
        assert_eq!(Precision::fastest() == Precision::Bf16, crate::nn::tile::tiles_available());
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
