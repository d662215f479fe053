//! Running a grid: one stage (resumed when partial), its record under `results/`, and every stage
//! not done yet, several side by side as their dependencies finish.

use std::collections::HashSet;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::status::module_episodes;
use super::{Grid, Stage, StageKind, StageStatus};
use crate::experiment::ExperimentError;
use crate::experiment::record::{self, StageRecord};
use crate::experiment::task_run::{evaluate_task_run, train_task};

/// The most stages `grid --jobs` runs side by side (each is a thread).
pub const MAX_JOBS: usize = 256;

impl Grid {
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
        if let Some(why) = self.past_budget(stage).or_else(|| self.other_run(stage)) {
            return Err(ExperimentError::Spec(format!("stage {}: {why}", stage.id)));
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
            StageKind::Pretrain { robot, config } => {
                let episodes = config.episodes;
                let mut on_episode = |row: &crate::skills::PretrainRow| {
                    tick(format!("episode {}/{episodes}", row.episode + 1));
                    Ok(())
                };
                crate::skills::pretrain(robot, config, &stage.folder, resume, &mut on_episode).map(|_| ())?;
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
                let done = StageRecord::new(&stage.id, episodes, env_steps, precision(&config.sac), config.run.threads);
                record::write_run(&stage.folder, &stage.record, &done, true)
            }
            StageKind::Task { spec, .. } => {
                let progress = crate::rl::checkpoint::read_manifest(&stage.folder.join("checkpoint"))
                    .map_err(|e| ExperimentError::Spec(format!("{}: {e}", stage.folder.display())))?
                    .progress;
                let c = &spec.config;
                let done =
                    StageRecord::new(&stage.id, progress.episodes, progress.env_steps, c.sac.precision, c.run.threads);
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
        if jobs > MAX_JOBS {
            return Err(ExperimentError::Spec(format!("--jobs {jobs}: at most {MAX_JOBS} stages side by side")));
        }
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
}
