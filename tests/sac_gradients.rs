//! SAC's critic, actor and α losses: their gradients against central finite differences, and the
//! critic target against a computation from the public pieces.

mod common;

use cmsprl::nn::{GaussianCache, Matrix, MlpCache, Precision, TanhGaussian};
use cmsprl::rl::{Batch, Sac, SacConfig};
use common::{check_gradient, random_matrix, random_vec, rng};
use faer::Par;

const EPS: f32 = 1e-3;
const RTOL: f64 = 2e-2;
const ATOL: f64 = 2e-3;
const OBS: usize = 3;
const ACT: usize = 2;
const B: usize = 6;

fn small_agent() -> (Sac, Batch, Vec<f32>) {
    // Finite differences resolve f32 products; bf16's rounding would swamp them.
    let config = SacConfig {
        hidden_width: 8,
        hidden_depth: 2,
        batch_size: B,
        init_alpha: 0.3,
        precision: Precision::F32,
        ..SacConfig::default()
    };
    let mut sac = Sac::new(OBS, ACT, config, 11).unwrap();
    let mut r = rng(12);
    let batch = Batch {
        obs: random_matrix(&mut r, B, OBS, 1.0),
        action: random_matrix(&mut r, B, ACT, 0.9),
        reward: random_vec(&mut r, B, 1.0),
        next_obs: random_matrix(&mut r, B, OBS, 1.0),
        terminated: vec![0.0, 1.0, 0.0, 0.0, 1.0, 0.0],
        extra: Matrix::zeros(B, 0),
        indices: (0..B).collect(),
    };
    // Make the targets differ from the critics so the critic loss has a real gradient.
    for i in 0..2 {
        sac.critic_params_mut(i).iter_mut().for_each(|p| *p *= 1.3);
    }
    sac.set_batch(&batch).unwrap();
    let eps = random_vec(&mut r, B * ACT, 1.0);
    sac.set_noise(&eps);
    (sac, batch, eps)
}

#[test]
fn critic_target_is_the_soft_bellman_backup() {
    let (mut sac, batch, eps) = small_agent();
    sac.compute_critic_target();
    // By hand from the public pieces: a′ = tanh(μ + σε) at s′, G = r + γ(1 − d)(min Q̄ − α log π).
    let mut cache = MlpCache::default();
    let head = sac.actor_net().forward(sac.actor_params(), &[&batch.next_obs], &mut cache, Par::Seq).clone();
    let mut g = GaussianCache::default();
    TanhGaussian::new(ACT).sample(head.view(), &eps, &mut g);
    let q: Vec<Vec<f32>> = (0..2)
        .map(|i| {
            let mut c = MlpCache::default();
            sac.critic_net()
                .forward(sac.critic_target_params(i), &[&batch.next_obs, g.action()], &mut c, Par::Seq)
                .data()
                .to_vec()
        })
        .collect();
    for k in 0..B {
        let v = q[0][k].min(q[1][k]) as f64 - sac.alpha() * g.log_prob()[k] as f64;
        let want = batch.reward[k] as f64 + 0.99 * (1.0 - batch.terminated[k] as f64) * v;
        assert!((sac.critic_targets()[k] as f64 - want).abs() < 1e-5, "sample {k}");
    }
    assert_eq!(sac.critic_targets()[1], batch.reward[1], "a terminal transition does not bootstrap");
}

#[test]
fn critic_loss_gradient_matches_finite_differences() {
    let (mut sac, _, _) = small_agent();
    sac.compute_critic_target();
    sac.critic_loss_and_grad();
    for i in 0..2 {
        let grad = sac.critic_grad(i).to_vec();
        let mut p = sac.critic_params(i).to_vec();
        check_gradient(&format!("critic {i}"), &mut p, &grad, EPS, RTOL, ATOL, |q| {
            sac.critic_params_mut(i).copy_from_slice(q);
            sac.critic_loss_and_grad().0
        });
    }
}

#[test]
fn actor_loss_gradient_matches_finite_differences() {
    let (mut sac, _, _) = small_agent();
    sac.actor_loss_and_grad();
    let grad = sac.actor_grad().to_vec();
    let mut p = sac.actor_params().to_vec();
    check_gradient("actor", &mut p, &grad, EPS, RTOL, ATOL, |q| {
        sac.actor_params_mut().copy_from_slice(q);
        sac.actor_loss_and_grad().0
    });
}

#[test]
fn alpha_loss_gradient_matches_finite_differences() {
    let (mut sac, _, _) = small_agent();
    let (_, mean_log_prob) = sac.actor_loss_and_grad();
    let (_, grad) = sac.alpha_loss_and_grad(mean_log_prob);
    let mut la = vec![sac.log_alpha()];
    check_gradient("log alpha", &mut la, &[grad as f32], EPS, RTOL, ATOL, |v| {
        sac.set_log_alpha(v[0]);
        sac.alpha_loss_and_grad(mean_log_prob).0
    });
    // The sign drives α the right way: entropy below target (log π high) → α grows.
    let (_, g_low_entropy) = sac.alpha_loss_and_grad(10.0);
    assert!(g_low_entropy < 0.0, "a negative gradient on log α raises α under gradient descent");
}

#[test]
fn bad_hyperparameters_are_errors() {
    let bad = [
        SacConfig { critic_lr: -1e-3, ..SacConfig::default() },
        SacConfig { batch_size: 0, ..SacConfig::default() },
        SacConfig { gamma: 1.5, ..SacConfig::default() },
        SacConfig { tau: 0.0, ..SacConfig::default() },
        SacConfig { hidden_width: 0, ..SacConfig::default() },
        SacConfig { init_alpha: 0.0, ..SacConfig::default() },
    ];
    for cfg in bad {
        assert!(Sac::new(3, 2, cfg.clone(), 0).is_err(), "{cfg:?}");
    }
    let mut sac = Sac::new(3, 2, SacConfig { hidden_width: 8, hidden_depth: 1, ..SacConfig::default() }, 0).unwrap();
    assert!(sac.act(&[0.0; 4], true, &mut [0.0; 2]).is_err());
}
