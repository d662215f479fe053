//! A run folder (`runs/<name>/`) and the rules every job keeps with it:
//! - one process at a time: the folder is locked (`run.lock`, an OS file lock released when the
//!   process ends, however it ends) while a [`RunFolder`] owns it;
//! - nothing trained is lost to a repeated command: a folder holding a checkpoint is continued only
//!   with `resume`, and `resume` needs a checkpoint to continue (a checkpoint folder without its
//!   manifest, a first save cut short, is moved aside for a fresh start, not deleted);
//! - a run is one thing: `run.json` records the run's identity (robot, task, method, seed, every
//!   hyperparameter) under a seal (its CRC-32), and a resume that gives another value for any of its
//!   fields is refused, naming it. A checkpoint without a readable `run.json` beside it is refused,
//!   never given a fresh identity; a record without one of the identity's own fields (`kind`,
//!   `robot`, `seed`, a module's digest …) is refused; a config field an older version did not record
//!   compares as that field's default. A `run.json` from before records were sealed is checked
//!   field by field and sealed on resume, with a message;
//! - a checkpoint is this run's: a run id drawn at the run's start (from the clock and the process,
//!   never from the run's RNG streams, so no number of the run depends on it) is recorded in
//!   `run.json`, in every checkpoint manifest (with the run's whole identity) and in the name and
//!   header of every checkpoint tensor file. A resume compares the flags with `run.json` and with the
//!   checkpoint's identity, and the checkpoint's run id with `run.json`'s, refusing any difference
//!   by name: another run's checkpoint copied in is never continued under this run's name. A
//!   checkpoint or record from before run ids is adopted with a message;
//! - a run says which builds made it: `run.json` lists, in order, every build ([`super::BUILD`])
//!   that ran it, and a resume by another build is allowed but said (docs/results.md "Which build
//!   made a record"). A resume rewrites `run.json` only once its job is built from the checkpoint
//!   ([`RunFolder::record_resume`]), so a resume that fails to load lists no build that never ran;
//! - `config.json` is the run's first resolved configuration; a resume keeps it.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::Serialize;
use serde_json::{Map, Value};

use super::{RunError, write_atomic};

/// The sub-folder of a run's checkpoint.
pub const CHECKPOINT_DIR: &str = "checkpoint";
/// The file whose presence makes a checkpoint complete (written last).
pub const CHECKPOINT_MANIFEST: &str = "manifest.json";

/// The key of the run id in `run.json` and in a checkpoint manifest.
pub const RUN_ID_KEY: &str = "run_id";
/// The key of the builds that ran the run, in order, in `run.json` ([`super::BUILD`]; not part of
/// its identity: a resume by another build is allowed, and said).
pub const BUILDS_KEY: &str = "builds";
/// What a record from before records named their build lists for the builds that ran it so far.
pub const UNRECORDED_BUILD: &str = "unrecorded";
/// The builds a run record (`run.json`, unsealed) lists under [`BUILDS_KEY`], in order; `None` for
/// a record from before records named their build.
pub fn recorded_builds(record: &Map<String, Value>) -> Option<Vec<String>> {
    match record.get(BUILDS_KEY) {
        Some(Value::Array(builds)) => Some(builds.iter().filter_map(Value::as_str).map(str::to_string).collect()),
        _ => None,
    }
}

/// The key of the run's identity (its `run.json` record, without the seal) in a checkpoint manifest.
pub const RUN_IDENTITY_KEY: &str = "run";

/// A fresh run id: 16 hex digits from the wall clock, the process id and a counter in this process
/// (two claims in one nanosecond differ). Drawn from none of the run's RNG streams, so a run's
/// numbers are the same whatever its id.
fn new_run_id() -> String {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let count = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let z = super::mix(super::mix(nanos) ^ (u64::from(std::process::id()) << 32) ^ count);
    format!("{z:016x}")
}

/// What a checkpoint (or module) written inside a run folder records of the run that wrote it: the
/// run id and the run's identity as `run.json` holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct RunStamp {
    pub run_id: String,
    pub identity: Map<String, Value>,
}

impl RunStamp {
    /// The stamp of the run whose folder holds `checkpoint_dir` (`<run>/checkpoint`), read from its
    /// `run.json` (which the run's claim wrote before any save). `Ok(None)` for a checkpoint folder
    /// outside a run folder (library use), which is then bound to no run.
    pub fn beside(checkpoint_dir: &Path) -> Result<Option<RunStamp>, RunError> {
        let Some(run) = checkpoint_dir.parent().filter(|_| checkpoint_dir.file_name() == Some(CHECKPOINT_DIR.as_ref()))
        else {
            return Ok(None);
        };
        Self::of_folder(run)
    }

    /// The stamp of the run folder `run`; `Ok(None)` when it has no `run.json` or the record no run id.
    pub fn of_folder(run: &Path) -> Result<Option<RunStamp>, RunError> {
        let Some((mut identity, _)) = read_record(run)? else { return Ok(None) };
        Ok(match identity.remove(RUN_ID_KEY) {
            Some(Value::String(run_id)) => Some(RunStamp { run_id, identity }),
            _ => None,
        })
    }
}

/// What a checkpoint manifest says of the run that wrote it: (run id, identity), each absent in a
/// checkpoint from before they were recorded. A manifest that cannot be read or whose seal fails is
/// left to the checkpoint's loader, which refuses it with its own error.
fn checkpoint_stamp(checkpoint: &Path) -> (Option<String>, Option<Map<String, Value>>) {
    let Ok(text) = fs::read(checkpoint.join(CHECKPOINT_MANIFEST)) else { return (None, None) };
    let Ok(mut value) = serde_json::from_slice::<Value>(&text) else { return (None, None) };
    if super::unseal_json_if_sealed(&mut value).is_err() {
        return (None, None);
    }
    let run_id = value.get(RUN_ID_KEY).and_then(Value::as_str).map(str::to_string);
    let identity = value.get(RUN_IDENTITY_KEY).and_then(Value::as_object).cloned();
    (run_id, identity)
}

/// The folder every run folder and grid folder is in, relative to where the command runs.
pub const RUNS_DIR: &str = "runs";

/// A robot or task as part of a default run name: a built-in name as it is, a file by its stem
/// (`cheetah` for `path/to/cheetah.toml`), so the name stays one folder name.
pub fn name_part(robot_or_task: &str) -> String {
    Path::new(robot_or_task).file_stem().map_or(robot_or_task.to_string(), |s| s.to_string_lossy().into_owned())
}

/// Whether `name` is one plain folder name (no separator, `.`, `..` or root): what a run or grid
/// name under `runs/` must be.
pub fn is_run_name(name: &str) -> bool {
    let mut parts = Path::new(name).components();
    matches!((parts.next(), parts.next()), (Some(std::path::Component::Normal(_)), None)) && !name.contains('\\')
}

/// Which job a run folder holds (`run.json`'s `kind`), so a reader (a chart, `eval`) need not guess.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunKind {
    /// Skill pre-training (`skills::pretrain`).
    Pretrain,
    /// SAC on the basic environment's dense reward.
    TrainSac,
    /// Task training: the high-level controller or the SAC baseline on a task.
    Task,
}

impl RunKind {
    /// The kind `run.json` in `run` records, if it records one.
    pub fn of_folder(run: &Path) -> Option<RunKind> {
        let text = fs::read_to_string(run.join("run.json")).ok()?;
        let record: Map<String, Value> = serde_json::from_str(&text).ok()?;
        serde_json::from_value(record.get("kind")?.clone()).ok()
    }
}

/// What makes a run the run it is: the fields a resume must match, and what else `run.json` keeps.
#[derive(Clone, Debug, PartialEq)]
pub struct RunIdentity {
    /// Fields a resume must give the same value for (paths compare as the files they name).
    pub fixed: Map<String, Value>,
    /// Recorded too, but a resume may change them (a budget, a preset).
    pub free: Map<String, Value>,
    /// For config fields: the value a record that lacks the field stands for (the config's default,
    /// which is how the version that started the run behaved before the field existed). Every other
    /// fixed field must be in the record.
    pub unrecorded: Map<String, Value>,
}

/// The run record (`run.json`) in `folder`, its seal checked and removed; `Ok(None)` when there is
/// none. `Ok(Some((record, false)))` for a record from before records were sealed.
pub fn read_record(folder: &Path) -> Result<Option<(Map<String, Value>, bool)>, RunError> {
    let path = folder.join("run.json");
    let text = match fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(RunError::io(&path)(e)),
    };
    let bad = |why: String| RunError::Folder { path: path.clone(), why };
    let mut value: Value = serde_json::from_str(&text).map_err(|e| bad(format!("not a run record: {e}")))?;
    let sealed = super::unseal_json_if_sealed(&mut value).map_err(|e| bad(format!("not a run record: {e}")))?;
    match value {
        Value::Object(map) => Ok(Some((map, sealed))),
        _ => Err(bad("not a run record: not a JSON object".into())),
    }
}

impl RunIdentity {
    /// The identity of a run of `kind`, to which the fields are added.
    pub fn of(kind: RunKind) -> Self {
        Self { fixed: Map::new(), free: Map::new(), unrecorded: Map::new() }.fixed("kind", kind)
    }

    /// Adds a field a resume must match.
    pub fn fixed(mut self, field: &str, value: impl Serialize) -> Self {
        self.fixed.insert(field.into(), serde_json::to_value(value).expect("identity values serialise"));
        self
    }
    /// Adds every field of `config` (nested tables as `a.b`, the run-settings block's fields under
    /// their own names: `settings::identity_name`) as a field a resume must match, except the fields
    /// named in `except` (config paths such as `total_steps` or `run.threads`; a table leaves out
    /// everything under it). A field added to the config after a run started is missing from its
    /// record; the run behaved as the field's default, so the record matches only a config that keeps
    /// the default (`unrecorded`).
    pub fn fixed_fields<C: Serialize + Default>(mut self, config: &C, except: &[&str]) -> Self {
        fn flatten(prefix: &str, v: Value, out: &mut Map<String, Value>) {
            match v {
                Value::Object(m) => {
                    for (k, v) in m {
                        let path = if prefix.is_empty() { k } else { format!("{prefix}.{k}") };
                        flatten(super::settings::identity_name(&path), v, out);
                    }
                }
                other => {
                    out.insert(prefix.to_string(), other);
                }
            }
        }
        let left_out: Vec<&str> = except.iter().map(|p| super::settings::identity_name(p)).collect();
        let kept = |name: &str| {
            !left_out.iter().any(|e| name == *e || name.strip_prefix(e).is_some_and(|rest| rest.starts_with('.')))
        };
        let (fields @ Value::Object(_), defaults @ Value::Object(_)) = (
            serde_json::to_value(config).expect("configs serialise"),
            serde_json::to_value(C::default()).expect("configs serialise"),
        ) else {
            return self.fixed("config", config);
        };
        let (mut given, mut unrecorded) = (Map::new(), Map::new());
        flatten("", fields, &mut given);
        flatten("", defaults, &mut unrecorded);
        // A record from before the arithmetic was recorded ran f32, as such a config reads
        // (`Precision::default`), not this machine's default for a new run (bf16 where it has tiles).
        for (field, value) in unrecorded.iter_mut() {
            if field == "precision" || field.ends_with(".precision") {
                *value = serde_json::to_value(crate::nn::Precision::default()).expect("precision serialises");
            }
        }
        self.fixed.extend(given.into_iter().filter(|(k, _)| kept(k)));
        self.unrecorded.extend(unrecorded.into_iter().filter(|(k, _)| kept(k)));
        self
    }
    /// The first field the run record in `folder` holds with another value than this identity, as
    /// (field, recorded, given); `None` when it agrees or there is no record. A record that cannot be
    /// read, or whose seal does not hold, differs in `run.json` itself.
    pub fn differs_from_record(&self, folder: &Path) -> Option<(String, String, String)> {
        match read_record(folder) {
            Ok(Some((saved, _))) => self.differs_from(&saved),
            Ok(None) => None,
            Err(e) => Some(("run.json".into(), e.to_string(), "a readable, sealed record".into())),
        }
    }

    /// The first field the record `saved` (a `run.json`, or the identity a checkpoint recorded)
    /// holds with another value than this identity, as (field, recorded, given).
    pub fn differs_from(&self, saved: &Map<String, Value>) -> Option<(String, String, String)> {
        self.fixed.iter().find_map(|(field, given)| match (saved.get(field), self.unrecorded.get(field)) {
            (Some(was), _) => (!same(was, given)).then(|| (field.clone(), show(was), show(given))),
            // The record has the table this field sits in, or holds a value where it sits: the field
            // is not new but another choice (an enum's other variant, `null` for a `Some`).
            (None, _) if another_shape(&saved, field) => {
                Some((field.clone(), "another variant or none".into(), show(given)))
            }
            (None, Some(default)) => (!same(default, given))
                .then(|| (field.clone(), format!("unrecorded (so {})", show(default)), show(given))),
            // One of the identity's own fields (not a config's): a record without it was changed.
            (None, None) => Some((field.clone(), "absent".into(), show(given))),
        })
    }

    /// Adds a field a resume must match that records made before it existed lack (a robot's or a
    /// task's content digest): such a record matches, and is checked against it from its next
    /// resume on, since the claim writes the field then.
    pub fn fixed_since(self, field: &str, value: impl Serialize) -> Self {
        let value = serde_json::to_value(value).expect("identity values serialise");
        self.fixed_since_as(field, value.clone(), value)
    }

    /// As [`Self::fixed_since`], for a field whose value before it was recorded is known (a
    /// built-in task file as it read then): a record without the field stands for `before`, so it
    /// matches only an identity that gives `before`.
    pub fn fixed_since_as(mut self, field: &str, value: impl Serialize, before: impl Serialize) -> Self {
        let before = serde_json::to_value(before).expect("identity values serialise");
        self.unrecorded.insert(field.into(), before);
        self.fixed.insert(field.into(), serde_json::to_value(value).expect("identity values serialise"));
        self
    }

    /// Adds a field a resume may change.
    pub fn free(mut self, field: &str, value: impl Serialize) -> Self {
        self.free.insert(field.into(), serde_json::to_value(value).expect("identity values serialise"));
        self
    }
    fn record(&self) -> Value {
        let mut all = self.fixed.clone();
        all.extend(self.free.clone());
        Value::Object(all)
    }
}

/// A run folder this process owns.
#[derive(Debug)]
pub struct RunFolder {
    path: PathBuf,
    resuming: bool,
    /// Drawn when the run started, kept by every resume ([`RUN_ID_KEY`]).
    run_id: String,
    /// A resume's `run.json` (sealed text) and what it says of the builds, written by
    /// [`Self::record_resume`] once the job is built from the checkpoint.
    pending_record: Mutex<Option<(Vec<u8>, Option<String>)>>,
    /// Held for the folder's lifetime: the OS releases the lock when the file closes.
    _lock: File,
}

impl RunFolder {
    /// Claims `path` for the run `identity` (a `what`, e.g. "trained run", in messages): locks it,
    /// refuses a fresh start over a checkpoint and a resume without one, checks a resume against
    /// `run.json`, and writes `run.json` (a resume's once its job is built: [`Self::record_resume`]).
    /// The folder is created only when the claim succeeds.
    pub fn claim(path: &Path, identity: &RunIdentity, resume: bool, what: &str) -> Result<Self, RunError> {
        // The lock first, so that no other process changes the folder between the checks and the
        // start; a folder this claim created is removed again when the claim is refused.
        let created = !path.exists();
        if let Some(link) = path.ancestors().find(|a| a.is_symlink() && !a.exists()) {
            let target = fs::read_link(link).map(|t| t.display().to_string()).unwrap_or_default();
            let why = format!("{} is a symbolic link to {target:?}, which does not exist", link.display());
            return Err(RunError::Folder { path: path.to_path_buf(), why });
        }
        fs::create_dir_all(path).map_err(RunError::io(path))?;
        let lock_path = path.join("run.lock");
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(RunError::io(&lock_path))?;
        let refused = |e: RunError| {
            if created {
                let _ = fs::remove_dir_all(path);
            }
            e
        };
        match lock.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let why = "another process is running this run (run.lock is held)".into();
                return Err(RunError::Folder { path: path.to_path_buf(), why });
            }
            Err(TryLockError::Error(e)) => return Err(refused(RunError::io(&lock_path)(e))),
        }
        let run_id = Self::check(path, identity, resume, what).map_err(refused)?.unwrap_or_else(new_run_id);
        let record_path = path.join("run.json");
        let (builds, message) =
            if resume { Self::builds_with_this_one(path)? } else { (vec![super::BUILD.to_string()], None) };
        let mut record = identity.record();
        let fields = record.as_object_mut().expect("a record is an object");
        fields.insert(RUN_ID_KEY.into(), run_id.clone().into());
        fields.insert(BUILDS_KEY.into(), builds.into());
        let text = super::seal_json(record);
        let pending = if resume {
            Some((text, message))
        } else {
            write_atomic(&record_path, |w| std::io::Write::write_all(w, &text))?;
            None
        };
        let resuming = resume;
        Ok(Self { path: path.to_path_buf(), resuming, run_id, pending_record: Mutex::new(pending), _lock: lock })
    }

    /// Writes a resume's `run.json` (its free fields as this claim gave them, this build added to
    /// its builds, with a message when it is another than the last): called once the job is built
    /// from the checkpoint, so a resume that failed to load it leaves the record as it was. Does
    /// nothing for a fresh run, whose claim wrote it, or a second time.
    pub fn record_resume(&self) -> Result<(), RunError> {
        let pending = self.pending_record.lock().map(|mut p| p.take()).unwrap_or(None);
        if let Some((text, message)) = pending {
            if let Some(message) = message {
                eprintln!("{message}");
            }
            let record_path = self.path.join("run.json");
            write_atomic(&record_path, |w| std::io::Write::write_all(w, &text))?;
        }
        Ok(())
    }

    /// The builds that ran the run in `path` so far (its `run.json`, read by the claim's checks),
    /// this one added when it is not the last: a run resumed by another build continues under that
    /// build's arithmetic, so its numbers reproduce under neither build alone, and the message (the
    /// second value) says so.
    fn builds_with_this_one(path: &Path) -> Result<(Vec<String>, Option<String>), RunError> {
        let record = read_record(path)?.map(|(record, _)| record).unwrap_or_default();
        let mut builds = recorded_builds(&record).unwrap_or_else(|| vec![UNRECORDED_BUILD.to_string()]);
        let last = builds.last().cloned().unwrap_or_else(|| UNRECORDED_BUILD.to_string());
        let mut message = None;
        if last != super::BUILD {
            let before = if last == UNRECORDED_BUILD {
                "a build from before run records named theirs".to_string()
            } else {
                format!("build {last}")
            };
            message = Some(format!(
                "{}: resumed by build {}, and {before} ran it until now: the run continues with this build's \
                 arithmetic, so as a whole it reproduces under neither build alone ({BUILDS_KEY} in run.json lists both)",
                path.display(),
                super::BUILD
            ));
            builds.push(super::BUILD.to_string());
        }
        Ok((builds, message))
    }

    /// The claim's rules, under the lock. A `checkpoint/` without its manifest (a first save cut
    /// short, or a damaged folder) is moved aside to `checkpoint.incomplete-<n>/` for a fresh start,
    /// so nothing is deleted and nothing blocks the run. Returns the run id a resume keeps (`None`:
    /// draw one, for a fresh run or a record from before run ids).
    fn check(path: &Path, identity: &RunIdentity, resume: bool, what: &str) -> Result<Option<String>, RunError> {
        let folder_err = |why: String| RunError::Folder { path: path.to_path_buf(), why };
        let checkpoint = path.join(CHECKPOINT_DIR);
        let has_checkpoint = checkpoint.join(CHECKPOINT_MANIFEST).exists();
        if has_checkpoint && !resume {
            return Err(folder_err(format!(
                "already holds a {what}; pass --resume to continue it or --name to start another"
            )));
        }
        if resume && !has_checkpoint {
            return Err(folder_err(format!(
                "--resume: there is no checkpoint here ({} is missing); drop --resume to start afresh",
                checkpoint.join(CHECKPOINT_MANIFEST).display()
            )));
        }
        if !resume && checkpoint.exists() {
            let aside = (0..).map(|n| path.join(format!("{CHECKPOINT_DIR}.incomplete-{n}"))).find(|p| !p.exists());
            let aside = aside.expect("some name is free");
            fs::rename(&checkpoint, &aside).map_err(RunError::io(&checkpoint))?;
        }
        let record_path = path.join("run.json");
        let mut run_id = None;
        if resume {
            // A checkpoint is continued as the run its record says, never as a fresh identity.
            let Some((record, sealed)) = read_record(path)? else {
                return Err(RunError::Folder {
                    path: record_path,
                    why: "is missing beside the checkpoint, so nothing says which run it is: restore it, or move the \
                          folder aside and start the run again"
                        .into(),
                });
            };
            if let Some((field, saved, given)) = identity.differs_from_record(path) {
                return Err(RunError::Identity { path: record_path, field, saved, given });
            }
            // The checkpoint is the run's too: written under the same identity, by the same run.
            let manifest_path = checkpoint.join(CHECKPOINT_MANIFEST);
            let (checkpoint_id, checkpoint_identity) = checkpoint_stamp(&checkpoint);
            if let Some(saved) = &checkpoint_identity
                && let Some((field, saved, given)) = identity.differs_from(saved)
            {
                return Err(RunError::Identity { path: manifest_path, field, saved, given });
            }
            let recorded_id = record.get(RUN_ID_KEY).and_then(Value::as_str).map(str::to_string);
            match (&recorded_id, &checkpoint_id) {
                (Some(ours), Some(theirs)) if ours != theirs => {
                    return Err(RunError::Folder {
                        path: manifest_path,
                        why: format!(
                            "was written by run {theirs}, and {} is run {ours}'s: another run's checkpoint is not \
                             continued under this run's name (restore this run's checkpoint, or start a new run)",
                            record_path.display()
                        ),
                    });
                }
                (None, Some(theirs)) => {
                    return Err(RunError::Folder {
                        path: record_path,
                        why: format!(
                            "records no {RUN_ID_KEY}, while the checkpoint beside it was written by run {theirs}: \
                             the record was changed or belongs to another run"
                        ),
                    });
                }
                (Some(_), None) => eprintln!(
                    "{}: written before checkpoints recorded their run; adopted as this run's (its next save \
                     records it)",
                    manifest_path.display()
                ),
                (None, None) => eprintln!(
                    "{}: written before runs had ids; this run is given one now, and its checkpoints record it",
                    record_path.display()
                ),
                (Some(_), Some(_)) => {}
            }
            run_id = recorded_id;
            if !sealed {
                eprintln!(
                    "{}: written before run records were sealed; its fields match this run, and it is sealed now",
                    record_path.display()
                );
            }
        }
        Ok(run_id)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The run's id, drawn when it started ([`RUN_ID_KEY`]).
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// Whether this claim continues a checkpoint.
    pub fn resuming(&self) -> bool {
        self.resuming
    }

    pub fn checkpoint_dir(&self) -> PathBuf {
        self.path.join(CHECKPOINT_DIR)
    }

    /// Writes `config.json` (atomically, sealed) for a fresh run; a resumed run keeps its first one,
    /// refusing one whose seal no longer holds (edited since) and sealing one from before config
    /// records were sealed, with a message.
    pub fn write_config(&self, config: &impl Serialize) -> Result<(), RunError> {
        let path = self.path.join("config.json");
        if self.resuming && path.exists() {
            let bad = |why: String| RunError::Folder { path: path.clone(), why };
            let text = std::fs::read(&path).map_err(RunError::io(&path))?;
            let mut kept: serde_json::Value =
                serde_json::from_slice(&text).map_err(|e| bad(format!("not a run's config: {e}")))?;
            // A run started by a build that names itself in run.json sealed its config.json when it
            // began (seals came first), so one without a seal there had it deleted, not never had it.
            let started_sealed = read_record(&self.path)?
                .and_then(|(record, _)| recorded_builds(&record))
                .and_then(|builds| builds.first().cloned())
                .is_some_and(|first| first != UNRECORDED_BUILD);
            return match super::unseal_json_if_sealed(&mut kept) {
                Ok(true) => Ok(()),
                Ok(false) if started_sealed => {
                    let why = "has no checksum, though this run wrote it with one: edited since, its seal removed";
                    Err(bad(why.into()))
                }
                Ok(false) => {
                    eprintln!("{}: sealed (written before config records carried a checksum)", path.display());
                    let text = super::seal_json(kept);
                    write_atomic(&path, |w| std::io::Write::write_all(w, &text))
                }
                Err(why) => Err(bad(format!("not the config this run wrote: {why}"))),
            };
        }
        let text = super::seal_json(serde_json::to_value(config).expect("config serialises"));
        write_atomic(&path, |w| std::io::Write::write_all(w, &text))
    }

    /// This run's `metrics.csv` for rows of type `R`, continued when resuming.
    pub fn metrics<R: Serialize + Default>(&self) -> Result<super::MetricsFile<R>, RunError> {
        let path = self.path.join("metrics.csv");
        super::MetricsFile::open(&path, self.resuming)
    }
}

/// Equal values, or two strings naming the same file.
/// Whether the record `saved` (flattened `a.b.c` keys) lacks `field` because it recorded another shape
/// there rather than an older config: some ancestor `a.b` is itself a recorded value (`null`, a
/// string), or the record has keys beside that ancestor but none under it (`a.x.*`, not `a.b.*`).
fn another_shape(saved: &Map<String, Value>, field: &str) -> bool {
    let parts: Vec<&str> = field.split('.').collect();
    let has_under = |prefix: &str| saved.keys().any(|k| k.starts_with(&format!("{prefix}.")));
    for depth in 1..parts.len() {
        let ancestor = parts[..depth].join(".");
        if saved.contains_key(&ancestor) {
            return true;
        }
        if has_under(&ancestor) && !has_under(&parts[..depth + 1].join(".")) && depth + 1 < parts.len() {
            return true;
        }
    }
    false
}

fn same(a: &Value, b: &Value) -> bool {
    if a == b {
        return true;
    }
    match (a, b) {
        (Value::String(x), Value::String(y)) => {
            let (x, y) = (Path::new(x).canonicalize(), Path::new(y).canonicalize());
            matches!((x, y), (Ok(x), Ok(y)) if x == y)
        }
        _ => false,
    }
}

fn show(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "unset".into(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("cmsprl-folder-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    fn fake_checkpoint(dir: &Path) {
        fs::create_dir_all(dir.join(CHECKPOINT_DIR)).unwrap();
        fs::write(dir.join(CHECKPOINT_DIR).join(CHECKPOINT_MANIFEST), "{}").unwrap();
    }

    #[test]
    fn a_run_folder_is_locked_and_claimed_by_one_run() {
        let dir = scratch("claim");
        let id = RunIdentity::of(RunKind::Task).fixed("robot", "cheetah").fixed("seed", 0).free("episodes", 10);
        // Resume needs a checkpoint; the refused claim leaves no folder behind.
        let err = RunFolder::claim(&dir, &id, true, "trained run").unwrap_err().to_string();
        assert!(err.contains("no checkpoint"), "{err}");
        assert!(!dir.exists());
        let first = RunFolder::claim(&dir, &id, false, "trained run").unwrap();
        assert!(!first.resuming());
        first.write_config(&serde_json::json!({"lr": 1})).unwrap();
        // A second owner is refused while the first holds the folder.
        let err = RunFolder::claim(&dir, &id, false, "trained run").unwrap_err().to_string();
        assert!(err.contains("another process"), "{err}");
        drop(first);
        fake_checkpoint(&dir);
        let err = RunFolder::claim(&dir, &id, false, "trained run").unwrap_err().to_string();
        assert!(err.contains("already holds a trained run") && err.contains("--resume"), "{err}");
        let other = RunIdentity::of(RunKind::Task).fixed("robot", "walker").fixed("seed", 0).free("episodes", 10);
        let err = RunFolder::claim(&dir, &other, true, "trained run").unwrap_err().to_string();
        assert!(err.contains("run.json: robot is cheetah, not walker"), "{err}");
        // A checkpoint folder without its manifest (a first save cut short) is moved aside.
        let other_dir = scratch("incomplete");
        fs::create_dir_all(other_dir.join(CHECKPOINT_DIR)).unwrap();
        fs::write(other_dir.join(CHECKPOINT_DIR).join("model-e1.safetensors"), "half").unwrap();
        let fresh = RunFolder::claim(&other_dir, &id, false, "trained run").unwrap();
        assert!(!fresh.resuming() && !other_dir.join(CHECKPOINT_DIR).exists());
        assert!(other_dir.join("checkpoint.incomplete-0/model-e1.safetensors").exists());
        drop(fresh);
        fs::remove_dir_all(&other_dir).unwrap();
        // The free field may change; config.json keeps the first run's.
        let longer = RunIdentity::of(RunKind::Task).fixed("robot", "cheetah").fixed("seed", 0).free("episodes", 20);
        let resumed = RunFolder::claim(&dir, &longer, true, "trained run").unwrap();
        assert!(resumed.resuming());
        resumed.write_config(&serde_json::json!({"lr": 2})).unwrap();
        let kept =
            || -> serde_json::Value { serde_json::from_slice(&fs::read(dir.join("config.json")).unwrap()).unwrap() };
        assert_eq!(kept()["lr"], 1);
        // It is sealed: edited, the resume is refused naming it; so is one whose seal was deleted
        // with the edit, since this run wrote it sealed (its record names the build that began it).
        let mut edited = kept();
        edited["lr"] = 3.into();
        fs::write(dir.join("config.json"), serde_json::to_vec(&edited).unwrap()).unwrap();
        let err = resumed.write_config(&serde_json::json!({"lr": 2})).unwrap_err().to_string();
        assert!(err.contains("config.json") && err.contains("checksum"), "{err}");
        fs::write(dir.join("config.json"), "{\"lr\": 3}").unwrap();
        let err = resumed.write_config(&serde_json::json!({"lr": 2})).unwrap_err().to_string();
        assert!(err.contains("config.json") && err.contains("its seal removed"), "{err}");
        // Unsealed in a run from before records named their build (an older run's): it is sealed.
        let (mut record, _) = read_record(&dir).unwrap().unwrap();
        record.insert(BUILDS_KEY.into(), serde_json::json!([UNRECORDED_BUILD, super::super::BUILD]));
        fs::write(dir.join("run.json"), super::super::seal_json(Value::Object(record))).unwrap();
        fs::write(dir.join("config.json"), "{\"lr\": 1}").unwrap();
        resumed.write_config(&serde_json::json!({"lr": 2})).unwrap();
        let mut sealed = kept();
        assert_eq!(super::super::unseal_json_if_sealed(&mut sealed), Ok(true));
        assert_eq!(sealed, serde_json::json!({"lr": 1}));
        drop(resumed);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_record_lists_every_build_that_ran_it_in_order() {
        let dir = scratch("builds");
        let id = RunIdentity::of(RunKind::Task).fixed("robot", "cheetah").fixed("seed", 0);
        let builds = || -> Value { read_record(&dir).unwrap().unwrap().0[BUILDS_KEY].clone() };
        drop(RunFolder::claim(&dir, &id, false, "trained run").unwrap());
        assert_eq!(builds(), serde_json::json!([crate::run::BUILD]));
        fake_checkpoint(&dir);
        // Resumed by the same build: listed once.
        let resumed = || RunFolder::claim(&dir, &id, true, "trained run").unwrap().record_resume().unwrap();
        resumed();
        assert_eq!(builds(), serde_json::json!([crate::run::BUILD]));
        // Started by another build (its record rewritten as that build would have, sealed): both, in order.
        let rewrite = |builds: Option<Value>| {
            let (mut record, _) = read_record(&dir).unwrap().unwrap();
            match builds {
                Some(b) => record.insert(BUILDS_KEY.into(), b),
                None => record.remove(BUILDS_KEY),
            };
            fs::write(dir.join("run.json"), crate::run::seal_json(Value::Object(record))).unwrap();
        };
        rewrite(Some(serde_json::json!(["0.1.0+release.0123456789abcdef"])));
        // A resume whose job was never built from the checkpoint (it failed to load) adds nothing.
        drop(RunFolder::claim(&dir, &id, true, "trained run").unwrap());
        assert_eq!(builds(), serde_json::json!(["0.1.0+release.0123456789abcdef"]));
        resumed();
        assert_eq!(builds(), serde_json::json!(["0.1.0+release.0123456789abcdef", crate::run::BUILD]));
        // A record from before builds were recorded: the earlier part's build is unknown, and says so.
        rewrite(None);
        resumed();
        assert_eq!(builds(), serde_json::json!([UNRECORDED_BUILD, crate::run::BUILD]));
        // The builds are no part of the identity: the checks above all resumed.
        assert!(id.differs_from_record(&dir).is_none());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unrecorded_precision_stands_for_f32_whatever_a_new_runs_default() {
        // A config whose new runs default to bf16, as `SacConfig`'s do on a CPU with matrix tiles.
        #[derive(Serialize)]
        struct Config {
            lr: f64,
            sac: Sac,
        }
        #[derive(Serialize)]
        struct Sac {
            precision: crate::nn::Precision,
        }
        impl Default for Config {
            fn default() -> Self {
                Self { lr: 1.0, sac: Sac { precision: crate::nn::Precision::Bf16 } }
            }
        }
        let id =
            |precision| RunIdentity::of(RunKind::Task).fixed_fields(&Config { lr: 1.0, sac: Sac { precision } }, &[]);
        // Recorded before the arithmetic was: the run was f32.
        let saved: Map<String, Value> = serde_json::from_str(r#"{"kind": "task", "lr": 1.0}"#).unwrap();
        assert_eq!(id(crate::nn::Precision::F32).differs_from(&saved), None);
        let (field, was, _) = id(crate::nn::Precision::Bf16).differs_from(&saved).expect("not the same arithmetic");
        assert_eq!((field.as_str(), was.as_str()), ("sac.precision", "unrecorded (so f32)"));
    }

    #[test]
    fn a_config_field_a_record_lacks_stands_for_its_default() {
        #[derive(Serialize)]
        struct Config {
            lr: f64,
            schedule: &'static str,
        }
        impl Default for Config {
            fn default() -> Self {
                Self { lr: 1.0, schedule: "episode" }
            }
        }
        let dir = scratch("unrecorded");
        fs::create_dir_all(&dir).unwrap();
        // Recorded by a version before `schedule` existed.
        fs::write(dir.join("run.json"), r#"{"kind": "task", "lr": 2.0}"#).unwrap();
        let id = |schedule| RunIdentity::of(RunKind::Task).fixed_fields(&Config { lr: 2.0, schedule }, &[]);
        assert_eq!(id("episode").differs_from_record(&dir), None);
        let (field, saved, given) = id("horizon").differs_from_record(&dir).expect("another schedule");
        assert_eq!(
            (field.as_str(), saved.as_str(), given.as_str()),
            ("schedule", "unrecorded (so episode)", "horizon")
        );
        // A recorded value is compared as it stands; a field of the identity's own (a digest) that
        // the record lacks differs: it was removed.
        let other = RunIdentity::of(RunKind::Task).fixed_fields(&Config { lr: 3.0, schedule: "episode" }, &[]);
        assert_eq!(other.differs_from_record(&dir).map(|d| d.0), Some("lr".to_string()));
        let with_digest = id("episode").fixed("skills_digest", "abc").differs_from_record(&dir);
        assert_eq!(with_digest, Some(("skills_digest".into(), "absent".into(), "abc".into())));
        // Another enum variant is not a field added later: the record's table holds the other one.
        #[derive(Serialize)]
        #[serde(rename_all = "snake_case")]
        enum Schedule {
            PerEpisode { updates: u64 },
            EverySteps { every: u64 },
        }
        #[derive(Serialize)]
        struct Run {
            schedule: Schedule,
            towers: Option<Schedule>,
        }
        impl Default for Run {
            fn default() -> Self {
                Self { schedule: Schedule::EverySteps { every: 1 }, towers: None }
            }
        }
        let record = |run: &Run| {
            let mut r = RunIdentity::of(RunKind::Task).fixed_fields(run, &[]).fixed;
            r.insert("kind".into(), serde_json::json!("task"));
            fs::write(dir.join("run.json"), serde_json::to_string(&r).unwrap()).unwrap();
        };
        record(&Run { schedule: Schedule::PerEpisode { updates: 5 }, towers: None });
        let resumed = RunIdentity::of(RunKind::Task).fixed_fields(&Run::default(), &[]);
        assert_eq!(resumed.differs_from_record(&dir).map(|d| d.0), Some("schedule.every_steps.every".to_string()));
        // `None` recorded, `Some` given: also another shape, not a new field.
        record(&Run::default());
        let with_towers = Run { towers: Some(Schedule::EverySteps { every: 1 }), ..Run::default() };
        let given = RunIdentity::of(RunKind::Task).fixed_fields(&with_towers, &[]);
        assert_eq!(given.differs_from_record(&dir).map(|d| d.0), Some("towers.every_steps.every".to_string()));
        assert_eq!(RunIdentity::of(RunKind::Task).fixed_fields(&Run::default(), &[]).differs_from_record(&dir), None);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn file_system_errors_name_the_path() {
        let dir = scratch("io-errors");
        fs::create_dir_all(&dir).unwrap();
        // A run folder under a plain file: "Not a directory" alone would not say which.
        let file = dir.join("plain-file");
        fs::write(&file, "x").unwrap();
        let id = RunIdentity::of(RunKind::Task).fixed("seed", 0);
        let under_file = file.join("run");
        let err = RunFolder::claim(&under_file, &id, false, "trained run").unwrap_err().to_string();
        assert!(err.contains(&under_file.display().to_string()), "{err}");
        // An atomic write into a folder that does not exist names the file it was writing.
        let target = dir.join("missing").join("config.json");
        let err = write_atomic(&target, |w| std::io::Write::write_all(w, b"{}")).unwrap_err().to_string();
        assert!(err.contains(&target.display().to_string()), "{err}");
        assert!(!dir.join("missing").exists());
        // A runs folder that is a dangling symbolic link: said so, not "File exists".
        #[cfg(unix)]
        {
            let runs = dir.join("runs");
            std::os::unix::fs::symlink(dir.join("gone"), &runs).unwrap();
            let err = RunFolder::claim(&runs.join("t"), &id, false, "trained run").unwrap_err().to_string();
            assert!(err.contains("symbolic link") && err.contains("gone") && err.contains("does not exist"), "{err}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_checkpoint_is_bound_to_its_run_id_and_identity_and_older_ones_are_adopted() {
        let dir = scratch("run-id");
        let id = RunIdentity::of(RunKind::Task).fixed("robot", "cheetah").fixed("seed", 4).free("episodes", 10);
        let first = RunFolder::claim(&dir, &id, false, "trained run").unwrap();
        let run_id = first.run_id().to_string();
        drop(first);
        let stamp = RunStamp::of_folder(&dir).unwrap().unwrap();
        assert_eq!(stamp.run_id, run_id);
        assert_eq!(stamp.identity.get("robot"), Some(&Value::from("cheetah")));
        assert!(!stamp.identity.contains_key(RUN_ID_KEY));
        let other = RunFolder::claim(&scratch("run-id-other"), &id, false, "trained run").unwrap();
        assert_ne!(other.run_id(), run_id, "every run draws its own");
        fs::remove_dir_all(other.path()).unwrap();
        drop(other);
        // Each resume as a session makes it once its job is built: claimed, then its record written.
        let resume = || {
            let folder = RunFolder::claim(&dir, &id, true, "trained run").map_err(|e| e.to_string())?;
            folder.record_resume().map_err(|e| e.to_string())?;
            Ok::<_, String>(folder)
        };
        // A checkpoint from before run ids: adopted, and the run keeps its id.
        fake_checkpoint(&dir);
        assert_eq!(resume().unwrap().run_id(), run_id);
        let manifest = dir.join(CHECKPOINT_DIR).join(CHECKPOINT_MANIFEST);
        let stamped = |run_id: &str, robot: &str| {
            let identity = serde_json::json!({"kind": "task", "robot": robot, "seed": 4, "episodes": 10});
            let text = super::super::seal_json(serde_json::json!({RUN_ID_KEY: run_id, RUN_IDENTITY_KEY: identity}));
            fs::write(&manifest, text).unwrap();
        };
        stamped(&run_id, "cheetah");
        assert_eq!(resume().unwrap().run_id(), run_id);
        // Another run's checkpoint: both ids named.
        stamped("0123456789abcdef", "cheetah");
        let err = resume().unwrap_err();
        assert!(err.contains("manifest.json: was written by run 0123456789abcdef") && err.contains(&run_id), "{err}");
        // This run's id, another identity: the field named.
        stamped(&run_id, "walker");
        let err = resume().unwrap_err();
        assert!(err.contains("manifest.json: robot is walker, not cheetah"), "{err}");
        // A record from before run ids beside a checkpoint from before them: given an id now.
        let record = dir.join("run.json");
        fs::write(&record, r#"{"kind": "task", "robot": "cheetah", "seed": 4, "episodes": 10}"#).unwrap();
        fake_checkpoint(&dir);
        let given = resume().unwrap().run_id().to_string();
        assert_eq!(RunStamp::of_folder(&dir).unwrap().unwrap().run_id, given);
        // A record without its run id beside a checkpoint that has one: refused.
        fs::write(&record, r#"{"kind": "task", "robot": "cheetah", "seed": 4, "episodes": 10}"#).unwrap();
        stamped(&given, "cheetah");
        let err = resume().unwrap_err();
        assert!(err.contains("run.json: records no run_id") && err.contains(&given), "{err}");
        // A field added to the identity later (a file's digest): absent from a record, it matches.
        let later = id.clone().fixed_since("robot_digest", "models/cheetah.toml crc32 01234567");
        assert_eq!(id.differs_from_record(&dir), None);
        assert_eq!(later.differs_from_record(&dir), None);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_checkpoint_resumes_only_beside_its_own_sealed_record() {
        let dir = scratch("sealed");
        let id = RunIdentity::of(RunKind::Task).fixed("robot", "cheetah").fixed("seed", 4).free("episodes", 10);
        drop(RunFolder::claim(&dir, &id, false, "trained run").unwrap());
        fake_checkpoint(&dir);
        let record = dir.join("run.json");
        let sealed = fs::read_to_string(&record).unwrap();
        assert!(sealed.contains("\"crc32\""), "{sealed}");
        let resume = || {
            RunFolder::claim(&dir, &id, true, "trained run").and_then(|f| f.record_resume()).map_err(|e| e.to_string())
        };
        resume().unwrap();
        // Deleted: the checkpoint is not given a fresh identity.
        fs::remove_file(&record).unwrap();
        let err = resume().unwrap_err();
        assert!(err.contains("run.json") && err.contains("missing beside the checkpoint"), "{err}");
        assert!(!record.exists(), "nothing rewrote it");
        // One byte of a key flipped: the seal no longer holds.
        fs::write(&record, sealed.replace("\"seed\"", "\"seee\"")).unwrap();
        let err = resume().unwrap_err();
        assert!(err.contains("run.json") && err.contains("checksum"), "{err}");
        // The seal removed as well: the identity's own field is absent.
        let mut v: Value = serde_json::from_str(&sealed.replace("\"seed\"", "\"seee\"")).unwrap();
        v.as_object_mut().unwrap().remove("crc32");
        fs::write(&record, serde_json::to_string(&v).unwrap()).unwrap();
        let err = resume().unwrap_err();
        assert!(err.contains("seed is absent, not 4"), "{err}");
        // Not JSON: named, not taken for a fresh start.
        fs::write(&record, "{\"robot\": \"chee").unwrap();
        let err = resume().unwrap_err();
        assert!(err.contains("run.json") && err.contains("not a run record"), "{err}");
        // A record from before seals whose every field matches is sealed on resume.
        let mut v: Value = serde_json::from_str(&sealed).unwrap();
        v.as_object_mut().unwrap().remove("crc32");
        fs::write(&record, serde_json::to_string(&v).unwrap()).unwrap();
        resume().unwrap();
        assert!(fs::read_to_string(&record).unwrap().contains("\"crc32\""));
        fs::remove_dir_all(&dir).unwrap();
    }
}
