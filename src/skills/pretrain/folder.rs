//! A pre-training run as a folder: its identity, its default name, the companion a bare URDF gets
//! there, and the entry points that start or resume it through a `run::Session`.

use super::*;

/// What makes a pre-training run the run it is (`run.json`): robot (by name and by the content of
/// its files), method, seed and every setting but the budget and the thread count.
pub fn pretrain_identity(robot: &str, config: &PretrainConfig) -> RunIdentity {
    identity(robot, RobotModel::content_digest(robot).ok(), config)
}

/// [`pretrain_identity`] with the robot's content digest given (none for an outside environment).
fn identity(robot: &str, digest: Option<String>, config: &PretrainConfig) -> RunIdentity {
    RunIdentity::of(RunKind::Pretrain)
        .fixed("robot", robot)
        .fixed_since("robot_digest", digest)
        .fixed("method", config.method)
        // One of the identity's own fields: a record without it is refused, not taken for seed 0.
        .fixed("seed", config.run.seed)
        .fixed_config(config, &["run.seed"])
        .free("episodes", config.episodes)
}

/// The run folder's name when none is given: method, robot (a file by its stem), preset, then what
/// sets the run apart from the preset's (a budget of its own, `-<n>ep`; a Table 5 activity set by its
/// name), and the seed: `cms-prl-cheetah-quick-2ep-severe-pd-seed0`.
pub fn pretrain_run_name(
    method: Method,
    robot: &str,
    preset: Preset,
    episodes: Option<u64>,
    activity: Option<&str>,
    seed: u64,
) -> String {
    let budget = episodes.map_or(String::new(), |n| format!("-{n}ep"));
    let set = activity.map_or(String::new(), |a| format!("-{a}"));
    format!("{method}-{}-{preset}{budget}{set}-seed{seed}", name_part(robot))
}

/// The companion file of a robot derived from the bare URDF `urdf` (`model`: its root and actuation
/// as the run asks), written to `folder/robot.toml` naming the URDF by its absolute path; returns the
/// file's path, which the run then names as its robot, so every later stage (skills, train, eval)
/// loads the same robot. Written before the run's claim, since the run's identity is the file's
/// content; a resume finds the same file there, or is refused: another URDF, root or actuation
/// would be another robot.
pub fn write_companion(model: &RobotModel, urdf: &Path, folder: &Path) -> Result<PathBuf, SkillError> {
    let mut data = model.data.clone();
    data.urdf = urdf.canonicalize().map_err(SkillError::io(urdf))?.display().to_string();
    let text = data.to_toml();
    let path = folder.join("robot.toml");
    match std::fs::read_to_string(&path) {
        Ok(existing) if existing == text => {}
        Ok(_) => {
            return Err(SkillError::Run(RunError::Folder {
                path: folder.to_path_buf(),
                why: "robot.toml holds another robot's companion (another URDF, --root or --actuation); use another \
                      --name"
                    .into(),
            }));
        }
        Err(_) => {
            std::fs::create_dir_all(folder).map_err(SkillError::io(folder))?;
            crate::run::write_atomic(&path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
        }
    }
    Ok(path)
}

/// Pre-trains a motor primitive module for `robot` with `config` (its seed: `config.run.seed`) in
/// the run folder `run_dir` (claimed as `run::Session` does: locked, never started over a
/// checkpoint; with `resume`, continued from its checkpoint for `config.episodes` episodes in all,
/// refused if the robot, method or seed differ). Writes `config.json`, `metrics.csv` (one [`PretrainRow`] per episode),
/// `checkpoint/` every `run.checkpoint_every` episodes and at the end, and the final module in
/// `motor_primitives/`. `on_episode` sees every row (a progress bar; returning an error stops the run).
pub fn pretrain(
    robot: &str,
    config: &PretrainConfig,
    run_dir: &Path,
    resume: bool,
    on_episode: &mut dyn FnMut(&PretrainRow) -> Result<(), SkillError>,
) -> Result<PretrainSummary, SkillError> {
    config.validate()?;
    let env = Box::new(RobotPretrainEnv::new(robot, config)?);
    pretrain_as(&pretrain_identity(robot, config), env, config, run_dir, resume, on_episode)
}

/// [`pretrain`] in any environment ([`PretrainEnv`]): the run records the environment by its name,
/// and a resume continues only in an environment of that name (the caller builds it as it was).
pub fn pretrain_in(
    env: Box<dyn PretrainEnv>,
    config: &PretrainConfig,
    run_dir: &Path,
    resume: bool,
    on_episode: &mut dyn FnMut(&PretrainRow) -> Result<(), SkillError>,
) -> Result<PretrainSummary, SkillError> {
    config.validate()?;
    pretrain_as(&identity(&env.name(), None, config), env, config, run_dir, resume, on_episode)
}

/// Pre-training in `env` as the run `identity` names, in the run folder `run_dir`: the run's session,
/// then the final module (stamped with the run's id) in `motor_primitives/`.
fn pretrain_as(
    identity: &RunIdentity,
    env: Box<dyn PretrainEnv>,
    config: &PretrainConfig,
    run_dir: &Path,
    resume: bool,
    on_episode: &mut dyn FnMut(&PretrainRow) -> Result<(), SkillError>,
) -> Result<PretrainSummary, SkillError> {
    let session = Session::claim(run_dir, identity, resume, "pre-training run")?;
    let resolved = serde_json::json!({ "command": "pretrain", "robot": env.name(), "pretrain": config });
    let episodes = config.episodes;
    let tail = (episodes / 10).max(1);
    let (mut acc_sum, mut acc_n) = (0.0, 0u64);
    let (mut env_seconds, mut update_seconds) = (0.0, 0.0);
    let updates_per_episode = config.updates_per_episode as f64;
    let mut on_row = |row: &PretrainRow| -> Result<(), SkillError> {
        if row.episode + tail >= episodes {
            acc_sum += row.discriminator_accuracy;
            acc_n += 1;
        }
        env_seconds += row.episode_length as f64 / row.env_steps_per_s.max(1e-9);
        if row.updates_per_s > 0.0 {
            update_seconds += updates_per_episode / row.updates_per_s;
        }
        on_episode(row)
    };
    let (job, summary) = session.run(|from| Pretrainer::start(env, config, from), &resolved, &mut on_row)?;
    let mut module = job.motor_primitives()?;
    module.manifest.run_id = session.folder().map(|f| f.run_id().to_string());
    module.save(&run_dir.join("motor_primitives"))?;
    Ok(PretrainSummary {
        episodes: summary.progress.episodes,
        env_steps: summary.progress.env_steps,
        updates: summary.updates,
        final_discriminator_accuracy: acc_sum / acc_n.max(1) as f64,
        env_seconds,
        update_seconds,
        wall_seconds: summary.wall_seconds,
    })
}
