//! The results grid: a grid file (`grids/<name>.toml`) names robots, tasks, methods, seeds and the
//! budget of each stage, and expands into the stages of the paper's protocol:
//! - `pretrain-<robot>-<method>-p<seed>`: a pre-training run per robot × method × pre-training seed;
//! - `task-<robot>-<task>-<method>-p<p>-t<t>`: a task run per cell × method × pre-training seed ×
//!   task seed (the controller over that pre-training run's module; `sac` from scratch), seed
//!   1000 p + t;
//! - `eval-<robot>-<task>-<method>-p<p>-t<t>`: its evaluation (`eval.json` in the task run's folder).
//!
//! Every stage is a run folder under `runs/grid-<name>/` and every run resumes, so [`Grid::run`] runs
//! what is missing, resumes what is partial and skips what is done, and can be stopped at any moment
//! losing at most a checkpoint's work. A run folder dies with its machine, so each finished stage
//! also writes its record, the small part of it, under `results/<name>/<stage>/` (committed to git;
//! docs/results.md): a stage whose record matches its identity is done on any machine, a task stage
//! drives the committed module when its pre-training run is not on this machine, and the tables read
//! the records. [`Grid::slurm`] writes the same stages as chained sbatch arrays,
//! each array task running one stage through `cmsprl grid <file> --only <stage>`.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde::Deserialize;

use super::ExperimentError;
use super::record::{self, StageRecord};
use super::task_run::{TaskMethod, TaskRunSpec, evaluate_task_run, train_task};
use crate::hrl::{HrlConfig, UpdatesPer};
use crate::nn::Precision;
use crate::run::{EvalReport, Preset};
use crate::skills::{Method, PretrainConfig};
use crate::task::TaskSpec;

/// A learner of the grid: SAC from scratch, or the controller over a module pre-trained by `Method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GridMethod {
    Sac,
    Skills(Method),
}

impl GridMethod {
    pub fn name(self) -> &'static str {
        match self {
            GridMethod::Sac => "sac",
            GridMethod::Skills(m) => m.name(),
        }
    }
}

impl std::str::FromStr for GridMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "sac" {
            return Ok(GridMethod::Sac);
        }
        s.parse::<Method>()
            .map(GridMethod::Skills)
            .map_err(|_| format!("unknown method {s:?} (sac, {})", Method::ALL.map(|m| m.name()).join(", ")))
    }
}

/// Pre-training's budget: a preset, optionally its episode count (N1), and optionally a config file
/// laid over the preset (a named variant of the paper's settings, such as `variants/beta0.9.toml`).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PretrainBudget {
    pub preset: Option<Preset>,
    pub episodes: Option<u64>,
    /// A `pretrain --config` file, relative to the grid file; its settings are part of each
    /// pre-training stage's identity, so its stages are other runs than the paper's.
    pub config: Option<PathBuf>,
}

/// Task training's budget: a preset, and optionally its episodes (N2) or control steps.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskBudget {
    pub preset: Option<Preset>,
    pub episodes: Option<u64>,
    /// Control steps (the controller and the SAC baseline alike), instead of episodes.
    pub steps: Option<u64>,
    /// What the controller's n updates count against (`HrlConfig::updates_per`): `episode` (the
    /// paper) or `horizon` (n per T steps, which a budget in steps wants). The SAC baseline keeps its
    /// own schedule.
    pub updates_per: Option<UpdatesPer>,
}

/// Per-robot changes to the budgets.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotBudget {
    #[serde(default)]
    pub pretrain: PretrainBudget,
    #[serde(default)]
    pub task: TaskBudget,
}

/// A grid file, as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GridFile {
    pub name: String,
    pub robots: Vec<String>,
    /// Tasks; each robot runs those that apply to it.
    pub tasks: Vec<String>,
    /// `sac`, `cms-prl`, `diayn-c`, `aps`, `no-sd`, `no-activity-reward`.
    pub methods: Vec<String>,
    pub pretrain_seeds: Vec<u64>,
    pub task_seeds: Vec<u64>,
    /// Evaluation episodes per task run (seeds 0..N−1). Paper: 50.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
    /// Threads per stage's updates.
    #[serde(default = "default_threads")]
    pub threads: usize,
    #[serde(default)]
    pub pretrain: PretrainBudget,
    #[serde(default)]
    pub task: TaskBudget,
    /// Budgets by robot, over the grid's.
    #[serde(default)]
    pub robot: BTreeMap<String, RobotBudget>,
    /// The networks' arithmetic in every stage, `f32` or `bf16`; absent, the fastest of the machine
    /// that reads the file ([`crate::nn::Precision::fastest`]). Name it when stages run on machines
    /// other than the one that plans (Slurm), so a stage is the same run wherever it lands.
    pub precision: Option<Precision>,
}

fn default_eval_episodes() -> usize {
    50
}
fn default_threads() -> usize {
    1
}

/// What a stage does.
#[derive(Clone, Debug, PartialEq)]
pub enum StageKind {
    Pretrain { robot: String, config: PretrainConfig, seed: u64 },
    Task { spec: TaskRunSpec, method: GridMethod, pretrain_seed: u64, task_seed: u64 },
    Eval { episodes: usize },
}

/// One stage: its id, what it does, the stages it needs, its run folder and its record.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    pub id: String,
    pub kind: StageKind,
    pub deps: Vec<String>,
    pub folder: PathBuf,
    /// `results/<grid>/<run>`: where the finished stage's record is written (an evaluation's goes
    /// into its task run's, as its `eval.json` goes into the task run's folder).
    pub record: PathBuf,
}

/// Where a stage stands on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageStatus {
    /// Complete: skipped.
    Done,
    /// A checkpoint short of the budget: resumed.
    Partial,
    /// Nothing yet: started.
    Missing,
}

/// A grid expanded into its stages, in an order that runs every stage after its dependencies.
#[derive(Clone, Debug)]
pub struct Grid {
    pub file: GridFile,
    /// Where the file was read from (the Slurm scripts call it again).
    pub path: PathBuf,
    /// `runs/grid-<name>`.
    pub root: PathBuf,
    /// `results/<name>`: the finished stages' records.
    pub records: PathBuf,
    pub stages: Vec<Stage>,
}

impl Grid {
    /// Reads and expands a grid file; run folders go under `runs_dir/grid-<name>/`, records under
    /// `results_dir/<name>/`.
    pub fn load(path: &Path, runs_dir: &Path, results_dir: &Path) -> Result<Self, ExperimentError> {
        Self::expand(Self::read(path)?, path, runs_dir, results_dir)
    }

    /// A grid file as written.
    pub fn read(path: &Path) -> Result<GridFile, ExperimentError> {
        let bad = |why: String| ExperimentError::File { path: path.to_path_buf(), why };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        toml::from_str(&text).map_err(|e| bad(e.to_string()))
    }

    /// Expands `file` (read from `path`) into stages.
    pub fn expand(file: GridFile, path: &Path, runs_dir: &Path, results_dir: &Path) -> Result<Self, ExperimentError> {
        let bad = |why: String| ExperimentError::File { path: path.to_path_buf(), why };
        if !crate::run::folder::is_run_name(&file.name) {
            return Err(bad(format!("name {:?}: one folder name under runs/", file.name)));
        }
        let methods =
            file.methods.iter().map(|m| m.parse::<GridMethod>()).collect::<Result<Vec<_>, _>>().map_err(bad)?;
        for (what, empty) in [
            ("robots", file.robots.is_empty()),
            ("tasks", file.tasks.is_empty()),
            ("methods", methods.is_empty()),
            ("pretrain_seeds", file.pretrain_seeds.is_empty()),
            ("task_seeds", file.task_seeds.is_empty()),
        ] {
            if empty {
                return Err(bad(format!("{what}: the list is empty")));
            }
        }
        if file.eval_episodes == 0 || file.threads == 0 {
            return Err(bad("eval_episodes and threads must be > 0".into()));
        }
        if let Some(robot) = file.robot.keys().find(|r| !file.robots.contains(r)) {
            return Err(bad(format!("[robot.{robot}]: {robot} is not in robots")));
        }
        let root = runs_dir.join(format!("grid-{}", file.name));
        let records = results_dir.join(&file.name);
        let mut stages = Vec::new();
        for robot in &file.robots {
            let over = file.robot.get(robot).cloned().unwrap_or_default();
            let task_config = task_config(&file, &over).map_err(|e| bad(format!("{robot}: {e}")))?;
            let task_preset = over.task.preset.or(file.task.preset).unwrap_or(Preset::Default);
            for &method in &methods {
                let GridMethod::Skills(m) = method else { continue };
                for &p in &file.pretrain_seeds {
                    let id = format!("pretrain-{robot}-{}-p{p}", m.name());
                    let config = pretrain_config(&file, path, &over, m).map_err(|e| bad(format!("{robot}: {e}")))?;
                    let kind = StageKind::Pretrain { robot: robot.clone(), config, seed: p };
                    let (folder, record) = (root.join(&id), records.join(&id));
                    stages.push(Stage { folder, record, id, kind, deps: vec![] });
                }
            }
            for task in &file.tasks {
                let robots = TaskSpec::robots_of(task).map_err(|e| bad(e.to_string()))?;
                if !robots.contains(robot) {
                    continue;
                }
                for &method in &methods {
                    for &p in &file.pretrain_seeds {
                        for &t in &file.task_seeds {
                            let cell = format!("{robot}-{task}-{}-p{p}-t{t}", method.name());
                            let (id, eval_id) = (format!("task-{cell}"), format!("eval-{cell}"));
                            let pretrain_id = format!("pretrain-{robot}-{}-p{p}", method.name());
                            let (task_method, skills, deps) = match method {
                                GridMethod::Sac => (TaskMethod::Sac, None, vec![]),
                                GridMethod::Skills(_) => {
                                    let skills = module_folder(&root.join(&pretrain_id), &records.join(&pretrain_id));
                                    (TaskMethod::Hrl, Some(skills), vec![pretrain_id])
                                }
                            };
                            let config = HrlConfig { seed: 1000 * p + t, threads: file.threads, ..task_config.clone() };
                            let spec = TaskRunSpec {
                                robot: robot.clone(),
                                task: task.clone(),
                                method: task_method,
                                skills,
                                config,
                                preset: task_preset.name().into(),
                            };
                            let (folder, record) = (root.join(&id), records.join(&id));
                            let kind = StageKind::Task { spec, method, pretrain_seed: p, task_seed: t };
                            let task = Stage { id: id.clone(), kind, deps, folder, record };
                            let kind = StageKind::Eval { episodes: file.eval_episodes };
                            let eval = Stage { id: eval_id, kind, deps: vec![id], ..task.clone() };
                            stages.extend([task, eval]);
                        }
                    }
                }
            }
        }
        // Pre-training stages first, then each task run followed by its evaluation.
        stages.sort_by_key(|s| !matches!(s.kind, StageKind::Pretrain { .. }));
        let mut seen = HashSet::new();
        if let Some(dup) = stages.iter().find(|s| !seen.insert(s.id.clone())) {
            return Err(bad(format!("stage {} appears twice (a robot, task, method or seed listed twice?)", dup.id)));
        }
        Ok(Self { file, path: path.to_path_buf(), root, records, stages })
    }

    /// The grid restricted to the robots, tasks and methods named (`None`: all of the file's), each
    /// of which must be in the file. Stage ids, folders and records are the whole grid's.
    pub fn select(
        &self,
        robots: Option<&[String]>,
        tasks: Option<&[String]>,
        methods: Option<&[String]>,
    ) -> Result<Grid, ExperimentError> {
        let mut file = self.file.clone();
        for (what, list, keep) in
            [("robots", &mut file.robots, robots), ("tasks", &mut file.tasks, tasks), ("methods", &mut file.methods, methods)]
        {
            let Some(keep) = keep else { continue };
            if let Some(unknown) = keep.iter().find(|k| !list.contains(k)) {
                let why = format!("--{what} {unknown}: not in the file's {what} ({})", list.join(", "));
                return Err(ExperimentError::File { path: self.path.clone(), why });
            }
            list.retain(|x| keep.contains(x));
        }
        file.robot.retain(|r, _| file.robots.contains(r));
        let runs = self.root.parent().unwrap_or(Path::new("."));
        let results = self.records.parent().unwrap_or(Path::new("."));
        Self::expand(file, &self.path, runs, results)
    }

    pub fn stage(&self, id: &str) -> Option<&Stage> {
        self.stages.iter().find(|s| s.id == id)
    }

    /// Where `stage` stands: done (its run folder holds the finished run, or its committed record
    /// matches the stage: [`Grid::committed`]), a checkpoint short of the budget, or nothing.
    pub fn status(&self, stage: &Stage) -> StageStatus {
        match self.local_status(stage) {
            StageStatus::Done => StageStatus::Done,
            _ if self.committed(stage) => StageStatus::Done,
            local => local,
        }
    }

    /// The folder holding `stage`'s finished files (`run.json`, `metrics.csv`, `eval.json`, the
    /// module): its run folder when the run is done there, else its record when that is committed.
    pub fn finished_folder<'s>(&self, stage: &'s Stage) -> Option<&'s Path> {
        if self.local_status(stage) == StageStatus::Done {
            Some(&stage.folder)
        } else if self.committed(stage) {
            Some(&stage.record)
        } else {
            None
        }
    }

    /// Whether `stage`'s record under `results/` is whole and is this stage's: its `stage.json` (the
    /// last file a record gets) says it reached the budget, and its `run.json` matches the stage's
    /// identity field for field (a record of another config, seed or module is not counted). A task
    /// run's record counts once its evaluation is in it (a task run without one must run again where
    /// its checkpoint is not at hand), and an evaluation is committed with its task run.
    pub fn committed(&self, stage: &Stage) -> bool {
        match &stage.kind {
            StageKind::Pretrain { .. } => self.committed_run(stage),
            StageKind::Task { .. } => {
                let episodes = self.eval_episodes_of(stage);
                self.committed_run(stage)
                    && read_eval(&stage.record.join("eval.json")).is_some_and(|r| r.returns.len() == episodes)
            }
            StageKind::Eval { .. } => {
                let task = stage.deps.first().and_then(|d| self.stage(d));
                task.is_some_and(|t| matches!(t.kind, StageKind::Task { .. }) && self.committed(t))
            }
        }
    }

    /// Whether the run part of `stage`'s record (all but an evaluation) is whole and is this stage's.
    fn committed_run(&self, stage: &Stage) -> bool {
        let Some(done) = StageRecord::read(&stage.record) else { return false };
        let identity = match &stage.kind {
            StageKind::Pretrain { robot, config, seed } => crate::skills::pretrain_identity(robot, config, *seed),
            StageKind::Task { spec, .. } => spec.identity(),
            StageKind::Eval { .. } => return false,
        };
        if done.stage != stage.id
            || !stage.record.join("run.json").is_file()
            || identity.differs_from_record(&stage.record).is_some()
        {
            return false;
        }
        match &stage.kind {
            StageKind::Pretrain { config, .. } => {
                done.episodes >= config.episodes && module_episodes(&stage.record).is_some_and(|e| e >= config.episodes)
            }
            StageKind::Task { spec, .. } => {
                let (budget, unit) = spec.budget();
                (if unit == "steps" { done.env_steps } else { done.episodes }) >= budget
            }
            StageKind::Eval { .. } => false,
        }
    }

    /// The evaluation episodes of `task`'s evaluation stage.
    fn eval_episodes_of(&self, task: &Stage) -> usize {
        match self.stage(&task.id.replacen("task-", "eval-", 1)).map(|s| &s.kind) {
            Some(StageKind::Eval { episodes }) => *episodes,
            _ => self.file.eval_episodes,
        }
    }

    /// Where `stage` stands in its run folder on this machine alone. A run whose `run.json` says it is
    /// another run than the stage's (another config, seed or module) is never done: running the stage
    /// then stops at the resume's refusal, which names the field.
    fn local_status(&self, stage: &Stage) -> StageStatus {
        let checkpoint = crate::rl::checkpoint::read_manifest(&stage.folder.join("checkpoint")).ok();
        let identity = match &stage.kind {
            StageKind::Pretrain { robot, config, seed } => Some(crate::skills::pretrain_identity(robot, config, *seed)),
            StageKind::Task { spec, .. } => Some(spec.identity()),
            StageKind::Eval { .. } => None,
        };
        if checkpoint.is_some() && identity.is_some_and(|i| i.differs_from_record(&stage.folder).is_some()) {
            return StageStatus::Partial;
        }
        match &stage.kind {
            StageKind::Pretrain { config, .. } => {
                match (module_episodes(&stage.folder), checkpoint) {
                    (Some(e), _) if e >= config.episodes => StageStatus::Done,
                    (_, Some(_)) => StageStatus::Partial,
                    _ => StageStatus::Missing,
                }
            }
            StageKind::Task { spec, .. } => match checkpoint {
                None => StageStatus::Missing,
                Some(m) => {
                    let (budget, unit) = spec.budget();
                    let at = if unit == "steps" { m.progress.env_steps } else { m.progress.episodes };
                    if at >= budget { StageStatus::Done } else { StageStatus::Partial }
                }
            },
            StageKind::Eval { episodes } => {
                let eval = stage.folder.join("eval.json");
                let report = read_eval(&eval);
                let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
                // An evaluation older than the run's last checkpoint is of an earlier policy.
                let fresh = modified(&eval) >= modified(&stage.folder.join("checkpoint/manifest.json"));
                match report {
                    Some(r) if r.returns.len() == *episodes && fresh => StageStatus::Done,
                    _ => StageStatus::Missing,
                }
            }
        }
    }

    /// Runs one stage (its dependencies must be done), resuming it when it has a checkpoint, and
    /// writes its record. `log` gets a line now and then.
    pub fn run_stage(&self, stage: &Stage, log: &(dyn Fn(&str) + Sync)) -> Result<(), ExperimentError> {
        if let Some(dep) = stage.deps.iter().find(|d| self.stage(d).is_none_or(|s| self.status(s) != StageStatus::Done))
        {
            return Err(ExperimentError::Spec(format!("stage {}: {dep} is not done yet", stage.id)));
        }
        let status = self.status(stage);
        if status == StageStatus::Done {
            return Ok(());
        }
        let resume = status == StageStatus::Partial;
        let started = Instant::now();
        let mut last = Instant::now();
        let mut tick = |what: String| {
            if last.elapsed() >= Duration::from_secs(60) {
                last = Instant::now();
                log(&format!("{}: {what}", stage.id));
            }
        };
        let result = match &stage.kind {
            StageKind::Pretrain { robot, config, seed } => {
                let episodes = config.episodes;
                let mut on_episode = |row: &crate::skills::PretrainRow| {
                    tick(format!("episode {}/{episodes}", row.episode + 1));
                    Ok(())
                };
                crate::skills::pretrain(robot, config, *seed, &stage.folder, resume, &mut on_episode).map(|_| ())?;
                Ok(())
            }
            StageKind::Task { spec, .. } => {
                let (budget, unit) = spec.budget();
                let mut on_row = |row: &crate::rl::EpisodeRow| {
                    let at = if unit == "steps" { row.step } else { row.episode + 1 };
                    tick(format!("{at}/{budget} {unit}, score {}", row.score));
                };
                train_task(&stage.folder, spec, resume, &mut on_row).map(|_| ())
            }
            StageKind::Eval { episodes } => {
                let report = evaluate_task_run(&stage.folder, *episodes, None)?;
                log(&format!("{}: score {:.2} ± {:.2}", stage.id, report.mean_score, report.std_score));
                Ok(())
            }
        };
        let seconds = started.elapsed().as_secs_f64();
        let result = result.and_then(|()| self.publish(stage));
        match result {
            Ok(()) => {
                log(&format!("{}: done in {seconds:.0} s, record in {}", stage.id, stage.record.display()));
                Ok(())
            }
            Err(e) => Err(ExperimentError::Stage { stage: stage.id.clone(), source: Box::new(e) }),
        }
    }

    /// Writes the record of `stage`, done in its run folder, under `results/` ([`record`]): a whole
    /// new record for a pre-training or task run (replacing an older one, so a retrained task run's
    /// old evaluation goes with it), the evaluation into its task run's record.
    pub fn publish(&self, stage: &Stage) -> Result<(), ExperimentError> {
        let precision = |c: &crate::rl::SacConfig| c.precision;
        match &stage.kind {
            StageKind::Pretrain { config, .. } => {
                let episodes = module_episodes(&stage.folder).unwrap_or(config.episodes);
                let env_steps = crate::run::metrics::column(&stage.folder.join("metrics.csv"), "episode_length")
                    .iter()
                    .sum::<f64>() as u64;
                let done = StageRecord::new(&stage.id, episodes, env_steps, precision(&config.sac), config.threads);
                record::write_run(&stage.folder, &stage.record, &done, true)
            }
            StageKind::Task { spec, .. } => {
                let progress = crate::rl::checkpoint::read_manifest(&stage.folder.join("checkpoint"))
                    .map_err(|e| ExperimentError::Spec(format!("{}: {e}", stage.folder.display())))?
                    .progress;
                let c = &spec.config;
                let done = StageRecord::new(&stage.id, progress.episodes, progress.env_steps, c.sac.precision, c.threads);
                record::write_run(&stage.folder, &stage.record, &done, false)
            }
            StageKind::Eval { .. } => {
                if let Some(task) = stage.deps.first().and_then(|d| self.stage(d))
                    && !self.committed_run(task)
                {
                    self.publish(task)?;
                }
                record::write_eval(&stage.folder, &stage.record)
            }
        }
    }

    /// Writes the record of every stage done in its run folder that has none yet (a grid run before
    /// records existed, or stopped between a stage's end and its record).
    pub fn publish_finished(&self) -> Result<usize, ExperimentError> {
        let mut written = 0;
        for stage in &self.stages {
            // A task run's record waits for its evaluation's to be committed.
            let recorded = match stage.kind {
                StageKind::Task { .. } => self.committed_run(stage),
                _ => self.committed(stage),
            };
            if self.local_status(stage) == StageStatus::Done && !recorded {
                self.publish(stage)?;
                written += 1;
            }
        }
        Ok(written)
    }

    /// Runs every stage not done yet, `jobs` side by side, each as soon as its dependencies are done.
    /// Stops starting stages at the first failure and returns it (the others run to their end).
    pub fn run(&self, jobs: usize, log: &(dyn Fn(&str) + Sync)) -> Result<(), ExperimentError> {
        let published = self.publish_finished()?;
        if published > 0 {
            log(&format!("wrote the records of {published} finished stages under {}", self.records.display()));
        }
        // Each stage's status read once, so every stage is either pending or done.
        let (done, pending): (Vec<&Stage>, Vec<&Stage>) =
            self.stages.iter().partition(|s| self.status(s) == StageStatus::Done);
        let done: HashSet<String> = done.into_iter().map(|s| s.id.clone()).collect();
        struct Board<'g> {
            pending: Vec<&'g Stage>,
            done: HashSet<String>,
            running: usize,
            error: Option<ExperimentError>,
        }
        let board = Mutex::new(Board { pending, done, running: 0, error: None });
        std::thread::scope(|scope| {
            for _ in 0..jobs.max(1) {
                scope.spawn(|| {
                    loop {
                        let next = {
                            let mut b = board.lock().expect("no stage panics holding the board");
                            if b.error.is_some() || (b.pending.is_empty() && b.running == 0) {
                                return;
                            }
                            let ready = b.pending.iter().position(|s| s.deps.iter().all(|d| b.done.contains(d)));
                            if ready.is_none() && b.running == 0 {
                                // Nothing can start and nothing will finish: a dependency is missing.
                                let stuck = b.pending.iter().map(|s| s.id.as_str()).collect::<Vec<_>>().join(", ");
                                b.error = Some(ExperimentError::Spec(format!(
                                    "stages {stuck} wait on stages that are not done"
                                )));
                                return;
                            }
                            ready.map(|i| {
                                b.running += 1;
                                b.pending.remove(i)
                            })
                        };
                        let Some(stage) = next else {
                            std::thread::sleep(Duration::from_millis(50));
                            continue;
                        };
                        log(&format!("{}: {}", stage.id, self.describe(stage)));
                        let result = self.run_stage(stage, log);
                        let mut b = board.lock().expect("no stage panics holding the board");
                        b.running -= 1;
                        match result {
                            Ok(()) => {
                                b.done.insert(stage.id.clone());
                            }
                            Err(e) => {
                                b.error.get_or_insert(e);
                            }
                        }
                    }
                });
            }
        });
        match board.into_inner().expect("no stage panics holding the board").error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// One line on what `stage` runs and its estimated wall time.
    pub fn describe(&self, stage: &Stage) -> String {
        let status = match self.status(stage) {
            StageStatus::Done => "done",
            StageStatus::Partial => "partial (resumes)",
            StageStatus::Missing => "to run",
        };
        let what = match &stage.kind {
            StageKind::Pretrain { config, .. } => format!("{} episodes of {} steps", config.episodes, config.horizon),
            StageKind::Task { spec, .. } => {
                let (n, unit) = spec.budget();
                format!("{n} {unit}")
            }
            StageKind::Eval { episodes } => format!("{episodes} episodes"),
        };
        format!("{status}, {what}, about {}", clock(self.estimate_seconds(stage)))
    }

    /// The plan: every stage with its status, dependencies and estimated wall time, and the totals:
    /// machine time at the grid's threads per stage, and wall time with `jobs` stages side by side
    /// ([`side_by_side_slowdown`]).
    pub fn plan(&self, jobs: usize) -> String {
        let mut out =
            format!("grid {} ({} stages, runs in {})\n", self.file.name, self.stages.len(), self.root.display());
        let mut left = 0.0;
        for s in &self.stages {
            let deps = if s.deps.is_empty() { String::new() } else { format!(" after {}", s.deps.join(", ")) };
            out.push_str(&format!("  {:<48} {}{deps}\n", s.id, self.describe(s)));
            if self.status(s) != StageStatus::Done {
                left += self.estimate_seconds(s);
            }
        }
        let jobs = jobs.max(1);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let slowdown = side_by_side_slowdown(jobs, self.file.threads, cores);
        out.push_str(&format!(
            "left: about {} of machine time at {} thread(s) per stage; about {} of wall time with --jobs {jobs} on {cores} cores (each stage {slowdown:.2}× slower side by side)\n",
            clock(left),
            self.file.threads,
            clock(left * slowdown / jobs as f64),
        ));
        out
    }

    /// Estimated wall time of `stage` from its budget and the rates measured on this project's
    /// 2-core machine ([`RATES`], [`env_rate`]), or from its own metrics when it has run a while.
    pub fn estimate_seconds(&self, stage: &Stage) -> f64 {
        let measured = measured_update_rate(&stage.folder.join("metrics.csv"));
        match &stage.kind {
            StageKind::Pretrain { robot, config, .. } => {
                let rate = measured.unwrap_or(match config.sac.precision {
                    Precision::F32 => RATES.pretrain_updates_per_s,
                    Precision::Bf16 => RATES.pretrain_bf16_updates_per_s,
                });
                let e = config.episodes as f64;
                let rate = if measured.is_some() { rate } else { rate * thread_speedup(config.threads) };
                e * config.horizon as f64 / env_rate(robot) + e * config.updates_per_episode as f64 / rate
            }
            StageKind::Task { spec, .. } => {
                let c = &spec.config;
                let (n, unit) = spec.budget();
                let steps = if unit == "steps" { n as f64 } else { n as f64 * c.horizon as f64 };
                let per_step = c.updates_per_episode as f64 / c.horizon as f64;
                let updates = match (spec.method, c.updates_per) {
                    (TaskMethod::Sac, _) => steps,
                    (TaskMethod::Hrl, UpdatesPer::Horizon) => steps * per_step,
                    // n per episode: a budget in episodes says how many; a budget in steps makes as
                    // many episodes as the measured episode length cuts it into (before the run has
                    // metrics, episodes of T steps: a lower bound).
                    (TaskMethod::Hrl, UpdatesPer::Episode) if unit == "episodes" => {
                        n as f64 * c.updates_per_episode as f64
                    }
                    (TaskMethod::Hrl, UpdatesPer::Episode) => {
                        let length = mean_episode_length(&stage.folder.join("metrics.csv")).unwrap_or(c.horizon as f64);
                        steps / length.max(1.0) * c.updates_per_episode as f64
                    }
                };
                let rate = measured.unwrap_or(
                    thread_speedup(c.threads)
                        * match (spec.method, c.sac.precision) {
                            (TaskMethod::Sac, Precision::F32) => RATES.baseline_updates_per_s,
                            (TaskMethod::Sac, Precision::Bf16) => RATES.baseline_bf16_updates_per_s,
                            (TaskMethod::Hrl, Precision::F32) => RATES.controller_updates_per_s,
                            (TaskMethod::Hrl, Precision::Bf16) => RATES.controller_bf16_updates_per_s,
                        },
                );
                steps / env_rate(&spec.robot) + updates / rate
            }
            StageKind::Eval { episodes } => *episodes as f64 * 1000.0 / env_rate(self.robot_of(stage)),
        }
    }

    fn robot_of<'a>(&'a self, stage: &'a Stage) -> &'a str {
        let task = stage.deps.first().and_then(|d| self.stage(d));
        match task.map(|s| &s.kind) {
            Some(StageKind::Task { spec, .. }) => &spec.robot,
            _ => "cheetah",
        }
    }

    /// Writes the grid as Slurm batch scripts into `dir`: one sbatch array per stage kind
    /// (`pretrain.sbatch`, `task.sbatch`, `eval.sbatch`, the stage ids of each in `stages-<kind>.txt`)
    /// and `submit.sh`, which submits them chained with `--dependency=afterok`. Each array task runs
    /// `<binary> grid <grid file> --only <stage>` in `workdir`; its time limit is 1.5 × the longest
    /// estimate of its array plus 10 minutes, its CPUs the grid's threads.
    pub fn slurm(&self, dir: &Path, binary: &Path, workdir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |e: std::io::Error| ExperimentError::File { path, why: e.to_string() }
        };
        std::fs::create_dir_all(dir.join("logs")).map_err(io(dir))?;
        let grid_file = self.path.canonicalize().unwrap_or_else(|_| self.path.clone());
        let dir_abs = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        let mut written = Vec::new();
        let mut arrays = Vec::new();
        for kind in ["pretrain", "task", "eval"] {
            let stages: Vec<&Stage> = self.stages.iter().filter(|s| s.id.starts_with(&format!("{kind}-"))).collect();
            if stages.is_empty() {
                continue;
            }
            let ids: String = stages.iter().map(|s| format!("{}\n", s.id)).collect();
            let list = dir.join(format!("stages-{kind}.txt"));
            std::fs::write(&list, ids).map_err(io(&list))?;
            let longest = stages.iter().map(|s| self.estimate_seconds(s)).fold(0.0, f64::max);
            let limit = slurm_time(longest * 1.5 + 600.0);
            let script = format!(
                "#!/bin/bash\n\
                 #SBATCH --job-name=cmsprl-{name}-{kind}\n\
                 #SBATCH --array=1-{n}\n\
                 #SBATCH --cpus-per-task={threads}\n\
                 #SBATCH --mem=4G\n\
                 #SBATCH --time={limit}\n\
                 #SBATCH --output={logs}/{kind}-%a.out\n\
                 set -euo pipefail\n\
                 cd '{workdir}'\n\
                 STAGE=$(sed -n \"${{SLURM_ARRAY_TASK_ID}}p\" '{list}')\n\
                 exec '{binary}' grid '{grid}' --only \"$STAGE\"\n",
                name = self.file.name,
                n = stages.len(),
                threads = self.file.threads,
                logs = dir_abs.join("logs").display(),
                workdir = workdir.display(),
                list = dir_abs.join(format!("stages-{kind}.txt")).display(),
                binary = binary.display(),
                grid = grid_file.display(),
            );
            let path = dir.join(format!("{kind}.sbatch"));
            std::fs::write(&path, script).map_err(io(&path))?;
            written.extend([list, path]);
            arrays.push(kind);
        }
        let mut submit = String::from(
            "#!/bin/bash\n# Submits the grid's stage arrays, each after the one before has succeeded.\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n",
        );
        let mut previous: Option<&str> = None;
        for kind in &arrays {
            // A failed stage cancels what waits on it instead of leaving it pending for ever.
            let after =
                previous.map_or(String::new(), |p| format!(" --dependency=afterok:${p}_job --kill-on-invalid-dep=yes"));
            submit.push_str(&format!("{kind}_job=$(sbatch --parsable{after} {kind}.sbatch)\n"));
            submit.push_str(&format!("echo \"{kind}: job ${kind}_job\"\n"));
            previous = Some(kind);
        }
        let path = dir.join("submit.sh");
        std::fs::write(&path, submit).map_err(io(&path))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755));
        }
        written.push(path);
        Ok(written)
    }
}

fn pretrain_config(file: &GridFile, path: &Path, over: &RobotBudget, method: Method) -> Result<PretrainConfig, String> {
    let preset = over.pretrain.preset.or(file.pretrain.preset).unwrap_or(Preset::Default);
    let mut c = PretrainConfig::preset(preset, method);
    if let Some(variant) = over.pretrain.config.as_ref().or(file.pretrain.config.as_ref()) {
        let variant = path.parent().unwrap_or(Path::new("")).join(variant);
        c = crate::run::config_file(&c, &variant).map_err(|e| format!("pretrain.config: {e}"))?;
        if c.method != method {
            return Err(format!("pretrain.config: {} sets method {}; the grid's methods say which", variant.display(), c.method));
        }
    }
    c.threads = file.threads;
    if let Some(n) = over.pretrain.episodes.or(file.pretrain.episodes) {
        c.episodes = n;
    }
    c.sac.precision = file.precision.unwrap_or(c.sac.precision);
    c.validate().map_err(|e| e.to_string())?;
    Ok(c)
}

fn task_config(file: &GridFile, over: &RobotBudget) -> Result<HrlConfig, String> {
    let preset = over.task.preset.or(file.task.preset).unwrap_or(Preset::Default);
    let mut c = HrlConfig::preset(preset);
    if let Some(n) = over.task.episodes.or(file.task.episodes) {
        c.episodes = n;
    }
    c.total_steps = over.task.steps.or(file.task.steps).or(c.total_steps);
    c.updates_per = over.task.updates_per.or(file.task.updates_per).unwrap_or(c.updates_per);
    c.sac.precision = file.precision.unwrap_or(c.sac.precision);
    c.validate().map_err(|e| e.to_string())?;
    Ok(c)
}

/// Rates measured on this project's 2-core machine (one stage per core), for estimates before a
/// stage has metrics of its own.
struct Rates {
    /// Pre-training updates (`default` sizes: D2RL 4 × 128, batch 256), in f32 and in bf16.
    pretrain_updates_per_s: f64,
    pretrain_bf16_updates_per_s: f64,
    /// The SAC baseline's updates on the two-tower networks, in f32 and in bf16.
    baseline_updates_per_s: f64,
    baseline_bf16_updates_per_s: f64,
    /// The controller's updates, in f32 and in bf16.
    controller_updates_per_s: f64,
    controller_bf16_updates_per_s: f64,
}

const RATES: Rates = Rates {
    pretrain_updates_per_s: 180.0,
    pretrain_bf16_updates_per_s: 330.0,
    baseline_updates_per_s: 35.0,
    baseline_bf16_updates_per_s: 84.0,
    controller_updates_per_s: 45.0,
    controller_bf16_updates_per_s: 87.0,
};

/// How many times faster a stage's updates run on `threads` threads than on one (the rates above
/// are one thread's). Measured on 2 cores: the SAC baseline's updates 84 → 157 per s (bf16, Xeon),
/// the paper-size SAC update 31.8 → 15.2 ms (f32, AMD EPYC): about 1.9×. More threads than that are
/// not measured here and count as two.
fn thread_speedup(threads: usize) -> f64 {
    if threads >= 2 { 1.9 } else { 1.0 }
}

/// How many times slower each stage runs with `jobs` side by side, `threads` each, on `cores`
/// cores, than alone: two one-thread stages on this project's 2-core machine take 1.6× as long each
/// (pre-training 178–185 s against 111 s alone, the Cheetah row's grid); stages wanting more threads
/// than there are cores share them besides.
pub fn side_by_side_slowdown(jobs: usize, threads: usize, cores: usize) -> f64 {
    if jobs <= 1 {
        return 1.0;
    }
    let oversubscribed = (jobs * threads) as f64 / cores.max(1) as f64;
    1.6 * oversubscribed.max(1.0)
}

/// Control steps per second of a robot's environment with a policy acting (measured).
fn env_rate(robot: &str) -> f64 {
    match robot {
        "cheetah" => 3000.0,
        "walker" => 2500.0,
        "quadruped" => 1200.0,
        "humanoid" => 500.0,
        _ => 1000.0,
    }
}

/// The mean `updates_per_s` of a run's metrics rows that updated (its own measured rate).
fn measured_update_rate(csv: &Path) -> Option<f64> {
    let rates: Vec<f64> = crate::run::metrics::column(csv, "updates_per_s").into_iter().filter(|&r| r > 0.0).collect();
    (rates.len() >= 3).then(|| rates.iter().sum::<f64>() / rates.len() as f64)
}

/// The mean `episode_length` of a run's metrics rows, once it has a few.
fn mean_episode_length(csv: &Path) -> Option<f64> {
    let lengths = crate::run::metrics::column(csv, "episode_length");
    (lengths.len() >= 3).then(|| lengths.iter().sum::<f64>() / lengths.len() as f64)
}

/// The pre-training run folder whose module a task stage drives: the run on this machine when its
/// module is here, else the committed record when its module is there, else the run (still to come).
fn module_folder(run: &Path, record: &Path) -> PathBuf {
    let has_module = |dir: &Path| dir.join("motor_primitives/manifest.json").is_file();
    if !has_module(run) && has_module(record) { record.to_path_buf() } else { run.to_path_buf() }
}

/// The episodes the module in `folder/motor_primitives` was trained for.
fn module_episodes(folder: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(folder.join("motor_primitives/manifest.json")).ok()?;
    serde_json::from_str::<serde_json::Value>(&text).ok()?.get("episodes")?.as_u64()
}

/// An evaluation report, when `path` holds one.
fn read_eval(path: &Path) -> Option<EvalReport> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Seconds as Slurm's `--time`: `h:mm:ss`, or `d-hh:mm:ss` from a day on.
fn slurm_time(seconds: f64) -> String {
    let s = seconds.max(60.0).ceil() as u64;
    let (d, h, m, s) = (s / 86_400, s / 3600 % 24, s / 60 % 60, s % 60);
    if d > 0 { format!("{d}-{h:02}:{m:02}:{s:02}") } else { format!("{h}:{m:02}:{s:02}") }
}

/// Seconds as `h:mm:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}
