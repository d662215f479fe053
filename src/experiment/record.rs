//! A finished stage's record: the small part of its run folder that outlives the machine, written
//! under `results/<grid>/<stage>/` to be committed (docs/results.md). A pre-training run's record is
//! its `run.json`, `config.json`, `metrics.csv` and motor primitive module; a task run's the same
//! less the module, plus its evaluation's `eval.json`. Checkpoints and replay buffers stay behind.
//! `stage.json`, written last, says the record is whole: how far the run got and on what machine.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ExperimentError;
use crate::nn::Precision;

/// The file that closes a record.
pub const STAGE_FILE: &str = "stage.json";

/// What `stage.json` says: the stage, how far its run got, and the arithmetic and machine it ran on
/// (a result's bits depend on both: docs/method.md "Arithmetic").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    pub stage: String,
    pub episodes: u64,
    pub env_steps: u64,
    pub precision: Precision,
    /// The update threads (not part of a run's identity: the bits are the same on 1 or 2).
    pub threads: usize,
    /// The CPU's model name, as the OS reports it.
    pub cpu: String,
}

impl StageRecord {
    /// The record of `stage` run on this machine.
    pub fn new(stage: &str, episodes: u64, env_steps: u64, precision: Precision, threads: usize) -> Self {
        Self { stage: stage.into(), episodes, env_steps, precision, threads, cpu: cpu_name() }
    }

    /// The `stage.json` in `record`, when there is a readable one.
    pub fn read(record: &Path) -> Option<Self> {
        serde_json::from_str(&std::fs::read_to_string(record.join(STAGE_FILE)).ok()?).ok()
    }

    /// How the table's caption names where a cell came from: "f32 on AMD EPYC".
    pub fn arithmetic(&self) -> String {
        format!("{} on {}", self.precision, self.cpu)
    }
}

/// The builds that ran the run whose `run.json` is in `folder` (a run folder or its record), in
/// order; empty for a record from before runs named their build (`run::folder::BUILDS_KEY`).
pub fn builds(folder: &Path) -> Vec<String> {
    let Ok(Some((record, _))) = crate::run::folder::read_record(folder) else { return Vec::new() };
    crate::run::folder::recorded_builds(&record).unwrap_or_default()
}

/// Whether the run in `folder` is known to have been made by more than one build (resumed by
/// another): its numbers then reproduce under neither build alone. A record whose first builds went
/// unrecorded is not known to be.
pub fn made_by_several_builds(folder: &Path) -> bool {
    let builds = builds(folder);
    builds.len() > 1 && !builds.iter().any(|b| b == crate::run::folder::UNRECORDED_BUILD)
}

/// This machine's CPU model ("model name" of /proc/cpuinfo where there is one, else the
/// architecture).
pub fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines().find_map(|l| {
                l.strip_prefix("model name").and_then(|r| r.split_once(':')).map(|(_, n)| n.trim().to_string())
            })
        })
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Writes the record of the run in `run` to `record`: its `run.json`, `config.json`, `metrics.csv`,
/// with `module` its `motor_primitives/`, then `done` as `stage.json`. The files go into a fresh
/// `<record>.partial/` that replaces the old record only when whole, so a record is never a mix of
/// two runs (a task run retrained replaces its old evaluation too).
pub fn write_run(run: &Path, record: &Path, done: &StageRecord, module: bool) -> Result<(), ExperimentError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |e: std::io::Error| ExperimentError::File { path, why: e.to_string() }
    };
    let name = record.file_name().and_then(|n| n.to_str()).unwrap_or("record");
    let partial = record.with_file_name(format!("{name}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(io(&partial))?;
    }
    std::fs::create_dir_all(&partial).map_err(io(&partial))?;
    for file in ["run.json", "config.json", "metrics.csv"] {
        let from = run.join(file);
        std::fs::copy(&from, partial.join(file)).map_err(io(&from))?;
    }
    if module {
        let (from, to) = (run.join("motor_primitives"), partial.join("motor_primitives"));
        std::fs::create_dir_all(&to).map_err(io(&to))?;
        // What the manifest commits, not a save's leftovers.
        let files = crate::skills::PretrainedModule::committed_files(&from)
            .map_err(|e| ExperimentError::File { path: from.clone(), why: e.to_string() })?;
        for file in files {
            std::fs::copy(from.join(&file), to.join(&file)).map_err(io(&from.join(&file)))?;
        }
    }
    let text = serde_json::to_vec_pretty(done).expect("a stage record serialises");
    crate::run::write_atomic(&partial.join(STAGE_FILE), |w| std::io::Write::write_all(w, &text))?;
    if record.exists() {
        std::fs::remove_dir_all(record).map_err(io(record))?;
    }
    std::fs::rename(&partial, record).map_err(io(record))
}

/// Adds the task run's evaluation (`run/eval.json`) to its record.
pub fn write_eval(run: &Path, record: &Path) -> Result<(), ExperimentError> {
    let from = run.join("eval.json");
    let text = std::fs::read(&from).map_err(|e| ExperimentError::File { path: from.clone(), why: e.to_string() })?;
    crate::run::write_atomic(&record.join("eval.json"), |w| std::io::Write::write_all(w, &text))?;
    Ok(())
}
