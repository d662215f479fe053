//! Flags shared by several commands, and the helpers every run command uses.

use std::path::{Path, PathBuf};

use clap::ValueEnum;
use cmsprl::nn::Precision;
use cmsprl::rl::SacConfig;
use cmsprl::run::folder::RUNS_DIR;

pub type CliResult = Result<(), Box<dyn std::error::Error>>;

/// Update threads where neither --threads nor a --config file names them (both cores of a 2-core machine).
pub const DEFAULT_THREADS: usize = 2;

/// Where a long run lives and how it is run.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// Run folder name under runs/ (one path component; the default names robot, method, preset and seed).
    #[arg(long)]
    pub name: Option<String>,
    /// Continue runs/<name> from its last checkpoint, exactly as if it had not stopped. A resume may
    /// change the budget (--episodes, --steps) and --threads, nothing else; given no budget, it keeps
    /// the one the run recorded.
    #[arg(long)]
    pub resume: bool,
    /// Threads per update (the numbers do not depend on it; 2 uses both cores of a 2-core machine).
    /// Default: the --config file's `threads`, else 2.
    #[arg(long)]
    pub threads: Option<usize>,
    /// A TOML file of config fields laid over the preset (any hyperparameter; flags win over it). The
    /// file is checked as laid over the preset, before the flags: each value must be valid on its own.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The networks' arithmetic: f32, or bf16 on the CPU's AMX tiles or AVX-512 BF16 vectors (f32
    /// sums, f32 weights). Default: bf16 where the CPU has tiles, f32 elsewhere; the run's config
    /// records which.
    #[arg(long)]
    pub precision: Option<Precision>,
}

impl RunArgs {
    /// runs/<name>, or runs/<default> when no --name is given. A name must be one path component.
    pub fn folder(&self, default: String) -> Result<PathBuf, Box<dyn std::error::Error>> {
        let name = self.name.clone().unwrap_or(default);
        if !cmsprl::run::folder::is_run_name(&name) {
            return Err(format!(
                "--name {name:?}: a run name is one folder name under runs/ (no '/', '..' or absolute path)"
            )
            .into());
        }
        Ok(Path::new(RUNS_DIR).join(name))
    }

    /// Sets `sac`'s arithmetic to --precision's, if given, and says which the run uses.
    pub fn set_precision(&self, sac: &mut SacConfig) {
        if let Some(p) = self.precision {
            sac.precision = p;
        }
        match (sac.precision, cmsprl::nn::tile::unit()) {
            (Precision::Bf16, Some(unit)) => println!("arithmetic: bf16 (on {})", unit.name()),
            (p, _) => println!("arithmetic: {p}"),
        }
    }

    /// `base` (a preset) with the CLI's thread count, the --config file laid over it (checked), then
    /// --threads if given: a flag left out keeps the file's value.
    pub fn layered_run<T: cmsprl::run::JobConfig + cmsprl::run::Validate>(
        &self,
        mut base: T,
    ) -> Result<T, cmsprl::run::RunError> {
        base.settings_mut().threads = DEFAULT_THREADS;
        let mut config = match &self.config {
            Some(path) => cmsprl::run::config_file(&base, path)?,
            None => base,
        };
        if let Some(n) = self.threads {
            config.settings_mut().threads = n;
        }
        Ok(config)
    }

    /// On `--resume` with no budget given (no budget flag, no --config file), the budget the run's
    /// `run.json` recorded (the last command that ran it), so a resume goes on to where the run was
    /// going, not to the preset's budget: `train … --steps 100000`, stopped and resumed by
    /// `train … --resume`, stops at 100,000 steps. `fields` pairs each budget field of the record
    /// with the config field it came from. Says which budget it kept.
    pub fn keep_recorded_budget<T: serde::Serialize + serde::de::DeserializeOwned>(
        &self,
        config: &mut T,
        folder: &Path,
        budget_given: bool,
        fields: &[(&str, &str)],
    ) -> CliResult {
        if !self.resume || budget_given || self.config.is_some() {
            return Ok(());
        }
        // No record: the resume itself says there is nothing to resume.
        let Some((record, _)) = cmsprl::run::folder::read_record(folder)? else { return Ok(()) };
        let mut merged = serde_json::to_value(&*config)?;
        let mut kept = Vec::new();
        for &(recorded, field) in fields {
            if let (Some(value), Some(slot)) = (record.get(recorded), merged.get_mut(field))
                && slot != value
            {
                kept.push(format!("{field} = {value}"));
                *slot = value.clone();
            }
        }
        *config = serde_json::from_value(merged)
            .map_err(|e| format!("{}: its budget: {e}", folder.join("run.json").display()))?;
        if !kept.is_empty() {
            eprintln!("resuming to the budget the run recorded ({}); give it again to change it", kept.join(", "));
        }
        Ok(())
    }
}

/// A scripted policy for `rollout` and `render`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ScriptedPolicy {
    Zero,
    Random,
}

impl ScriptedPolicy {
    pub fn build(self, seed: u64) -> Box<dyn cmsprl::env::Policy> {
        match self {
            ScriptedPolicy::Zero => Box::new(cmsprl::env::ZeroPolicy),
            ScriptedPolicy::Random => Box::new(cmsprl::env::RandomPolicy::new(seed ^ 0x5eed)),
        }
    }
}

/// Writes a finished run's standard charts and names them.
pub fn print_plots(run: &Path) -> CliResult {
    for file in cmsprl::report::plot::plot_run(run)? {
        println!("plot: {}", file.display());
    }
    Ok(())
}

/// One line on a finished run's physics blow-ups, from its `metrics.csv` (the whole run, resumes
/// included; rows from before blow-ups were counted have none to add).
pub fn print_blowups(run: &Path) {
    let counts = cmsprl::run::metrics::column(&run.join("metrics.csv"), "physics_blowups");
    let episodes = counts.iter().filter(|&&n| n > 0.0).count();
    let total: f64 = counts.iter().sum();
    println!("physics blow-ups: {total} in {episodes} of {} episodes counted", counts.len());
}

/// Says so when a resumed run had already gone past the budget it was given (`done` of `budget`
/// `unit`): a resume extends a run, never shortens it, so nothing was trained.
pub fn warn_past_budget(done: u64, budget: u64, unit: &str) {
    if done > budget {
        eprintln!(
            "warning: the run had already done {done} {unit}, more than the {budget} asked for; a resume never \
             shortens a run, so nothing was trained (ask for more than {done} to extend it)"
        );
    }
}

/// How a bare `.urdf` given as `--robot` is read (a built-in robot or a companion `.toml` ignores these).
#[derive(clap::Args)]
pub struct BareUrdfArgs {
    /// A folder where `package://` meshes are looked for (repeatable), after those of ROS_PACKAGE_PATH.
    #[arg(long)]
    pub package_path: Vec<PathBuf>,
    /// A bare .urdf's root: free, fixed or planar (default: free on a floating joint, else fixed;
    /// planar: the URDF's chain of two slides and a hinge from its root link).
    #[arg(long, value_enum)]
    pub root: Option<RootArg>,
    /// How collision meshes collide: `hull` (each mesh's convex hull, as MuJoCo; the default) or
    /// `decomposition` (convex parts, for concave bodies; slower to load). Overrides a companion's
    /// `[contact] mesh_collision`.
    #[arg(long, value_enum)]
    pub mesh_collision: Option<MeshCollisionArg>,
    /// What an action drives: `torque` (motors, the default) or `pd` (PD servos holding target
    /// angles around the home pose, gains from the torque limits, as legged_gym drives Unitree
    /// robots). Overrides a companion's `[actuation]`.
    #[arg(long, value_enum)]
    pub actuation: Option<ActuationArg>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ActuationArg {
    Torque,
    Pd,
}

impl ActuationArg {
    /// The companion's `[actuation]` this asks for (`None`: torque motors, the companion's default).
    pub fn data(self) -> Option<cmsprl::robot::ActuationData> {
        match self {
            ActuationArg::Torque => None,
            ActuationArg::Pd => Some(cmsprl::robot::ActuationData::pd()),
        }
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum MeshCollisionArg {
    Hull,
    Decomposition,
}

impl BareUrdfArgs {
    pub fn packages(&self) -> cmsprl::robot::PackagePath {
        cmsprl::robot::PackagePath::from_env().with(self.package_path.iter().cloned())
    }

    /// `robot` (built-in, companion `.toml`, bare `.urdf` or MuJoCo `.xml`), loaded with these settings.
    pub fn load(&self, robot: &str) -> Result<cmsprl::robot::RobotModel, cmsprl::robot::RobotError> {
        use cmsprl::robot::MeshCollision;
        use cmsprl::robot::{RobotModel, RootKind};
        let path = Path::new(robot);
        let model = match path.extension().and_then(|e| e.to_str()) {
            Some("urdf") => RobotModel::from_urdf(path, self.root.map(RootKind::from), &self.packages()),
            Some("xml") => RobotModel::from_mjcf(path, self.root.map(RootKind::from)),
            Some("toml") => RobotModel::from_toml_file_with(path, &self.packages()),
            _ => RobotModel::load(robot),
        }?;
        let model = match self.mesh_collision {
            Some(MeshCollisionArg::Hull) => model.with_mesh_collision(MeshCollision::Hull)?,
            Some(MeshCollisionArg::Decomposition) => model.with_mesh_collision(MeshCollision::Decomposition)?,
            None => model,
        };
        match self.actuation {
            Some(a) => model.with_actuation(a.data()),
            None => Ok(model),
        }
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum RootArg {
    Free,
    Fixed,
    /// The URDF's own chain of two slides and a hinge from its root link (dm_control's rootx, rootz,
    /// rooty) held in the x-z plane.
    Planar,
}

impl From<RootArg> for cmsprl::robot::RootKind {
    fn from(r: RootArg) -> Self {
        match r {
            RootArg::Free => cmsprl::robot::RootKind::Free,
            RootArg::Fixed => cmsprl::robot::RootKind::Fixed,
            RootArg::Planar => cmsprl::robot::RootKind::Planar,
        }
    }
}
