//! Where the time goes, per stage kind and robot (issue: machine time per row): a short run of each
//! stage a grid runs (pre-training, the controller, the SAC baseline, evaluation) at the grid's
//! `default` sizes, one update thread, with `run::profile` counting wall time per phase. Prints one
//! row per stage: its wall time and the share spent in updates, physics, sensing (s and φ), s^e,
//! the acting policy's forward pass (the skill policy, the frozen module, SAC's), the controller's
//! forward pass, I/O (checkpoints, modules, metrics rows), and the rest (the loops themselves: replay
//! pushes, episode bookkeeping, the skill encoder's samples).
//!
//! `cargo run --release --example where_time_goes [robots] [pretrain-episodes] [task-steps] [precision]`
//! (default `cheetah,walker,quadruped,humanoid 30 3000`, the CPU's fastest arithmetic). Runs go to a
//! temporary folder, removed at the end. Shares depend on the CPU and on what else runs on it: name both.

use std::path::{Path, PathBuf};

use cmsprl::experiment::{TaskMethod, TaskRunSpec, evaluate_task_run, train_task};
use cmsprl::hrl::{HrlConfig, UpdatesPer};
use cmsprl::nn::Precision;
use cmsprl::run::Preset;
use cmsprl::run::profile::{self, Phase};
use cmsprl::skills::{Method, PretrainConfig, pretrain};

fn measure(
    what: &str,
    robot: &str,
    run: impl FnOnce() -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), Box<dyn std::error::Error>> {
    profile::enable();
    let started = std::time::Instant::now();
    run()?;
    let wall = started.elapsed().as_secs_f64();
    profile::disable();
    let phases = profile::seconds();
    let counted: f64 = phases.iter().map(|(_, s)| s).sum();
    let mut row = format!("| {what} | {robot} | {wall:.1} |");
    for (_, s) in phases {
        row.push_str(&format!(" {:.1} |", 100.0 * s / wall));
    }
    row.push_str(&format!(" {:.1} |", 100.0 * (wall - counted).max(0.0) / wall));
    println!("{row}");
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let robots = args.next().unwrap_or_else(|| "cheetah,walker,quadruped,humanoid".into());
    let episodes: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(30);
    let steps: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(3000);
    let precision = args.next().map(|p| p.parse::<Precision>()).transpose()?.unwrap_or_else(Precision::fastest);
    precision.check_available().map_err(|why| format!("{precision} {why}"))?;
    let dir: PathBuf = std::env::temp_dir().join(format!("cmsprl-where-time-goes-{}", std::process::id()));
    let cpu = cmsprl::experiment::record::cpu_name();
    let arithmetic = match (precision, cmsprl::nn::tile::unit()) {
        (Precision::Bf16, Some(unit)) => format!("bf16 on {}", unit.name()),
        (p, _) => p.to_string(),
    };
    println!(
        "{cpu}, {arithmetic}, 1 update thread; pre-training {episodes} episodes, task stages {steps} control steps, evaluation 2 episodes"
    );
    print!("| stage | robot | wall s |");
    for p in Phase::ALL {
        print!(" {} % |", p.name());
    }
    println!(" rest % |");
    println!("|---|---|---|{}---|", "---|".repeat(Phase::ALL.len()));
    for robot in robots.split(',') {
        let pre = dir.join(format!("pretrain-{robot}"));
        let mut config = PretrainConfig::preset(Preset::Default, Method::CmsPrl);
        (config.episodes, config.run.threads, config.run.checkpoint_every) = (episodes, 1, episodes);
        config.sac.precision = precision;
        measure("pre-training", robot, || Ok(pretrain(robot, &config, &pre, false, &mut |_| Ok(())).map(|_| ())?))?;
        let mut task = HrlConfig::preset(Preset::Default);
        (task.total_steps, task.updates_per, task.run.threads) = (Some(steps), UpdatesPer::Horizon, 1);
        task.sac.precision = precision;
        for (what, method) in [("controller", TaskMethod::Hrl), ("SAC baseline", TaskMethod::Sac)] {
            let skills = (method == TaskMethod::Hrl).then(|| pre.clone());
            let spec = TaskRunSpec {
                robot: robot.into(),
                task: "hurdles".into(),
                method,
                skills,
                config: task.clone(),
                preset: "default".into(),
            };
            let folder = dir.join(format!("{method}-{robot}"));
            measure(what, robot, || Ok(train_task(&folder, &spec, false, &mut |_| {}).map(|_| ())?))?;
            if method == TaskMethod::Hrl {
                measure("evaluation", robot, || Ok(evaluate_task_run(&folder, 2, None).map(|_| ())?))?;
            }
        }
    }
    let _ = std::fs::remove_dir_all(Path::new(&dir));
    Ok(())
}
