//! `experiment`: the paper's protocol on top of the learners. A task run as a folder (train and
//! evaluate it, [`task_run`]), a SAC run on the basic environment as a folder ([`sac_run`]), the
//! results grid that expands robots × tasks × methods × seeds into
//! pre-training, task-training and evaluation stages and runs what is missing ([`grid`]), its Slurm
//! export, the tables of scores the evaluations add up to ([`table`]), and the figures of
//! pre-training (Figs. 7–9: [`figures`]).
//!
//! It sits above `skills` and `hrl` (it loads a pre-trained module and hands it to the controller)
//! and below the command line, which only parses flags and calls it.

pub mod figures;
pub mod budget;
pub mod grid;
pub mod paper;
pub mod record;
pub mod sac_run;
pub mod table;
pub mod task_run;

use std::path::PathBuf;

use thiserror::Error;

pub use figures::{
    Fig7Config, Fig8Config, Fig8Data, Fig9Config, Fig9Group, FigureError, HiddenPoints, fig7, fig7_band,
    fig7_grid_runs, fig8, fig8_data, fig9, fig9_groups,
};
pub use grid::{Grid, GridFile, Stage, StageKind, StageStatus};
pub use record::StageRecord;
pub use sac_run::{SacRunSpec, train_sac_run};
pub use table::{Tables, tables};
pub use task_run::{TaskMethod, TaskRunRecord, TaskRunSpec, evaluate_task_run, task_record, train_task};

#[derive(Debug, Error)]
pub enum ExperimentError {
    #[error("{0}")]
    Spec(String),
    #[error("{path}: {why}")]
    File { path: PathBuf, why: String },
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
    #[error(transparent)]
    Task(#[from] crate::task::TaskError),
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
    #[error(transparent)]
    Skill(#[from] crate::skills::SkillError),
    #[error(transparent)]
    Train(#[from] crate::rl::TrainError),
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    #[error(transparent)]
    Rollout(#[from] crate::report::RolloutError),
    #[error("stage {stage}: {source}")]
    Stage { stage: String, source: Box<ExperimentError> },
}
