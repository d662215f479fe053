//! The `cmsprl` command line: `inspect` a robot, `rollout` a simple policy.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use cmsprl::robot::{JointKind, RobotModel, load_urdf};
use cmsprl::task::{BUILTIN_TASKS, BasicEnv, BasicEnvConfig, RobotEnv, TaskSpec, make_env};

#[derive(Parser)]
#[command(name = "cmsprl", version, about = "Pure-Rust robot learning: dm_control robots in rapier, SAC and CMS-PRL")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a robot: links, joints, degrees of freedom, masses, action and observation dims.
    Inspect {
        /// A built-in robot (cheetah, walker, quadruped, humanoid), a companion .toml, or a bare .urdf.
        robot: String,
        /// Also describe a task for this robot (its s^e dims and geometry).
        #[arg(long)]
        task: Option<String>,
    },
    /// List the tasks, the robots each applies to, and their task-feature (s^e) dims.
    Tasks,
    /// Run a simple policy in the basic environment and report return, falls, distance and speed.
    Rollout {
        robot: String,
        /// `basic` (flat ground, dense r^m) or a task: hurdles, limbos, gaps, stairs, vtrack, goals, or a task file.
        #[arg(long, default_value = "basic")]
        task: String,
        #[arg(long, value_enum, default_value_t = Policy::Random)]
        policy: Policy,
        /// Control steps in total (episodes restart after a fall).
        #[arg(long, default_value_t = 1000)]
        steps: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Episode horizon in control steps.
        #[arg(long, default_value_t = 1000)]
        horizon: usize,
    },
    /// Pre-train a motor primitive module (CMS-PRL, DIAYN-C, APS or an ablation) in the basic environment.
    Pretrain {
        #[arg(long, default_value = "cheetah")]
        robot: String,
        /// cms-prl | diayn-c | aps | no-sd | no-activity-reward
        #[arg(long, default_value = "cms-prl")]
        method: String,
        /// quick (seconds: a smoke test) | default (5–12 minutes per robot here) | paper (Table Params1: 2e5 episodes)
        #[arg(long, default_value = "default")]
        preset: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Run folder name under runs/ (default: <method>-<robot>-<preset>-seed<seed>; with --episodes N,
        /// <method>-<robot>-<preset>-<N>ep-seed<seed>).
        #[arg(long)]
        name: Option<String>,
        /// σ: std of the per-step latent noise z^c = tanh(μ + σε) (preset value if absent; paper 0.3).
        #[arg(long)]
        skill_std: Option<f64>,
        /// Fix the entropy temperature α at this value instead of learning it.
        #[arg(long)]
        fixed_alpha: Option<f64>,
        /// SD objective form: paper (tanh(μ)/‖μ‖, which shrinks the codes) or tanh.
        #[arg(long, value_enum)]
        sd_form: Option<SdFormArg>,
        /// N1: pre-training episodes (the preset's if absent), e.g. a longer budget than `default`.
        /// With --resume, extends the run to N1 episodes in all.
        #[arg(long)]
        episodes: Option<u64>,
        /// Continue runs/<name> from its last checkpoint, bit for bit as if it had not stopped (pass
        /// --name when --episodes changes, since the default name depends on it).
        #[arg(long)]
        resume: bool,
        /// Threads per update (the numbers do not depend on it; 2 uses both cores of a 2-core machine).
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Roll out a pre-trained module's skills (200 random z^c and each discrete z): r^m, speed,
    /// discriminator accuracy; writes <run>/skills.csv.
    Skills {
        /// The pre-training run folder (runs/<name>).
        #[arg(long)]
        run: std::path::PathBuf,
        #[arg(long, default_value_t = 200)]
        latent_skills: usize,
        #[arg(long, default_value_t = 5)]
        episodes_per_skill: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Task training: a high-level controller over a pre-trained module (`--skills runs/<run>`), or
    /// the SAC baseline on torques from scratch (`--method sac`).
    Train {
        #[arg(long)]
        robot: String,
        #[arg(long)]
        task: String,
        /// A pre-training run folder (any method's motor primitive module).
        #[arg(long)]
        skills: Option<std::path::PathBuf>,
        /// `hrl` (needs --skills) or `sac` (from scratch).
        #[arg(long, default_value = "hrl")]
        method: String,
        /// quick | default | paper (Table Params2: 1e4 episodes of 1000 steps)
        #[arg(long, default_value = "default")]
        preset: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Run folder name under runs/ (default: <method>-<robot>-<task>-<preset>-seed<seed>).
        #[arg(long)]
        name: Option<String>,
        /// Continue runs/<name> from its last checkpoint.
        #[arg(long)]
        resume: bool,
        /// N2: task episodes (the preset's if absent; the SAC baseline trains N2 · T steps). With
        /// --resume, extends or shortens the run.
        #[arg(long)]
        episodes: Option<u64>,
        /// Threads per update (the numbers do not depend on it; 2 uses both cores of a 2-core machine).
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Evaluate a task-training run: deterministic policy on seeds 0..N-1, mean ± std of score and
    /// return, written to <run>/eval.json; `--render out.gif` renders episode 0.
    Eval {
        #[arg(long)]
        run: std::path::PathBuf,
        #[arg(long, default_value_t = 50)]
        episodes: usize,
        #[arg(long)]
        render: Option<std::path::PathBuf>,
    },
    /// Plot a run's metrics.csv as PNG line charts: its standard charts into the run folder, or
    /// chosen columns (`--y`, repeatable) against `--x` into `--out`.
    Plot {
        #[arg(long)]
        run: std::path::PathBuf,
        /// The x column for `--y` charts (default: the file's first column).
        #[arg(long, requires = "y")]
        x: Option<String>,
        /// Columns to plot against x; without any, the run's standard charts are written.
        #[arg(long)]
        y: Vec<String>,
        /// Output PNG for `--y` charts (default: <run>/<first y>.png).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
    },
    /// Train SAC from scratch in the basic environment on the dense motor reward r^m.
    TrainSac(TrainSacArgs),
    /// Render a rollout in the basic environment to an animated GIF (side view, camera on the torso).
    Render {
        #[arg(long)]
        robot: String,
        /// `basic` or a task (see `rollout`).
        #[arg(long, default_value = "basic")]
        task: String,
        #[arg(long, value_enum, default_value_t = Policy::Random)]
        policy: Policy,
        #[arg(long, default_value_t = 200)]
        steps: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output GIF; a PNG of the last frame is written beside it.
        #[arg(long, default_value = "runs/render/rollout.gif")]
        out: std::path::PathBuf,
        /// Also write every frame as a PNG into this folder (frame_00000.png, ...).
        #[arg(long)]
        frames: Option<std::path::PathBuf>,
    },
}

#[derive(clap::Args)]
struct TrainSacArgs {
    #[arg(long, default_value = "cheetah")]
    robot: String,
    /// The environment (only `basic` so far: flat ground, dense r^m reward).
    #[arg(long, default_value = "basic")]
    env: String,
    /// Episode length in control steps.
    #[arg(long, default_value_t = 1000)]
    horizon: usize,
    /// Environment steps in total.
    #[arg(long, default_value_t = 300_000)]
    steps: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads per SAC update (1 or 2 on a 2-core machine).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Run folder name under runs/ (default: sac-<robot>-seed<seed>).
    #[arg(long)]
    name: Option<String>,
    /// Continue the run in runs/<name> from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// γ: discount factor.
    #[arg(long, default_value_t = 0.99)]
    gamma: f64,
    /// τ: Polyak factor of the target critics.
    #[arg(long, default_value_t = 0.005)]
    tau: f64,
    /// Learning rate of actor, critics and α.
    #[arg(long, default_value_t = 3e-4)]
    lr: f64,
    /// B: minibatch size.
    #[arg(long, default_value_t = 256)]
    batch_size: usize,
    /// Hidden width of the D2RL networks.
    #[arg(long, default_value_t = 256)]
    hidden_width: usize,
    /// Hidden layers of the D2RL networks.
    #[arg(long, default_value_t = 4)]
    hidden_depth: usize,
    /// Gradient updates after every environment step.
    #[arg(long, default_value_t = 1)]
    updates_per_step: u64,
    /// Uniform-random steps before the policy acts and updates begin.
    #[arg(long, default_value_t = 5_000)]
    random_steps: u64,
    /// Evaluate the deterministic policy every this many steps (0: never).
    #[arg(long, default_value_t = 10_000)]
    eval_every: u64,
    #[arg(long, default_value_t = 10)]
    eval_episodes: usize,
}

#[derive(Clone, Copy, ValueEnum)]
enum SdFormArg {
    Paper,
    Tanh,
}

#[derive(Clone, Copy, ValueEnum)]
enum Policy {
    Zero,
    Random,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { robot, task } => inspect(&robot, task.as_deref()),
        Command::Tasks => list_tasks(),
        Command::Rollout { robot, task, policy, steps, seed, horizon } => {
            rollout(&robot, &task, policy, steps, seed, horizon)
        }
        Command::Render { robot, task, policy, steps, seed, out, frames } => {
            render(&robot, &task, policy, steps, seed, &out, frames.as_deref())
        }
        Command::TrainSac(args) => train_sac(args),
        Command::Train { robot, task, skills, method, preset, seed, name, resume, episodes, threads } => {
            let budget = TaskBudget { preset, episodes };
            train_task(&robot, &task, skills.as_deref(), &method, &budget, seed, name, resume, threads)
        }
        Command::Eval { run, episodes, render } => eval_run(&run, episodes, render.as_deref()),
        Command::Plot { run, x, y, out } => plot(&run, x.as_deref(), &y, out.as_deref()),
        Command::Pretrain {
            robot,
            method,
            preset,
            seed,
            name,
            skill_std,
            fixed_alpha,
            sd_form,
            episodes,
            resume,
            threads,
        } => pretrain(
            &robot,
            &method,
            &preset,
            seed,
            name,
            PretrainOverrides { skill_std, fixed_alpha, sd_form, episodes },
            resume,
            threads,
        ),
        Command::Skills { run, latent_skills, episodes_per_skill, seed } => {
            skills_report(&run, latent_skills, episodes_per_skill, seed)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Writes a finished run's standard charts and names them.
fn print_plots(run: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    for file in cmsprl::report::plot::plot_run(run)? {
        println!("plot: {}", file.display());
    }
    Ok(())
}

fn plot(
    run: &std::path::Path,
    x: Option<&str>,
    ys: &[String],
    out: Option<&std::path::Path>,
) -> Result<(), Box<dyn std::error::Error>> {
    use cmsprl::report::plot::plot_csv;
    if ys.is_empty() {
        return print_plots(run);
    }
    let csv = run.join("metrics.csv");
    let out = out.map(|p| p.to_path_buf()).unwrap_or_else(|| run.join(format!("{}.png", ys[0])));
    let ys: Vec<&str> = ys.iter().map(String::as_str).collect();
    let title = format!("{}: {}", run.display(), ys.join(", "));
    println!("plot: {}", plot_csv(&csv, x, &ys, &title, &out)?.display());
    Ok(())
}

fn list_tasks() -> Result<(), Box<dyn std::error::Error>> {
    println!("{:<8} {:>6} {:>9}  robots", "task", "s^e", "episode");
    for task in BUILTIN_TASKS {
        let robots = TaskSpec::robots_of(task)?;
        let model = Arc::new(RobotModel::load(&robots[0])?);
        let env = make_env(model, task, 1000)?;
        println!("{task:<8} {:>6} {:>9}  {}", env.task_features_dim(), env.horizon(), robots.join(", "));
    }
    Ok(())
}

fn inspect(robot: &str, task: Option<&str>) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(task) = task {
        let model = Arc::new(RobotModel::load(robot)?);
        let spec = TaskSpec::load(task, &model.name)?;
        let env = make_env(model.clone(), task, 1000)?;
        println!(
            "task {} ({}) for {robot}: s dim {}, s^e dim {}, action dim {}, {} control steps per episode",
            spec.name,
            spec.source.display(),
            env.obs_dim(),
            env.task_features_dim(),
            env.action_dim(),
            spec.episode_steps
        );
        println!("{:#?}", spec.kind);
        return Ok(());
    }
    if robot.ends_with(".urdf") {
        let d = load_urdf(std::path::Path::new(robot))?;
        println!("robot {} ({robot})", d.name);
        print_description(&d);
        println!("degrees of freedom: {}", d.dofs());
        return Ok(());
    }
    let m = RobotModel::load(robot)?;
    println!("robot {} ({})", m.name, m.source.display());
    print_description(&m.description);
    println!("root: {:?}", m.data.root.kind);
    println!(
        "degrees of freedom: {} (root {}, joints {})",
        m.root_qvel_dim() + m.joints.len(),
        m.root_qvel_dim(),
        m.joints.len()
    );
    println!("actuators ({}):", m.action_dim());
    for a in &m.actuators {
        match a {
            cmsprl::robot::Actuator::Motor { name, joint, gear } => {
                println!("  {name:<22} motor  joint {:<18} gear {gear}", m.joint_name(*joint))
            }
            cmsprl::robot::Actuator::Servo { name, joints, gain, ctrl_range, .. } => {
                let js: Vec<String> = joints.iter().map(|(j, c)| format!("{c}*{}", m.joint_name(*j))).collect();
                println!("  {name:<22} servo  {} gain {gain} range {ctrl_range:?}", js.join(" + "))
            }
        }
    }
    println!(
        "physics dt {} s, control interval {} s ({} physics steps), solver iterations {}",
        m.data.physics.dt,
        m.data.physics.control_interval,
        m.frame_skip(),
        m.data.physics.solver_iterations
    );
    println!(
        "observation dim {} (qpos {}, qvel {}, contact wrenches 6 x {} bodies)",
        m.obs_dim(),
        m.root_qpos_obs_dim() + m.joints.len(),
        m.root_qvel_dim() + m.joints.len(),
        m.bodies.len()
    );
    Ok(())
}

fn print_description(d: &cmsprl::robot::RobotDescription) {
    println!("links ({}), total mass {:.4} kg:", d.links.len(), d.total_mass());
    for l in &d.links {
        let mass = l.inertial.as_ref().map_or("massless".to_string(), |i| format!("{:.5} kg", i.mass));
        println!("  {:<34} {:>12}  {} collision shape(s)", l.name, mass, l.collisions.len());
    }
    println!("joints ({}):", d.joints.len());
    for j in &d.joints {
        let range = j.limits.map_or(String::from("unlimited"), |[lo, hi]| format!("[{lo:.4}, {hi:.4}]"));
        let kind = match j.kind {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Floating => "floating",
        };
        println!(
            "  {:<22} {:<10} {} -> {}  axis {:?}  range {range}  damping {}",
            j.name,
            kind,
            d.links[j.parent].name,
            d.links[j.child].name,
            j.axis.as_slice(),
            j.damping
        );
    }
}

fn rollout(
    robot: &str,
    task: &str,
    policy: Policy,
    steps: usize,
    seed: u64,
    horizon: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let model = Arc::new(RobotModel::load(robot)?);
    let mut env = make_env(model.clone(), task, horizon)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut action = vec![0.0f32; env.action_dim()];
    let (mut episodes, mut falls, mut blowups) = (0usize, 0usize, 0usize);
    let (mut total_return, mut total_score, mut distance, mut start_x) = (0.0, 0u64, 0.0, 0.0);
    let mut needs_reset = true;
    let t0 = Instant::now();
    for _ in 0..steps {
        if needs_reset {
            env.reset(seed + episodes as u64)?;
            start_x = env.sim().world().torso_pose().translation.x;
            episodes += 1;
            needs_reset = false;
        }
        if let Policy::Random = policy {
            action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
        }
        let step = env.step(&action)?;
        total_return += step.reward;
        if step.terminated || step.truncated {
            distance += step.info.torso_x - start_x;
            falls += step.info.fell as usize;
            blowups += step.info.physics_blowup as usize;
            total_score += step.info.score as u64;
            needs_reset = true;
        }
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
    println!("falls {falls}, physics blow-ups {blowups}, torso distance {distance:.3} m");
    println!(
        "{:.0} control steps/s, {:.0} physics steps/s ({:.1} us per physics step)",
        steps as f64 / secs,
        physics_steps as f64 / secs,
        secs * 1e6 / physics_steps as f64
    );
    Ok(())
}

fn render(
    robot: &str,
    task: &str,
    policy: Policy,
    steps: usize,
    seed: u64,
    out: &std::path::Path,
    frames: Option<&std::path::Path>,
) -> Result<(), Box<dyn std::error::Error>> {
    use cmsprl::report::gif::{GifOptions, GifWriter, write_png};
    use cmsprl::report::{Camera, Overlay, render_frame, world_scene};
    let model = Arc::new(RobotModel::load(robot)?);
    let mut env = make_env(model.clone(), task, steps.max(1))?;
    env.reset(seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut action = vec![0.0f32; env.action_dim()];
    let camera_height = model.root.origin().translation.z * 0.7;
    let frame = |env: &dyn RobotEnv, step: usize, score: u32, speed: f64| {
        let world = env.sim().world();
        let torso = world.torso_pose().translation.vector;
        let camera = Camera { center_z: camera_height.max(torso.z - 0.2), ..Camera::following(torso.x) };
        let overlay = Overlay::text(format!("{robot} {task}  step {step}  score {score}  v {speed:.2} m/s"));
        render_frame(&world_scene(world), &camera, &overlay)
    };
    let first = frame(env.as_ref(), 0, 0, 0.0)?;
    let options = GifOptions { frame_delay_s: model.data.physics.control_interval.max(0.02), ..Default::default() };
    let mut gif = GifWriter::create(out, first.width, first.height, &options)?;
    let save_frame = |t: usize, image: &cmsprl::report::RgbaImage| -> Result<(), Box<dyn std::error::Error>> {
        if let Some(dir) = frames {
            write_png(dir.join(format!("frame_{t:05}.png")), image)?;
        }
        Ok(())
    };
    gif.add_frame(&first)?;
    save_frame(0, &first)?;
    let mut last = first;
    for t in 1..=steps {
        if let Policy::Random = policy {
            action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
        }
        let step = env.step(&action)?;
        last = frame(env.as_ref(), t, step.info.score, step.info.forward_velocity)?;
        gif.add_frame(&last)?;
        save_frame(t, &last)?;
        if step.terminated || step.truncated {
            break;
        }
    }
    let gif_path = gif.finish()?;
    let png_path = write_png(out.with_extension("png"), &last)?;
    println!("wrote {} and {}", gif_path.display(), png_path.display());
    Ok(())
}

fn train_sac(args: TrainSacArgs) -> Result<(), Box<dyn std::error::Error>> {
    use cmsprl::rl::{EpisodeRow, SacConfig, TrainConfig, UpdateSchedule, train};
    use cmsprl::run::{RunFolder, RunIdentity};
    use std::io::Write;
    if args.env != "basic" {
        return Err(format!(
            "--env {}: only `basic` exists so far (the obstacle tasks come with the tasks issue)",
            args.env
        )
        .into());
    }
    let model = Arc::new(RobotModel::load(&args.robot)?);
    let mut env = BasicEnv::new(model, BasicEnvConfig { horizon: args.horizon, ..Default::default() })?;
    let config = TrainConfig {
        sac: SacConfig {
            gamma: args.gamma,
            tau: args.tau,
            critic_lr: args.lr,
            actor_lr: args.lr,
            alpha_lr: args.lr,
            batch_size: args.batch_size,
            hidden_width: args.hidden_width,
            hidden_depth: args.hidden_depth,
            ..SacConfig::default()
        },
        total_steps: args.steps,
        random_steps: args.random_steps,
        learning_starts: args.random_steps,
        schedule: UpdateSchedule::EverySteps { every: 1, updates: args.updates_per_step },
        eval_every: args.eval_every,
        eval_episodes: args.eval_episodes,
        seed: args.seed,
        threads: args.threads,
        ..TrainConfig::default()
    };
    let name = args.name.clone().unwrap_or_else(|| format!("sac-{}-seed{}", args.robot, args.seed));
    config.validate()?;
    let run = std::path::Path::new("runs").join(&name);
    // Everything but the budget and the thread count makes the run the run it is.
    let identity = RunIdentity::default()
        .fixed("command", "train-sac")
        .fixed("robot", &args.robot)
        .fixed("env", &args.env)
        .fixed("horizon", args.horizon)
        .fixed("seed", args.seed)
        .fixed("gamma", args.gamma)
        .fixed("tau", args.tau)
        .fixed("lr", args.lr)
        .fixed("batch_size", args.batch_size)
        .fixed("hidden_width", args.hidden_width)
        .fixed("hidden_depth", args.hidden_depth)
        .fixed("random_steps", args.random_steps)
        .fixed("updates_per_step", args.updates_per_step)
        .fixed("eval_every", args.eval_every)
        .fixed("eval_episodes", args.eval_episodes)
        .free("steps", args.steps);
    let folder = RunFolder::claim(&run, &identity, args.resume, "trained run")?;
    // A resumed run keeps the configuration it was started with (its checkpoint holds it too).
    let resolved = serde_json::json!({ "command": "train-sac", "robot": args.robot, "env": args.env, "horizon": args.horizon, "train": config });
    folder.write_config(&resolved)?;
    let mut csv = folder.metrics::<EpisodeRow>()?;
    let mut bar = Progress::new(args.steps, "steps")?;
    let mut on_episode = |row: &EpisodeRow| -> Result<(), cmsprl::rl::TrainError> {
        csv.write(row)?;
        let eval = row.eval_forward_velocity.map_or(String::new(), |v| format!(" eval speed {v:.2} m/s"));
        bar.update(row.step, format!("return {:.1} speed {:.2} m/s{eval}", row.episode_return, row.forward_velocity));
        Ok(())
    };
    let (_, summary) = train(&mut env, &config, Some(&folder.checkpoint_dir()), folder.resuming(), &mut on_episode)?;
    bar.finish();
    if let Some(e) = &summary.last_eval {
        println!(
            "final evaluation ({} episodes): return {:.2} ± {:.2}, forward speed {:.2} m/s",
            e.returns.len(),
            e.mean_return,
            e.std_return,
            e.mean_forward_velocity
        );
    }
    print_plots(&run)?;
    println!("run folder: {}", run.display());
    std::io::stdout().flush()?;
    Ok(())
}

/// Pre-training settings the command line may change from the preset's.
struct PretrainOverrides {
    skill_std: Option<f64>,
    fixed_alpha: Option<f64>,
    sd_form: Option<SdFormArg>,
    episodes: Option<u64>,
}

#[allow(clippy::too_many_arguments)]
fn pretrain(
    robot: &str,
    method: &str,
    preset: &str,
    seed: u64,
    name: Option<String>,
    overrides: PretrainOverrides,
    resume: bool,
    threads: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let PretrainOverrides { skill_std, fixed_alpha, sd_form, episodes } = overrides;
    use cmsprl::skills::{Method, Preset, PretrainConfig, PretrainRow, SdForm, SkillError, pretrain};
    let method_v: Method = method.parse()?;
    let preset_v: Preset = preset.parse()?;
    let mut config = PretrainConfig::preset(preset_v, method_v);
    config.threads = threads;
    if let Some(sd) = skill_std {
        config.skill_std = sd;
    }
    if let Some(a) = fixed_alpha {
        config.sac.learn_alpha = false;
        config.sac.init_alpha = a;
    }
    match sd_form {
        Some(SdFormArg::Paper) => config.sd_form = SdForm::Paper,
        Some(SdFormArg::Tanh) => config.sd_form = SdForm::Tanh,
        None => {}
    }
    if let Some(n) = episodes {
        config.episodes = n;
    }
    config.validate()?;
    // A changed budget gets its own default folder, so it does not meet the preset's run.
    let budget = episodes.map_or(String::new(), |n| format!("-{n}ep"));
    let name = name.unwrap_or_else(|| format!("{method}-{robot}-{preset}{budget}-seed{seed}"));
    let run = std::path::Path::new("runs").join(&name);
    let mut bar = Progress::new(config.episodes, "episodes")?;
    let mut on_episode = |row: &PretrainRow| -> Result<(), SkillError> {
        bar.update(
            row.episode + 1,
            format!(
                "r^f {:.1} r^m {:.1} r^z {:.1} disc acc {:.2}",
                row.fusion_return, row.motor_return, row.mi_return, row.discriminator_accuracy
            ),
        );
        Ok(())
    };
    let summary = pretrain(robot, &config, seed, &run, resume, &mut on_episode)?;
    bar.finish();
    println!(
        "{} episodes, {} env steps, {} updates; final discriminator accuracy {:.3} (chance {:.2}); env {:.0} s, updates {:.0} s",
        summary.episodes,
        summary.env_steps,
        summary.updates,
        summary.final_discriminator_accuracy,
        1.0 / config.num_skills as f64,
        summary.env_seconds,
        summary.update_seconds
    );
    print_plots(&run)?;
    println!("run folder: {} (motor primitive module in {}/motor_primitives)", run.display(), run.display());
    Ok(())
}

fn skills_report(
    run: &std::path::Path,
    latent_skills: usize,
    episodes: usize,
    seed: u64,
) -> Result<(), Box<dyn std::error::Error>> {
    use cmsprl::skills::{SkillReportConfig, skill_report_for_run};
    let config = SkillReportConfig { latent_skills, discrete_episodes: episodes, seed, ..SkillReportConfig::default() };
    let report = skill_report_for_run(run, &config)?;
    println!("{} skills rolled out; rows in {}", report.rows.len(), run.join("skills.csv").display());
    if let Some(a) = report.discrete_accuracy {
        println!("discriminator accuracy over the discrete skills: {a:.3}");
    }
    if let Some(r) = report.activity_spearman {
        println!("Spearman correlation between z (h(z)) and mean r^m per discrete skill: {r:.3}");
    }
    Ok(())
}

/// What a task-training run folder holds, so `eval` can rebuild its environment and policy.
#[derive(serde::Serialize, serde::Deserialize, Clone, Debug, PartialEq)]
struct TaskRun {
    method: String,
    robot: String,
    task: String,
    skills: Option<std::path::PathBuf>,
    preset: String,
    seed: u64,
}

/// A long job's progress: indicatif's bar (rate, ETA) on a terminal. indicatif draws nothing when
/// stderr is not a terminal, so a run under `nohup` or CI would log nothing; there it prints a plain
/// line every [`Progress::LINE_EVERY`] and one at the end instead.
enum Progress {
    Bar(indicatif::ProgressBar),
    Lines(ProgressLines),
}

struct ProgressLines {
    len: u64,
    unit: String,
    start: std::time::Instant,
    /// The first position reported and when: a resumed run starts part way, and its rate counts from here.
    first: Option<(u64, std::time::Instant)>,
    last_line: std::time::Instant,
    position: u64,
    message: String,
}

impl Progress {
    const LINE_EVERY: std::time::Duration = std::time::Duration::from_secs(30);

    fn new(len: u64, unit: &str) -> Result<Progress, Box<dyn std::error::Error>> {
        use std::io::IsTerminal;
        if !std::io::stderr().is_terminal() {
            let now = std::time::Instant::now();
            return Ok(Progress::Lines(ProgressLines {
                len,
                unit: unit.to_string(),
                start: now,
                first: None,
                last_line: now,
                position: 0,
                message: String::new(),
            }));
        }
        let bar = indicatif::ProgressBar::new(len);
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} {{per_sec}} ETA {{eta}} {{msg}}"
            ))?
            .progress_chars("=> "),
        );
        Ok(Progress::Bar(bar))
    }

    fn update(&mut self, position: u64, message: String) {
        match self {
            Progress::Bar(bar) => {
                bar.set_position(position);
                bar.set_message(message);
            }
            Progress::Lines(lines) => {
                let now = std::time::Instant::now();
                lines.first.get_or_insert((position, now));
                lines.position = position;
                lines.message = message;
                if now.duration_since(lines.last_line) >= Self::LINE_EVERY {
                    lines.last_line = now;
                    eprintln!("{}", lines.line(now));
                }
            }
        }
    }

    fn finish(&self) {
        match self {
            Progress::Bar(bar) => bar.finish(),
            Progress::Lines(lines) => eprintln!("{}", lines.line(std::time::Instant::now())),
        }
    }
}

impl ProgressLines {
    /// `[0:12:30] 12345/300000 steps (4.1 %) 33.2/s ETA 2:24:10 <message>`
    fn line(&self, now: std::time::Instant) -> String {
        let clock = |secs: f64| {
            let s = secs.max(0.0).round() as u64;
            format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
        };
        let percent = 100.0 * self.position as f64 / self.len.max(1) as f64;
        let (done_since, since) = self.first.unwrap_or((self.position, now));
        let seconds = now.duration_since(since).as_secs_f64();
        let rate = if seconds > 0.0 { self.position.saturating_sub(done_since) as f64 / seconds } else { 0.0 };
        let eta = if rate > 0.0 { clock(self.len.saturating_sub(self.position) as f64 / rate) } else { "?".into() };
        format!(
            "[{}] {}/{} {} ({percent:.1} %) {rate:.1}/s ETA {eta} {}",
            clock(now.duration_since(self.start).as_secs_f64()),
            self.position,
            self.len,
            self.unit,
            self.message
        )
    }
}

/// A task run's budget: a preset, and optionally its episode count changed.
struct TaskBudget {
    preset: String,
    episodes: Option<u64>,
}

#[allow(clippy::too_many_arguments)]
fn train_task(
    robot: &str,
    task: &str,
    skills: Option<&std::path::Path>,
    method: &str,
    budget: &TaskBudget,
    seed: u64,
    name: Option<String>,
    resume: bool,
    threads: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    use cmsprl::hrl::{HrlConfig, Preset};
    use cmsprl::rl::EpisodeRow;
    use cmsprl::run::{RunFolder, RunIdentity};
    let preset = budget.preset.as_str();
    let preset_v: Preset = preset.parse()?;
    let mut config = HrlConfig::preset(preset_v);
    if let Some(n) = budget.episodes {
        config.episodes = n;
    }
    config.seed = seed;
    config.threads = threads;
    config.validate()?;
    if !["hrl", "sac"].contains(&method) {
        return Err(format!("--method {method}: expected hrl or sac").into());
    }
    // The module is checked before the run folder is claimed, so a refused command leaves none.
    let mut primitives = match (method, skills) {
        ("hrl", None) => return Err("--method hrl needs --skills runs/<pre-training run>".into()),
        ("hrl", Some(skills)) => {
            let primitives = cmsprl::skills::PretrainedModule::load(&skills.join("motor_primitives"))?;
            if primitives.manifest.robot != robot {
                let found = &primitives.manifest.robot;
                return Err(format!("{} was pre-trained on {found}, not {robot}", skills.display()).into());
            }
            Some(primitives)
        }
        ("sac", Some(skills)) => {
            return Err(
                format!("--skills {}: the SAC baseline trains from scratch; drop --skills", skills.display()).into()
            );
        }
        _ => None,
    };
    let model = Arc::new(RobotModel::load(robot)?);
    let mut env = make_env(model, task, 1000)?;
    let name = name.unwrap_or_else(|| format!("{method}-{robot}-{task}-{preset}-seed{seed}"));
    let run = std::path::Path::new("runs").join(&name);
    // The module by its absolute path, so `eval` finds it from any directory. Method, robot, task,
    // module and seed decide the checkpoint's numbers; the preset and budget may change on resume.
    let skills_abs = skills.map(|p| p.canonicalize().unwrap_or_else(|_| p.to_path_buf()));
    let identity = RunIdentity::default()
        .fixed("method", method)
        .fixed("robot", robot)
        .fixed("task", task)
        .fixed("skills", &skills_abs)
        .fixed("seed", seed)
        .free("preset", preset)
        .free("episodes", config.episodes);
    let folder = RunFolder::claim(&run, &identity, resume, "trained run")?;
    // On resume from a checkpoint its config wins (see `hrl::train_controller`), so the first config.json stays.
    let mut csv = folder.metrics::<EpisodeRow>()?;
    let (checkpoint, resume) = (folder.checkpoint_dir(), folder.resuming());
    let last_eval = match primitives.as_mut() {
        None => {
            let train_config = config.sac_baseline(env.task_features_dim());
            folder.write_config(&train_config)?;
            let mut bar = Progress::new(train_config.total_steps, "steps")?;
            let mut on_episode = |row: &EpisodeRow| -> Result<(), cmsprl::rl::TrainError> {
                csv.write(row)?;
                bar.update(row.step, format!("score {} return {:.1}", row.score, row.episode_return));
                Ok(())
            };
            let (_, summary) =
                cmsprl::hrl::train_sac_baseline(env.as_mut(), &config, Some(&checkpoint), resume, &mut on_episode)?;
            bar.finish();
            summary.last_eval
        }
        Some(primitives) => {
            folder.write_config(&config)?;
            let mut bar = Progress::new(config.episodes, "episodes")?;
            let mut on_episode = |row: &EpisodeRow| -> Result<(), cmsprl::hrl::HrlError> {
                csv.write(row).map_err(cmsprl::hrl::HrlError::from)?;
                bar.update(row.episode + 1, format!("score {} return {:.1}", row.score, row.episode_return));
                Ok(())
            };
            let (_, summary) = cmsprl::hrl::train_controller(
                env.as_mut(),
                primitives,
                &config,
                Some(&checkpoint),
                resume,
                &mut on_episode,
            )?;
            bar.finish();
            summary.last_eval
        }
    };
    if let Some(e) = last_eval {
        println!(
            "last evaluation: score {:.2} ± {:.2}, return {:.2} ± {:.2}",
            e.mean_score, e.std_score, e.mean_return, e.std_return
        );
    }
    print_plots(&run)?;
    println!("run folder: {}", run.display());
    Ok(())
}

/// One policy function for evaluation and rendering: s, s^e → torques.
type TaskPolicy = Box<dyn FnMut(&[f32], &[f32], &mut [f32]) -> Result<(), Box<dyn std::error::Error>>>;

fn eval_run(
    run: &std::path::Path,
    episodes: usize,
    render_path: Option<&std::path::Path>,
) -> Result<(), Box<dyn std::error::Error>> {
    let record: TaskRun = serde_json::from_str(
        &std::fs::read_to_string(run.join("run.json"))
            .map_err(|e| format!("{}: {e}", run.join("run.json").display()))?,
    )?;
    let model = Arc::new(RobotModel::load(&record.robot)?);
    let mut env = make_env(model, &record.task, 1000)?;
    let checkpoint = run.join("checkpoint");
    let mut policy: TaskPolicy;
    let report = if record.method == "sac" {
        let (mut sac, train_config) = cmsprl::hrl::load_sac_baseline(&checkpoint)?;
        let horizon = train_config.episode_steps.unwrap_or(usize::MAX);
        let report = cmsprl::hrl::evaluate_sac_baseline(env.as_mut(), &mut sac, horizon, episodes)?;
        let mut input = Vec::new();
        policy = Box::new(move |s, se, a| {
            input.clear();
            input.extend_from_slice(s);
            input.extend_from_slice(se);
            sac.act(&input, true, a)?;
            Ok(())
        });
        report
    } else {
        let skills = record.skills.clone().ok_or("run.json has no skills folder")?;
        let mut primitives = cmsprl::skills::PretrainedModule::load(&skills.join("motor_primitives"))?;
        let (mut agent, hrl_run, _, _) = cmsprl::hrl::load_controller(&checkpoint)?;
        let report =
            cmsprl::hrl::evaluate_controller(env.as_mut(), &mut primitives, &mut agent, &hrl_run.config, episodes)?;
        let (k, mut step, mut z) = (hrl_run.config.k, 0usize, vec![0.0f32; hrl_run.skill_dim]);
        let mut input = Vec::new();
        policy = Box::new(move |s, se, a| {
            if step % k == 0 {
                input.clear();
                input.extend_from_slice(s);
                input.extend_from_slice(se);
                agent.act(&input, true, &mut z)?;
            }
            step += 1;
            Ok(cmsprl::hrl::MotorPrimitives::act(&mut primitives, s, &z, a)?)
        });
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
    std::fs::write(run.join("eval.json"), serde_json::to_string_pretty(&report)?)?;
    println!("wrote {}", run.join("eval.json").display());
    if let Some(out) = render_path {
        use cmsprl::report::gif::{GifOptions, GifWriter};
        use cmsprl::report::{Camera, Overlay, render_frame, world_scene};
        let reset = env.reset(0)?;
        let (mut s, mut se) = (reset.obs, reset.task_features);
        let options = GifOptions {
            frame_delay_s: env.sim().model().data.physics.control_interval.max(0.02),
            ..Default::default()
        };
        let mut gif: Option<GifWriter> = None;
        let mut action = vec![0.0f32; env.action_dim()];
        for t in 0..env.horizon() {
            let world = env.sim().world();
            let camera = Camera::following(world.torso_pose().translation.x);
            let frame = render_frame(
                &world_scene(world),
                &camera,
                &Overlay::text(format!("{} {}  step {t}", record.robot, record.task)),
            )?;
            let writer = match &mut gif {
                Some(g) => g,
                None => gif.insert(GifWriter::create(out, frame.width, frame.height, &options)?),
            };
            writer.add_frame(&frame)?;
            policy(&s, &se, &mut action)?;
            let step = env.step(&action)?;
            if step.terminated || step.truncated {
                break;
            }
            (s, se) = (step.obs, step.task_features);
        }
        if let Some(g) = gif {
            println!("wrote {}", g.finish()?.display());
        }
    }
    Ok(())
}
