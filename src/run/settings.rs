//! The settings every job's run shares, written once (docs/runs.md "Run settings"): the block
//! [`RunSettings`] that sits as `run` inside each job's config (`rl::TrainConfig`,
//! `hrl::HrlConfig`, `skills::PretrainConfig`), and the one scheme by which a run's seed is split
//! into independent random streams ([`Stream`]).
//!
//! Records written before the block existed keep their meaning: the run record (`run.json`) names
//! the block's fields without the `run.` prefix, as it always did ([`identity_name`]), and a config
//! written with the fields at its top level (a checkpoint's manifest, a module's, a `--config` file)
//! is read by moving them into the block ([`lift_flat_settings`]).

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::BlowupLimit;

/// The key of the block inside a job's config.
pub const BLOCK: &str = "run";

/// The most threads a run's updates use.
pub const MAX_THREADS: usize = 256;
/// The most episodes one evaluation runs.
pub const MAX_EVAL_EPISODES: usize = 1_000_000;

/// What every run has, whatever the job: its seed, its threads, when it checkpoints and evaluates,
/// and when it stops for blow-ups.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunSettings {
    /// Seed of everything the run draws (network init, noise, replay sampling, episode resets),
    /// split into independent streams by [`Stream`].
    pub seed: u64,
    /// Threads per update (1 or 2 on this project's machines). A resume may change it.
    pub threads: usize,
    /// Checkpoint every this many episodes (0: only at the end; needs a checkpoint directory).
    pub checkpoint_every: u64,
    /// Save the replay buffer with each checkpoint, which an exact resume needs. Pre-training's
    /// checkpoints always hold it (its resume needs it), so there it must stay `true`.
    pub checkpoint_replay: bool,
    /// Evaluate the deterministic policy every this many units of the job's budget (0: never):
    /// environment steps for `rl::TrainConfig` (when an episode ends past a multiple), episodes for
    /// `hrl::HrlConfig`. Pre-training does not evaluate (its skills report does), so there it must
    /// stay 0. Each config's doc says its unit ([`EvalUnit`]).
    pub eval_every: u64,
    /// N: episodes per evaluation.
    pub eval_episodes: usize,
    /// When the run stops for physics blow-ups (`run::BlowupLimit`).
    pub blowups: BlowupLimit,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            seed: 0,
            threads: 1,
            checkpoint_every: 0,
            checkpoint_replay: true,
            eval_every: 0,
            eval_episodes: 10,
            blowups: BlowupLimit::default(),
        }
    }
}

/// What [`RunSettings::eval_every`] counts in a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalUnit {
    Steps,
    Episodes,
    /// The job does not evaluate: `eval_every` must be 0.
    Never,
}

impl RunSettings {
    /// The first value out of range for a job whose evaluations count in `unit` and whose
    /// checkpoints must hold the replay buffer when `needs_replay`: (field under `run.`, value, why).
    pub fn check(&self, unit: EvalUnit, needs_replay: bool) -> Option<(&'static str, String, &'static str)> {
        if self.threads == 0 || self.threads > MAX_THREADS {
            return Some(("run.threads", self.threads.to_string(), "must be in 1..=256"));
        }
        if self.checkpoint_every > super::MAX_BUDGET {
            return Some(("run.checkpoint_every", self.checkpoint_every.to_string(), "is larger than 1e12"));
        }
        if self.eval_every > super::MAX_BUDGET {
            return Some(("run.eval_every", self.eval_every.to_string(), "is larger than 1e12"));
        }
        if unit == EvalUnit::Never && self.eval_every != 0 {
            return Some((
                "run.eval_every",
                self.eval_every.to_string(),
                "this job does not evaluate (0); its skills report measures the module",
            ));
        }
        // A setting the job never reads is refused rather than recorded as if it meant something.
        if unit == EvalUnit::Never && self.eval_episodes != Self::default().eval_episodes {
            return Some((
                "run.eval_episodes",
                self.eval_episodes.to_string(),
                "this job does not evaluate; leave it at its default (10)",
            ));
        }
        if self.eval_every > 0 && self.eval_episodes == 0 {
            return Some(("run.eval_episodes", "0".into(), "an evaluation needs at least one episode"));
        }
        if self.eval_episodes > MAX_EVAL_EPISODES {
            return Some(("run.eval_episodes", self.eval_episodes.to_string(), "at most 1e6 episodes"));
        }
        if needs_replay && !self.checkpoint_replay {
            return Some(("run.checkpoint_replay", "false".into(), "this job's resume needs the replay buffer"));
        }
        if let Some((field, value, why)) = self.blowups.check() {
            // The field as the block names it.
            let field = match field {
                "blowups.window" => "run.blowups.window",
                "blowups.max_fraction" => "run.blowups.max_fraction",
                other => other,
            };
            return Some((field, value, why));
        }
        None
    }

    /// The seed of stream `stream` of this run.
    pub fn stream_seed(&self, stream: Stream) -> u64 {
        stream.seed(self.seed)
    }
}

/// The independent random streams of one run, all derived from its seed in one way: the run seed
/// is mixed with the stream's number (SplitMix64 twice, [`super::episode_seed`]). Episode resets
/// take numbers 0, 1, 2, … (the episode's index); evaluation resets a family of their own
/// ([`super::eval_seed`], the same episodes at every evaluation); a job's other streams take
/// numbers counted down from `u64::MAX`, which no run reaches in episodes. The one exception is
/// [`Stream::Agent`], the SAC agent of the controller, the SAC baseline and `train-sac`, which is
/// seeded with the run seed itself, as it was before the scheme was written down (so those runs
/// keep their bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// Reset of training episode `e`.
    Episode(u64),
    /// Reset of evaluation episode `i`, at every evaluation during training.
    Eval(u64),
    /// The agent of a SAC run (the controller, the SAC baseline, `train-sac`): the run seed.
    Agent,
    /// Pre-training: the skill-conditioned SAC agent (`u64::MAX`).
    PretrainAgent,
    /// Pre-training: initial weights of the skill encoder, discriminator or APS features.
    SkillModules,
    /// Pre-training: skills drawn, latent noise, replay sampling.
    PretrainLoop,
    /// Pre-training, collecting ahead: the collector's copy of the policy's noise.
    CollectorPolicy,
    /// Pre-training, collecting ahead: the collector's skills and latent noise.
    Collector,
}

impl Stream {
    /// The stream's seed for the run seed `run_seed`.
    pub fn seed(self, run_seed: u64) -> u64 {
        let counted_down = |k: u64| super::episode_seed(run_seed, u64::MAX - k);
        match self {
            Stream::Episode(e) => super::episode_seed(run_seed, e),
            Stream::Eval(i) => super::eval_seed(run_seed, i as usize),
            Stream::Agent => run_seed,
            Stream::PretrainAgent => counted_down(0),
            Stream::SkillModules => counted_down(1),
            Stream::PretrainLoop => counted_down(2),
            Stream::CollectorPolicy => counted_down(3),
            Stream::Collector => counted_down(4),
        }
    }
}

/// The name a config field has in a run record: the block's fields without the `run.` prefix (the
/// names records had before the block existed), every other field as its path.
pub fn identity_name(path: &str) -> &str {
    path.strip_prefix(BLOCK).and_then(|rest| rest.strip_prefix('.')).unwrap_or(path)
}

/// The block's field names, as a config written before the block holds them at its top level.
const FIELDS: [&str; 7] =
    ["seed", "threads", "checkpoint_every", "checkpoint_replay", "eval_every", "eval_episodes", "blowups"];

/// A table of named values: a config as JSON (records, manifests) or as TOML (`--config` files),
/// so that one [`lift_flat_settings`] serves both without a round trip through the other (which
/// would lose TOML's `nan` and `inf`).
pub trait Fields: Sized {
    type Value;
    fn take(&mut self, key: &str) -> Option<Self::Value>;
    fn holds(&self, key: &str) -> bool;
    fn put(&mut self, key: &str, value: Self::Value);
    /// The table under `key`, made empty if absent; `None` if `key` holds something else.
    fn table(&mut self, key: &str) -> Option<&mut Self>;
}

impl Fields for Map<String, Value> {
    type Value = Value;
    fn take(&mut self, key: &str) -> Option<Value> {
        self.remove(key)
    }
    fn holds(&self, key: &str) -> bool {
        self.contains_key(key)
    }
    fn put(&mut self, key: &str, value: Value) {
        self.insert(key.into(), value);
    }
    fn table(&mut self, key: &str) -> Option<&mut Self> {
        self.entry(key).or_insert_with(|| Value::Object(Map::new())).as_object_mut()
    }
}

impl Fields for toml::Table {
    type Value = toml::Value;
    fn take(&mut self, key: &str) -> Option<toml::Value> {
        self.remove(key)
    }
    fn holds(&self, key: &str) -> bool {
        self.contains_key(key)
    }
    fn put(&mut self, key: &str, value: toml::Value) {
        self.insert(key.into(), value);
    }
    fn table(&mut self, key: &str) -> Option<&mut Self> {
        self.entry(key).or_insert_with(|| toml::Value::Table(toml::Table::new())).as_table_mut()
    }
}

/// A config written with the block's fields at its top level (before the block existed), moved
/// into the block; a config that has them in both places is an error naming the field. A config
/// without any is left as it is.
pub fn lift_flat_settings<F: Fields>(config: &mut F) -> Result<(), String> {
    let flat: Vec<(&str, F::Value)> = FIELDS.iter().filter_map(|&k| config.take(k).map(|v| (k, v))).collect();
    if flat.is_empty() {
        return Ok(());
    }
    let Some(block) = config.table(BLOCK) else {
        return Err(format!("`{BLOCK}` is not a table of run settings"));
    };
    for (key, value) in flat {
        if block.holds(key) {
            return Err(format!("`{key}` is given both at the top level and as `{BLOCK}.{key}`; keep one"));
        }
        block.put(key, value);
    }
    Ok(())
}

/// [`lift_flat_settings`] on a JSON config, which may stand alone or inside a record; `seed` is the
/// run seed a record from before the block kept beside its config (a module's manifest, a
/// pre-training checkpoint's), which such a config (one without the block) takes.
pub fn lift_json(config: &mut Value, seed: Option<Value>) -> Result<(), String> {
    let Value::Object(fields) = config else { return Ok(()) };
    if let Some(seed) = seed
        && !fields.contains_key(BLOCK)
    {
        fields.insert("seed".into(), seed);
    }
    lift_flat_settings(fields)
}

/// A job's config read from `value`, which may have been written before the block existed
/// ([`lift_flat_settings`]).
pub fn read_config<C: serde::de::DeserializeOwned>(mut value: Value) -> Result<C, String> {
    lift_json(&mut value, None)?;
    serde_json::from_value(value).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    struct Config {
        lr: f64,
        run: RunSettings,
    }

    #[test]
    fn a_flat_config_reads_as_the_block() {
        let flat = json!({"lr": 0.5, "seed": 7, "threads": 2, "blowups": {"window": 5, "max_fraction": 1.0}});
        let c: Config = read_config(flat).unwrap();
        assert_eq!(c.lr, 0.5);
        assert_eq!((c.run.seed, c.run.threads, c.run.blowups.window), (7, 2, 5));
        let nested = serde_json::to_value(&c).unwrap();
        assert_eq!(read_config::<Config>(nested).unwrap(), c);
    }

    #[test]
    fn a_field_in_both_places_is_refused_by_name() {
        let both = json!({"seed": 7, "run": {"seed": 8}});
        let err = read_config::<Config>(both).unwrap_err();
        assert!(err.contains("`seed`") && err.contains("run.seed"), "{err}");
        let unknown = json!({"run": {"sede": 8}});
        assert!(read_config::<Config>(unknown).unwrap_err().contains("sede"));
    }

    #[test]
    fn record_names_drop_the_prefix_only() {
        assert_eq!(identity_name("run.threads"), "threads");
        assert_eq!(identity_name("run.blowups.window"), "blowups.window");
        assert_eq!(identity_name("total_steps"), "total_steps");
        assert_eq!(identity_name("runner"), "runner");
    }

    #[test]
    fn streams_are_the_documented_derivations() {
        let s = 42;
        assert_eq!(Stream::Agent.seed(s), s);
        assert_eq!(Stream::Episode(3).seed(s), super::super::episode_seed(s, 3));
        assert_eq!(Stream::Eval(3).seed(s), super::super::eval_seed(s, 3));
        assert_eq!(Stream::PretrainAgent.seed(s), super::super::episode_seed(s, u64::MAX));
        assert_eq!(Stream::Collector.seed(s), super::super::episode_seed(s, u64::MAX - 4));
        let all = [
            Stream::Episode(0),
            Stream::Eval(0),
            Stream::PretrainAgent,
            Stream::SkillModules,
            Stream::PretrainLoop,
            Stream::CollectorPolicy,
            Stream::Collector,
        ];
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a.seed(s), b.seed(s), "{a:?} and {b:?} share a seed");
            }
        }
    }

    #[test]
    fn checks_name_the_block_field() {
        let s = RunSettings { eval_every: 5, ..RunSettings::default() };
        assert_eq!(s.check(EvalUnit::Never, true).unwrap().0, "run.eval_every");
        let s = RunSettings { eval_episodes: 3, ..RunSettings::default() };
        assert_eq!(s.check(EvalUnit::Never, true).unwrap().0, "run.eval_episodes");
        assert_eq!(s.check(EvalUnit::Steps, true), None);
        let s = RunSettings { checkpoint_replay: false, ..RunSettings::default() };
        assert_eq!(s.check(EvalUnit::Never, true).unwrap().0, "run.checkpoint_replay");
        let s = RunSettings { threads: 0, ..RunSettings::default() };
        assert_eq!(s.check(EvalUnit::Steps, false).unwrap().0, "run.threads");
        let s = RunSettings { blowups: BlowupLimit { window: 0, max_fraction: 0.5 }, ..RunSettings::default() };
        assert_eq!(s.check(EvalUnit::Steps, false).unwrap().0, "run.blowups.window");
    }
}
