//! Where a stage stands: done in its run folder, done by its committed record under `results/`,
//! partial (a checkpoint short of its budget, or past it: not done, and refused when run) or missing.

use std::path::Path;

use super::{Grid, Stage, StageKind, StageStatus};
use crate::experiment::record::StageRecord;
use crate::experiment::table::read_eval;

impl Grid {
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
                    && read_eval(&stage.record.join("eval.json")).is_ok_and(|r| r.returns.len() == episodes)
            }
            StageKind::Eval { .. } => {
                let task = stage.deps.first().and_then(|d| self.stage(d));
                task.is_some_and(|t| matches!(t.kind, StageKind::Task { .. }) && self.committed(t))
            }
        }
    }

    /// Whether the run part of `stage`'s record (all but an evaluation) is whole and is this stage's.
    pub(super) fn committed_run(&self, stage: &Stage) -> bool {
        let Some(done) = StageRecord::read(&stage.record) else { return false };
        let identity = match &stage.kind {
            StageKind::Pretrain { robot, config } => crate::skills::pretrain_identity(robot, config),
            StageKind::Task { spec, .. } => spec.identity(),
            StageKind::Eval { .. } => return false,
        };
        if done.stage != stage.id
            || !stage.record.join("run.json").is_file()
            || identity.differs_from_record(&stage.record).is_some()
        {
            return false;
        }
        // At the budget, not past it: a run trained further is another budget's run.
        match &stage.kind {
            StageKind::Pretrain { config, .. } => {
                done.episodes == config.episodes && module_episodes(&stage.record) == Some(config.episodes)
            }
            StageKind::Task { spec, .. } => {
                let (budget, unit) = spec.budget();
                (if unit == "steps" { done.env_steps } else { done.episodes }) == budget
            }
            StageKind::Eval { .. } => false,
        }
    }

    /// Where `stage`'s run folder holds a run trained past the stage's budget (the grid's budget
    /// lowered, or the run extended by hand), what it says: such a run is not the stage's cell, and
    /// a resume never shortens a run, so the grid cannot make it the stage's.
    pub fn past_budget(&self, stage: &Stage) -> Option<String> {
        let checkpoint = crate::rl::checkpoint::read_manifest(&stage.folder.join("checkpoint")).ok();
        let (at, budget, unit) = match &stage.kind {
            StageKind::Pretrain { config, .. } => {
                let at = module_episodes(&stage.folder).or(checkpoint.map(|m| m.progress.episodes))?;
                (at, config.episodes, "episodes")
            }
            StageKind::Task { spec, .. } => {
                let (budget, unit) = spec.budget();
                let m = checkpoint?;
                (if unit == "steps" { m.progress.env_steps } else { m.progress.episodes }, budget, unit)
            }
            StageKind::Eval { .. } => return None,
        };
        (at > budget).then(|| {
            format!(
                "its run in {} is at {at} {unit}, past the grid's {budget}; a run is never shortened, so move \
                 the folder away (it is another budget's run) or give the grid that budget",
                stage.folder.display()
            )
        })
    }

    /// Where `stage`'s run folder holds a checkpoint of another run than the stage's (another config,
    /// seed, module, robot or task file), which field differs: a resume refuses it, so the folder
    /// has to be moved away before the stage can run.
    pub fn other_run(&self, stage: &Stage) -> Option<String> {
        crate::rl::checkpoint::read_manifest(&stage.folder.join("checkpoint")).ok()?;
        let identity = match &stage.kind {
            StageKind::Pretrain { robot, config } => crate::skills::pretrain_identity(robot, config),
            StageKind::Task { spec, .. } => spec.identity(),
            StageKind::Eval { .. } => return None,
        };
        let (field, recorded, given) = identity.differs_from_record(&stage.folder)?;
        Some(format!(
            "its run in {} is another run ({field}: {recorded} there, {given} here); move the folder away",
            stage.folder.display()
        ))
    }

    /// The evaluation episodes of `task`'s evaluation stage.
    pub(super) fn eval_episodes_of(&self, task: &Stage) -> usize {
        match self.stage(&task.id.replacen("task-", "eval-", 1)).map(|s| &s.kind) {
            Some(StageKind::Eval { episodes }) => *episodes,
            _ => self.file.eval_episodes,
        }
    }

    /// Where `stage` stands in its run folder on this machine alone. A run whose `run.json` says it is
    /// another run than the stage's (another config, seed or module) is never done: running the stage
    /// then stops at the resume's refusal, which names the field.
    pub(super) fn local_status(&self, stage: &Stage) -> StageStatus {
        let checkpoint = crate::rl::checkpoint::read_manifest(&stage.folder.join("checkpoint")).ok();
        let identity = match &stage.kind {
            StageKind::Pretrain { robot, config } => Some(crate::skills::pretrain_identity(robot, config)),
            StageKind::Task { spec, .. } => Some(spec.identity()),
            StageKind::Eval { .. } => None,
        };
        if checkpoint.is_some() && identity.is_some_and(|i| i.differs_from_record(&stage.folder).is_some()) {
            return StageStatus::Partial;
        }
        if self.past_budget(stage).is_some() {
            return StageStatus::Partial;
        }
        match &stage.kind {
            StageKind::Pretrain { config, .. } => match (module_episodes(&stage.folder), checkpoint) {
                (Some(e), _) if e == config.episodes => StageStatus::Done,
                (_, Some(_)) => StageStatus::Partial,
                _ => StageStatus::Missing,
            },
            StageKind::Task { spec, .. } => match checkpoint {
                None => StageStatus::Missing,
                Some(m) => {
                    let (budget, unit) = spec.budget();
                    let at = if unit == "steps" { m.progress.env_steps } else { m.progress.episodes };
                    if at == budget { StageStatus::Done } else { StageStatus::Partial }
                }
            },
            StageKind::Eval { episodes } => {
                // An evaluation is of its task run as that run stands here: a run short of its
                // budget, or one of another identity (another config, seed or module), makes its
                // earlier evaluation stale. (A folder holding only an evaluation, its checkpoint
                // pruned, keeps it.)
                let task = stage.deps.first().and_then(|d| self.stage(d));
                let stale = task.is_some_and(|t| match &t.kind {
                    StageKind::Task { spec, .. } => {
                        let other_run = t.folder.join("run.json").is_file()
                            && spec.identity().differs_from_record(&t.folder).is_some();
                        other_run || self.local_status(t) == StageStatus::Partial
                    }
                    _ => false,
                });
                if stale {
                    return StageStatus::Missing;
                }
                let eval = stage.folder.join("eval.json");
                let report = read_eval(&eval).ok();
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
}

/// The episodes the module in `folder/motor_primitives` was trained for.
pub(super) fn module_episodes(folder: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(folder.join("motor_primitives/manifest.json")).ok()?;
    serde_json::from_str::<serde_json::Value>(&text).ok()?.get("episodes")?.as_u64()
}
