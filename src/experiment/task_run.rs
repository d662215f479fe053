//! One task-training run as a folder: train it (the high-level controller over a pre-trained module,
//! or the SAC baseline from scratch), and evaluate it (`eval.json`, optionally a GIF of episode 0).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::ExperimentError;
use crate::env::Policy;
use crate::hrl::{self, Controller, HrlConfig};
use crate::report::{RecordOptions, record_rollout};
use crate::rl::{EpisodeRow, SacPolicy};
use crate::robot::RobotModel;
use crate::run::folder::name_part;
use crate::run::{EvalReport, RunIdentity, RunKind, RunSummary, Session, write_atomic};
use crate::skills::PretrainedModule;
use crate::task::{RobotEnv, make_env};

/// What learns a task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum TaskMethod {
    /// The high-level controller over a pre-trained module.
    Hrl,
    /// The SAC baseline on torques, from scratch.
    Sac,
}

impl std::fmt::Display for TaskMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TaskMethod::Hrl => "hrl",
            TaskMethod::Sac => "sac",
        })
    }
}

/// A task run: which robot, task and learner, with which module, config and seed.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskRunSpec {
    pub robot: String,
    pub task: String,
    pub method: TaskMethod,
    /// The pre-training run folder whose `motor_primitives/` the controller drives (`Hrl` only).
    pub skills: Option<PathBuf>,
    /// The run's config; `config.run.seed` is its seed, and the SAC baseline takes its budget from it.
    pub config: HrlConfig,
    /// Recorded in `run.json` (a resume may change it).
    pub preset: String,
}

impl TaskRunSpec {
    /// What makes the run the run it is (`run.json`): method, robot, task, module (by its content
    /// digest, so a module replaced under its path is noticed; unset while the module does not
    /// exist), seed and every setting but the budget and threads. The module's absolute path is
    /// recorded too, so `eval` finds it from any directory, but a resume may change it: the same
    /// module committed under `results/` and read from there is the same run (docs/results.md).
    pub fn identity(&self) -> RunIdentity {
        let skills = self.skills.as_ref().map(|p| p.canonicalize().unwrap_or_else(|_| p.clone()));
        let digest = skills.as_ref().and_then(|p| PretrainedModule::digest(&p.join("motor_primitives")).ok());
        let c = &self.config;
        let task_digest = crate::task::TaskSpec::content_digest(&self.task).ok();
        // A record from before task digests were recorded ran a built-in task as it read then.
        let task_before =
            crate::task::TaskSpec::digest_before_recorded(&self.task).map(str::to_string).or(task_digest.clone());
        RunIdentity::of(RunKind::Task)
            .fixed("method", self.method)
            .fixed("robot", &self.robot)
            .fixed("task", &self.task)
            // By content too, so a robot or task file edited in place is another run.
            .fixed_since("robot_digest", RobotModel::content_digest(&self.robot).ok())
            .fixed_since_as("task_digest", &task_digest, &task_before)
            .fixed("skills_digest", &digest)
            // One of the identity's own fields: a record without it is refused, not taken for seed 0.
            .fixed("seed", c.run.seed)
            // The SAC baseline keeps its own update schedule and acts every step on torques
            // (`HrlConfig::sac_baseline`): the controller's k, n, what n counts against and its
            // random-skill episodes do not change its run.
            .fixed_config(
                c,
                match self.method {
                    TaskMethod::Hrl => &["run.seed"],
                    TaskMethod::Sac => &["run.seed", "updates_per", "k", "updates_per_episode", "random_episodes"],
                },
            )
            .free("skills", &skills)
            .free("preset", &self.preset)
            .free("episodes", c.episodes)
            .free("total_steps", c.total_steps)
    }

    /// The run folder's name when none is given: method, robot and task (files by their stems),
    /// preset and seed: `hrl-cheetah-hurdles-quick-seed0`.
    pub fn default_name(&self) -> String {
        let (robot, task) = (name_part(&self.robot), name_part(&self.task));
        format!("{}-{robot}-{task}-{}-seed{}", self.method, self.preset, self.config.run.seed)
    }

    /// The progress a bar counts in: (total, unit). The SAC baseline and a step budget count
    /// environment steps, the controller episodes.
    pub fn budget(&self) -> (u64, &'static str) {
        match (self.method, self.config.total_steps) {
            (TaskMethod::Sac, _) => (self.config.sac_baseline(0).total_steps, "steps"),
            (TaskMethod::Hrl, Some(steps)) => (steps, "steps"),
            (TaskMethod::Hrl, None) => (self.config.episodes, "episodes"),
        }
    }
}

/// What `run.json` says of a task run (what `eval` needs to rebuild its environment and policy).
#[derive(Clone, Debug, Deserialize)]
pub struct TaskRunRecord {
    pub method: TaskMethod,
    pub robot: String,
    pub task: String,
    pub skills: Option<PathBuf>,
    /// The module's content digest when the run started (absent in runs from before it was recorded).
    pub skills_digest: Option<String>,
    /// The robot's and the task's file digests when the run started (absent in older runs).
    pub robot_digest: Option<String>,
    pub task_digest: Option<String>,
}

/// The task digest a run record stands for: the one it holds, or for a record from before records
/// held one, the built-in task's as it read then (`TaskSpec::digest_before_recorded`).
fn recorded_or_before(recorded: &Option<String>, task: &str) -> Option<String> {
    recorded.clone().or_else(|| crate::task::TaskSpec::digest_before_recorded(task).map(str::to_string))
}

/// The module a controller run drives, checked against the robot.
fn load_module(spec: &TaskRunSpec) -> Result<Option<PretrainedModule>, ExperimentError> {
    let bad = |why: String| Err(ExperimentError::Spec(why));
    match (spec.method, &spec.skills) {
        (TaskMethod::Hrl, None) => bad("--method hrl needs --skills runs/<pre-training run>".into()),
        (TaskMethod::Sac, Some(skills)) => {
            bad(format!("--skills {}: the SAC baseline trains from scratch; drop --skills", skills.display()))
        }
        (TaskMethod::Sac, None) => Ok(None),
        (TaskMethod::Hrl, Some(skills)) => {
            let module = PretrainedModule::load(&skills.join("motor_primitives"))?;
            if module.manifest.robot != spec.robot {
                let found = &module.manifest.robot;
                return bad(format!("{} was pre-trained on {found}, not {}", skills.display(), spec.robot));
            }
            Ok(Some(module))
        }
    }
}

/// Trains `spec` in the run folder `folder` (a `run::Session`: claimed, and with `resume`
/// continued from its checkpoint), handing each episode's row to `on_row` after `metrics.csv`.
pub fn train_task(
    folder: &Path,
    spec: &TaskRunSpec,
    resume: bool,
    on_row: &mut dyn FnMut(&EpisodeRow),
) -> Result<RunSummary, ExperimentError> {
    spec.config.validate()?;
    // The module is checked before the folder is claimed, so a refused run leaves none.
    let mut module = load_module(spec)?;
    let model = Arc::new(RobotModel::load(&spec.robot)?);
    let mut env = task_env(model, &spec.task)?;
    let c = &spec.config;
    let session = Session::claim(folder, &spec.identity(), resume, "trained run")?;
    let summary = match module.as_mut() {
        None => {
            let mut on_episode = |row: &EpisodeRow| -> Result<(), crate::rl::TrainError> {
                on_row(row);
                Ok(())
            };
            hrl::train_sac_baseline_session(&session, env.as_mut(), c, &mut on_episode)?.1
        }
        Some(module) => {
            let mut on_episode = |row: &EpisodeRow| -> Result<(), crate::rl::TrainError> {
                on_row(row);
                Ok(())
            };
            hrl::train_controller_session(&session, env.as_mut(), module, c, &mut on_episode)?.1
        }
    };
    Ok(summary)
}

/// Reads `run.json` of a task run (its seal checked).
pub fn task_record(run: &Path) -> Result<TaskRunRecord, ExperimentError> {
    let path = run.join("run.json");
    let bad = |why: String| ExperimentError::File { path: path.clone(), why };
    let (record, _) =
        crate::run::folder::read_record(run)?.ok_or_else(|| bad("is missing: not a run folder".into()))?;
    let record = serde_json::Value::Object(record);
    if let Some(kind) = record.get("kind").and_then(|k| serde_json::from_value::<RunKind>(k.clone()).ok())
        && kind != RunKind::Task
    {
        return Err(bad(format!("a {kind:?} run, not a task-training run")));
    }
    serde_json::from_value(record).map_err(|e| bad(e.to_string()))
}

/// Control steps per episode of `basic` trained as a task: the tasks' 1,000 (the basic
/// environment's own default is pre-training's 100).
const BASIC_AS_TASK_STEPS: usize = 1000;

/// The environment a task run trains and is evaluated in: a task as its file says, `basic` in
/// episodes of [`BASIC_AS_TASK_STEPS`].
pub(crate) fn task_env(model: Arc<RobotModel>, task: &str) -> Result<Box<dyn RobotEnv>, crate::env::EnvError> {
    make_env(model, task, (task == "basic").then_some(BASIC_AS_TASK_STEPS))
}

/// Evaluates the task run in `run` on `episodes` episodes (seeds 0..N−1, deterministic policy),
/// writes `eval.json`, and renders episode 0 to `render` when given.
pub fn evaluate_task_run(run: &Path, episodes: usize, render: Option<&Path>) -> Result<EvalReport, ExperimentError> {
    if episodes == 0 || episodes > 1_000_000 {
        return Err(ExperimentError::Spec(format!("--episodes {episodes}: evaluate 1 to 10⁶ episodes")));
    }
    let record = task_record(run)?;
    // A robot or task file edited since the run trained is another environment than its policy
    // learnt (a task's rule changed, say): its score would not be this run's.
    let task_recorded = recorded_or_before(&record.task_digest, &record.task);
    let files = [
        ("robot", &record.robot_digest, RobotModel::content_digest(&record.robot).ok()),
        ("task", &task_recorded, crate::task::TaskSpec::content_digest(&record.task).ok()),
    ];
    for (what, recorded, now) in files {
        if let (Some(recorded), Some(now)) = (recorded, now)
            && *recorded != now
        {
            return Err(ExperimentError::File {
                path: run.join("run.json"),
                why: format!(
                    "was trained on the {what} file {recorded}, which now reads {now}: the environment changed \
                     since, so an evaluation would not be this run's (train it again)"
                ),
            });
        }
    }
    let model = Arc::new(RobotModel::load(&record.robot)?);
    let mut env = task_env(model, &record.task)?;
    let checkpoint = run.join("checkpoint");
    let label = format!("{} {}", record.robot, record.task);
    // The trained policy over s^+ = (s, s^e), the same for the report and the rendering.
    let record_gif = |env: &mut dyn RobotEnv, policy: &mut dyn Policy, steps: usize| -> Result<(), ExperimentError> {
        if let Some(out) = render {
            record_rollout(env, policy, &RecordOptions { steps, seed: 0, out, frames: None, label: label.clone() })?;
        }
        Ok(())
    };
    let report = match record.method {
        TaskMethod::Sac => {
            let (mut sac, train_config) = hrl::load_sac_baseline(&checkpoint)?;
            let horizon = train_config.episode_steps.unwrap_or(usize::MAX).min(env.horizon());
            let report = hrl::evaluate_sac_baseline(env.as_mut(), &mut sac, horizon, episodes)?;
            record_gif(env.as_mut(), &mut SacPolicy { sac: &mut sac, deterministic: true }, horizon)?;
            report
        }
        TaskMethod::Hrl => {
            let skills = record.skills.clone().ok_or_else(|| ExperimentError::File {
                path: run.join("run.json"),
                why: "a controller run without a skills folder".into(),
            })?;
            let module_dir = skills.join("motor_primitives");
            // The digest is what ties the run to its module: a record without one is refused.
            let recorded = record.skills_digest.as_ref().ok_or_else(|| ExperimentError::File {
                path: run.join("run.json"),
                why: "records no skills_digest, so the module it was trained over cannot be told".into(),
            })?;
            {
                let now = PretrainedModule::digest(&module_dir)?;
                if &now != recorded {
                    return Err(ExperimentError::File {
                        path: module_dir,
                        why: format!(
                            "is not the module this run was trained over (its digest was {recorded}, now {now}): \
                             it was retrained or replaced"
                        ),
                    });
                }
            }
            let mut module = PretrainedModule::load(&module_dir)?;
            let (mut agent, hrl_run, _, _) = hrl::load_controller(&checkpoint)?;
            let config = &hrl_run.config;
            let report = hrl::evaluate_controller(env.as_mut(), &mut module, &mut agent, config, episodes)?;
            let (s_dim, steps) = (env.obs_dim(), config.horizon.min(env.horizon()));
            record_gif(env.as_mut(), &mut Controller::new(&mut agent, &mut module, config.k, s_dim), steps)?;
            report
        }
    };
    let path = run.join("eval.json");
    let text = crate::run::seal_json(serde_json::to_value(&report).expect("reports serialise"));
    write_atomic(&path, |w| std::io::Write::write_all(w, &text))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sac_baselines_identity_leaves_out_the_controllers_own_settings() {
        let spec = |method, k, n| TaskRunSpec {
            robot: "cheetah".into(),
            task: "hurdles".into(),
            method,
            skills: None,
            config: HrlConfig { k, updates_per_episode: n, ..HrlConfig::default() },
            preset: "default".into(),
        };
        // k and n do not reach the SAC baseline's run: the same run either way.
        assert_eq!(spec(TaskMethod::Sac, 3, 50).identity(), spec(TaskMethod::Sac, 5, 10).identity());
        // They are the controller's: another run.
        assert_ne!(spec(TaskMethod::Hrl, 3, 50).identity(), spec(TaskMethod::Hrl, 5, 50).identity());
        // A setting the baseline does use (the batch) still tells its runs apart.
        let mut other = spec(TaskMethod::Sac, 3, 50);
        other.config.sac.batch_size = 128;
        assert_ne!(spec(TaskMethod::Sac, 3, 50).identity(), other.identity());
    }

    #[test]
    fn a_record_from_before_task_digests_stands_for_the_built_in_task_as_it_read_then() {
        let identity = |task: &str| {
            let spec = TaskRunSpec {
                robot: "cheetah".into(),
                task: task.into(),
                method: TaskMethod::Sac,
                skills: None,
                config: HrlConfig::default(),
                preset: "default".into(),
            };
            spec.identity()
        };
        // The record as the identity writes it, less the task digest (as records before it read).
        let old_record = |task: &str| {
            let id = identity(task);
            let mut record = id.fixed.clone();
            record.extend(id.free.clone());
            record.remove("task_digest");
            record
        };
        // Hurdles reads as it did then (edited, its old records become another run's, as Gaps's).
        assert_eq!(identity("hurdles").differs_from(&old_record("hurdles")), None);
        // Gaps has changed since (its lava rule): the record is another run's, the field named.
        let (field, was, now) = identity("gaps").differs_from(&old_record("gaps")).unwrap();
        assert_eq!(field, "task_digest");
        assert!(was.contains("0e47a54b") && now.contains(&crate::task::TaskSpec::content_digest("gaps").unwrap()));
        // A record that holds its digest is compared by it.
        let mut record = old_record("gaps");
        record.insert("task_digest".into(), identity("gaps").fixed["task_digest"].clone());
        assert_eq!(identity("gaps").differs_from(&record), None);
    }
}
