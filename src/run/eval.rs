//! Evaluation: run a policy for N episodes and report the mean ± std of the return and of the task
//! score.

use serde::{Deserialize, Serialize};

use crate::env::{Env, EnvError, Policy};

/// Returns of `episodes` evaluation episodes and their summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub returns: Vec<f64>,
    /// Mean forward velocity of each episode (m/s, from `StepInfo`).
    pub forward_velocities: Vec<f64>,
    /// Control steps of each episode (`StepInfo::episode_step` at its end), also for an environment
    /// whose step spans several control steps (the high-level controller's `SkillEnv`).
    pub lengths: Vec<usize>,
    pub mean_return: f64,
    /// Population standard deviation (numpy's default) of the returns.
    pub std_return: f64,
    pub mean_forward_velocity: f64,
    /// Task score of each episode (`StepInfo::score` at its end: the count of +1 events).
    #[serde(default)]
    pub scores: Vec<f64>,
    #[serde(default)]
    pub mean_score: f64,
    /// Population standard deviation of the scores.
    #[serde(default)]
    pub std_score: f64,
}

pub(crate) fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
    (mean, var.sqrt())
}

/// Runs `episodes` episodes of `policy` (reset at each episode's start), episode `i` reset with
/// `seeds(i)`. Episodes end on termination, truncation or the environment's horizon. Lengths and mean
/// velocities are over control steps: a step that spans several (per `StepInfo::episode_step`) weighs
/// its velocity by their number.
pub fn evaluate<E: Env + ?Sized, P: Policy + ?Sized>(
    env: &mut E,
    episodes: usize,
    seeds: impl Fn(usize) -> u64,
    policy: &mut P,
) -> Result<EvalReport, EnvError> {
    let mut report = EvalReport::default();
    let mut action = vec![0.0f32; env.action_dim()];
    for i in 0..episodes {
        let mut obs = env.reset(seeds(i))?.obs;
        policy.reset();
        let (mut ret, mut vel, mut steps, mut control_steps) = (0.0, 0.0, 0usize, 0usize);
        let score = loop {
            policy.act(&obs, &mut action)?;
            let step = env.step(&action)?;
            // An environment that does not count its control steps counts as one per step.
            let spanned = step.info.episode_step.saturating_sub(control_steps).max(1);
            control_steps += spanned;
            ret += step.reward;
            vel += step.info.forward_velocity() * spanned as f64;
            steps += 1;
            obs = step.obs;
            if step.terminated || step.truncated || steps >= env.horizon() {
                break step.info.score as f64;
            }
        };
        report.returns.push(ret);
        report.forward_velocities.push(vel / control_steps as f64);
        report.lengths.push(control_steps);
        report.scores.push(score);
    }
    (report.mean_score, report.std_score) = mean_std(&report.scores);
    (report.mean_return, report.std_return) = mean_std(&report.returns);
    report.mean_forward_velocity = mean_std(&report.forward_velocities).0;
    Ok(report)
}

#[cfg(test)]
mod tests {
    #[test]
    fn mean_std_is_the_population_formula() {
        let (m, s) = super::mean_std(&[1.0, 3.0]);
        assert_eq!((m, s), (2.0, 1.0));
    }
}
