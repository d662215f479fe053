//! Same seed, same run, bit for bit, with one thread and with two.

mod common;

use cmsprl::rl::{Sac, SacConfig, TrainConfig, UpdateSchedule, train};
use common::PointMass;

fn run(threads: usize) -> Sac {
    let config = TrainConfig {
        sac: SacConfig { hidden_width: 32, hidden_depth: 2, batch_size: 64, ..SacConfig::default() },
        total_steps: 400,
        random_steps: 100,
        learning_starts: 100,
        schedule: UpdateSchedule::PerEpisode { updates: 10 },
        replay_capacity: 1000,
        eval_every: 0,
        checkpoint_every: 0,
        seed: 9,
        threads,
        ..TrainConfig::default()
    };
    train(&mut PointMass::new(), &config, None, false, &mut |_| Ok(())).unwrap().0
}

fn bits(s: &Sac) -> Vec<u32> {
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
