//! One run session: how every job runs, from its folder's claim to its summary (docs/runs.md).
//!
//! A [`Session`] is a claimed run folder ([`RunFolder`]: lock, identity in `run.json`, the refusals
//! of a resume) and the checkpoint the run continues, if any. [`Session::run`] then does the rest in
//! one order for every job: build the job (fresh, or from the checkpoint), write `config.json`, open
//! `metrics.csv`, and [`drive`] the job to its budget, each row written before the caller sees it.
//! A [`Session::detached`] is the same run without a folder (the library's train functions given
//! only a checkpoint folder, or none): no claim, no files but the checkpoints.
//!
//! Resuming has one rule, written here once: a resume continues the checkpoint's run with every
//! setting the run recorded, except its budget and thread count, which the resume gives. Each job's
//! config says which fields those are ([`JobConfig::MAY_CHANGE`]); [`resumed`] applies the rule, and
//! [`RunIdentity::fixed_config`] leaves the same fields out of the identity a resume must match, so
//! what a resume may change and what it is refused for cannot drift apart.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::folder::{CHECKPOINT_MANIFEST, RunFolder, RunIdentity};
use super::{Job, OnRow, RunError, RunSummary, drive};

/// A job's config as far as resuming goes (`rl::TrainConfig`, `hrl::HrlConfig`,
/// `skills::PretrainConfig`).
pub trait JobConfig: Serialize + DeserializeOwned + Default {
    /// The fields a resume may change, as paths (`episodes`, `run.threads`): the budget and the
    /// thread count. Every other field is the run's, fixed when it started.
    const MAY_CHANGE: &'static [&'static str];
    /// The config's run-settings block (`run`).
    fn settings_mut(&mut self) -> &mut super::RunSettings;
    /// The config with `seed` as its run's seed.
    fn with_seed(mut self, seed: u64) -> Self {
        self.settings_mut().seed = seed;
        self
    }
}

/// The config a resume continues with: `saved` (what the checkpoint recorded) with `given`'s values
/// of the fields a resume may change. `checkpoint` names the checkpoint in an error.
pub fn resumed<C: JobConfig>(saved: &C, given: &C, checkpoint: &Path) -> Result<C, RunError> {
    let bad = |why: String| RunError::Config { path: checkpoint.join(CHECKPOINT_MANIFEST), why };
    let (mut merged, given) = (
        serde_json::to_value(saved).expect("configs serialise"),
        serde_json::to_value(given).expect("configs serialise"),
    );
    for &field in C::MAY_CHANGE {
        // A field the config does not serialise is a mistake in its MAY_CHANGE, not a resume's.
        let pointer = format!("/{}", field.replace('.', "/"));
        let missing = || bad(format!("the config has no field {field} to resume with"));
        let value = given.pointer(&pointer).ok_or_else(missing)?.clone();
        *merged.pointer_mut(&pointer).ok_or_else(missing)? = value;
    }
    serde_json::from_value(merged)
        .map_err(|e| bad(format!("the recorded config does not take the resume's budget and threads: {e}")))
}

impl RunIdentity {
    /// Adds every field of `config` as one a resume must match, but for those a resume may change
    /// ([`JobConfig::MAY_CHANGE`]) and `except` (fields the identity records under its own name).
    pub fn fixed_config<C: JobConfig>(self, config: &C, except: &[&str]) -> Self {
        let left_out: Vec<&str> = C::MAY_CHANGE.iter().chain(except).copied().collect();
        self.fixed_fields(config, &left_out)
    }
}

/// A job's run: the folder it runs in (or none) and the checkpoint it continues (or none).
#[derive(Debug)]
pub struct Session {
    /// The claimed run folder; `None` for a detached session.
    folder: Option<RunFolder>,
    /// Where checkpoints are written.
    checkpoint: Option<PathBuf>,
    /// Whether the job continues the checkpoint there (when it holds one).
    resume: bool,
}

impl Session {
    /// A run in the run folder `path`, claimed for the run `identity` ([`RunFolder::claim`]: locked,
    /// never started over a checkpoint, resumed only from one and only as the same run).
    pub fn claim(path: &Path, identity: &RunIdentity, resume: bool, what: &str) -> Result<Self, RunError> {
        let folder = RunFolder::claim(path, identity, resume, what)?;
        let (checkpoint, resume) = (Some(folder.checkpoint_dir()), folder.resuming());
        Ok(Self { folder: Some(folder), checkpoint, resume })
    }

    /// A run outside a run folder: checkpoints into `checkpoint_dir` when given, continued from it
    /// when `resume` and it holds a checkpoint (a fresh start when it holds none).
    pub fn detached(checkpoint_dir: Option<&Path>, resume: bool) -> Self {
        Self { folder: None, checkpoint: checkpoint_dir.map(Path::to_path_buf), resume }
    }

    /// The claimed run folder (`None` for a detached session).
    pub fn folder(&self) -> Option<&RunFolder> {
        self.folder.as_ref()
    }

    /// The checkpoint the job continues; `None` for a fresh start.
    pub fn resume_from(&self) -> Option<&Path> {
        self.checkpoint.as_deref().filter(|dir| self.resume && dir.join(CHECKPOINT_MANIFEST).exists())
    }

    /// Runs a job to its budget: `start` builds it from the checkpoint it is given (a resume, which
    /// applies [`resumed`]) or afresh; in a run folder, `config.json` records `config` (a resume keeps
    /// the first run's) and `metrics.csv` gets each row before `on_row` does. Returns the job as it
    /// ended and the run's summary.
    pub fn run<J>(
        &self,
        start: impl FnOnce(Option<&Path>) -> Result<J, J::Error>,
        config: &impl Serialize,
        on_row: &mut OnRow<'_, J>,
    ) -> Result<(J, RunSummary), J::Error>
    where
        J: Job,
        J::Row: Serialize + Default,
    {
        let mut job = start(self.resume_from())?;
        let Some(folder) = &self.folder else {
            let summary = drive(&mut job, self.checkpoint.as_deref(), on_row)?;
            return Ok((job, summary));
        };
        folder.record_resume()?;
        folder.write_config(config)?;
        let mut metrics = folder.metrics::<J::Row>()?;
        let mut on_row = |row: &J::Row| -> Result<(), J::Error> {
            metrics.write(row)?;
            on_row(row)
        };
        let summary = drive(&mut job, Some(&folder.checkpoint_dir()), &mut on_row)?;
        Ok((job, summary))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
    struct Config {
        lr: f64,
        episodes: u64,
        total_steps: Option<u64>,
        inner: Inner,
        run: super::super::RunSettings,
    }
    #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
    struct Inner {
        episodes: u64,
    }
    impl JobConfig for Config {
        const MAY_CHANGE: &'static [&'static str] = &["episodes", "total_steps", "run.threads"];
        fn settings_mut(&mut self) -> &mut super::super::RunSettings {
            &mut self.run
        }
    }

    #[test]
    fn a_resume_takes_the_budget_and_threads_and_keeps_everything_else() {
        let settings = |seed, threads| super::super::RunSettings { seed, threads, ..Default::default() };
        let saved =
            Config { lr: 0.1, episodes: 4, total_steps: None, inner: Inner { episodes: 9 }, run: settings(5, 1) };
        let given =
            Config { lr: 0.2, episodes: 8, total_steps: Some(3), inner: Inner { episodes: 1 }, run: settings(6, 2) };
        let resumed = resumed(&saved, &given, Path::new("ckpt")).unwrap();
        // A nested field of the same name is a setting, not the budget; the seed is the run's.
        let expected = Config { episodes: 8, total_steps: Some(3), run: settings(5, 2), ..saved.clone() };
        assert_eq!(resumed, expected);
        // The identity leaves out exactly those fields (and the ones named besides), and names the
        // run settings as records always have (`seed`, not `run.seed`).
        let id = RunIdentity::of(super::super::RunKind::Task).fixed_config(&given, &["lr"]);
        let mut fields: Vec<&str> = id.fixed.keys().map(String::as_str).collect();
        fields.sort();
        let expected = [
            "blowups.max_fraction",
            "blowups.window",
            "checkpoint_every",
            "checkpoint_replay",
            "eval_episodes",
            "eval_every",
            "inner.episodes",
            "kind",
            "seed",
        ];
        assert_eq!(fields, expected);
    }

    #[test]
    fn a_detached_session_resumes_only_a_checkpoint_that_is_there() {
        let dir = std::env::temp_dir().join(format!("cmsprl-session-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(Session::detached(Some(&dir), true).resume_from(), None);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(CHECKPOINT_MANIFEST), "{}").unwrap();
        assert_eq!(Session::detached(Some(&dir), true).resume_from(), Some(dir.as_path()));
        assert_eq!(Session::detached(Some(&dir), false).resume_from(), None);
        assert_eq!(Session::detached(None, true).resume_from(), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
