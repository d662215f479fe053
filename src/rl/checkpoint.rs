//! Checkpoints of a SAC run: tensors in safetensors files, everything else in a JSON manifest.
//!
//! A checkpoint directory holds
//! - `model-<id>.safetensors`: every weight, target weight, Adam moment and log α of the agent;
//! - `replay-<id>.safetensors` (optional): the replay buffer's columns;
//! - `manifest.json`: schema version, the run's resolved config, counters, Adam step counts, the
//!   RNG state, and the names of the two files above.
//!
//! Saving writes each file to a temporary name, fsyncs it and renames it into place, the manifest
//! last: the manifest's rename is the commit point, so a crash at any moment leaves the previous
//! complete checkpoint readable. Files no manifest names any more are removed afterwards.
//!
//! Loading checks the schema version, the agent's dimensions, every tensor's name and shape, and
//! that each file belongs to the manifest (its `checkpoint` metadata), with a typed error for each.
//!
//! A checkpoint written inside a run folder (`<run>/checkpoint`) records the run that wrote it
//! ([`crate::run::folder::RunStamp`]): its run id and identity in the manifest, and the run id in
//! the checkpoint id (`<run id>-e<episodes>-u<updates>`), which names the tensor files and is in
//! their metadata. Two runs at the same step so name different files, and another run's file
//! renamed to this one's name is refused as belonging to another checkpoint.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::replay::{ReplayBuffer, ReplayError};
use super::sac::Sac;
use crate::nn::Network;
use crate::run::tensor_file::{self, Tensor, TensorFileError, TensorRef};
pub use crate::run::{Progress, RngState};
use crate::run::{RunError, write_atomic};

/// Version of the manifest and tensor naming; bumped on any incompatible change.
pub const SCHEMA_VERSION: u32 = 1;
pub const MANIFEST: &str = "manifest.json";
const KIND: &str = "cmsprl-sac";

#[derive(Debug, Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path}: {source}")]
    TensorFile { path: PathBuf, source: TensorFileError },
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("checkpoint manifest is malformed: {0}")]
    BadManifest(String),
    #[error("checkpoint schema version {found}; this build reads version {expected}")]
    Version { found: u32, expected: u32 },
    #[error("checkpoint has no tensor {0}")]
    MissingTensor(String),
    #[error("checkpoint tensor {name} has shape {found:?}, the agent has {expected:?}")]
    Shape { name: String, expected: Vec<usize>, found: Vec<usize> },
    #[error("checkpoint holds tensor {0}, which the agent does not have")]
    UnexpectedTensor(String),
    #[error("checkpoint is for {what} {found}, this run has {expected}")]
    Mismatch { what: &'static str, expected: String, found: String },
    #[error("{file} belongs to checkpoint {found}, the manifest names {expected} (interrupted or mixed save)")]
    Inconsistent { file: String, expected: String, found: String },
    #[error("checkpoint replay buffer: {0}")]
    Replay(#[from] ReplayError),
    #[error(
        "not saved: tensor {tensor} holds {value} at index {index} (the run diverged); the last checkpoint is kept"
    )]
    NonFinite { tensor: String, index: usize, value: f32 },
    /// Any of the above found in a file: the error with the file's path.
    #[error("{path}: {source}")]
    In { path: PathBuf, source: Box<CheckpointError> },
}

impl CheckpointError {
    /// Refuses a checkpoint whose `found` (its dimensions, mostly) is not the `expected` this run
    /// needs, naming `what`.
    pub fn unless_same<T: PartialEq + std::fmt::Debug>(what: &'static str, expected: T, found: T) -> Result<(), Self> {
        if expected == found {
            return Ok(());
        }
        Err(CheckpointError::Mismatch { what, expected: format!("{expected:?}"), found: format!("{found:?}") })
    }

    /// What is wrong, without the file it was found in.
    pub fn cause(&self) -> &CheckpointError {
        match self {
            CheckpointError::In { source, .. } => source.cause(),
            e => e,
        }
    }
}

/// Names `path` in an error that does not name a file yet (a checkpoint's every load error names
/// the file it found wrong).
pub(crate) fn within(path: &Path) -> impl FnOnce(CheckpointError) -> CheckpointError + '_ {
    move |e| match e {
        e @ (CheckpointError::Io { .. }
        | CheckpointError::TensorFile { .. }
        | CheckpointError::In { .. }
        | CheckpointError::Run(_)) => e,
        other => CheckpointError::In { path: path.to_path_buf(), source: Box::new(other) },
    }
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io { path: path.to_path_buf(), source }
}

/// Reads a tensor file, naming it in any error.
pub fn read_tensor_file(path: &Path) -> Result<tensor_file::Decoded, CheckpointError> {
    let bytes = fs::read(path).map_err(io_err(path))?;
    tensor_file::decode(&bytes).map_err(|source| CheckpointError::TensorFile { path: path.to_path_buf(), source })
}

/// A job's own state saved beside the agent's: more tensors in the model file (names must not
/// clash with the agent's) and a JSON value in the manifest.
#[derive(Default)]
pub struct JobState<'a> {
    pub tensors: Vec<TensorRef<'a>>,
    pub state: serde_json::Value,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReplayManifest {
    pub file: String,
    pub capacity: usize,
    pub cursor: usize,
    pub len: usize,
    pub obs_dim: usize,
    pub action_dim: usize,
    pub extra_dim: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub schema_version: u32,
    pub kind: String,
    /// Identifies this checkpoint's files (their `checkpoint` metadata).
    pub id: String,
    pub obs_dim: usize,
    pub action_dim: usize,
    /// The run's resolved configuration, as the caller serialised it.
    pub config: serde_json::Value,
    pub progress: Progress,
    pub updates: u64,
    /// Adam step counts: actor, critic 1, critic 2, α.
    pub adam_steps: [u64; 4],
    pub rng: RngState,
    pub model_file: String,
    pub replay: Option<ReplayManifest>,
    /// True when the replay buffer was saved: a resumed run then continues bit for bit. When false,
    /// a resume starts from an empty buffer and is not the uninterrupted run.
    pub exact_resume: bool,
    /// The job's own state beside the agent's ([`JobState::state`]); null for plain SAC runs.
    #[serde(default, skip_serializing_if = "serde_json::Value::is_null")]
    pub job: serde_json::Value,
    /// The run that wrote it (`run.json`'s run id; absent outside a run folder and in checkpoints
    /// from before run ids). `id` starts with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
    /// That run's identity as its `run.json` recorded it (without the run id and the seal), which a
    /// resume compares with its flags.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<serde_json::Map<String, serde_json::Value>>,
}

fn metadata(id: &str) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("checkpoint".to_string(), id.to_string()),
        ("schema_version".to_string(), SCHEMA_VERSION.to_string()),
    ])
}

/// Saves the agent, optionally its replay buffer, the progress and the caller's config into `dir`
/// (created if needed). Returns the manifest written.
pub fn save<N: Network>(
    dir: &Path,
    sac: &Sac<N>,
    replay: Option<&ReplayBuffer>,
    progress: Progress,
    config: serde_json::Value,
) -> Result<Manifest, CheckpointError> {
    save_with(dir, sac, replay, progress, config, JobState::default())
}

/// [`save`] with a job's own state beside the agent's.
pub fn save_with<N: Network>(
    dir: &Path,
    sac: &Sac<N>,
    replay: Option<&ReplayBuffer>,
    progress: Progress,
    config: serde_json::Value,
    job: JobState<'_>,
) -> Result<Manifest, CheckpointError> {
    let _span = crate::run::profile::span(crate::run::profile::Phase::Io);
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    // A diverged agent is not saved over the last good checkpoint (which the save would delete).
    let state = sac.state_tensors();
    let job_values = job.tensors.iter().map(|t| (t.name.clone(), t.data));
    for (name, data) in state.iter().map(|(n, _, d)| (n.clone(), *d)).chain(job_values) {
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(CheckpointError::NonFinite { tensor: name, index: i, value: data[i] });
        }
    }
    drop(state);
    // Nor a replay buffer the load would refuse (an environment's infinite reward, say).
    if let Some(r) = replay {
        for (name, _, data) in r.columns() {
            if let Some(i) = data.iter().position(|v| !v.is_finite()) {
                return Err(CheckpointError::NonFinite { tensor: format!("replay.{name}"), index: i, value: data[i] });
            }
        }
    }
    let stamp = crate::run::folder::RunStamp::beside(dir)?;
    let step = format!("e{:09}-u{:010}", progress.episodes, sac.updates());
    let id = match &stamp {
        Some(s) => format!("{}-{step}", s.run_id),
        None => step,
    };
    let model_file = format!("model-{id}.safetensors");
    let mut tensors: Vec<TensorRef<'_>> =
        sac.state_tensors().into_iter().map(|(name, shape, data)| TensorRef { name, shape, data }).collect();
    tensors.extend(job.tensors);
    write_atomic(&dir.join(&model_file), |w| tensor_file::write(w, &tensors, &metadata(&id)))?;
    let replay_manifest = match replay {
        Some(r) => {
            let file = format!("replay-{id}.safetensors");
            let cols: Vec<TensorRef<'_>> = r
                .columns()
                .into_iter()
                .map(|(name, width, data)| TensorRef {
                    name: format!("replay.{name}"),
                    shape: vec![r.len(), width],
                    data,
                })
                .collect();
            write_atomic(&dir.join(&file), |w| tensor_file::write(w, &cols, &metadata(&id)))?;
            Some(ReplayManifest {
                file,
                capacity: r.capacity(),
                cursor: r.cursor,
                len: r.len(),
                obs_dim: r.obs_dim(),
                action_dim: r.action_dim(),
                extra_dim: r.extra_dim(),
            })
        }
        None => None,
    };
    let manifest = Manifest {
        schema_version: SCHEMA_VERSION,
        kind: KIND.into(),
        id,
        obs_dim: sac.obs_dim(),
        action_dim: sac.action_dim(),
        config,
        progress,
        updates: sac.updates(),
        adam_steps: sac.adam_steps(),
        rng: RngState::of(&sac.rng),
        model_file,
        exact_resume: replay_manifest.is_some(),
        replay: replay_manifest,
        job: job.state,
        run_id: stamp.as_ref().map(|s| s.run_id.clone()),
        run: stamp.map(|s| s.identity),
    };
    let text = crate::run::seal_json(serde_json::to_value(&manifest).expect("manifest serialises"));
    write_atomic(&dir.join(MANIFEST), |w| w.write_all(&text))?;
    File::open(dir).and_then(|d| d.sync_all()).map_err(io_err(dir))?;
    remove_stale(dir, &manifest);
    Ok(manifest)
}

/// Removes tensor files of earlier checkpoints and what an interrupted save left (`*.tmp`).
fn remove_stale(dir: &Path, keep: &Manifest) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = name == keep.model_file || keep.replay.as_ref().is_some_and(|r| r.file == name);
        let tensor_file = (name.starts_with("model-") || name.starts_with("replay-")) && name.ends_with(".safetensors");
        if (tensor_file && !ours) || name.ends_with(crate::run::TMP_SUFFIX) {
            crate::run::remove_leftover(&e.path());
        }
    }
}

/// Reads and checks `dir/manifest.json` (schema version and kind).
pub fn read_manifest(dir: &Path) -> Result<Manifest, CheckpointError> {
    let path = dir.join(MANIFEST);
    let text = fs::read(&path).map_err(io_err(&path))?;
    let read = || {
        let mut value: serde_json::Value =
            serde_json::from_slice(&text).map_err(|e| CheckpointError::BadManifest(e.to_string()))?;
        // The version first, so a future manifest gives a version error rather than a field error.
        let found = value.get("schema_version").and_then(|v| v.as_u64()).unwrap_or(0) as u32;
        if found != SCHEMA_VERSION {
            return Err(CheckpointError::Version { found, expected: SCHEMA_VERSION });
        }
        crate::run::unseal_json(&mut value).map_err(CheckpointError::BadManifest)?;
        let m: Manifest = serde_json::from_value(value).map_err(|e| CheckpointError::BadManifest(e.to_string()))?;
        if m.kind != KIND {
            return Err(CheckpointError::Mismatch { what: "kind", expected: KIND.into(), found: m.kind });
        }
        // The id names the tensor files the run id binds; one without it is not this run's.
        if let Some(run) = &m.run_id
            && !m.id.starts_with(&format!("{run}-"))
        {
            return Err(CheckpointError::BadManifest(format!("id {} is not one of run {run}'s", m.id)));
        }
        Ok(m)
    };
    read().map_err(within(&path))
}

/// Reads a tensor file and checks it belongs to checkpoint `id`.
fn read_tensors(dir: &Path, file: &str, id: &str) -> Result<BTreeMap<String, Tensor>, CheckpointError> {
    let (tensors, meta) = read_tensor_file(&dir.join(file))?;
    let found = meta.get("checkpoint").cloned().unwrap_or_default();
    if found != id {
        return Err(within(&dir.join(file))(CheckpointError::Inconsistent {
            file: file.into(),
            expected: id.into(),
            found,
        }));
    }
    Ok(tensors)
}

/// Loads the checkpoint described by `manifest` into `sac` (built with the manifest's config and
/// dimensions), restoring weights, targets, Adam state, counters and the RNG. Returns the replay
/// buffer when one was saved.
pub fn restore<N: Network>(
    dir: &Path,
    manifest: &Manifest,
    sac: &mut Sac<N>,
) -> Result<Option<ReplayBuffer>, CheckpointError> {
    restore_with(dir, manifest, sac, Vec::new())
}

/// [`restore`] for a checkpoint with a job's own tensors: each of `job_tensors` (name, shape, where
/// it goes) must be in the model file; nothing is written anywhere unless everything checks.
pub fn restore_with<N: Network>(
    dir: &Path,
    manifest: &Manifest,
    sac: &mut Sac<N>,
    job_tensors: Vec<(String, Vec<usize>, &mut [f32])>,
) -> Result<Option<ReplayBuffer>, CheckpointError> {
    let dims = CheckpointError::unless_same::<usize>;
    let manifest_path = dir.join(MANIFEST);
    dims("observation dimension", sac.obs_dim(), manifest.obs_dim).map_err(within(&manifest_path))?;
    dims("action dimension", sac.action_dim(), manifest.action_dim).map_err(within(&manifest_path))?;
    let mut tensors = read_tensors(dir, &manifest.model_file, &manifest.id)?;
    // Check everything before writing anything, so a failed load leaves the agent untouched.
    let mut expected: Vec<(String, Vec<usize>)> = sac.state_tensors().into_iter().map(|(n, s, _)| (n, s)).collect();
    expected.extend(job_tensors.iter().map(|(n, s, _)| (n.clone(), s.clone())));
    check_tensors(&tensors, &expected).map_err(within(&dir.join(&manifest.model_file)))?;
    let rng = manifest.rng.restore(&manifest_path)?;
    let replay = match &manifest.replay {
        Some(r) => Some(restore_replay(dir, r, &manifest.id).map_err(within(&dir.join(&r.file)))?),
        None => None,
    };
    for (name, _, dst) in sac.state_tensors_mut().into_iter().chain(job_tensors) {
        dst.copy_from_slice(&tensors.remove(&name).expect("checked above").data);
    }
    sac.rng = rng;
    sac.set_adam_steps(manifest.adam_steps);
    sac.set_updates(manifest.updates);
    Ok(replay)
}

/// Every expected tensor present with its shape, and no other: the one check of a loaded tensor file
/// against the networks it is for (checkpoints and motor primitive modules).
pub(crate) fn check_tensors(
    tensors: &BTreeMap<String, Tensor>,
    expected: &[(String, Vec<usize>)],
) -> Result<(), CheckpointError> {
    for (name, shape) in expected {
        let t = tensors.get(name).ok_or_else(|| CheckpointError::MissingTensor(name.clone()))?;
        if &t.shape != shape {
            return Err(CheckpointError::Shape { name: name.clone(), expected: shape.clone(), found: t.shape.clone() });
        }
    }
    if let Some(extra) = tensors.keys().find(|k| !expected.iter().any(|(n, _)| n == *k)) {
        return Err(CheckpointError::UnexpectedTensor(extra.clone()));
    }
    Ok(())
}

fn restore_replay(dir: &Path, r: &ReplayManifest, id: &str) -> Result<ReplayBuffer, CheckpointError> {
    let mut tensors = read_tensors(dir, &r.file, id)?;
    let widths = [r.obs_dim, r.action_dim, 1, r.obs_dim, 1, r.extra_dim];
    let names = ["obs", "action", "reward", "next_obs", "terminated", "extra"];
    let mut cols: [Vec<f32>; 6] = Default::default();
    for ((col, name), width) in cols.iter_mut().zip(names).zip(widths) {
        let key = format!("replay.{name}");
        let t = tensors.remove(&key).ok_or_else(|| CheckpointError::MissingTensor(key.clone()))?;
        if t.shape != [r.len, width] {
            return Err(CheckpointError::Shape { name: key, expected: vec![r.len, width], found: t.shape });
        }
        *col = t.data;
    }
    if let Some(extra) = tensors.keys().next() {
        return Err(CheckpointError::UnexpectedTensor(extra.clone()));
    }
    Ok(ReplayBuffer::from_columns(r.capacity, (r.obs_dim, r.action_dim, r.extra_dim), r.cursor, cols)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::SacConfig;
    use crate::rl::replay::Transition;
    use crate::run::fault;

    const OBS: usize = 3;
    const ACT: usize = 2;

    fn agent(seed: u64) -> Sac {
        let config = SacConfig { hidden_width: 8, hidden_depth: 2, batch_size: 4, ..SacConfig::default() };
        Sac::new(OBS, ACT, config, seed).unwrap()
    }

    fn replay(n: usize) -> ReplayBuffer {
        let mut r = ReplayBuffer::new(16, OBS, ACT, 0).unwrap();
        for i in 0..n {
            let x = i as f32;
            let t = Transition { obs: &[x; OBS], action: &[x; ACT], reward: x, next_obs: &[x; OBS], terminated: false, extra: &[] };
            r.push(&t).unwrap();
        }
        r
    }

    /// What a checkpoint in `dir` restores: its episodes, the actor's bits and the replay's length.
    fn restored(dir: &Path) -> Result<(u64, Vec<u32>, usize), CheckpointError> {
        let manifest = read_manifest(dir)?;
        let mut sac = agent(99);
        let replay = restore(dir, &manifest, &mut sac)?;
        Ok((manifest.progress.episodes, sac.actor_params().iter().map(|v| v.to_bits()).collect(), replay.map_or(0, |r| r.len())))
    }

    #[test]
    fn a_save_killed_between_any_two_file_operations_leaves_the_old_checkpoint_or_the_new_one_whole() {
        let (old, new) = (agent(1), agent(2));
        let (old_replay, new_replay) = (replay(5), replay(9));
        let save_old = |dir: &Path| save(dir, &old, Some(&old_replay), Progress { env_steps: 50, episodes: 5 }, serde_json::json!({}));
        let save_new = |dir: &Path| save(dir, &new, Some(&new_replay), Progress { env_steps: 90, episodes: 9 }, serde_json::json!({}));
        let root = std::env::temp_dir().join(format!("cmsprl-unit-checkpoint-kill-{}", std::process::id()));
        let reference = |dir: &Path, save: &dyn Fn(&Path) -> Result<Manifest, CheckpointError>| {
            save(dir).unwrap();
            restored(dir).unwrap()
        };
        let (want_old, want_new) = (reference(&root.join("old"), &save_old), reference(&root.join("new"), &save_new));
        let mut kills = 0;
        for k in 0.. {
            let dir = root.join(k.to_string());
            save_old(&dir).unwrap();
            fault::kill_after(k);
            let result = save_new(&dir);
            let killed = fault::disarm();
            let found = restored(&dir).unwrap_or_else(|e| panic!("killed after {k} operations: {e}"));
            assert!(found == want_old || found == want_new, "killed after {k} operations: a mixed checkpoint");
            if !killed {
                result.unwrap();
                assert_eq!(found, want_new);
                break;
            }
            kills += 1;
            // The next save completes and leaves only the files its manifest names.
            let manifest = save_new(&dir).unwrap();
            let mut names: Vec<String> =
                fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
            names.sort();
            let mut want = vec![MANIFEST.to_string(), manifest.model_file.clone(), manifest.replay.unwrap().file];
            want.sort();
            assert_eq!(names, want, "killed after {k} operations, then saved again");
        }
        // Create, write, sync and rename of three files, and two old files' removal.
        assert!(kills >= 14, "only {kills} file operations in a save");
        fs::remove_dir_all(&root).unwrap();
    }
}
