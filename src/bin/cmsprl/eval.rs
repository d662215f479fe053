//! `eval`: a task-training run's deterministic policy on seeds 0..N−1, written to `eval.json`, and
//! optionally episode 0 rendered.

use std::path::PathBuf;
use std::sync::Arc;

use cmsprl::env::Policy;
use cmsprl::hrl::Controller;
use cmsprl::report::{RecordOptions, record_rollout};
use cmsprl::rl::SacPolicy;
use cmsprl::robot::RobotModel;
use cmsprl::run::write_atomic;
use cmsprl::skills::PretrainedModule;
use cmsprl::task::make_env;

use crate::args::CliResult;

#[derive(clap::Args)]
pub struct EvalArgs {
    /// The task-training run folder (runs/<name>).
    #[arg(long)]
    pub run: PathBuf,
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Also render episode 0 to this GIF.
    #[arg(long)]
    pub render: Option<PathBuf>,
}

/// What `eval` needs of a task run's `run.json`.
#[derive(serde::Deserialize)]
struct TaskRun {
    method: String,
    robot: String,
    task: String,
    skills: Option<PathBuf>,
}

pub fn eval(args: EvalArgs) -> CliResult {
    let record_path = args.run.join("run.json");
    if let Some(kind) = cmsprl::run::RunKind::of_folder(&args.run)
        && kind != cmsprl::run::RunKind::Task
    {
        return Err(
            format!("{}: a {kind:?} run; eval takes a task-training run (`train`)", record_path.display()).into()
        );
    }
    let text = std::fs::read_to_string(&record_path).map_err(|e| format!("{}: {e}", record_path.display()))?;
    let record: TaskRun = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", record_path.display()))?;
    let model = Arc::new(RobotModel::load(&record.robot)?);
    let mut env = make_env(model, &record.task, 1000)?;
    let checkpoint = args.run.join("checkpoint");
    let label = format!("{} {}", record.robot, record.task);
    // The trained policy over s^+ = (s, s^e), the same for the report and the rendering.
    let render = |env: &mut dyn cmsprl::task::RobotEnv, policy: &mut dyn Policy, steps: usize| -> CliResult {
        if let Some(out) = &args.render {
            let options = RecordOptions { steps, seed: 0, out, frames: None, label: label.clone() };
            println!("wrote {}", record_rollout(env, policy, &options)?.gif.display());
        }
        Ok(())
    };
    let report = if record.method == "sac" {
        let (mut sac, train_config) = cmsprl::hrl::load_sac_baseline(&checkpoint)?;
        let horizon = train_config.episode_steps.unwrap_or(usize::MAX).min(env.horizon());
        let report = cmsprl::hrl::evaluate_sac_baseline(env.as_mut(), &mut sac, horizon, args.episodes)?;
        render(env.as_mut(), &mut SacPolicy { sac: &mut sac, deterministic: true }, horizon)?;
        report
    } else {
        let skills = record.skills.clone().ok_or_else(|| format!("{}: no skills folder", record_path.display()))?;
        let mut primitives = PretrainedModule::load(&skills.join("motor_primitives"))?;
        let (mut agent, hrl_run, _, _) = cmsprl::hrl::load_controller(&checkpoint)?;
        let config = &hrl_run.config;
        let report =
            cmsprl::hrl::evaluate_controller(env.as_mut(), &mut primitives, &mut agent, config, args.episodes)?;
        let (s_dim, steps) = (env.obs_dim(), config.horizon.min(env.horizon()));
        let mut controller = Controller::new(&mut agent, &mut primitives, config.k, s_dim);
        render(env.as_mut(), &mut controller, steps)?;
        report
    };
    println!(
        "{} episodes: score {:.2} ± {:.2}, return {:.2} ± {:.2}",
        report.scores.len(),
        report.mean_score,
        report.std_score,
        report.mean_return,
        report.std_return
    );
    let path = args.run.join("eval.json");
    let text = serde_json::to_vec_pretty(&report)?;
    write_atomic(&path, |w| std::io::Write::write_all(w, &text))?;
    println!("wrote {}", path.display());
    Ok(())
}
