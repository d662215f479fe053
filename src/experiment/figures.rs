//! The paper's figures of pre-training (Figs. 7–9) from run folders, as PNG files:
//! - [`fig7`]: the fusion-reward return r^f over pre-training episodes, mean ± std over seeds
//!   (`fig7-<robot>.png`), from the `fusion_return` column of each run's `metrics.csv`, each run
//!   first smoothed by a trailing moving average.
//! - [`fig8`]: a t-SNE map of the policy's last hidden layer at (s_t, z^c) for random latent skills,
//!   coloured by each skill's mean motor reward r^m (`fig8-<robot>.png`).
//! - [`fig9`]: the distributions of per-step r^m of random skills under modules pre-trained with
//!   different activity parameters (Table 5), one violin per module (`fig9-<robot>.png`).
//!
//! Random latent skills are z^c ~ U(−1, 1)^{d_z} from the config's seed (the same draws for every
//! module, as in the skill report), held for the whole rollout; actions are the policy's mean;
//! rollouts run in the basic environment the module was pre-trained in, episode i reset with
//! `eval_seed(seed, i)`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use super::grid::{Grid, StageKind};
use crate::env::Env;
use crate::report::band::{BandChart, BandSeries, moving_average, write_band_chart};
use crate::report::plot::{PlotError, read_series};
use crate::report::scatter::{ScatterChart, ScatterPoint, write_scatter};
use crate::report::tsne::{Embedding, TsneConfig, TsneError, tsne};
use crate::report::violin::{Distribution, ViolinChart, summary, write_violins};
use crate::run::eval_seed;
use crate::skills::{ActivityParams, Method, PretrainedModule, SkillError, basic_env_for};
use crate::task::BasicEnv;

/// What building a figure can get wrong; each names the run folder or file concerned.
#[derive(Debug, Error)]
pub enum FigureError {
    /// A run folder lacks what the figure reads, or holds something else.
    #[error("{path}: {why}")]
    Run { path: PathBuf, why: String },
    /// Loading or rolling out the motor primitive module of a run.
    #[error("{path}: {source}")]
    Module { path: PathBuf, source: Box<SkillError> },
    /// Rolling out a module given as a value (no folder to name).
    #[error("rolling out the {robot} module: {source}")]
    Rollout { robot: String, source: Box<SkillError> },
    #[error("{what}: {source}")]
    Tsne { what: String, source: TsneError },
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Arguments that make no figure (no runs, zero skills, …).
    #[error("{0}")]
    Spec(String),
}

/// The robot's name as a file-name part (`walker`; the file stem for a robot given as a path).
fn robot_slug(robot: &str) -> String {
    let stem = Path::new(robot).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let slug: String = stem.chars().filter(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_')).collect();
    if slug.is_empty() { "robot".into() } else { slug }
}

/// `walker` → `Walker`.
fn capitalised(robot: &str) -> String {
    let slug = robot_slug(robot);
    let mut c = slug.chars();
    c.next().map(|f| f.to_ascii_uppercase().to_string() + c.as_str()).unwrap_or_default()
}

/// The robot a run folder's `run.json` records.
pub fn run_robot(run: &Path) -> Result<String, FigureError> {
    let path = run.join("run.json");
    if !path.is_file() {
        return Err(FigureError::Run { path, why: "not found: not a run folder".into() });
    }
    run_field(run, "robot")?.ok_or_else(|| FigureError::Run { path, why: "no `robot` field".into() })
}

/// A text field of `run`'s `run.json` (None where there is no record or it has no such field).
fn run_field(run: &Path, key: &str) -> Result<Option<String>, FigureError> {
    let path = run.join("run.json");
    if !path.is_file() {
        return Ok(None);
    }
    let bad = |why: String| FigureError::Run { path: path.clone(), why };
    let text = std::fs::read_to_string(&path).map_err(|e| bad(e.to_string()))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    Ok(value.get(key).and_then(|r| r.as_str()).map(str::to_string))
}

fn load_module(run: &Path) -> Result<PretrainedModule, FigureError> {
    let dir = run.join("motor_primitives");
    if !dir.join("manifest.json").is_file() {
        return Err(FigureError::Run {
            path: run.to_path_buf(),
            why: "no motor_primitives/manifest.json: not a pre-training run, or one that has not saved its module yet"
                .into(),
        });
    }
    PretrainedModule::load(&dir).map_err(|source| FigureError::Module { path: dir, source: Box::new(source) })
}

// ---------------------------------------------------------------------------------------------
// Fig. 7

/// How Fig. 7 is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Fig7Config {
    /// Episodes of the trailing moving average applied to each run before averaging over runs.
    pub window: usize,
    pub width: usize,
    pub height: usize,
}

impl Default for Fig7Config {
    fn default() -> Self {
        Self { window: 20, width: 720, height: 420 }
    }
}

/// The r^f curve of Fig. 7 over `runs` (pre-training run folders of one robot, one per seed): each
/// run's `fusion_return` against `episode`, smoothed by a `window`-episode trailing moving average,
/// then the mean and population std over the runs at each episode, over the episodes every run has.
pub fn fig7_band(runs: &[PathBuf], window: usize) -> Result<BandSeries, FigureError> {
    if runs.is_empty() {
        return Err(FigureError::Spec("Fig. 7: no pre-training runs given".into()));
    }
    // A band over seeds is of one robot's runs of one method (a run.json that does not say is let be).
    let first = (run_field(&runs[0], "robot")?, run_field(&runs[0], "method")?);
    for run in &runs[1..] {
        for (key, theirs) in [("robot", &first.0), ("method", &first.1)] {
            let mine = run_field(run, key)?;
            if let (Some(mine), Some(theirs)) = (&mine, theirs)
                && mine != theirs
            {
                let why = format!(
                    "{key} {mine}, the first run's is {theirs}: Fig. 7 averages one robot's seeds of one method"
                );
                return Err(FigureError::Run { path: run.join("run.json"), why });
            }
        }
    }
    let mut curves = Vec::with_capacity(runs.len());
    let mut x: Vec<f64> = Vec::new();
    for run in runs {
        let csv = run.join("metrics.csv");
        let series = read_series(&csv, "episode", &["fusion_return"])?;
        let (xs, ys): (Vec<f64>, Vec<f64>) = series[0].points.iter().copied().unzip();
        if xs.len() > x.len() {
            x = xs;
        }
        curves.push(moving_average(&ys, window));
    }
    let shortest = curves.iter().map(Vec::len).min().unwrap_or(0);
    x.truncate(shortest);
    for c in &mut curves {
        c.truncate(shortest);
    }
    let label = format!("mean of {} seed{}", runs.len(), if runs.len() == 1 { "" } else { "s" });
    Ok(BandSeries::from_runs(&label, x, &curves)?)
}

/// Fig. 7 for one robot: `fig7-<robot>.png` in `out_dir` from its pre-training runs (one per seed).
pub fn fig7(robot: &str, runs: &[PathBuf], out_dir: &Path, config: &Fig7Config) -> Result<PathBuf, FigureError> {
    let band = fig7_band(runs, config.window)?;
    let n = runs.len();
    let chart = BandChart {
        title: format!(
            "{}: return of the fusion reward r^f during pre-training\nmean +/- std over {n} seed{}, each run smoothed by a {}-episode moving average",
            capitalised(robot),
            if n == 1 { "" } else { "s" },
            config.window
        ),
        x_label: "pre-training episode".into(),
        y_label: "r^f return per episode".into(),
        band_label: "+/- 1 std over seeds".into(),
        series: vec![band],
        width: config.width,
        height: config.height,
    };
    Ok(write_band_chart(&chart, &out_dir.join(format!("fig7-{}.png", robot_slug(robot))))?)
}

/// A grid's finished CMS-PRL pre-training runs by robot (for Fig. 7), and the stage folders left out
/// because their runs are not finished (a run part-way would cut every seed's curve to its length).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fig7Runs {
    pub by_robot: BTreeMap<String, Vec<PathBuf>>,
    pub missing: Vec<PathBuf>,
}

/// The finished CMS-PRL pre-training stages of `grid` (on this machine or by their committed
/// records), by robot.
pub fn fig7_grid_runs(grid: &Grid) -> Fig7Runs {
    let mut out = Fig7Runs::default();
    for stage in &grid.stages {
        if let StageKind::Pretrain { robot, config, .. } = &stage.kind {
            if config.method != Method::CmsPrl {
                continue;
            }
            match grid.finished_folder(stage).filter(|f| f.join("metrics.csv").is_file()) {
                Some(folder) => out.by_robot.entry(robot.clone()).or_default().push(folder.to_path_buf()),
                None => out.missing.push(stage.folder.clone()),
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Rollouts of latent skills

/// What one latent skill's rollout gave.
struct Rollout {
    /// r^m of each step.
    rewards: Vec<f64>,
    /// The actor's last hidden layer at each step's (s_t, z^c), when asked for.
    hidden: Vec<Vec<f32>>,
}

/// Random latent skills z^c ~ U(−1, 1)^{d_z} from `seed`.
fn latent_skills(count: usize, dim: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count).map(|_| (0..dim).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect()).collect()
}

/// The most latent skills, and control steps per skill, a figure rolls out (as the skills report).
const MAX_ROLLOUT_SIZE: usize = 1_000_000;
/// The most r^m samples Fig. 9 keeps per module (800 MB of f64).
const MAX_FIG9_SAMPLES: usize = 100_000_000;
/// The most points Fig. 8's exact t-SNE embeds (its pairwise matrices grow with the square).
const MAX_FIG8_POINTS: usize = 20_000;

/// Refuses a figure's `skills` or `steps` beyond [`MAX_ROLLOUT_SIZE`], naming the figure and field.
fn check_rollout_size(figure: &str, skills: usize, steps: usize) -> Result<(), FigureError> {
    for (field, value) in [("skills", skills), ("steps", steps)] {
        if value > MAX_ROLLOUT_SIZE {
            return Err(FigureError::Spec(format!("{figure}: {field} = {value}, at most {MAX_ROLLOUT_SIZE}")));
        }
    }
    Ok(())
}

/// The basic environment and the count of episodes reset so far (episode i is reset with
/// `eval_seed(seed, i)`).
struct Roller {
    env: BasicEnv,
    seed: u64,
    episode: usize,
}

impl Roller {
    fn reset(&mut self) -> Result<Vec<f32>, SkillError> {
        let obs = self.env.reset(eval_seed(self.seed, self.episode))?.obs;
        self.episode += 1;
        Ok(obs)
    }

    /// Rolls `module` out with skill `z` held for `steps` control steps. An episode that ends early
    /// (a fall) ends the rollout, or, with `restart`, is reset and the rollout goes on.
    fn roll_out(
        &mut self,
        module: &mut PretrainedModule,
        z: &[f32],
        steps: usize,
        restart: bool,
        keep_hidden: bool,
    ) -> Result<Rollout, SkillError> {
        let mut out = Rollout { rewards: Vec::with_capacity(steps.min(MAX_ROLLOUT_SIZE)), hidden: Vec::new() };
        let mut action = vec![0.0f32; self.env.action_dim()];
        let mut unused = ChaCha8Rng::seed_from_u64(0);
        let mut obs = self.reset()?;
        while out.rewards.len() < steps {
            if keep_hidden {
                out.hidden.push(module.hidden(&obs, z)?);
            }
            module.act(&obs, z, true, &mut unused, &mut action)?;
            let step = self.env.step(&action)?;
            out.rewards.push(step.reward);
            obs = step.obs;
            if step.terminated || step.truncated {
                if !restart || out.rewards.len() >= steps {
                    break;
                }
                obs = self.reset()?;
            }
        }
        Ok(out)
    }
}

// ---------------------------------------------------------------------------------------------
// Fig. 8

/// Which hidden vectors of a skill's rollout become points of Fig. 8.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HiddenPoints {
    /// One point per skill: the hidden vector averaged over the rollout's states.
    MeanOverRollout,
    /// This many points per skill: the hidden vectors at states spread evenly over the rollout.
    States(usize),
}

/// How Fig. 8 is made.
#[derive(Clone, Debug, PartialEq)]
pub struct Fig8Config {
    /// Random latent skills (paper: 200).
    pub skills: usize,
    /// Control steps per skill (`None`: the module's pre-training horizon T). A fall ends the rollout.
    pub steps: Option<usize>,
    pub points: HiddenPoints,
    /// Seed of the skills and the resets.
    pub seed: u64,
    /// The embedding's settings (its own seed included).
    pub tsne: TsneConfig,
    pub width: usize,
    pub height: usize,
}

impl Default for Fig8Config {
    fn default() -> Self {
        Self {
            skills: 200,
            steps: None,
            points: HiddenPoints::MeanOverRollout,
            seed: 0,
            tsne: TsneConfig::default(),
            width: 720,
            height: 560,
        }
    }
}

/// Everything Fig. 8 shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Fig8Data {
    /// The latent skills z^c, in order.
    pub skills: Vec<Vec<f32>>,
    /// Each skill's mean r^m per step over its rollout.
    pub skill_motor_reward: Vec<f64>,
    /// Each skill's rollout length (shorter than asked where the robot fell).
    pub skill_steps: Vec<usize>,
    /// The skill of each point.
    pub point_skill: Vec<usize>,
    /// Each point's hidden vector (the actor's last hidden layer).
    pub hidden: Vec<Vec<f64>>,
    /// Their t-SNE embedding, one 2-D point per hidden vector.
    pub embedding: Embedding,
}

/// Rolls `module` out for `config.skills` random latent skills and embeds the hidden vectors.
/// The t-SNE settings are checked against the number of points before anything is rolled out.
pub fn fig8_data(module: &mut PretrainedModule, config: &Fig8Config) -> Result<Fig8Data, FigureError> {
    check_rollout_size("Fig. 8", config.skills, config.steps.unwrap_or(0))?;
    let points = match config.points {
        HiddenPoints::MeanOverRollout => Some(config.skills),
        HiddenPoints::States(k) => config.skills.checked_mul(k),
    };
    let points = match points {
        Some(0) => {
            return Err(FigureError::Spec("Fig. 8: at least one skill and one point per skill are needed".into()));
        }
        Some(n) if n <= MAX_FIG8_POINTS => n,
        _ => {
            let why = format!("Fig. 8: more than {MAX_FIG8_POINTS} points (skills × points per skill)");
            return Err(FigureError::Spec(why));
        }
    };
    let tsne_error = |source| FigureError::Tsne { what: format!("Fig. 8 ({points} points)"), source };
    let max = crate::report::tsne::max_perplexity(points);
    if !(config.tsne.perplexity >= 1.0 && config.tsne.perplexity < max) {
        return Err(tsne_error(TsneError::Perplexity { perplexity: config.tsne.perplexity, points, max }));
    }
    let robot = module.manifest.robot.clone();
    let rollout_error = |source| FigureError::Rollout { robot: robot.clone(), source: Box::new(source) };
    let steps = config.steps.unwrap_or(module.manifest.config.horizon);
    let env = basic_env_for(module, steps).map_err(rollout_error)?;
    let mut roller = Roller { env, seed: config.seed, episode: 0 };
    let skills = latent_skills(config.skills, module.skill_dim(), config.seed);
    let (mut skill_motor_reward, mut skill_steps, mut point_skill, mut hidden) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, z) in skills.iter().enumerate() {
        let r = roller.roll_out(module, z, steps, false, true).map_err(rollout_error)?;
        let len = r.rewards.len();
        skill_motor_reward.push(r.rewards.iter().sum::<f64>() / len.max(1) as f64);
        skill_steps.push(len);
        let as_f64 = |h: &[f32]| h.iter().map(|&v| v as f64).collect::<Vec<f64>>();
        match config.points {
            HiddenPoints::MeanOverRollout => {
                let mut mean = vec![0.0f64; r.hidden[0].len()];
                for h in &r.hidden {
                    for (m, &v) in mean.iter_mut().zip(h) {
                        *m += v as f64;
                    }
                }
                mean.iter_mut().for_each(|m| *m /= len as f64);
                hidden.push(mean);
                point_skill.push(i);
            }
            HiddenPoints::States(k) => {
                let k = k.min(len);
                for j in 0..k {
                    hidden.push(as_f64(&r.hidden[(2 * j + 1) * len / (2 * k)]));
                    point_skill.push(i);
                }
            }
        }
    }
    // A fall shortens a rollout, which can leave fewer points than asked: checked again here.
    let embedding = tsne(&hidden, &config.tsne).map_err(tsne_error)?;
    Ok(Fig8Data { skills, skill_motor_reward, skill_steps, point_skill, hidden, embedding })
}

/// Fig. 8 of the pre-training run `run`: `fig8-<robot>.png` in `out_dir`. Returns the file and the
/// data it shows.
pub fn fig8(run: &Path, out_dir: &Path, config: &Fig8Config) -> Result<(PathBuf, Fig8Data), FigureError> {
    let mut module = load_module(run)?;
    let data = fig8_data(&mut module, config).map_err(|e| match e {
        FigureError::Rollout { source, .. } => FigureError::Module { path: run.join("motor_primitives"), source },
        e => e,
    })?;
    let robot = module.manifest.robot.clone();
    let steps = config.steps.unwrap_or(module.manifest.config.horizon);
    let what = match config.points {
        HiddenPoints::MeanOverRollout => {
            format!("one point per skill: its hidden vector averaged over its rollout (up to {steps} steps)")
        }
        HiddenPoints::States(k) => {
            format!("{k} points per skill: hidden vectors at states spread over its rollout (up to {steps} steps)")
        }
    };
    let points = data
        .embedding
        .points
        .iter()
        .zip(&data.point_skill)
        .map(|(p, &s)| ScatterPoint { x: p[0], y: p[1], value: data.skill_motor_reward[s] })
        .collect();
    let chart = ScatterChart {
        title: format!(
            "{}: t-SNE of the policy's last hidden layer at (s_t, z^c) for {} random skills z^c\n{what}; colour: mean r^m",
            capitalised(&robot),
            config.skills
        ),
        x_label: "t-SNE dimension 1".into(),
        y_label: "t-SNE dimension 2".into(),
        color_label: "mean motor reward r^m per step".into(),
        points,
        radius: if data.hidden.len() > 600 { 2.2 } else { 3.5 },
        width: config.width,
        height: config.height,
    };
    let file = write_scatter(&chart, &out_dir.join(format!("fig8-{}.png", robot_slug(&robot))))?;
    Ok((file, data))
}

// ---------------------------------------------------------------------------------------------
// Fig. 9

/// How Fig. 9 is made.
#[derive(Clone, Debug, PartialEq)]
pub struct Fig9Config {
    /// Random latent skills per module (paper: 200).
    pub skills: usize,
    /// Control steps per skill (paper: 250); a fall resets the robot and the skill goes on.
    pub steps: usize,
    pub seed: u64,
    pub width: usize,
    pub height: usize,
}

impl Default for Fig9Config {
    fn default() -> Self {
        Self { skills: 200, steps: 250, seed: 0, width: 800, height: 480 }
    }
}

/// One module's share of Fig. 9.
#[derive(Clone, Debug, PartialEq)]
pub struct Fig9Group {
    pub run: PathBuf,
    /// The Table 5 set its activity parameters are (`Severe HD`, …), or `custom`.
    pub name: String,
    pub activity: ActivityParams,
    /// r^m of every step of every skill.
    pub rewards: Vec<f64>,
}

/// The Table 5 name of an activity parameter set, `custom` for any other.
pub fn table5_name(p: &ActivityParams) -> &'static str {
    match ActivityParams::TABLE5.iter().find(|(_, q)| q == p).map(|(n, _)| *n) {
        Some("severe-hd") => "Severe HD",
        Some("mild-hd") => "Mild HD",
        Some("normal") => "Normal",
        Some("mild-pd") => "Mild PD",
        Some("severe-pd") => "Severe PD",
        _ => "custom",
    }
}

/// The per-step r^m of `config.skills` random skills × `config.steps` steps of `module`.
pub fn motor_rewards(module: &mut PretrainedModule, config: &Fig9Config) -> Result<Vec<f64>, SkillError> {
    let env = basic_env_for(module, config.steps)?;
    let mut roller = Roller { env, seed: config.seed, episode: 0 };
    let mut rewards = Vec::with_capacity(config.skills.saturating_mul(config.steps).min(MAX_FIG9_SAMPLES));
    for z in latent_skills(config.skills, module.skill_dim(), config.seed) {
        rewards.extend(roller.roll_out(module, &z, config.steps, true, false)?.rewards);
    }
    Ok(rewards)
}

/// Fig. 9's data: for each pre-training run (one per activity parameter set, in the order given),
/// the r^m distribution of its module. Every run must be of the same robot.
pub fn fig9_groups(runs: &[PathBuf], config: &Fig9Config) -> Result<(String, Vec<Fig9Group>), FigureError> {
    if runs.is_empty() {
        return Err(FigureError::Spec("Fig. 9: no pre-training runs given (one per activity parameter set)".into()));
    }
    if config.skills == 0 || config.steps == 0 {
        return Err(FigureError::Spec("Fig. 9: skills and steps must be > 0".into()));
    }
    check_rollout_size("Fig. 9", config.skills, config.steps)?;
    if config.skills.saturating_mul(config.steps) > MAX_FIG9_SAMPLES {
        let why = format!("Fig. 9: skills × steps = {} × {}, at most {MAX_FIG9_SAMPLES}", config.skills, config.steps);
        return Err(FigureError::Spec(why));
    }
    // Every module is loaded and checked before any is rolled out.
    let modules = runs.iter().map(|run| load_module(run)).collect::<Result<Vec<_>, _>>()?;
    let robot = modules[0].manifest.robot.clone();
    if let Some((run, m)) = runs.iter().zip(&modules).find(|(_, m)| m.manifest.robot != robot) {
        return Err(FigureError::Run {
            path: run.clone(),
            why: format!(
                "a module of the {}, the first run's is of the {robot}: Fig. 9 compares one robot's modules",
                m.manifest.robot
            ),
        });
    }
    // One figure compares h(z)'s sets alone: every module weighs r^m by h(z) and was pre-trained
    // with the first's settings but for its activity set (and run settings: threads, checkpoints).
    let settings = |m: &PretrainedModule| {
        let compared = crate::skills::PretrainConfig {
            activity: ActivityParams::NORMAL,
            run: crate::run::RunSettings::default(),
            ..m.manifest.config.clone()
        };
        crate::run::RunIdentity::of(crate::run::RunKind::Pretrain).fixed_fields(&compared, &[])
    };
    let first = settings(&modules[0]);
    for (run, m) in runs.iter().zip(&modules) {
        let method = m.manifest.config.method;
        let why = if !method.uses_activity() {
            Some(format!("a {method} module, which does not weigh r^m by h(z): Fig. 9 compares the activity sets"))
        } else {
            first.differs_from(&settings(m).fixed).map(|(field, theirs, first)| {
                format!(
                    "pre-trained with {field} = {theirs}, the first run's {first}: Fig. 9 varies the activity set alone"
                )
            })
        };
        if let Some(why) = why {
            return Err(FigureError::Run { path: run.join("motor_primitives"), why });
        }
    }
    let mut groups = Vec::with_capacity(runs.len());
    for (run, mut module) in runs.iter().zip(modules) {
        let activity = module.manifest.config.activity;
        let rewards = motor_rewards(&mut module, config)
            .map_err(|source| FigureError::Module { path: run.join("motor_primitives"), source: Box::new(source) })?;
        groups.push(Fig9Group { run: run.clone(), name: table5_name(&activity).into(), activity, rewards });
    }
    Ok((robot, groups))
}

/// Fig. 9: `fig9-<robot>.png` in `out_dir` from one pre-training run per activity parameter set.
/// Returns the file and the data it shows.
pub fn fig9(runs: &[PathBuf], out_dir: &Path, config: &Fig9Config) -> Result<(PathBuf, Vec<Fig9Group>), FigureError> {
    let (robot, groups) = fig9_groups(runs, config)?;
    let distributions = groups
        .iter()
        .map(|g| {
            let s = summary(&g.rewards).expect("skills and steps > 0");
            let a = g.activity;
            Distribution {
                label: format!("{}\nD={} k1={} k2={}\nmedian {:.3}", g.name, a.dopamine, a.k1, a.k2, s.median),
                values: g.rewards.clone(),
            }
        })
        .collect();
    let chart = ViolinChart {
        title: format!(
            "{}: motor reward r^m of {} random skills z^c x {} steps under each skill activity parameter set (Table 5)\none CMS-PRL pre-training per set; width: density of the per-step r^m, bar: quartiles, dot: median",
            capitalised(&robot),
            config.skills,
            config.steps
        ),
        x_label: "activity parameters of the pre-training (D, k1, k2 of h(z))".into(),
        y_label: "motor reward r^m per step".into(),
        groups: distributions,
        width: config.width,
        height: config.height,
    };
    let file = write_violins(&chart, &out_dir.join(format!("fig9-{}.png", robot_slug(&robot))))?;
    Ok((file, groups))
}
