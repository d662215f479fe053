//! `pretrain` (a motor primitive module, any method) and `skills` (the report of a module's skills).

use std::path::PathBuf;

use cmsprl::run::Preset;
use cmsprl::skills::{
    ActivityParams, Method, PretrainConfig, PretrainRow, SdForm, SkillError, SkillReportConfig, pretrain_run_name,
    skill_report_for_run, write_companion,
};

use crate::args::{ActuationArg, CliResult, RootArg, RunArgs, print_blowups, print_plots, warn_past_budget};
use crate::progress::Progress;

#[derive(clap::Args)]
pub struct PretrainArgs {
    /// A built-in robot (cheetah, walker, quadruped, humanoid), a companion `.toml`, or a bare `.urdf`
    /// (its companion derived; meshes' `package://` through ROS_PACKAGE_PATH).
    #[arg(long, default_value = "cheetah")]
    pub robot: String,
    /// A bare .urdf's root, free, fixed or planar (default: free on a floating joint, else fixed). The derived
    /// companion is then written to the run folder as `robot.toml`, which the module names, so every
    /// later stage (skills, train, eval) loads the same robot.
    #[arg(long, value_enum)]
    pub root: Option<RootArg>,
    /// A bare .urdf's actuation: `torque` (motors, the default) or `pd` (PD servos holding target
    /// angles around the home pose, gains from the torque limits, as legged_gym drives Unitree
    /// robots). The derived companion is then written to the run folder, as with --root.
    #[arg(long, value_enum)]
    pub actuation: Option<ActuationArg>,
    /// A folder where `package://` meshes are looked for (repeatable), after those of
    /// ROS_PACKAGE_PATH. This process's ROS_PACKAGE_PATH gets them, so every part of the run (the
    /// robot's digest, its companion, the environments) finds the same meshes; later stages (skills,
    /// train, eval) need them in ROS_PACKAGE_PATH too.
    #[arg(long)]
    pub package_path: Vec<PathBuf>,
    /// cms-prl (the default), diayn-c, aps, no-sd, no-activity-reward; or the --config file's `method`.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// quick (seconds: a smoke test) | default (5–12 minutes per robot here) | paper (Table Params1: 2e5 episodes)
    #[arg(long, value_enum, default_value_t = Preset::Default)]
    pub preset: Preset,
    /// The run's seed (default: the --config file's `run.seed`, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// σ: std of the per-step latent noise z^c = tanh(μ + σε) (the preset's if absent; paper 0.3).
    #[arg(long)]
    pub skill_std: Option<f64>,
    /// Fix the entropy temperature α at this value instead of learning it.
    #[arg(long)]
    pub fixed_alpha: Option<f64>,
    /// SD objective form (the preset's if absent).
    #[arg(long, value_enum)]
    pub sd_form: Option<SdForm>,
    /// (D, k1, k2) of h(z) (eq11) by Table 5's name: severe-hd | mild-hd | normal | mild-pd | severe-pd
    /// (the preset's if absent: normal). The default folder name then says the set.
    #[arg(long, value_parser = parse_activity)]
    pub activity: Option<String>,
    /// N1: pre-training episodes (the preset's if absent); the default folder name then says N1. With
    /// --resume, the run's new total (a run started with --episodes: resume it with its --name).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Roll out the next episode on a second thread while this one's updates run, its policy one
    /// episode stale (off: Algorithm 1's order). Deterministic either way; a resume keeps the run's
    /// setting, with or without the flag.
    #[arg(long)]
    pub collect_ahead: bool,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(clap::Args)]
pub struct SkillsArgs {
    /// The pre-training run folder (runs/<name>).
    #[arg(long)]
    pub run: PathBuf,
    #[arg(long, default_value_t = SkillReportConfig::default().latent_skills)]
    pub latent_skills: usize,
    #[arg(long, default_value_t = SkillReportConfig::default().discrete_episodes)]
    pub episodes_per_skill: usize,
    #[arg(long, default_value_t = SkillReportConfig::default().seed)]
    pub seed: u64,
    /// A latent skill "moves" when its mean forward speed is above this, m/s (the summary's fractions).
    #[arg(long, default_value_t = SkillReportConfig::default().moving_speed)]
    pub moving_speed: f64,
}

/// A Table 5 set's name, checked.
fn parse_activity(name: &str) -> Result<String, String> {
    match ActivityParams::preset(name) {
        Some(_) => Ok(name.to_string()),
        None => Err(format!("not a Table 5 set ({})", ActivityParams::TABLE5.map(|(n, _)| n).join(", "))),
    }
}

pub fn pretrain(args: PretrainArgs) -> CliResult {
    let PretrainArgs {
        robot,
        root,
        actuation,
        package_path,
        method,
        preset,
        seed,
        skill_std,
        fixed_alpha,
        sd_form,
        activity,
        episodes,
        collect_ahead,
        run,
    } = args;
    add_package_path(&package_path)?;
    let mut config = run.layered_run(PretrainConfig::preset(preset, method.unwrap_or(Method::CmsPrl)))?;
    // The method names the run's folder, so a flag and a file that disagree are refused, not merged.
    if let (Some(flag), Some(file)) = (method, &run.config)
        && config.method != flag
    {
        let why = format!("--method {flag}, but {} says method = {}: give one of them", file.display(), config.method);
        return Err(why.into());
    }
    let method = config.method;
    // A flag the method has no use for would name the folder (and Fig. 9's label) for nothing.
    if activity.is_some() && !method.uses_activity() {
        return Err(format!("--activity: {method} does not weigh r^m by h(z); only cms-prl and no-sd do").into());
    }
    if sd_form.is_some() && !method.uses_sd() {
        return Err(format!("--sd-form: {method} has no SD objective; only cms-prl and no-activity-reward do").into());
    }
    if let Some(seed) = seed {
        config.run.seed = seed;
    }
    let seed = config.run.seed;
    if let Some(sd) = skill_std {
        config.skill_std = sd;
    }
    if let Some(a) = fixed_alpha {
        config.sac.learn_alpha = false;
        config.sac.init_alpha = a;
    }
    if let Some(form) = sd_form {
        config.sd_form = form;
    }
    if let Some(set) = &activity {
        config.activity = ActivityParams::preset(set).expect("checked by parse_activity");
    }
    if let Some(n) = episodes {
        config.episodes = n;
    }
    config.collect_ahead |= collect_ahead;
    run.set_precision(&mut config.sac);
    config.validate()?;
    // A changed budget gets its own default folder, so it does not meet the preset's run; a resume
    // (which may change the budget) continues the preset's folder unless --name says otherwise.
    let budget = episodes.filter(|_| !run.resume);
    let folder = run.folder(pretrain_run_name(method, &robot, preset, budget, activity.as_deref(), seed))?;
    run.keep_recorded_budget(&mut config, &folder, episodes.is_some(), &[("episodes", "episodes")])?;
    // A resume without --collect-ahead keeps the run's setting, as its record says (the flag can only
    // switch it on; a run that did not collect ahead is refused if a resume asks it to).
    if run.resume
        && !collect_ahead
        && let Some((record, _)) = cmsprl::run::folder::read_record(&folder)?
        && record.get("collect_ahead") == Some(&serde_json::Value::Bool(true))
    {
        config.collect_ahead = true;
    }
    let robot = if root.is_some() || actuation.is_some() {
        let model = derived_robot(&robot, root, actuation)?;
        write_companion(&model, std::path::Path::new(&robot), &folder)?.display().to_string()
    } else {
        robot
    };
    let model = std::sync::Arc::new(cmsprl::robot::RobotModel::load(&robot)?);
    crate::rollout::print_warnings(&model);
    if !run.resume {
        check_learnable(&model, &config, seed)?;
    }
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
    let summary = cmsprl::skills::pretrain(&robot, &config, &folder, run.resume, &mut on_episode)?;
    bar.reached(summary.episodes);
    bar.finish();
    warn_past_budget(summary.episodes, config.episodes, "episodes");
    println!(
        "{} episodes, {} env steps, {} updates; final discriminator accuracy {:.3} (chance {:.2}); env {:.0} s, updates {:.0} s, wall {:.0} s",
        summary.episodes,
        summary.env_steps,
        summary.updates,
        summary.final_discriminator_accuracy,
        1.0 / config.num_skills as f64,
        summary.env_seconds,
        summary.update_seconds,
        summary.wall_seconds
    );
    if summary.updates == 0 {
        eprintln!(
            "warning: no update ran: the {} env steps stored are fewer than the {} (learning_starts) an update \
             needs, so nothing was learned (resume with a larger --episodes, or a robot whose episodes last)",
            summary.env_steps, config.learning_starts
        );
    }
    print_blowups(&folder);
    print_plots(&folder)?;
    println!("run folder: {} (motor primitive module in {}/motor_primitives)", folder.display(), folder.display());
    Ok(())
}

/// Adds `folders` to this process's ROS_PACKAGE_PATH, after its own entries, so that every load of
/// the robot in this run (its digest, its companion, the environments) resolves `package://` meshes
/// through them.
fn add_package_path(folders: &[PathBuf]) -> Result<(), Box<dyn std::error::Error>> {
    if folders.is_empty() {
        return Ok(());
    }
    let key = cmsprl::robot::PackagePath::ENV;
    let mut paths: Vec<PathBuf> =
        std::env::var_os(key).map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    paths.extend(folders.iter().cloned());
    let joined = std::env::join_paths(paths).map_err(|e| format!("--package-path: {e}"))?;
    // SAFETY: called first thing in the command, before this process starts any thread.
    unsafe { std::env::set_var(key, joined) };
    Ok(())
}

/// Probe episodes [`check_learnable`] rolls out at most.
const PROBE_EPISODES: u64 = 5;

/// Refuses a robot on which no update could run: one with no actuator, or whose every episode, under
/// random actions, ends within one control step (it falls, or falls and blows up, at once), so the
/// replay buffer would only fill with the first step of each episode. A robot whose every episode
/// blows up is the run's `[blowups]` rule's to judge (it stops the run, naming what diverged).
fn check_learnable(
    model: &std::sync::Arc<cmsprl::robot::RobotModel>,
    config: &PretrainConfig,
    seed: u64,
) -> Result<(), Box<dyn std::error::Error>> {
    use cmsprl::env::Policy;
    let name = model.source.display();
    if model.action_dim() == 0 {
        return Err(format!(
            "robot {name} has no actuator (no motor a policy could drive: see the warnings above), so no \
             skill can be learned on it"
        )
        .into());
    }
    let mut env = cmsprl::task::make_env(model.clone(), "basic", Some(config.horizon))?;
    let mut policy = cmsprl::env::RandomPolicy::new(seed ^ 0x9e3779b97f4a7c15);
    let mut action = vec![0.0f32; env.action_dim()];
    let (mut fell, mut blew) = (0, Vec::new());
    for episode in 0..PROBE_EPISODES {
        let r = env.reset(seed.wrapping_add(episode))?;
        let mut obs = [r.obs, r.task_features].concat();
        for step in 1..=2 {
            policy.act(&obs, &mut action)?;
            let s = env.step(&action)?;
            if step == 2 && !(s.terminated || s.truncated) {
                return Ok(());
            }
            if s.terminated || s.truncated {
                let robot = s.info.robot.unwrap_or_default();
                if robot.physics_blowup {
                    blew.push(s.info.diverged.unwrap_or_else(|| {
                        env.sim().world().divergence(cmsprl::task::SimConfig::default().max_speed).to_string()
                    }));
                } else if robot.fell {
                    fell += 1;
                } else {
                    // An episode the horizon ends: nothing is wrong with the robot.
                    return Ok(());
                }
                break;
            }
            obs = [s.obs, s.task_features].concat();
        }
    }
    if fell == 0 {
        // Every episode blew up: the run's [blowups] rule stops it (naming what diverged), or was
        // told to tolerate it.
        return Ok(());
    }
    let mut why = format!(
        "robot {name}: every one of {PROBE_EPISODES} episodes under random actions ended within one control step ({fell} \
         fell, {} blew up), so the replay buffer would hold only first steps and no update could learn from them",
        blew.len()
    );
    if fell > 0 {
        why.push_str(&format!(
            "; a fall ends an episode when the fall rule ({:?}) holds: a robot that starts fallen needs another \
             torso, spawn or fall rule (a companion file)",
            model.data.fall
        ));
    }
    if let Some(first) = blew.first() {
        why.push_str(&format!("; the first blow-up: {first}"));
    }
    Err(why.into())
}

/// The robot the bare URDF `robot` describes, its root held as `root` and its motors driven as
/// `actuation` says (what `write_companion` writes into the run folder). --root and --actuation are
/// for a bare URDF only: a companion file sets its own.
fn derived_robot(
    robot: &str,
    root: Option<RootArg>,
    actuation: Option<ActuationArg>,
) -> Result<cmsprl::robot::RobotModel, Box<dyn std::error::Error>> {
    let urdf = std::path::Path::new(robot);
    if urdf.extension().is_none_or(|e| e != "urdf") {
        let flags = match (root, actuation) {
            (Some(_), Some(_)) => "--root and --actuation are",
            (Some(_), None) => "--root is",
            _ => "--actuation is",
        };
        return Err(format!(
            "{flags} for a bare .urdf; {robot} is not one (a companion file sets [root] kind and [actuation])"
        )
        .into());
    }
    let packages = cmsprl::robot::PackagePath::from_env();
    let model = cmsprl::robot::RobotModel::from_urdf(urdf, root.map(Into::into), &packages)?
        .with_actuation(actuation.and_then(ActuationArg::data))?;
    // The companion's own warnings: the robot is loaded from it afterwards, which knows only the URDF's.
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    Ok(model)
}

pub fn skills(args: SkillsArgs) -> CliResult {
    let config = SkillReportConfig {
        latent_skills: args.latent_skills,
        discrete_episodes: args.episodes_per_skill,
        seed: args.seed,
        moving_speed: args.moving_speed,
        ..SkillReportConfig::default()
    };
    let report = skill_report_for_run(&args.run, &config)?;
    println!("{} skills rolled out; rows in {}", report.rows.len(), args.run.join("skills.csv").display());
    if let Some(a) = report.discrete_accuracy {
        println!("discriminator accuracy over the discrete skills: {a:.3}");
    }
    if let Some(r) = report.activity_spearman {
        println!("Spearman correlation between z (h(z)) and mean r^m per discrete skill: {r:.3}");
    }
    let s = &report.summary;
    println!(
        "latent skills: {:.0} % stay up all {} steps, {:.0} % move faster than {} m/s, {:.0} % both; median speed {:.2} m/s, median episode {:.0} steps (summary in {})",
        100.0 * s.standing,
        s.horizon,
        100.0 * s.moving,
        s.moving_speed,
        100.0 * s.standing_and_moving,
        s.median_speed,
        s.median_steps,
        args.run.join("skills.json").display()
    );
    Ok(())
}
