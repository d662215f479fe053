//! `train` (task training: the high-level controller over a pre-trained module, or the SAC baseline
//! from scratch) and `train-sac` (SAC on the basic environment's dense motor reward).

use std::io::Write;
use std::path::PathBuf;

use cmsprl::experiment::{SacRunSpec, TaskMethod, TaskRunSpec, train_sac_run, train_task};
use cmsprl::hrl::HrlConfig;
use cmsprl::rl::{EpisodeRow, TrainConfig, UpdateSchedule};
use cmsprl::run::Preset;

use crate::args::{CliResult, RunArgs, print_blowups, print_plots, warn_past_budget};
use crate::progress::Progress;

#[derive(clap::Args)]
pub struct TrainArgs {
    #[arg(long)]
    pub robot: String,
    #[arg(long)]
    pub task: String,
    /// A pre-training run folder (any method's motor primitive module).
    #[arg(long)]
    pub skills: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = TaskMethod::Hrl)]
    pub method: TaskMethod,
    /// quick | default | paper (Table Params2: 1e4 episodes of 1000 steps)
    #[arg(long, value_enum, default_value_t = Preset::Default)]
    pub preset: Preset,
    /// The run's seed (default: the --config file's `run.seed`, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// N2: task episodes (the preset's if absent; the SAC baseline trains N2 · T steps). With
    /// --resume, the run's new total (never shorter than it has run).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// A budget in control steps instead of episodes (the controller and the SAC baseline alike, as
    /// a grid's `[task] steps`). With --resume, the run's new total. Not with --episodes.
    #[arg(long, conflicts_with = "episodes")]
    pub steps: Option<u64>,
    /// What the controller's n updates count against: episode (the paper) or horizon (n per T
    /// control steps, which a budget in steps wants). The preset's (episode) if absent.
    #[arg(long, value_enum)]
    pub updates_per: Option<cmsprl::hrl::UpdatesPer>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(clap::Args)]
pub struct TrainSacArgs {
    #[arg(long, default_value = "cheetah")]
    pub robot: String,
    /// The environment (only `basic`: flat ground, dense r^m reward; the tasks train with `train`).
    #[arg(long, alias = "env", default_value = "basic")]
    pub task: String,
    /// Episode length in control steps (dm_control's 1000).
    #[arg(long, default_value_t = 1000)]
    pub horizon: usize,
    /// Environment steps in total (TrainConfig's if absent). With --resume, the run's new total.
    #[arg(long)]
    pub steps: Option<u64>,
    /// The run's seed (default: the --config file's `run.seed`, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// γ: discount factor (SacConfig's if absent, as every setting below).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// τ: Polyak factor of the target critics.
    #[arg(long)]
    pub tau: Option<f64>,
    /// Learning rate of actor, critics and α.
    #[arg(long)]
    pub lr: Option<f64>,
    /// B: minibatch size.
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Hidden width of the D2RL networks.
    #[arg(long)]
    pub hidden_width: Option<usize>,
    /// Hidden layers of the D2RL networks.
    #[arg(long)]
    pub hidden_depth: Option<usize>,
    /// Gradient updates after every environment step.
    #[arg(long)]
    pub updates_per_step: Option<u64>,
    /// Uniform-random steps before the policy acts and updates begin.
    #[arg(long)]
    pub random_steps: Option<u64>,
    /// Evaluate the deterministic policy every this many steps (0: never).
    #[arg(long)]
    pub eval_every: Option<u64>,
    #[arg(long)]
    pub eval_episodes: Option<usize>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// A flag given on the command line replaces the config's value.
fn set<T>(slot: &mut T, flag: Option<T>) {
    if let Some(v) = flag {
        *slot = v;
    }
}

pub fn train_sac(args: TrainSacArgs) -> CliResult {
    if args.task != "basic" {
        return Err(format!(
            "--task {}: train-sac trains on `basic`; the tasks train with `train --method sac`",
            args.task
        )
        .into());
    }
    let mut config = args.run.layered_run(TrainConfig::default())?;
    set(&mut config.sac.gamma, args.gamma);
    set(&mut config.sac.tau, args.tau);
    if let Some(lr) = args.lr {
        (config.sac.critic_lr, config.sac.actor_lr, config.sac.alpha_lr) = (lr, lr, lr);
    }
    set(&mut config.sac.batch_size, args.batch_size);
    set(&mut config.sac.hidden_width, args.hidden_width);
    set(&mut config.sac.hidden_depth, args.hidden_depth);
    set(&mut config.total_steps, args.steps);
    if let Some(n) = args.random_steps {
        (config.random_steps, config.learning_starts) = (n, n);
    }
    if let Some(updates) = args.updates_per_step {
        config.schedule = UpdateSchedule::EverySteps { every: 1, updates };
    }
    set(&mut config.run.eval_every, args.eval_every);
    set(&mut config.run.eval_episodes, args.eval_episodes);
    set(&mut config.run.seed, args.seed);
    args.run.set_precision(&mut config.sac);
    config.validate()?;
    let mut spec = SacRunSpec { robot: args.robot, horizon: args.horizon, config };
    let run = args.run.folder(spec.default_name())?;
    args.run.keep_recorded_budget(&mut spec.config, &run, args.steps.is_some(), &[("steps", "total_steps")])?;
    let mut bar = Progress::new(spec.config.total_steps, "steps")?;
    let mut on_row = |row: &EpisodeRow| {
        let eval = row.eval_forward_velocity.map_or(String::new(), |v| format!(" eval speed {v:.2} m/s"));
        bar.update(row.step, format!("return {:.1} speed {:.2} m/s{eval}", row.episode_return, row.forward_velocity));
    };
    let summary = train_sac_run(&run, &spec, args.run.resume, &mut on_row)?;
    bar.reached(summary.progress.env_steps);
    bar.finish();
    warn_past_budget(summary.progress.env_steps, spec.config.total_steps, "steps");
    if !summary.exact {
        eprintln!("warning: the checkpoint kept no replay buffer, so this resume is not the uninterrupted run");
    }
    if let Some(e) = &summary.last_eval {
        println!(
            "final evaluation ({} episodes): return {:.2} ± {:.2}, forward speed {:.2} m/s",
            e.returns.len(),
            e.mean_return,
            e.std_return,
            e.mean_forward_velocity
        );
    }
    print_blowups(&run);
    print_plots(&run)?;
    println!("run folder: {}", run.display());
    std::io::stdout().flush()?;
    Ok(())
}

pub fn train(args: TrainArgs) -> CliResult {
    let TrainArgs { robot, task, skills, method, preset, seed, episodes, steps, updates_per, run } = args;
    let mut config = run.layered_run(HrlConfig::preset(preset))?;
    // One budget: --episodes or --steps (clap refuses both). The flag wins over a --config file's
    // budget in the other unit, which would otherwise stop the run instead.
    if let Some(n) = episodes {
        (config.episodes, config.total_steps) = (n, None);
    }
    if steps.is_some() {
        config.total_steps = steps;
    }
    set(&mut config.updates_per, updates_per);
    set(&mut config.run.seed, seed);
    run.set_precision(&mut config.sac);
    let mut spec = TaskRunSpec { robot, task, method, skills, config, preset: preset.name().into() };
    let folder = run.folder(spec.default_name())?;
    let budget = [("episodes", "episodes"), ("total_steps", "total_steps")];
    run.keep_recorded_budget(&mut spec.config, &folder, episodes.is_some() || steps.is_some(), &budget)?;
    let (total, unit) = spec.budget();
    let mut bar = Progress::new(total, unit)?;
    let mut on_row = |row: &EpisodeRow| {
        let at = if unit == "steps" { row.step } else { row.episode + 1 };
        bar.update(at, format!("score {} return {:.1}", row.score, row.episode_return));
    };
    let summary = train_task(&folder, &spec, run.resume, &mut on_row)?;
    let done = if unit == "steps" { summary.progress.env_steps } else { summary.progress.episodes };
    bar.reached(done);
    bar.finish();
    warn_past_budget(done, total, unit);
    if !summary.exact {
        eprintln!("warning: the checkpoint kept no replay buffer, so this resume is not the uninterrupted run");
    }
    if let Some(e) = summary.last_eval {
        println!(
            "last evaluation: score {:.2} ± {:.2}, return {:.2} ± {:.2}",
            e.mean_score, e.std_score, e.mean_return, e.std_return
        );
    }
    print_blowups(&folder);
    print_plots(&folder)?;
    println!("run folder: {}", folder.display());
    Ok(())
}
