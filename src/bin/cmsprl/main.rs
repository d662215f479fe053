//! The `cmsprl` command line. It only parses and calls the library: one file per group of commands,
//! the same flag for the same thing in every command (`--robot`, `--task`, `--name`, `--resume`,
//! `--threads`, `--config`), closed sets as value enums, and every default taken from the library's
//! config structs and presets (a flag left out keeps the config's value).

mod args;
mod eval;
mod figures;
mod grid;
mod inspect;
mod plot;
mod pretrain;
mod progress;
mod rollout;
mod train;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "cmsprl", version = cmsprl::run::BUILD, about = "Pure-Rust robot learning: dm_control robots in rapier, SAC and CMS-PRL")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a robot: links, joints, degrees of freedom, masses, action and observation dims.
    Inspect(inspect::InspectArgs),
    /// List the tasks, the robots each applies to, and their task-feature (s^e) dims.
    Tasks,
    /// Run a simple policy and report return, falls, distance and speed.
    Rollout(rollout::RolloutArgs),
    /// Render a rollout to an animated GIF (side view, camera on the torso).
    Render(rollout::RenderArgs),
    /// Pre-train a motor primitive module (CMS-PRL, DIAYN-C, APS or an ablation) in the basic environment.
    Pretrain(pretrain::PretrainArgs),
    /// Roll out a pre-trained module's skills (random z^c and each discrete z): r^m, speed,
    /// discriminator accuracy; writes <run>/skills.csv.
    Skills(pretrain::SkillsArgs),
    /// Task training: a high-level controller over a pre-trained module (`--skills runs/<run>`), or
    /// the SAC baseline on torques from scratch (`--method sac`).
    Train(train::TrainArgs),
    /// Train SAC from scratch in the basic environment on the dense motor reward r^m.
    TrainSac(train::TrainSacArgs),
    /// Evaluate a task-training run: deterministic policy on seeds 0..N-1, mean ± std of score and
    /// return, written to <run>/eval.json; `--render out.gif` renders episode 0.
    Eval(eval::EvalArgs),
    /// Run a results grid (grids/<name>.toml): pre-training, task runs and evaluations, resuming what
    /// is partial and skipping what is done; --dry-run plans it, --export slurm DIR writes sbatch arrays.
    Grid(grid::GridArgs),
    /// Tables 3 and 4 (Markdown and CSV under results/) from a grid's evaluations.
    Table(grid::TableArgs),
    /// The paper's pre-training figures as PNG under --out: Fig. 7 (r^f return over pre-training,
    /// mean ± std over seeds, per robot), Fig. 8 (t-SNE of the policy's hidden layer for random
    /// skills, coloured by r^m), Fig. 9 (r^m distributions under the Table 5 activity parameters).
    Figures(figures::FiguresArgs),
    /// Plot a run's metrics.csv as PNG line charts: its standard charts into the run folder, or
    /// chosen columns (`--y`, repeatable) against `--x` into `--out`.
    Plot(plot::PlotArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Inspect(a) => inspect::inspect(a),
        Command::Tasks => inspect::list_tasks(),
        Command::Rollout(a) => rollout::rollout(a),
        Command::Render(a) => rollout::render(a),
        Command::Pretrain(a) => pretrain::pretrain(a),
        Command::Skills(a) => pretrain::skills(a),
        Command::Train(a) => train::train(a),
        Command::TrainSac(a) => train::train_sac(a),
        Command::Eval(a) => eval::eval(a),
        Command::Plot(a) => plot::plot(a),
        Command::Grid(a) => grid::grid(a),
        Command::Table(a) => grid::table(a),
        Command::Figures(a) => figures::figures(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
