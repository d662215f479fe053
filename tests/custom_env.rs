//! The user-written environment of `examples/custom_env.rs` (Pendulum-v1 against the public API)
//! trains to a return no random policy reaches: −186 to −124 over seeds 0–3 at 10k steps, where a
//! random policy scores about −1,100 to −1,200.

#[path = "../examples/custom_env.rs"]
mod custom_env;

#[test]
fn sac_swings_up_a_user_written_pendulum() {
    let (trained, random, updates) = custom_env::train_pendulum(10_000, 0).unwrap();
    assert_eq!(updates, 9_001, "one update per step after 1,000 random steps");
    assert!(random.mean_return < -900.0, "a random policy does not hold the pole up: {}", random.mean_return);
    assert!(trained.mean_return > -400.0, "SAC holds it up: {} (random {})", trained.mean_return, random.mean_return);
}
