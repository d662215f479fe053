//! Physics throughput per robot: single thread, random actions resampled every control step, episodes
//! of 1000 control steps on flat ground. Prints control steps/s, physics steps/s and µs per physics
//! step beside MuJoCo 4.0.1's cost on a 2-core machine like ours (dm_control-robots.txt, section 7).
//! Where Linux says how long this thread was on a CPU (`/proc/thread-self/schedstat`), it also prints
//! µs per physics step of CPU time: on a machine shared with other jobs the wall-clock figure is an
//! upper bound, the CPU figure closer to what a quiet machine gives.
//!
//! `cargo run --release --example bench_physics [seconds per robot]`

use std::sync::Arc;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use cmsprl::physics::Terrain;
use cmsprl::robot::RobotModel;
use cmsprl::task::{RobotSim, SimConfig};

/// Nanoseconds this thread has spent on a CPU, where Linux says.
fn thread_cpu_ns() -> Option<f64> {
    std::fs::read_to_string("/proc/thread-self/schedstat").ok()?.split_whitespace().next()?.parse().ok()
}

fn main() {
    let seconds: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    // MuJoCo's µs per physics step (per CPU-second, method B).
    let mujoco = [("cheetah", 7.6), ("walker", 8.7), ("quadruped", 22.0), ("humanoid", 30.0)];
    println!(
        "{:<10} {:>8} {:>10} {:>13} {:>13} {:>10} {:>8} {:>12}",
        "robot", "iters", "dt", "ctrl steps/s", "phys steps/s", "us/phys", "vs MuJoCo", "cpu us/phys"
    );
    for (robot, mujoco_us) in mujoco {
        let model = Arc::new(RobotModel::load(robot).expect("built-in robot"));
        let mut sim = RobotSim::new(model.clone(), Terrain::flat(), SimConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut action = vec![0.0f32; model.action_dim()];
        let (mut control_steps, mut episode) = (0usize, 0u64);
        let start = Instant::now();
        let cpu_start = thread_cpu_ns();
        while start.elapsed().as_secs_f64() < seconds {
            sim.reset(episode).expect("reset");
            episode += 1;
            for _ in 0..1000 {
                action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
                let outcome = sim.control_step(&action).expect("an action of the robot's length, in [-1, 1]");
                control_steps += 1;
                if outcome.blowup {
                    break;
                }
            }
        }
        let secs = start.elapsed().as_secs_f64();
        let physics_steps = control_steps * model.frame_skip();
        let us = secs * 1e6 / physics_steps as f64;
        let cpu_us = match (cpu_start, thread_cpu_ns()) {
            (Some(a), Some(b)) => format!("{:.1}", (b - a) * 1e-3 / physics_steps as f64),
            _ => "-".to_string(),
        };
        println!(
            "{robot:<10} {:>8} {:>10} {:>13.0} {:>13.0} {:>10.1} {:>7.1}x {cpu_us:>12}",
            model.data.physics.solver_iterations,
            model.data.physics.dt,
            control_steps as f64 / secs,
            physics_steps as f64 / secs,
            us,
            us / mujoco_us
        );
    }
}
