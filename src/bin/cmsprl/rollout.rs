//! `rollout` (a scripted policy's return, falls, distance and physics rate) and `render` (its GIF).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use cmsprl::report::{RecordOptions, record_rollout};
use cmsprl::task::make_env;

use crate::args::{CliResult, ScriptedPolicy};

/// A scripted policy on a robot in an environment.
#[derive(clap::Args)]
pub struct ScriptedArgs {
    #[arg(long)]
    pub robot: String,
    /// `basic` (flat ground, dense r^m) or a task: hurdles, limbos, gaps, stairs, vtrack, goals, or a task file.
    #[arg(long, default_value = "basic")]
    pub task: String,
    #[arg(long, value_enum, default_value_t = ScriptedPolicy::Random)]
    pub policy: ScriptedPolicy,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub bare: crate::args::BareUrdfArgs,
}

#[derive(clap::Args)]
pub struct RolloutArgs {
    #[command(flatten)]
    pub scripted: ScriptedArgs,
    /// Control steps in total (episodes restart after a fall).
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// Episode horizon in control steps (the basic environment's and a task's alike).
    #[arg(long, default_value_t = 1000)]
    pub horizon: usize,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scripted: ScriptedArgs,
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Output GIF; a PNG of the last frame is written beside it.
    #[arg(long, default_value = "runs/render/rollout.gif")]
    pub out: PathBuf,
    /// Also write every frame as a PNG into this folder (frame_00000.png, ...).
    #[arg(long)]
    pub frames: Option<PathBuf>,
}

/// Prints every warning of loading `model` (the URDF loader's, then the derived companion's) to
/// stderr, one line each.
pub fn print_warnings(model: &cmsprl::robot::RobotModel) {
    for w in model.all_warnings() {
        eprintln!("warning: {w}");
    }
}

pub fn rollout(args: RolloutArgs) -> CliResult {
    let RolloutArgs { scripted: ScriptedArgs { robot, task, policy, seed, bare }, steps, horizon } = args;
    let model = Arc::new(bare.load(&robot)?);
    print_warnings(&model);
    let mut env = make_env(model.clone(), &task, Some(horizon))?;
    let mut policy = policy.build(seed);
    // The first blow-up: episode, control step in it, and what went first.
    let mut first_blowup: Option<(usize, usize, String)> = None;
    let mut episode_step = 0usize;
    let mut action = vec![0.0f32; env.action_dim()];
    let (mut episodes, mut falls, mut blowups) = (0usize, 0usize, 0usize);
    let (mut total_return, mut total_score, mut distance, mut start_x) = (0.0, 0u64, 0.0, 0.0);
    let mut obs = Vec::new();
    let mut needs_reset = true;
    let t0 = Instant::now();
    for _ in 0..steps {
        if needs_reset {
            let r = env.reset(seed.wrapping_add(episodes as u64))?;
            obs = [r.obs, r.task_features].concat();
            policy.reset();
            start_x = env.sim().world().torso_pose().translation.x;
            episodes += 1;
            episode_step = 0;
            needs_reset = false;
        }
        policy.act(&obs, &mut action)?;
        let step = env.step(&action)?;
        episode_step += 1;
        if first_blowup.is_none() && step.info.robot.as_ref().is_some_and(|r| r.physics_blowup) {
            first_blowup = Some((
                episodes,
                episode_step,
                env.sim().world().divergence(cmsprl::task::SimConfig::default().max_speed).to_string(),
            ));
        }
        total_return += step.reward;
        if step.terminated || step.truncated {
            let robot = step.info.robot.unwrap_or_default();
            // Where a blown-up body ended is not a distance anyone walked.
            if !robot.physics_blowup {
                distance += robot.torso_x - start_x;
            }
            falls += robot.fell as usize;
            blowups += robot.physics_blowup as usize;
            total_score += step.info.score as u64;
            needs_reset = true;
        }
        obs = [step.obs, step.task_features].concat();
    }
    if !needs_reset {
        distance += env.sim().world().torso_pose().translation.x - start_x;
    }
    let secs = t0.elapsed().as_secs_f64();
    let physics_steps = steps * model.frame_skip();
    println!("robot {robot}, task {task}, {steps} control steps in {episodes} episode(s)");
    println!(
        "return {total_return:.3} (mean per episode {:.3}), score of finished episodes {total_score}",
        total_return / episodes.max(1) as f64
    );
    let uncounted = if blowups > 0 { " (episodes that blew up not counted)" } else { "" };
    println!("falls {falls}, physics blow-ups {blowups}, torso distance {distance:.3} m{uncounted}");
    if let Some((episode, step, what)) = &first_blowup {
        println!("first blow-up: episode {episode}, control step {step}: {what}");
    }
    println!(
        "{:.0} control steps/s, {:.0} physics steps/s ({:.1} us per physics step)",
        steps as f64 / secs,
        physics_steps as f64 / secs,
        secs * 1e6 / physics_steps as f64
    );
    Ok(())
}

pub fn render(args: RenderArgs) -> CliResult {
    let ScriptedArgs { robot, task, policy, seed, bare } = &args.scripted;
    let model = Arc::new(bare.load(robot)?);
    print_warnings(&model);
    let mut env = make_env(model, task, Some(args.steps.max(1)))?;
    let mut policy = policy.build(*seed);
    let options = RecordOptions {
        steps: args.steps,
        seed: *seed,
        out: &args.out,
        frames: args.frames.as_deref(),
        label: format!("{robot} {task}"),
    };
    let recording = record_rollout(env.as_mut(), policy.as_mut(), &options)?;
    println!("wrote {} and {}", recording.gif.display(), recording.png.display());
    Ok(())
}
