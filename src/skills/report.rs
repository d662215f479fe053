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
    /// A latent skill "moves" when its mean forward speed is above this, m/s (the summary's
    /// `moving` fractions; docs/budget.md).
    pub moving_speed: f64,
}

impl Default for SkillReportConfig {
    fn default() -> Self {
        Self { latent_skills: 200, discrete_episodes: 5, steps: None, seed: 0, deterministic: true, moving_speed: 0.5 }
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
    /// What the latent skills do, in a few numbers.
    pub summary: SkillSummary,
}

/// The latent skills of a report in a few numbers: how many stay up for the whole episode, how many
/// move forward, how many do both (what a controller needs of them; docs/budget.md), and the two
/// discriminator measures. Written as `skills.json` beside `skills.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct SkillSummary {
    /// Latent skills rolled out.
    pub latent_skills: usize,
    /// Control steps of a whole episode (the report's horizon).
    pub horizon: usize,
    /// The speed above which a skill counts as moving, m/s.
    pub moving_speed: f64,
    /// Fraction of latent skills whose episode ran the whole horizon (no fall).
    pub standing: f64,
    /// Fraction whose mean forward speed is above `moving_speed`.
    pub moving: f64,
    /// Fraction that do both.
    pub standing_and_moving: f64,
    /// Median over latent skills of the mean forward speed, m/s.
    pub median_speed: f64,
    /// Median episode length of the latent skills, control steps.
    pub median_steps: f64,
    /// Mean discriminator accuracy over the discrete skills (absent for APS).
    pub discrete_accuracy: Option<f64>,
    /// Spearman ρ between h(z) and mean r^m per discrete skill (absent for APS).
    pub activity_spearman: Option<f64>,
}

impl SkillSummary {
    /// The summary of `rows` (only the latent ones count) for episodes of `horizon` steps.
    pub fn of(
        rows: &[SkillRow],
        horizon: usize,
        moving_speed: f64,
        discrete_accuracy: Option<f64>,
        activity_spearman: Option<f64>,
    ) -> Self {
        let latent: Vec<&SkillRow> = rows.iter().filter(|r| r.kind == "latent").collect();
        let n = latent.len().max(1) as f64;
        let share = |keep: &dyn Fn(&SkillRow) -> bool| latent.iter().filter(|r| keep(r)).count() as f64 / n;
        let stands = |r: &SkillRow| r.steps >= horizon;
        let moves = |r: &SkillRow| r.forward_speed > moving_speed;
        Self {
            latent_skills: latent.len(),
            horizon,
            moving_speed,
            standing: share(&stands),
            moving: share(&moves),
            standing_and_moving: share(&|r| stands(r) && moves(r)),
            median_speed: median(latent.iter().map(|r| r.forward_speed).collect()),
            median_steps: median(latent.iter().map(|r| r.steps as f64).collect()),
            discrete_accuracy,
            activity_spearman,
        }
    }
}

/// The median of `values` (the mean of the middle two for an even count; 0 for none).
fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let mid = values.len() / 2;
    if values.len() % 2 == 1 { values[mid] } else { (values[mid - 1] + values[mid]) / 2.0 }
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
    if !config.moving_speed.is_finite() {
        let value = config.moving_speed.to_string();
        return Err(SkillError::BadConfig { field: "moving_speed", value, why: "must be a finite speed in m/s" });
    }
    let c = module.manifest.config.clone();
    let steps = config.steps.unwrap_or(c.horizon);
    let env = basic_env_for(module, steps)?;
    let features = FeatureFn::for_robot(env.sim().model())?;
    // A module pre-trained in an outside environment of a built-in robot's name has its own φ.
    let manifest = &module.manifest;
    if features.kind() != manifest.feature || features.dim() != manifest.feature_dim {
        return Err(SkillError::Mismatch {
            what: "φ (feature kind/length)",
            expected: format!("{:?}/{}", manifest.feature, manifest.feature_dim),
            found: format!("{:?}/{}", features.kind(), features.dim()),
        });
    }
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
    let activity_spearman = spearman(&activity, &motor);
    let summary = SkillSummary::of(&rows, steps, config.moving_speed, discrete_accuracy, activity_spearman);
    Ok(SkillReport { rows, discrete_accuracy, activity_spearman, summary })
}

/// The report of the run in `run_dir` (its `motor_primitives/`), also written to `run_dir/skills.csv`
/// (every row) and `run_dir/skills.json` (the summary).
pub fn skill_report_for_run(run_dir: &Path, config: &SkillReportConfig) -> Result<SkillReport, SkillError> {
    let mut module = PretrainedModule::load(&run_dir.join("motor_primitives"))?;
    let report = skill_report(&mut module, config)?;
    report.write_csv(&run_dir.join("skills.csv"))?;
    let json = run_dir.join("skills.json");
    let text = serde_json::to_string_pretty(&report.summary).expect("a summary of numbers serialises");
    crate::run::write_atomic(&json, |w| w.write_all(text.as_bytes()))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn latent(steps: usize, speed: f64) -> SkillRow {
        SkillRow {
            kind: "latent",
            index: 0,
            skill: -1,
            activity: f64::NAN,
            steps,
            motor_return: 0.0,
            mean_motor_reward: 0.0,
            forward_speed: speed,
            discriminator_accuracy: 0.0,
            predicted_skill: -1,
            latent: vec![],
        }
    }

    #[test]
    fn the_summary_counts_latent_skills_that_stand_move_or_both() {
        let mut discrete = latent(100, 9.0);
        discrete.kind = "discrete";
        // Standing and fast, standing and slow, fallen and fast, fallen and slow; the discrete row
        // (fast and standing) must not count.
        let rows = vec![latent(100, 0.8), latent(100, 0.2), latent(40, 1.5), latent(10, -0.3), discrete];
        let s = SkillSummary::of(&rows, 100, 0.5, Some(0.7), None);
        assert_eq!(s.latent_skills, 4);
        assert_eq!(s.standing, 0.5);
        assert_eq!(s.moving, 0.5);
        assert_eq!(s.standing_and_moving, 0.25);
        // Speeds −0.3, 0.2, 0.8, 1.5: median (0.2 + 0.8) / 2; lengths 10, 40, 100, 100: 70.
        assert!((s.median_speed - 0.5).abs() < 1e-12);
        assert_eq!(s.median_steps, 70.0);
        assert_eq!(s.discrete_accuracy, Some(0.7));
        // A skill exactly at the threshold does not move.
        assert_eq!(SkillSummary::of(&[latent(100, 0.5)], 100, 0.5, None, None).moving, 0.0);
    }
}
