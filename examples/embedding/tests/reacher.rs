//! What an outside crate gets from cmsprl alone: a robot from URDF text whose fingertip is where
//! the links put it, an environment of its own that cmsprl's SAC trains to beat a random policy, and
//! the same run twice from one seed.

use cmsprl::prelude::Env;
use cmsprl_embedding::{Reacher, train_reacher};

#[test]
fn the_fingertip_starts_where_the_links_put_it() {
    let mut env = Reacher::new().unwrap();
    let reset = env.reset(3).unwrap();
    // Both joints at 0: the two 0.1 m links lie along x, the tip at (0.2, 0); the target is the
    // last two observations.
    let (tx, ty) = (reset.obs[6] as f64, reset.obs[7] as f64);
    let hand = ((0.2 - tx).powi(2) + ty.powi(2)).sqrt();
    assert!((env.distance() - hand).abs() < 1e-6, "{} against {hand}", env.distance());
    assert_eq!(&reset.obs[..4], &[1.0, 0.0, 1.0, 0.0], "cos and sin of both joints at 0");
}

#[test]
fn sac_learns_to_reach_and_a_seed_gives_one_run() {
    let (trained, random) = train_reacher(20_000, 0).unwrap();
    // The random policy's fingertip stays about 0.21 m from the target on average (a return of
    // −10.5 over 50 steps); after 20,000 steps the trained one reaches it, averaging about 0.12 m
    // over the episode, approach included.
    assert!(trained.mean_return > 0.75 * random.mean_return, "trained {} random {}", trained.mean_return, random.mean_return);
    let (short, _) = train_reacher(2_000, 7).unwrap();
    let (again, _) = train_reacher(2_000, 7).unwrap();
    assert_eq!(short.returns.len(), 10);
    assert!(short.returns.iter().zip(&again.returns).all(|(a, b)| a.to_bits() == b.to_bits()), "the same seed, the same run");
}
