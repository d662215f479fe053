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
//!
//! This file holds the grid file's schema and its expansion into stages; `status` says where each
//! stage stands (a run folder, a committed record), `running` runs and publishes stages, `estimate`
//! plans machine time, `slurm` writes batch scripts.

mod estimate;
mod running;
mod slurm;
mod status;

pub use estimate::side_by_side_slowdown;

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::ExperimentError;
use super::task_run::{TaskMethod, TaskRunSpec};
use crate::hrl::{HrlConfig, UpdatesPer};
use crate::nn::Precision;
use crate::run::{JobConfig, Preset};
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
    /// Its seed: `config.run.seed`.
    Pretrain {
        robot: String,
        config: PretrainConfig,
    },
    Task {
        spec: TaskRunSpec,
        method: GridMethod,
        pretrain_seed: u64,
        task_seed: u64,
    },
    Eval {
        episodes: usize,
    },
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
    /// A checkpoint short of the budget: resumed. (Or past it: refused, since a run is never shortened.)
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
        use crate::run::settings::{MAX_EVAL_EPISODES, MAX_THREADS};
        if file.eval_episodes > MAX_EVAL_EPISODES || file.threads > MAX_THREADS {
            let (e, t) = (file.eval_episodes, file.threads);
            let why = format!(
                "eval_episodes = {e}, threads = {t}: at most {MAX_EVAL_EPISODES} episodes and {MAX_THREADS} threads"
            );
            return Err(bad(why));
        }
        // A task stage's seed is 1000·p + t, one per (pre-training seed, task seed) pair.
        if let Some(t) = file.task_seeds.iter().find(|&&t| t >= 1000) {
            return Err(bad(format!("task_seeds: {t} is not below 1000 (seed 1000·p + t would repeat a cell's)")));
        }
        if let Some(p) = file.pretrain_seeds.iter().find(|&&p| p > u64::MAX / 1000 - 1) {
            return Err(bad(format!("pretrain_seeds: {p} is too large (a task seed is 1000·p + t)")));
        }
        if let Some(robot) = file.robot.keys().find(|r| !file.robots.contains(r)) {
            return Err(bad(format!("[robot.{robot}]: {robot} is not in robots")));
        }
        // Stage ids and folders carry the robot, and task files list robots by name: a robot file
        // (which `pretrain --robot` takes) would name no task's robot and nest the stage folders.
        if let Some(robot) = file.robots.iter().find(|r| !crate::run::folder::is_run_name(r) || r.contains('.')) {
            return Err(bad(format!("robots: {robot:?} is not a robot's name (a grid takes names, such as walker)")));
        }
        for task in &file.tasks {
            let robots = TaskSpec::robots_of(task).map_err(|e| bad(e.to_string()))?;
            if !file.robots.iter().any(|r| robots.contains(r)) {
                let why = format!("tasks: {task} is for {}, none of the grid's robots", robots.join(", "));
                return Err(bad(why));
            }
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
                    let kind = StageKind::Pretrain { robot: robot.clone(), config: config.with_seed(p) };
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
                                    // The run folder to come; pointed at the finished module below.
                                    (TaskMethod::Hrl, Some(root.join(&pretrain_id)), vec![pretrain_id])
                                }
                            };
                            let mut config = task_config.clone().with_seed(1000 * p + t);
                            config.run.threads = file.threads;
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
        let mut grid = Self { file, path: path.to_path_buf(), root, records, stages };
        grid.point_tasks_at_finished_modules();
        Ok(grid)
    }

    /// Each task stage drives the module its pre-training stage finished: the run folder on this
    /// machine when the run is done there, else the committed record. A local run of another
    /// identity or short of the budget is never driven while a finished one is at hand; with none
    /// finished, the run folder the pre-training stage will fill.
    fn point_tasks_at_finished_modules(&mut self) {
        let finished: BTreeMap<String, PathBuf> = self
            .stages
            .iter()
            .filter(|s| matches!(s.kind, StageKind::Pretrain { .. }))
            .map(|s| (s.id.clone(), self.finished_folder(s).unwrap_or(&s.folder).to_path_buf()))
            .collect();
        for stage in &mut self.stages {
            let StageKind::Task { spec, .. } = &mut stage.kind else { continue };
            if let (Some(skills), Some(folder)) =
                (spec.skills.as_mut(), stage.deps.first().and_then(|d| finished.get(d)))
            {
                *skills = folder.clone();
            }
        }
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
        for (what, list, keep) in [
            ("robots", &mut file.robots, robots),
            ("tasks", &mut file.tasks, tasks),
            ("methods", &mut file.methods, methods),
        ] {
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
}

fn pretrain_config(file: &GridFile, path: &Path, over: &RobotBudget, method: Method) -> Result<PretrainConfig, String> {
    let preset = over.pretrain.preset.or(file.pretrain.preset).unwrap_or(Preset::Default);
    let mut c = PretrainConfig::preset(preset, method);
    if let Some(variant) = over.pretrain.config.as_ref().or(file.pretrain.config.as_ref()) {
        let variant = path.parent().unwrap_or(Path::new("")).join(variant);
        let preset = c.clone();
        c = crate::run::config_file(&c, &variant).map_err(|e| format!("pretrain.config: {e}"))?;
        // What the grid itself says, which a variant would set only to be overridden: always the
        // method, seed and threads; the budget and arithmetic where the grid names them.
        let episodes_named = over.pretrain.episodes.or(file.pretrain.episodes).is_some();
        let owned = [
            ("method", c.method != preset.method, "methods"),
            ("run.seed", c.run.seed != preset.run.seed, "pretrain_seeds"),
            ("run.threads", c.run.threads != preset.run.threads, "threads"),
            ("episodes", episodes_named && c.episodes != preset.episodes, "[pretrain] episodes"),
            ("sac.precision", file.precision.is_some() && c.sac.precision != preset.sac.precision, "precision"),
        ];
        if let Some((field, _, grid)) = owned.into_iter().find(|&(_, set, _)| set) {
            return Err(format!("pretrain.config: {} sets {field}; the grid's {grid} say which", variant.display()));
        }
    }
    c.run.threads = file.threads;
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
    // The budget is the robot's where it names one (in either unit), else the grid's; one unit per
    // level, since a budget in control steps would stop the run before its episodes.
    let budget = if over.task.episodes.is_some() || over.task.steps.is_some() { &over.task } else { &file.task };
    match (budget.episodes, budget.steps) {
        (Some(n), Some(steps)) => {
            return Err(format!("task: episodes = {n} and steps = {steps}; a budget is one of them"));
        }
        (Some(n), None) => (c.episodes, c.total_steps) = (n, None),
        (None, Some(steps)) => c.total_steps = Some(steps),
        (None, None) => {}
    }
    c.updates_per = over.task.updates_per.or(file.task.updates_per).unwrap_or(c.updates_per);
    c.sac.precision = file.precision.unwrap_or(c.sac.precision);
    c.validate().map_err(|e| e.to_string())?;
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_expands_into_its_stages_in_dependency_order() {
        let text = "name = \"e\"\nrobots = [\"walker\"]\ntasks = [\"hurdles\", \"gaps\"]\nmethods = [\"sac\", \"cms-prl\"]\n\
            pretrain_seeds = [0, 1]\ntask_seeds = [2]\nprecision = \"f32\"\n";
        let file: GridFile = toml::from_str(text).unwrap();
        let g = Grid::expand(file, Path::new("grids/e.toml"), Path::new("runs"), Path::new("results")).unwrap();
        // 2 pre-trainings (SAC has none), then per task × method × pre-training seed a task and its evaluation.
        assert_eq!(g.stages.len(), 2 + 2 * 2 * 2 * 2);
        let position = |id: &str| g.stages.iter().position(|s| s.id == id).unwrap_or_else(|| panic!("{id}"));
        for s in &g.stages {
            for d in &s.deps {
                assert!(position(d) < position(&s.id), "{} before {d}", s.id);
            }
        }
        let task = &g.stages[position("task-walker-gaps-cms-prl-p1-t2")];
        assert_eq!(task.deps, ["pretrain-walker-cms-prl-p1"]);
        assert_eq!(task.folder, Path::new("runs/grid-e/task-walker-gaps-cms-prl-p1-t2"));
        assert_eq!(task.record, Path::new("results/e/task-walker-gaps-cms-prl-p1-t2"));
        let StageKind::Task { spec, .. } = &task.kind else { unreachable!() };
        assert_eq!(spec.config.run.seed, 1000 + 2, "seed 1000 p + t");
        assert!(g.stages[position("task-walker-hurdles-sac-p0-t2")].deps.is_empty());
        // Past the thread limit, refused before any stage starts.
        let err = g.run(1_000_000, &|_| {}).unwrap_err().to_string();
        assert!(err.contains("--jobs 1000000"), "{err}");
        assert_eq!(g.stages[position("eval-walker-hurdles-sac-p0-t2")].deps, ["task-walker-hurdles-sac-p0-t2"]);
        // A robot given as a file, and a task none of the grid's robots runs, are refused by name.
        let file_robot = text.replace("[\"walker\"]", "[\"models/walker.urdf\"]");
        let err =
            Grid::expand(toml::from_str(&file_robot).unwrap(), Path::new("g.toml"), Path::new("r"), Path::new("s"));
        assert!(err.unwrap_err().to_string().contains("robots: \"models/walker.urdf\" is not a robot's name"));
        let cheetah = text.replace("[\"walker\"]", "[\"cheetah\"]").replace("\"hurdles\", \"gaps\"", "\"limbos\"");
        let err = Grid::expand(toml::from_str(&cheetah).unwrap(), Path::new("g.toml"), Path::new("r"), Path::new("s"));
        assert!(err.unwrap_err().to_string().contains("tasks: limbos is for"), "limbos is no Cheetah task");
        // An unknown method is named.
        let bad = text.replace("\"sac\", \"cms-prl\"", "\"sac\", \"ppo\"");
        let err = Grid::expand(toml::from_str(&bad).unwrap(), Path::new("g.toml"), Path::new("r"), Path::new("s"));
        assert!(err.unwrap_err().to_string().contains("ppo"));
        // A task seed of 1000 would give cell (p0, t1000) the seed of cell (p1, t0): refused.
        let clash = text.replace("task_seeds = [2]", "task_seeds = [2, 1000]");
        let err = Grid::expand(toml::from_str(&clash).unwrap(), Path::new("g.toml"), Path::new("r"), Path::new("s"));
        let err = err.unwrap_err().to_string();
        assert!(err.contains("g.toml") && err.contains("task_seeds: 1000"), "{err}");
        let many = format!("{text}eval_episodes = 2000000\n");
        let err = Grid::expand(toml::from_str(&many).unwrap(), Path::new("g.toml"), Path::new("r"), Path::new("s"));
        assert!(err.unwrap_err().to_string().contains("eval_episodes = 2000000"));
    }

    #[test]
    fn a_task_budget_is_one_unit_and_the_robots_beats_the_grids() {
        let base = "name = \"e\"\nrobots = [\"walker\"]\ntasks = [\"hurdles\"]\nmethods = [\"cms-prl\"]\n\
            pretrain_seeds = [0]\ntask_seeds = [0]\nprecision = \"f32\"\n[task]\nsteps = 20000\n";
        let expand = |text: &str| {
            Grid::expand(toml::from_str(text).unwrap(), Path::new("g.toml"), Path::new("r"), Path::new("s"))
        };
        let budget = |g: &Grid| match &g.stage("task-walker-hurdles-cms-prl-p0-t0").unwrap().kind {
            StageKind::Task { spec, .. } => (spec.config.episodes, spec.config.total_steps),
            _ => unreachable!(),
        };
        let default_episodes = HrlConfig::preset(Preset::Default).episodes;
        assert_eq!(budget(&expand(base).unwrap()), (default_episodes, Some(20000)));
        let both = format!("{base}episodes = 30\n");
        let err = expand(&both).unwrap_err().to_string();
        assert!(err.contains("g.toml") && err.contains("episodes = 30 and steps = 20000"), "{err}");
        // The Walker's budget in episodes replaces the grid's in steps, not both standing.
        let walker = format!("{base}[robot.walker.task]\nepisodes = 30\n");
        assert_eq!(budget(&expand(&walker).unwrap()), (30, None));
    }
}
