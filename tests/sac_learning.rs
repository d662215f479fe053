//! SAC learns: the point mass (tests/common) is brought to rest at the origin.
//!
//! Doing nothing scores about −20 and a random policy worse; the trained deterministic policy must
//! beat `THRESHOLD` (the correct update reaches about −2.8). Broken updates, tried by hand: a critic
//! target without bootstrap (G = r) ends at −6.7, one bootstrapping from s instead of s′ at −7.3, a
//! sign-flipped tanh correction at −218. Dropping the tanh correction altogether still learns this
//! task under automatic α (−3.0); `nn_gradients` catches that one through the log-density check.

mod common;

use cmsprl::rl::{SacConfig, TrainConfig, UpdateSchedule, train};
use common::PointMass;

const THRESHOLD: f64 = -5.0;

pub fn learning_config(seed: u64) -> TrainConfig {
    TrainConfig {
        sac: SacConfig {
            hidden_width: 64,
            hidden_depth: 2,
            batch_size: 128,
            critic_lr: 1e-3,
            actor_lr: 1e-3,
            alpha_lr: 1e-3,
            ..SacConfig::default()
        },
        total_steps: 8_000,
        random_steps: 1_000,
        learning_starts: 500,
        schedule: UpdateSchedule::EverySteps { every: 1, updates: 1 },
        replay_capacity: 100_000,
        towers: None,
        episode_steps: None,
        run: cmsprl::run::RunSettings {
            eval_every: 2_000,
            eval_episodes: 20,
            checkpoint_every: 0,
            checkpoint_replay: false,
            seed,
            threads: 1,
            blowups: Default::default(),
            ..Default::default()
        },
    }
}

#[test]
fn sac_brings_the_point_mass_to_rest() {
    let mut env = PointMass::new();
    let mut curve = Vec::new();
    let (_, summary) = train(&mut env, &learning_config(1), None, false, &mut |row| {
        if let Some(r) = row.eval_mean_return {
            curve.push((row.step, r, row.alpha));
        }
        Ok(())
    })
    .unwrap();
    println!("eval curve (step, mean return, alpha): {curve:?}");
    let eval = summary.last_eval.unwrap();
    println!("final: {:.2} ± {:.2}", eval.mean_return, eval.std_return);
    assert!(eval.mean_return > THRESHOLD, "final return {:.2} ≤ {THRESHOLD}", eval.mean_return);
}
