//! Your own environment, trained by our SAC: Gymnasium's Pendulum-v1 written against the public API
//! (`env::Env`), then `rl::train` and `run::evaluate`. Prints the mean evaluation return beside a
//! random policy's; Stable-Baselines3's SAC reaches about −140 on Pendulum-v1 at 20k steps.
//!
//! `cargo run --release --example custom_env [steps] [seed]` (default 20000 steps, seed 0)

use cmsprl::env::{Env, EnvError, RandomPolicy, Reset, Step, StepInfo, check_action};
use cmsprl::rl::{SacConfig, SacPolicy, TrainConfig, UpdateSchedule, progress_lines, train};
use cmsprl::run::{EvalReport, evaluate};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Pendulum-v1: swing a pole up and hold it (θ = 0 upright), torque in [−2, 2] N·m.
struct Pendulum {
    theta: f64,
    omega: f64,
    t: usize,
}

impl Pendulum {
    fn obs(&self) -> Vec<f32> {
        vec![self.theta.cos() as f32, self.theta.sin() as f32, self.omega as f32]
    }
}

impl Env for Pendulum {
    fn obs_dim(&self) -> usize {
        3
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn horizon(&self) -> usize {
        200
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (self.theta, self.omega, self.t) =
            (rng.random_range(-1.0..1.0) * std::f64::consts::PI, rng.random_range(-1.0..1.0), 0);
        Ok(Reset { obs: self.obs(), ..Reset::default() })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        check_action(action, 1)?;
        // Actions arrive in [−1, 1] (SAC's tanh); Pendulum's torque range is ±2.
        let u = 2.0 * (action[0] as f64).clamp(-1.0, 1.0);
        let angle = (self.theta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let reward = -(angle * angle + 0.1 * self.omega * self.omega + 0.001 * u * u);
        let (g, m, l, dt) = (10.0, 1.0, 1.0, 0.05);
        self.omega =
            (self.omega + (3.0 * g / (2.0 * l) * self.theta.sin() + 3.0 / (m * l * l) * u) * dt).clamp(-8.0, 8.0);
        self.theta += self.omega * dt;
        self.t += 1;
        let info = StepInfo { episode_step: self.t, ..StepInfo::default() };
        let truncated = self.t >= self.horizon();
        Ok(Step { obs: self.obs(), reward, truncated, info, ..Step::default() })
    }
}

/// Trains SAC on Pendulum for `steps` steps from `seed`; returns the trained and the random policy's
/// evaluations (10 episodes, the same seeds) and the update count.
pub fn train_pendulum(steps: u64, seed: u64) -> Result<(EvalReport, EvalReport, u64), Box<dyn std::error::Error>> {
    let mut env = Pendulum { theta: 0.0, omega: 0.0, t: 0 };
    let config = TrainConfig {
        // A plain MLP suffices here (`d2rl: true`, the paper's networks, is the default).
        sac: SacConfig { hidden_width: 64, hidden_depth: 2, d2rl: false, batch_size: 128, ..SacConfig::default() },
        total_steps: steps,
        random_steps: 1_000,
        learning_starts: 1_000,
        schedule: UpdateSchedule::EverySteps { every: 1, updates: 1 },
        run: cmsprl::run::RunSettings { eval_every: 0, seed, threads: 1, ..TrainConfig::default().run },
        ..TrainConfig::default()
    };
    // A line on stderr every 5 s: how the run goes, without a callback of our own.
    let mut progress = progress_lines(steps, std::time::Duration::from_secs(5));
    let (mut sac, summary) = train(&mut env, &config, None, false, &mut progress)?;
    let seeds = |i| 10_000 + i as u64;
    let trained = evaluate(&mut env, 10, seeds, &mut SacPolicy { sac: &mut sac, deterministic: true })?;
    let random = evaluate(&mut env, 10, seeds, &mut RandomPolicy::new(seed))?;
    Ok((trained, random, summary.updates))
}

#[allow(dead_code)] // a test includes this file for `train_pendulum`
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<u64>());
    let steps = args.next().transpose()?.unwrap_or(20_000);
    let seed = args.next().transpose()?.unwrap_or(0);
    let started = std::time::Instant::now();
    let (trained, random, updates) = train_pendulum(steps, seed)?;
    println!(
        "Pendulum-v1, {steps} steps, seed {seed}: mean return {:.1} ± {:.1} (random policy {:.1}); {updates} updates in {:.1} s",
        trained.mean_return,
        trained.std_return,
        random.mean_return,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
