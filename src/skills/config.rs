//! Every pre-training hyperparameter in one struct, with the paper's symbol in each doc comment and
//! Table "Params1" as the defaults; the methods as configurations of the one loop; the presets.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::SkillError;
use super::activity::ActivityParams;
use crate::rl::SacConfig;
use crate::run::{EvalUnit, Preset, RunSettings};
use crate::task::MotorReward;

/// The pre-training methods, all run by the same loop (docs/method.md "Baselines and ablations").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Method {
    /// The paper's method: r^f = β h(z) r^m + (1 − β) r^z (eq15), with SD steps on the encoder.
    CmsPrl,
    /// DIAYN with discrete skills through the linear encoder: r = r^z only; no SD, no h(z), no r^m.
    DiaynC,
    /// CMS-PRL with the encoder left at its initialisation (no SD steps).
    NoSd,
    /// CMS-PRL without the weighted motor reward: r^f = (1 − β) r^z.
    NoActivityReward,
    /// APS: unit-sphere skills, learned features, k-NN entropy + successor-feature reward.
    Aps,
}

impl Method {
    pub const ALL: [Method; 5] = [Method::CmsPrl, Method::DiaynC, Method::NoSd, Method::NoActivityReward, Method::Aps];

    pub fn name(self) -> &'static str {
        match self {
            Method::CmsPrl => "cms-prl",
            Method::DiaynC => "diayn-c",
            Method::NoSd => "no-sd",
            Method::NoActivityReward => "no-activity-reward",
            Method::Aps => "aps",
        }
    }

    /// Whether the encoder takes SD steps (eq8).
    pub fn uses_sd(self) -> bool {
        matches!(self, Method::CmsPrl | Method::NoActivityReward)
    }

    /// Whether the reward weighs r^m by the activity h(z) (eq15): CMS-PRL and No SD.
    pub fn uses_activity(self) -> bool {
        matches!(self, Method::CmsPrl | Method::NoSd)
    }

    /// Whether skills are discrete z through the encoder and a discriminator (all but APS).
    pub fn uses_discriminator(self) -> bool {
        self != Method::Aps
    }

    /// The reward the critic regresses for a discriminator-based method, from h(z), r^m and r^z:
    /// eq15 for CMS-PRL and no-SD, (1 − β) r^z without the activity term, r^z alone for DIAYN-C.
    pub fn reward(self, beta: f64, h: f64, r_m: f64, r_z: f64) -> f64 {
        match self {
            Method::CmsPrl | Method::NoSd => fusion_reward(beta, h, r_m, r_z),
            Method::NoActivityReward => (1.0 - beta) * r_z,
            Method::DiaynC => r_z,
            // APS has its own reward (aps.rs); nothing of r^m or r^z.
            Method::Aps => 0.0,
        }
    }
}

/// The fusion reward r^f = β h(z) r^m + (1 − β) r^z (eq15).
pub fn fusion_reward(beta: f64, h: f64, r_m: f64, r_z: f64) -> f64 {
    beta * h * r_m + (1.0 - beta) * r_z
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = SkillError;
    fn from_str(s: &str) -> Result<Self, SkillError> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| SkillError::UnknownMethod(s.to_string()))
    }
}

/// Every pre-training hyperparameter. Defaults: Table "Params1" (the `paper` preset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PretrainConfig {
    pub method: Method,
    /// N1: pre-training episodes. Paper: 2·10⁵.
    pub episodes: u64,
    /// T: control steps per episode (horizon). Paper: 100.
    pub horizon: usize,
    /// n: update steps after each episode. Paper: 50.
    pub updates_per_episode: usize,
    /// C: number of discrete skills. Paper: 10.
    pub num_skills: usize,
    /// d_z: latent skill dimension. Paper: 7.
    pub skill_dim: usize,
    /// σ_z: standard deviation of the latent skill around μ before the tanh (eq7). Paper: 0.3.
    pub skill_std: f64,
    /// The form of μ̂ in the SD objective (eq8): `tanh` (every preset), `unit` or `printed`
    /// (docs/method.md "SD objective").
    pub sd_form: super::encoder::SdForm,
    /// β: share of the motor reward in the fusion reward (eq15). Paper: 0.5.
    pub beta: f64,
    /// (D, k1, k2) of the skill activity function h(z) (eq11). Paper: (1, 1, 1).
    pub activity: ActivityParams,
    /// w_v: weight of the torso's forward velocity in r^m (eq12). Paper: 1.0.
    pub w_v: f64,
    /// w_c: weight of the energy cost ‖a‖² in r^m (eq12). Paper: 0.1.
    pub w_c: f64,
    /// w_f: reward for not having fallen in r^m (eq12). Paper: 0.1.
    pub w_f: f64,
    /// η for ξ: learning rate of the encoder's SD ascent (eq8). Paper: 3·10⁻⁴.
    pub encoder_lr: f64,
    /// η for φ: learning rate of the discriminator (eq14). Paper: 3·10⁻⁴.
    pub discriminator_lr: f64,
    /// Hidden widths of the discriminator q_φ. docs/method.md "Discriminator": 2 × 256.
    pub discriminator_hidden: Vec<usize>,
    /// APS: k of the k-nearest-neighbour particle entropy, within the batch. docs/method.md "APS": 12.
    pub aps_knn: usize,
    /// APS: hidden widths of the learned feature network (the discriminator's size).
    pub aps_feature_hidden: Vec<usize>,
    /// APS: learning rate of the feature network. Paper's η: 3·10⁻⁴.
    pub aps_lr: f64,
    /// SAC (eq16–eq20): γ, τ, learning rates of θ and ρ (η), batch size B, D2RL 4 × 256, α.
    pub sac: SacConfig,
    /// Replay capacity in transitions (the paper does not say; 10⁶).
    pub replay_capacity: usize,
    /// Transitions stored before the first update (at least one batch: B).
    pub learning_starts: usize,
    /// Roll out the next episode on a second thread while this episode's updates run, with the
    /// policy and skill encoder as they were before those updates: one episode stale, and the
    /// environment's time hidden behind the learner's. Off (the default): Algorithm 1's order.
    /// Deterministic either way (docs/method.md "Collecting ahead").
    pub collect_ahead: bool,
    /// Seed, threads, checkpoints (every `checkpoint_every` episodes, always with the replay buffer)
    /// and the blow-up limit: the settings every job's run shares (`run::RunSettings`).
    /// Pre-training does not evaluate (`eval_every` 0): its skills report measures the module.
    pub run: RunSettings,
}

impl Default for PretrainConfig {
    fn default() -> Self {
        Self {
            method: Method::CmsPrl,
            episodes: 200_000,
            horizon: 100,
            updates_per_episode: 50,
            num_skills: 10,
            skill_dim: 7,
            skill_std: 0.3,
            sd_form: super::encoder::SdForm::Tanh,
            beta: 0.5,
            activity: ActivityParams::NORMAL,
            w_v: 1.0,
            w_c: 0.1,
            w_f: 0.1,
            encoder_lr: 3e-4,
            discriminator_lr: 3e-4,
            discriminator_hidden: vec![256, 256],
            aps_knn: 12,
            aps_feature_hidden: vec![256, 256],
            aps_lr: 3e-4,
            sac: SacConfig::default(),
            replay_capacity: 1_000_000,
            learning_starts: 256,
            collect_ahead: false,
            run: RunSettings { checkpoint_every: 1_000, ..RunSettings::default() },
        }
    }
}

impl PretrainConfig {
    /// A preset for `method`.
    pub fn preset(preset: Preset, method: Method) -> Self {
        let paper = Self { method, ..Self::default() };
        match preset {
            Preset::Paper => paper,
            // Smaller networks (D2RL 4 × 128, discriminator 2 × 128) make an update about 3× cheaper;
            // the learning rate is raised to learn in the few updates ten minutes allow. The SD
            // objective spreads the codes tanh(μ) themselves, as in every preset: eq8 as printed,
            // tanh(μ)/‖μ‖, shrinks every skill's code toward 0 and no skills separate (the Cheetah's
            // measurements: docs/method.md "SD objective").
            Preset::Default => Self {
                episodes: 600,
                sd_form: super::encoder::SdForm::Tanh,
                discriminator_hidden: vec![128, 128],
                aps_feature_hidden: vec![128, 128],
                encoder_lr: 1e-3,
                discriminator_lr: 1e-3,
                aps_lr: 1e-3,
                sac: SacConfig {
                    hidden_width: 128,
                    critic_lr: 1e-3,
                    actor_lr: 1e-3,
                    alpha_lr: 1e-3,
                    ..SacConfig::default()
                },
                run: RunSettings { checkpoint_every: 100, ..paper.run.clone() },
                ..paper
            },
            Preset::Quick => Self {
                episodes: 12,
                sd_form: super::encoder::SdForm::Tanh,
                updates_per_episode: 10,
                discriminator_hidden: vec![32, 32],
                aps_feature_hidden: vec![32, 32],
                sac: SacConfig { hidden_width: 32, hidden_depth: 2, batch_size: 64, ..SacConfig::default() },
                learning_starts: 64,
                replay_capacity: 10_000,
                run: RunSettings { checkpoint_every: 0, ..paper.run.clone() },
                ..paper
            },
        }
    }

    /// The motor reward weights of eq12 as the environment takes them.
    pub fn motor_reward(&self) -> MotorReward {
        MotorReward { w_v: self.w_v, w_c: self.w_c, w_f: self.w_f }
    }

    /// Checks every value a user can set; the error names the field and the value.
    pub fn validate(&self) -> Result<(), SkillError> {
        fn bad(field: &'static str, value: impl fmt::Display, why: &'static str) -> Result<(), SkillError> {
            Err(SkillError::BadConfig { field, value: value.to_string(), why })
        }
        let positive = [
            ("episodes", self.episodes as usize),
            ("horizon", self.horizon),
            ("updates_per_episode", self.updates_per_episode),
            ("skill_dim", self.skill_dim),
            ("replay_capacity", self.replay_capacity),
        ];
        for (field, v) in positive {
            if v == 0 {
                return bad(field, v, "must be > 0");
            }
        }
        if self.num_skills < 2 {
            return bad("num_skills", self.num_skills, "C must be at least 2");
        }
        // Upper bounds: a typo must be an error, not an allocation that aborts the process.
        let bounded = [
            ("horizon", self.horizon, 1_000_000),
            ("updates_per_episode", self.updates_per_episode, 1_000_000),
            ("skill_dim", self.skill_dim, 1024),
            ("num_skills", self.num_skills, 4096),
            ("replay_capacity", self.replay_capacity, crate::rl::train::MAX_REPLAY),
            ("aps_knn", self.aps_knn, 1_000_000),
            ("learning_starts", self.learning_starts, crate::rl::train::MAX_REPLAY),
        ];
        for (field, v, max) in bounded {
            if v > max {
                return bad(field, v, "is larger than this project allows (see PretrainConfig::validate)");
            }
        }
        for (field, h) in
            [("discriminator_hidden", &self.discriminator_hidden), ("aps_feature_hidden", &self.aps_feature_hidden)]
        {
            if h.len() > crate::rl::sac::MAX_DEPTH || h.iter().any(|&w| w > crate::rl::sac::MAX_WIDTH) {
                return bad(field, format!("{h:?}"), "at most 64 hidden layers of 8192 units");
            }
        }
        if !(self.skill_std.is_finite() && self.skill_std >= 0.0) {
            return bad("skill_std", self.skill_std, "σ must be finite and ≥ 0");
        }
        if !(0.0..=1.0).contains(&self.beta) {
            return bad("beta", self.beta, "β must be in [0, 1]");
        }
        if let Some((field, value, why)) = self.activity.check() {
            return bad(field, value, why);
        }
        for (field, w) in [("w_v", self.w_v), ("w_c", self.w_c), ("w_f", self.w_f)] {
            if !w.is_finite() {
                return bad(field, w, "must be finite");
            }
        }
        if self.episodes > crate::run::MAX_BUDGET {
            return bad("episodes", self.episodes, "is larger than this project allows (at most 1e12)");
        }
        for (field, lr) in
            [("encoder_lr", self.encoder_lr), ("discriminator_lr", self.discriminator_lr), ("aps_lr", self.aps_lr)]
        {
            if !(lr > 0.0 && lr <= crate::run::MAX_LEARNING_RATE) {
                return bad(field, lr, "must be in (0, 1]");
            }
        }
        if let Some((field, value, why)) = self.run.check(EvalUnit::Never, true) {
            return bad(field, value, why);
        }
        for (field, h) in
            [("discriminator_hidden", &self.discriminator_hidden), ("aps_feature_hidden", &self.aps_feature_hidden)]
        {
            if h.contains(&0) {
                return bad(field, format!("{h:?}"), "hidden widths must be > 0");
            }
        }
        if self.aps_knn == 0 {
            return bad("aps_knn", self.aps_knn, "k must be > 0");
        }
        // APS searches a batch for each point's k nearest others: a k past them would be cut silently.
        if self.method == Method::Aps && self.aps_knn >= self.sac.batch_size {
            return bad(
                "aps_knn",
                self.aps_knn,
                "k must be less than the batch size sac.batch_size (the points searched)",
            );
        }
        if self.learning_starts < self.sac.batch_size {
            return bad("learning_starts", self.learning_starts, "must be at least the batch size sac.batch_size");
        }
        // The buffer never holds more than its capacity, so a larger start would never update.
        if self.learning_starts > self.replay_capacity {
            return bad(
                "learning_starts",
                self.learning_starts,
                "must be at most replay_capacity (the buffer never holds more)",
            );
        }
        self.sac.validate()?;
        Ok(())
    }
}

impl crate::run::JobConfig for PretrainConfig {
    const MAY_CHANGE: &'static [&'static str] = &["episodes", "run.threads"];
    fn settings_mut(&mut self) -> &mut RunSettings {
        &mut self.run
    }
}

impl crate::run::Validate for PretrainConfig {
    fn check(&self) -> Result<(), String> {
        self.validate().map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_params1_and_presets_validate() {
        let c = PretrainConfig::default();
        assert_eq!((c.episodes, c.sac.batch_size, c.horizon, c.updates_per_episode), (200_000, 256, 100, 50));
        assert_eq!((c.num_skills, c.skill_dim, c.skill_std, c.beta), (10, 7, 0.3, 0.5));
        assert_eq!((c.w_v, c.w_f, c.w_c, c.sac.gamma, c.sac.actor_lr), (1.0, 0.1, 0.1, 0.99, 3e-4));
        assert_eq!(c.activity, ActivityParams::NORMAL);
        for p in Preset::ALL {
            for m in Method::ALL {
                PretrainConfig::preset(p, m).validate().unwrap();
            }
        }
    }

    #[test]
    fn bad_values_name_their_field() {
        let err = PretrainConfig { beta: 1.5, ..PretrainConfig::default() }.validate().unwrap_err();
        assert!(matches!(err, SkillError::BadConfig { field: "beta", .. }), "{err}");
        assert!(err.to_string().contains("1.5"));
        let err = PretrainConfig { num_skills: 1, ..PretrainConfig::default() }.validate().unwrap_err();
        assert!(matches!(err, SkillError::BadConfig { field: "num_skills", .. }));
        let bad_k2 = ActivityParams { k2: -0.1, ..ActivityParams::NORMAL };
        let err = PretrainConfig { activity: bad_k2, ..PretrainConfig::default() }.validate().unwrap_err();
        assert!(matches!(err, SkillError::BadConfig { field: "activity.k2", .. }));
        // APS's k is bounded by the batch it searches; other methods do not use it.
        let aps = PretrainConfig { aps_knn: 256, ..PretrainConfig::preset(Preset::Default, Method::Aps) };
        let err = aps.validate().unwrap_err();
        assert!(matches!(err, SkillError::BadConfig { field: "aps_knn", .. }) && err.to_string().contains("256"));
        PretrainConfig { aps_knn: 255, ..aps.clone() }.validate().unwrap();
        PretrainConfig { method: Method::CmsPrl, ..aps }.validate().unwrap();
        // A start the buffer can never reach would run the whole budget without an update.
        let small = PretrainConfig { replay_capacity: 10_000, learning_starts: 20_000, ..PretrainConfig::default() };
        let err = small.validate().unwrap_err();
        assert!(
            matches!(err, SkillError::BadConfig { field: "learning_starts", .. }) && err.to_string().contains("20000")
        );
        PretrainConfig { learning_starts: 10_000, ..small }.validate().unwrap();
        assert!("dance".parse::<Method>().is_err());
        assert_eq!("no-sd".parse::<Method>().unwrap(), Method::NoSd);
        assert_eq!("quick".parse::<Preset>().unwrap(), Preset::Quick);
    }
}
