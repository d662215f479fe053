//! The skill report: roll out a motor primitive module for random latent skills z^c and for each
//! discrete skill z, and measure what each does: the motor reward r^m (the activity), the forward
//! speed, and whether the discriminator recognises it. This is what shows that skills differ and
//! that activity follows h(z) (paper Figs. 8–9; the benchmark figures).
//!
//! - Latent rows: z^c uniform in (−1, 1)^{d_z}, held for the whole episode.
//! - Discrete rows: z^c = tanh(μ_z + σ ε) drawn every step from the encoder, as in training
//!   (discriminator-based methods only; APS has no discrete skills).
//!
//! Actions are the policy's deterministic mean unless the config says otherwise.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::SkillError;
use super::artifact::PretrainedModule;
use super::features::FeatureFn;
use super::stats::spearman;
use crate::env::Env;
use crate::nn::Matrix;
use crate::rl::train::eval_seed;
use crate::robot::RobotModel;
use crate::task::{BasicEnv, BasicEnvConfig, MotorReward, RobotEnv};

#[derive(Clone, Debug, PartialEq)]
pub struct SkillReportConfig {
    /// Random latent skills z^c to roll out (paper: 200).
    pub latent_skills: usize,
    /// Episodes per discrete skill z.
    pub discrete_episodes: usize,
    /// Control steps per episode (`None`: the module's pre-training horizon T).
    pub steps: Option<usize>,
    /// Seed of the latent skills, the per-step noise and the episodes' resets.
    pub seed: u64,
    /// Deterministic (mean) actions.
    pub deterministic: bool,
}

impl Default for SkillReportConfig {
    fn default() -> Self {
        Self { latent_skills: 200, discrete_episodes: 5, steps: None, seed: 0, deterministic: true }
    }
}

/// One rolled-out skill (a latent z^c, or a discrete z over its episodes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkillRow {
    /// `latent` or `discrete`.
    pub kind: &'static str,
    pub index: usize,
    /// The discrete skill (−1 for latent rows).
    pub skill: i64,
    /// h(z) under the module's activity parameters (NaN for latent rows).
    pub activity: f64,
    /// Control steps rolled out in total.
    pub steps: usize,
    /// Mean Σ r^m per episode.
    pub motor_return: f64,
    /// Mean r^m per step.
    pub mean_motor_reward: f64,
    /// Mean forward speed, m/s.
    pub forward_speed: f64,
    /// Discrete rows: fraction of steps whose most likely skill under q_φ(· | φ(s′)) is z. Latent
    /// rows: the share of the most frequent prediction (how consistently it reads as one skill).
    pub discriminator_accuracy: f64,
    /// The most frequent prediction (−1 without a discriminator).
    pub predicted_skill: i64,
    /// The latent skill (latent rows; empty for discrete rows).
    pub latent: Vec<f32>,
}

/// All rows and the two figures.
#[derive(Clone, Debug, PartialEq)]
pub struct SkillReport {
    pub rows: Vec<SkillRow>,
    /// Mean discriminator accuracy over the discrete skills (chance: 1/C).
    pub discrete_accuracy: Option<f64>,
    /// Spearman ρ between h(z) and the mean r^m of each discrete skill.
    pub activity_spearman: Option<f64>,
}

impl SkillReport {
    pub const CSV_HEADER: &'static str = "kind,index,skill,activity,steps,motor_return,mean_motor_reward,forward_speed,discriminator_accuracy,predicted_skill,latent";

    pub fn write_csv(&self, path: &Path) -> Result<(), SkillError> {
        let file = fs::File::create(path).map_err(SkillError::io(path))?;
        let mut w = BufWriter::new(file);
        let mut write = || -> std::io::Result<()> {
            writeln!(w, "{}", Self::CSV_HEADER)?;
            for r in &self.rows {
                let latent: Vec<String> = r.latent.iter().map(|v| format!("{v:.4}")).collect();
                let activity = if r.activity.is_nan() { String::new() } else { r.activity.to_string() };
                writeln!(
                    w,
                    "{},{},{},{},{},{},{},{},{},{},{}",
                    r.kind,
                    r.index,
                    r.skill,
                    activity,
                    r.steps,
                    r.motor_return,
                    r.mean_motor_reward,
                    r.forward_speed,
                    r.discriminator_accuracy,
                    r.predicted_skill,
                    latent.join(";")
                )?;
            }
            w.flush()
        };
        write().map_err(SkillError::io(path))
    }
}

/// What the rollouts of one skill gave.
#[derive(Default)]
struct Rollouts {
    episodes: usize,
    steps: usize,
    motor: f64,
    speed: f64,
    /// How often each skill was predicted.
    predicted: Vec<usize>,
}

struct Runner<'a> {
    env: BasicEnv,
    features: FeatureFn,
    module: &'a mut PretrainedModule,
    rng: ChaCha8Rng,
    deterministic: bool,
    next_episode: usize,
    seed: u64,
}

impl Runner<'_> {
    /// One episode with skill `z` (discrete: a fresh draw each step) or the fixed latent `latent`.
    fn episode(&mut self, z: Option<usize>, latent: &[f32], out: &mut Rollouts) -> Result<(), SkillError> {
        let mut obs = self.env.reset(eval_seed(self.seed, self.next_episode))?.obs;
        self.next_episode += 1;
        let mut skill = latent.to_vec();
        let mut action = vec![0.0f32; self.env.action_dim()];
        let mut phi = Vec::new();
        let mut phis = Vec::new();
        let mut len = 0;
        loop {
            if let (Some(z), Some(enc)) = (z, self.module.encoder.as_ref()) {
                enc.sample(z, &mut self.rng, &mut skill);
            }
            self.module.act(&obs, &skill, self.deterministic, &mut self.rng, &mut action)?;
            let step = self.env.step(&action)?;
            self.features.compute(self.env.sim().world(), &step.obs, &mut phi);
            phis.extend_from_slice(&phi);
            out.motor += step.reward;
            out.speed += step.info.forward_velocity();
            len += 1;
            obs = step.obs;
            if step.terminated || step.truncated || len >= self.env.horizon() {
                break;
            }
        }
        if let Some(d) = self.module.discriminator.as_mut() {
            let m = Matrix::from_col_major(len, phi.len(), transpose(&phis, len, phi.len()));
            out.predicted.resize(d.num_skills(), 0);
            for p in d.predict(&m) {
                out.predicted[p] += 1;
            }
        }
        out.episodes += 1;
        out.steps += len;
        Ok(())
    }
}

/// Row-major `rows × cols` to column-major.
fn transpose(data: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut out = vec![0.0; data.len()];
    for r in 0..rows {
        for c in 0..cols {
            out[c * rows + r] = data[r * cols + c];
        }
    }
    out
}

fn row(
    kind: &'static str,
    index: usize,
    skill: Option<usize>,
    activity: f64,
    r: &Rollouts,
    latent: Vec<f32>,
) -> SkillRow {
    let mode = r.predicted.iter().enumerate().max_by_key(|(i, n)| (**n, std::cmp::Reverse(*i))).map(|(i, _)| i);
    let total: usize = r.predicted.iter().sum();
    let accuracy = match (skill, mode) {
        _ if total == 0 => 0.0,
        (Some(z), _) => r.predicted.get(z).copied().unwrap_or(0) as f64 / total as f64,
        (None, Some(m)) => r.predicted[m] as f64 / total as f64,
        (None, None) => 0.0,
    };
    SkillRow {
        kind,
        index,
        skill: skill.map_or(-1, |z| z as i64),
        activity,
        steps: r.steps,
        motor_return: r.motor / r.episodes.max(1) as f64,
        mean_motor_reward: r.motor / r.steps.max(1) as f64,
        forward_speed: r.speed / r.steps.max(1) as f64,
        discriminator_accuracy: accuracy,
        predicted_skill: if total == 0 { -1 } else { mode.map_or(-1, |m| m as i64) },
        latent,
    }
}

/// The basic environment `module` was pre-trained in (its robot, its r^m weights), with episodes of
/// at most `horizon` control steps. Refuses a module whose dimensions are not its robot's.
pub fn basic_env_for(module: &PretrainedModule, horizon: usize) -> Result<BasicEnv, SkillError> {
    let model = Arc::new(RobotModel::load(&module.manifest.robot)?);
    if model.obs_dim() != module.obs_dim() || model.action_dim() != module.action_dim() {
        return Err(SkillError::Mismatch {
            what: "robot (observation/action dims)",
            expected: format!("{}/{}", module.obs_dim(), module.action_dim()),
            found: format!("{}/{}", model.obs_dim(), model.action_dim()),
        });
    }
    if horizon == 0 {
        return Err(SkillError::BadConfig { field: "steps", value: "0".into(), why: "must be > 0" });
    }
    let c = &module.manifest.config;
    let reward = MotorReward { w_v: c.w_v, w_c: c.w_c, w_f: c.w_f };
    Ok(BasicEnv::new(model, BasicEnvConfig { horizon, reward, ..BasicEnvConfig::default() })?)
}

/// Rolls out `module` in the basic environment of its robot (see the module comment).
pub fn skill_report(module: &mut PretrainedModule, config: &SkillReportConfig) -> Result<SkillReport, SkillError> {
    if config.latent_skills == 0 && config.discrete_episodes == 0 {
        let why = "a report of no skills: give latent_skills or discrete_episodes > 0";
        return Err(SkillError::BadConfig { field: "latent_skills/discrete_episodes", value: "0/0".into(), why });
    }
    if config.latent_skills > 1_000_000 || config.discrete_episodes > 1_000_000 {
        let value = format!("{}/{}", config.latent_skills, config.discrete_episodes);
        return Err(SkillError::BadConfig { field: "latent_skills/discrete_episodes", value, why: "at most 10⁶" });
    }
    let c = module.manifest.config.clone();
    let steps = config.steps.unwrap_or(c.horizon);
    let env = basic_env_for(module, steps)?;
    let features = FeatureFn::for_robot(env.sim().model())?;
    let dz = module.skill_dim();
    let mut runner = Runner {
        env,
        features,
        module,
        rng: ChaCha8Rng::seed_from_u64(config.seed),
        deterministic: config.deterministic,
        next_episode: 0,
        seed: config.seed,
    };
    let mut rows = Vec::new();
    for i in 0..config.latent_skills {
        let latent: Vec<f32> = (0..dz).map(|_| runner.rng.random::<f32>() * 2.0 - 1.0).collect();
        let mut r = Rollouts::default();
        runner.episode(None, &latent, &mut r)?;
        rows.push(row("latent", i, None, f64::NAN, &r, latent));
    }
    let (mut activity, mut motor, mut accuracy) = (Vec::new(), Vec::new(), Vec::new());
    if runner.module.encoder.is_some() {
        for z in 0..c.num_skills {
            let mut r = Rollouts::default();
            for _ in 0..config.discrete_episodes {
                runner.episode(Some(z), &vec![0.0; dz], &mut r)?;
            }
            let h = c.activity.h(z, c.num_skills);
            let sr = row("discrete", z, Some(z), h, &r, Vec::new());
            activity.push(h);
            motor.push(sr.mean_motor_reward);
            accuracy.push(sr.discriminator_accuracy);
            rows.push(sr);
        }
    }
    let discrete_accuracy = (!accuracy.is_empty()).then(|| accuracy.iter().sum::<f64>() / accuracy.len() as f64);
    Ok(SkillReport { rows, discrete_accuracy, activity_spearman: spearman(&activity, &motor) })
}

/// The report of the run in `run_dir` (its `motor_primitives/`), also written to `run_dir/skills.csv`.
pub fn skill_report_for_run(run_dir: &Path, config: &SkillReportConfig) -> Result<SkillReport, SkillError> {
    let mut module = PretrainedModule::load(&run_dir.join("motor_primitives"))?;
    let report = skill_report(&mut module, config)?;
    report.write_csv(&run_dir.join("skills.csv"))?;
    Ok(report)
}
