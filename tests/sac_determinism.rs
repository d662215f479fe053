//! Same seed, same run, bit for bit, with one thread and with two.

mod common;

use cmsprl::nn::{Network, Precision, TwoTower};
use cmsprl::rl::{Sac, SacConfig, TaskTowers, TrainConfig, UpdateSchedule, train, train_with};
use common::PointMass;

fn config(threads: usize) -> TrainConfig {
    TrainConfig {
        // The f32 path on every CPU; the bf16 test below sets its own.
        sac: SacConfig {
            hidden_width: 32,
            hidden_depth: 2,
            batch_size: 64,
            precision: Precision::F32,
            ..SacConfig::default()
        },
        total_steps: 400,
        random_steps: 100,
        learning_starts: 100,
        schedule: UpdateSchedule::PerEpisode { updates: 10 },
        replay_capacity: 1000,
        run: cmsprl::run::RunSettings {
            eval_every: 0,
            checkpoint_every: 0,
            seed: 9,
            threads,
            ..TrainConfig::default().run
        },
        ..TrainConfig::default()
    }
}

fn run(threads: usize) -> Sac {
    train(&mut PointMass::new(), &config(threads), None, false, &mut |_| Ok(())).unwrap().0
}

/// The task baseline's networks: the point mass's velocity plays the task feature.
fn run_two_tower(threads: usize) -> Sac<TwoTower> {
    let towers = TaskTowers { task_features: 1, side_width: 8, side_depth: 2, head_depth: 1 };
    let config = TrainConfig { towers: Some(towers), ..config(threads) };
    train_with(&mut PointMass::new(), &config, None, false, &mut |_| Ok(())).unwrap().0
}

fn bits<N: Network>(s: &Sac<N>) -> Vec<u32> {
    s.actor_params().iter().chain(s.critic_params(0)).chain(s.critic_params(1)).map(|x| x.to_bits()).collect()
}

#[test]
fn same_seed_gives_the_same_bits() {
    let one = bits(&run(1));
    assert_eq!(one, bits(&run(1)));
    let two = bits(&run(2));
    assert_eq!(two, bits(&run(2)));
    assert_eq!(one, two, "the two-thread update computes the same numbers as the one-thread update");
}

#[test]
fn two_tower_networks_give_the_same_bits_on_one_thread_and_two() {
    let one = bits(&run_two_tower(1));
    assert_eq!(one, bits(&run_two_tower(2)));
}

#[test]
fn the_bf16_tile_path_is_deterministic_and_is_the_path_taken() {
    let bf16 = |threads| {
        let mut c = config(threads);
        c.sac.precision = Precision::Bf16;
        c
    };
    if !cmsprl::nn::tile::available() {
        // A CPU with neither tiles nor AVX-512 BF16 refuses the setting by name instead of computing
        // in f32 under its name.
        let Err(err) = train(&mut PointMass::new(), &bf16(1), None, false, &mut |_| Ok(())) else {
            panic!("bf16 without a bf16 unit must be refused")
        };
        assert!(err.to_string().contains("precision"), "{err}");
        return;
    }
    let run = |threads| train(&mut PointMass::new(), &bf16(threads), None, false, &mut |_| Ok(())).unwrap().0;
    let one = bits(&run(1));
    assert_eq!(one, bits(&run(1)));
    assert_eq!(one, bits(&run(2)), "one thread and two give the same bits in bf16 too");
    assert_ne!(one, bits(&self::run(1)), "bf16 products are not f32's: the bf16 path ran");
    assert!(run(1).actor_params().iter().all(|p| p.is_finite()));
}
