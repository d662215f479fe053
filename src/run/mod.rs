//! `run`: what every long job shares, written once. A job (SAC training, task training of the
//! high-level controller, skill pre-training) says how to run one episode with its updates, how to
//! evaluate and how to save itself; [`drive`] owns the loop around it: the thread pool the updates
//! run in, the evaluation and checkpoint cadence, timing, and the row handed on after each episode.
//! Every job starts and resumes through one [`Session`] ([`session`]): the run folder's claim, the
//! resume rule, `config.json`, `metrics.csv`, then [`drive`].
//!
//! Also here, because checkpoints and artifacts of every layer above use them: the run folder and
//! its lock ([`folder`]), `metrics.csv` from a serde row type ([`metrics`]), tensor files
//! ([`tensor_file`]), atomic file writes, counters and RNG state ([`Progress`], [`RngState`]), policy
//! evaluation ([`eval`]), config files laid over presets ([`config`]), the presets ([`Preset`]), and
//! the settings block every job's config holds and the run seed's streams ([`settings`]).
//!
//! Determinism: a job resets episode `e` with a seed derived from the run's seed and `e`, and
//! checkpoints are taken at episode ends, so a run resumed from a checkpoint (with its replay
//! buffer) continues exactly as the uninterrupted run would have, bit for bit.

pub mod blowup;
pub mod config;
pub mod eval;
pub mod folder;
pub mod metrics;
pub mod profile;
pub mod session;
pub mod settings;
pub mod tensor_file;

use std::fs::{self, File};
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use blowup::{BlowupGuard, BlowupLimit};
pub use config::{Validate, config_file, overlay_toml};
pub use eval::{EvalReport, evaluate};
pub use folder::{RunFolder, RunIdentity, RunKind};
pub use metrics::{MetricsFile, csv_header, csv_row};
pub use session::{JobConfig, Session, resumed};
pub use settings::{EvalUnit, RunSettings, Stream};
pub use tensor_file::{Tensor, TensorFileError, TensorRef};

/// What the shared run machinery can get wrong.
#[derive(Debug, Error)]
pub enum RunError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("cannot build a thread pool: {0}")]
    Threads(String),
    #[error("{path}: RNG state {state} is malformed")]
    BadRng { path: PathBuf, state: String },
    #[error("{path}: {why}")]
    Config { path: PathBuf, why: String },
    #[error("unknown preset {0:?} (quick, default, paper)")]
    UnknownPreset(String),
    #[error("{path}: {why}")]
    Folder { path: PathBuf, why: String },
    #[error("{path}: {why}")]
    Metrics { path: PathBuf, why: String },
    #[error(
        "{path}: {field} is {saved}, not {given}; --resume continues the same run (pass another --name for a new one)"
    )]
    Identity { path: PathBuf, field: String, saved: String, given: String },
    #[error(
        "physics blew up in {blown} of the last {window} episodes (more than blowups.max_fraction = {max_fraction}); \
         the last blow-up: {diverged}. The robot's masses, gears, springs or time step make its simulation \
         unstable; fix the robot, or set [blowups] in a --config file to tolerate more"
    )]
    Blowups { blown: u64, window: u64, max_fraction: f64, diverged: String },
}

impl RunError {
    pub fn io(path: &Path) -> impl FnOnce(io::Error) -> RunError + '_ {
        move |source| RunError::Io { path: path.to_path_buf(), source }
    }
}

/// This binary's build: the crate version, the profile and a digest of the source, compiler and
/// flags that made it (build.rs). Two runs of one build compute the same bits on one machine; run
/// records list every build that ran them (docs/results.md "Which build made a record").
pub const BUILD: &str = env!("CMSPRL_BUILD");

/// Largest budget or cadence a config may name, in episodes or environment steps: 10¹², centuries
/// on this project's machines, so a larger one is a typo rather than a run.
pub const MAX_BUDGET: u64 = 1_000_000_000_000;

/// Largest count of things done per episode, step or evaluation (updates, evaluation episodes):
/// the bound of the `eval` command's `--episodes` as well.
pub const MAX_PER_EPISODE: u64 = 1_000_000;

/// Largest learning rate: an Adam step moves each weight by about the rate, so a rate above 1 ends in
/// non-finite losses, not in learning.
pub const MAX_LEARNING_RATE: f64 = 1.0;

/// How far a run got: restored on resume.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Progress {
    pub env_steps: u64,
    pub episodes: u64,
}

/// ChaCha8's full state: seed, stream and position (in 32-bit words).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    pub seed_hex: String,
    pub stream: u64,
    /// u128 as a decimal string (JSON numbers stop at 2⁵³ in many readers).
    pub word_pos: String,
}

impl RngState {
    pub fn of(rng: &ChaCha8Rng) -> Self {
        let seed_hex = rng.get_seed().iter().map(|b| format!("{b:02x}")).collect();
        Self { seed_hex, stream: rng.get_stream(), word_pos: rng.get_word_pos().to_string() }
    }

    /// The generator this state describes; `path` names the file it was read from in an error.
    pub fn restore(&self, path: &Path) -> Result<ChaCha8Rng, RunError> {
        let bad = || RunError::BadRng { path: path.to_path_buf(), state: format!("{self:?}") };
        let hex = self.seed_hex.as_bytes();
        if hex.len() != 64 {
            return Err(bad());
        }
        let mut seed = [0u8; 32];
        for (i, b) in seed.iter_mut().enumerate() {
            let s = std::str::from_utf8(&hex[2 * i..2 * i + 2]).map_err(|_| bad())?;
            *b = u8::from_str_radix(s, 16).map_err(|_| bad())?;
        }
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos.parse().map_err(|_| bad())?);
        Ok(rng)
    }
}

/// Writes a file atomically: temporary name, fsync, rename, fsync of the directory (so the rename
/// itself survives a power loss, and a later file's rename cannot reach the disk before it). A crash
/// leaves the old file or the new one, never a mix.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> Result<(), RunError> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let tmp = path.with_file_name(format!("{name}{TMP_SUFFIX}"));
    let result = (|| {
        fault::point()?;
        let mut w = BufWriter::new(File::create(&tmp)?);
        fault::point()?;
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        fault::point()?;
        file.sync_all()?;
        fault::point()?;
        fs::rename(&tmp, path)?;
        // Where the platform opens a directory as a file (Unix); elsewhere the rename is what it is.
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if let Ok(d) = File::open(dir) {
            d.sync_all()?;
        }
        Ok(())
    })();
    // A killed process cleans nothing up; the injected kill does not either.
    if result.is_err() && !fault::killed() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(RunError::io(path))
}

/// What [`write_atomic`] appends to a file's name while writing it: a file so named is a save's
/// leftover, never data, and the next save of the same folder removes it.
pub const TMP_SUFFIX: &str = ".tmp";

/// Removes `path` where a save's last step drops what the committed files no longer name (best
/// effort: a leftover is harmless, and the next save tries again).
pub fn remove_leftover(path: &Path) {
    if fault::point().is_ok() {
        let _ = fs::remove_file(path);
    }
}

/// Kill injection for the tests of atomic saves: `kill_after(n)` lets the calling thread's next `n`
/// file operations of [`write_atomic`] and [`remove_leftover`] happen and fails every later one,
/// without the clean-up a failed write does, as if the process had been killed there.
#[cfg(test)]
pub(crate) mod fault {
    use std::cell::Cell;
    use std::io;

    thread_local! {
        static LEFT: Cell<Option<usize>> = const { Cell::new(None) };
        static KILLED: Cell<bool> = const { Cell::new(false) };
    }

    pub fn kill_after(n: usize) {
        LEFT.set(Some(n));
        KILLED.set(false);
    }

    /// Disarms; whether the kill happened.
    pub fn disarm() -> bool {
        LEFT.set(None);
        KILLED.replace(false)
    }

    pub fn killed() -> bool {
        KILLED.get()
    }

    pub fn point() -> io::Result<()> {
        match LEFT.get() {
            Some(0) => {
                KILLED.set(true);
                Err(io::Error::other("killed here by the test"))
            }
            Some(n) => {
                LEFT.set(Some(n - 1));
                Ok(())
            }
            None => Ok(()),
        }
    }
}

#[cfg(not(test))]
mod fault {
    #[inline(always)]
    pub fn point() -> std::io::Result<()> {
        Ok(())
    }
    #[inline(always)]
    pub fn killed() -> bool {
        false
    }
}

/// The key of a JSON file's own checksum ([`seal_json`]).
const SEAL_KEY: &str = "crc32";

/// `value` (a JSON object) as pretty text carrying its own checksum: CRC-32 of the compact text of
/// the object without it (serde_json's maps are sorted, so the text is canonical). Manifests are
/// sealed, so a changed digit in a step count or a learning rate is found like a flipped tensor byte.
pub fn seal_json(mut value: serde_json::Value) -> Vec<u8> {
    if let serde_json::Value::Object(map) = &mut value {
        let compact = serde_json::to_vec(map).expect("JSON values serialise");
        let crc = tensor_file::crc32(compact.iter().copied());
        map.insert(SEAL_KEY.into(), format!("{crc:08x}").into());
    }
    serde_json::to_vec_pretty(&value).expect("JSON values serialise")
}

/// Checks and removes the checksum [`seal_json`] wrote. A file without one is refused: a seal that
/// can be deleted guards nothing. The error says what differs.
pub fn unseal_json(value: &mut serde_json::Value) -> Result<(), String> {
    match unseal_json_if_sealed(value)? {
        true => Ok(()),
        false => {
            Err(format!("it carries no checksum (`{SEAL_KEY}`): its seal was removed, or it is not a sealed file"))
        }
    }
}

/// [`unseal_json`] for a file that may come from before its kind was sealed: `Ok(false)` when it
/// carries no seal (the caller says so and checks it field by field), `Ok(true)` when its seal holds.
pub fn unseal_json_if_sealed(value: &mut serde_json::Value) -> Result<bool, String> {
    let serde_json::Value::Object(map) = value else { return Err("not a JSON object".into()) };
    let Some(stored) = map.remove(SEAL_KEY) else { return Ok(false) };
    let compact = serde_json::to_vec(map).expect("JSON values serialise");
    let found = format!("{:08x}", tensor_file::crc32(compact.iter().copied()));
    match stored.as_str() {
        Some(s) if s == found => Ok(true),
        _ => {
            let stored = stored.as_str().map_or_else(|| stored.to_string(), str::to_string);
            Err(format!("its checksum is {stored}, its content's is {found}: the file was changed or damaged"))
        }
    }
}

/// The content of the files a run is defined by (a robot's companion file and URDF, a task file), as
/// one identity value: `<file> crc32 <hex>` for each, comma-separated, so a refused resume names the
/// file whose content changed.
pub fn files_digest<'a>(files: impl IntoIterator<Item = (String, &'a [u8])>) -> String {
    let parts: Vec<String> = files
        .into_iter()
        .map(|(name, bytes)| format!("{name} crc32 {:08x}", tensor_file::crc32(bytes.iter().copied())))
        .collect();
    parts.join(", ")
}

/// SplitMix64: decorrelates the per-episode seeds derived from one run seed.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The reset seed of training episode `episode` (also the seed of a job's independent streams,
/// with `episode` near `u64::MAX`).
pub fn episode_seed(run_seed: u64, episode: u64) -> u64 {
    mix(mix(run_seed) ^ episode)
}

/// The reset seed of evaluation episode `i` (the same episodes at every evaluation).
pub fn eval_seed(run_seed: u64, i: usize) -> u64 {
    mix(mix(run_seed ^ 0xE7A1_0000_0000_0000) ^ i as u64)
}

/// A named budget, the same three for every job: `quick` (seconds: CI and smoke runs), `default`
/// (this project's benchmarks, minutes on a 2-core machine: a small fraction of the paper's budget),
/// `paper` (the paper's tables exactly: Params1 for pre-training, Params2 for task training).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Preset {
    Quick,
    Default,
    Paper,
}

impl Preset {
    pub const ALL: [Preset; 3] = [Preset::Quick, Preset::Default, Preset::Paper];
    pub fn name(self) -> &'static str {
        match self {
            Preset::Quick => "quick",
            Preset::Default => "default",
            Preset::Paper => "paper",
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Preset {
    type Err = RunError;
    fn from_str(s: &str) -> Result<Self, RunError> {
        Preset::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| RunError::UnknownPreset(s.to_string()))
    }
}

/// How often something happens during a run, besides once at its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Every {
    /// Only at the end (evaluation: never).
    End,
    /// When an episode ends past a multiple of this many environment steps.
    Steps(u64),
    /// After every this many episodes.
    Episodes(u64),
}

impl Every {
    /// `Steps(0)` and `Episodes(0)` mean [`Every::End`].
    fn due(self, before: Progress, after: Progress) -> bool {
        match self {
            Every::End => false,
            Every::Steps(0) | Every::Episodes(0) => false,
            Every::Steps(n) => after.env_steps / n > before.env_steps / n,
            Every::Episodes(n) => after.episodes / n > before.episodes / n,
        }
    }
}

/// When a run evaluates and checkpoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cadence {
    /// Evaluations: at this cadence and at the end; `None`: never.
    pub eval: Option<Every>,
    /// Checkpoints (when the run has a checkpoint folder): at this cadence and at the end.
    pub checkpoint: Every,
    /// Threads of the pool the updates run in.
    pub threads: usize,
}

/// One long job, as [`drive`] runs it.
pub trait Job {
    /// One `metrics.csv` row, made after each episode.
    type Row;
    type Error: From<RunError>;

    fn progress(&self) -> Progress;
    /// When it evaluates and checkpoints, and its threads (from its config).
    fn cadence(&self) -> Cadence;
    /// Whether the budget is spent.
    fn finished(&self) -> bool;
    /// Update steps taken so far.
    fn updates(&self) -> u64;
    /// False when the run was resumed from a checkpoint saved without its replay buffer.
    fn exact(&self) -> bool {
        true
    }
    /// One episode with the updates that belong to it; updates run inside `pool`, so that every
    /// `rayon::join` of an update uses exactly the run's threads.
    fn episode(&mut self, pool: &rayon::ThreadPool) -> Result<Self::Row, Self::Error>;
    /// Evaluates the deterministic policy and records the result in `row`.
    fn evaluate(&mut self, _row: &mut Self::Row) -> Result<Option<EvalReport>, Self::Error> {
        Ok(None)
    }
    /// Writes a checkpoint into `dir`.
    fn save(&self, dir: &Path) -> Result<(), Self::Error>;
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub progress: Progress,
    pub updates: u64,
    /// False when resumed from a checkpoint saved without its replay buffer.
    pub exact: bool,
    pub last_eval: Option<EvalReport>,
    /// Wall-clock seconds of this process's part of the run, and its update rate.
    pub wall_seconds: f64,
    pub updates_per_s: f64,
}

/// What a run hands each episode's row to (metrics file, progress bar); an error stops the run.
pub type OnRow<'a, J> = dyn FnMut(&<J as Job>::Row) -> Result<(), <J as Job>::Error> + 'a;

/// Runs `job` until its budget is spent: episode, evaluation when due, `on_row`, checkpoint into
/// `checkpoint_dir` when due (and at the end), at the job's cadence. A job runs through a [`Session`],
/// which calls this.
pub fn drive<J: Job>(
    job: &mut J,
    checkpoint_dir: Option<&Path>,
    on_row: &mut OnRow<'_, J>,
) -> Result<RunSummary, J::Error> {
    let cadence = job.cadence();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cadence.threads.max(1))
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))?;
    let started = Instant::now();
    let updates_before = job.updates();
    let mut last_eval = None;
    while !job.finished() {
        let before = job.progress();
        let mut row = job.episode(&pool)?;
        let after = job.progress();
        let finished = job.finished();
        if let Some(every) = cadence.eval
            && (finished || every.due(before, after))
            && let Some(report) = job.evaluate(&mut row)?
        {
            last_eval = Some(report);
        }
        on_row(&row)?;
        if let Some(dir) = checkpoint_dir
            && (finished || cadence.checkpoint.due(before, after))
        {
            job.save(dir)?;
        }
    }
    let wall_seconds = started.elapsed().as_secs_f64();
    let updates = job.updates();
    let updates_per_s = if wall_seconds > 0.0 { (updates - updates_before) as f64 / wall_seconds } else { 0.0 };
    Ok(RunSummary { progress: job.progress(), updates, exact: job.exact(), last_eval, wall_seconds, updates_per_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cadence_counts_crossings_of_multiples() {
        let p = |env_steps, episodes| Progress { env_steps, episodes };
        assert!(Every::Steps(10).due(p(8, 1), p(12, 2)));
        assert!(!Every::Steps(10).due(p(10, 1), p(19, 2)));
        assert!(Every::Steps(10).due(p(5, 1), p(30, 2)));
        assert!(Every::Episodes(2).due(p(0, 1), p(9, 2)));
        assert!(!Every::Episodes(2).due(p(0, 2), p(9, 3)));
        assert!(!Every::Episodes(0).due(p(0, 0), p(9, 1)));
        assert!(!Every::End.due(p(0, 0), p(9, 1)));
    }

    #[test]
    fn a_sealed_json_file_finds_any_changed_value_and_an_unsealed_one_is_refused() {
        let value = serde_json::json!({"updates": 400, "config": {"lr": 0.0003, "name": "a"}, "list": [1, 2]});
        let text = seal_json(value.clone());
        let mut back: serde_json::Value = serde_json::from_slice(&text).unwrap();
        assert!(back.get(SEAL_KEY).is_some());
        unseal_json(&mut back).unwrap();
        assert_eq!(back, value, "the seal comes off and leaves the content as it was");
        // Reformatted (compact, another key order) it is the same content.
        let mut compact: serde_json::Value = serde_json::from_slice(&text).unwrap();
        let compact_text = serde_json::to_string(&compact).unwrap();
        compact = serde_json::from_str(&compact_text).unwrap();
        unseal_json(&mut compact).unwrap();
        // One changed number, one changed string, a seal that is not a string: each is found.
        let sealed: serde_json::Value = serde_json::from_slice(&text).unwrap();
        for (pointer, new) in [("/updates", serde_json::json!(401)), ("/config/name", "b".into()), ("/crc32", 7.into())]
        {
            let mut changed = sealed.clone();
            *changed.pointer_mut(pointer).unwrap() = new;
            let err = unseal_json(&mut changed).unwrap_err();
            assert!(err.contains("checksum"), "{pointer}: {err}");
        }
        // A file without a seal (its seal deleted, or from before seals) is refused, unless the
        // reader takes files from before seals and says so.
        let mut old = value.clone();
        assert!(unseal_json(&mut old).unwrap_err().contains("no checksum"));
        assert_eq!(unseal_json_if_sealed(&mut old), Ok(false));
        assert_eq!(old, value);
    }

    #[test]
    fn rng_state_round_trips_and_bad_state_names_the_file() {
        use rand::RngExt;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let _: u64 = rng.random();
        let state = RngState::of(&rng);
        let mut back = state.restore(Path::new("m.json")).unwrap();
        assert_eq!(rng.random::<u64>(), back.random::<u64>());
        let bad = RngState { seed_hex: "zz".into(), ..state };
        assert!(bad.restore(Path::new("m.json")).unwrap_err().to_string().contains("m.json"));
    }
}
