//! The floor every method must beat: a uniform-random policy's score (count of +1s) and undiscounted
//! return on every robot × task cell, mean ± std over N episodes (seeds 0..N−1), plus task dims.
//!
//! `cargo run --release --example random_scores [episodes]` (default 100); prints a Markdown table.

use std::sync::Arc;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use cmsprl::env::Env;
use cmsprl::robot::RobotModel;
use cmsprl::task::{BUILTIN_TASKS, TaskEnv, TaskSpec};

fn mean_std(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
}

fn main() {
    let episodes: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    println!("| robot | task | s dim | s^e dim | score (mean ± std) | return (mean ± std) | mean length | wall s |");
    println!("|---|---|---|---|---|---|---|---|");
    for robot in ["cheetah", "walker", "quadruped", "humanoid"] {
        let model = Arc::new(RobotModel::load(robot).expect("robot"));
        for task in BUILTIN_TASKS {
            if !TaskSpec::robots_of(task).expect("task").iter().any(|r| r == robot) {
                continue;
            }
            let t0 = Instant::now();
            let mut env = TaskEnv::new(model.clone(), task).expect("task env");
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let mut action = vec![0.0f32; env.action_dim()];
            let (mut scores, mut returns, mut lengths) = (vec![], vec![], vec![]);
            for seed in 0..episodes {
                env.reset(seed).expect("reset");
                loop {
                    action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
                    let s = env.step(&action).expect("step");
                    if s.terminated || s.truncated {
                        scores.push(s.info.score as f64);
                        returns.push(s.info.episode_return);
                        lengths.push(s.info.episode_step as f64);
                        break;
                    }
                }
            }
            let ((sm, ss), (rm, rs), (lm, _)) = (mean_std(&scores), mean_std(&returns), mean_std(&lengths));
            println!(
                "| {robot} | {task} | {} | {} | {sm:.2} ± {ss:.2} | {rm:.2} ± {rs:.2} | {lm:.0} | {:.0} |",
                env.obs_dim(),
                env.task_features_dim(),
                t0.elapsed().as_secs_f64()
            );
        }
    }
}
