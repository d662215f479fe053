//! The task-training networks and losses: `nn::TwoTower`'s backward pass, and the step-conditioned
//! learner's critic and actor gradients, against central finite differences.

mod common;

use cmsprl::hrl::target::sample_extra;
use cmsprl::hrl::{HrlConfig, HrlRun, high_level_agent};
use cmsprl::nn::{Matrix, Network, Precision, TowerShape, TwoTower, TwoTowerCache};
use cmsprl::rl::{Batch, SacConfig};
use common::{check_gradient, random_matrix, random_vec, rng, weighted_sum};
use faer::Par;

const EPS: f32 = 1e-3;
const RTOL: f64 = 2e-2;
const ATOL: f64 = 2e-3;

fn loss(net: &TwoTower, p: &[f32], parts: &[&Matrix], c: &[f32]) -> f64 {
    let mut cache = TwoTowerCache::default();
    weighted_sum(net.forward(p, parts, &mut cache, Par::Seq).data(), c)
}

#[test]
fn two_tower_backward_matches_finite_differences() {
    let mut r = rng(7);
    // Input [s (3), s^e (2), z (2)]: s^e to the side tower.
    let net =
        TwoTower::new(7, 3..5, TowerShape { width: 6, depth: 3 }, TowerShape { width: 4, depth: 2 }, &[5], 2).unwrap();
    let mut p = vec![0.0; net.param_count()];
    net.init(&mut p, &mut r);
    let b = 4;
    let (s, se, z) =
        (random_matrix(&mut r, b, 3, 1.0), random_matrix(&mut r, b, 2, 1.0), random_matrix(&mut r, b, 2, 1.0));
    let c = random_vec(&mut r, b * 2, 1.0);
    let mut cache = TwoTowerCache::default();
    net.forward(&p, &[&s, &se, &z], &mut cache, Par::Seq);
    let mut grad = vec![0.0; p.len()];
    let mut dz = Matrix::zeros(b, 2);
    net.backward(&p, &mut cache, &c, Some(&mut grad), Some((5, &mut dz)), Par::Seq);
    check_gradient("two-tower params", &mut p.clone(), &grad, EPS, RTOL, ATOL, |q| loss(&net, q, &[&s, &se, &z], &c));
    let mut zv = z.data().to_vec();
    check_gradient("two-tower input z", &mut zv, dz.data(), EPS, RTOL, ATOL, |v| {
        loss(&net, &p, &[&s, &se, &Matrix::from_col_major(b, 2, v.to_vec())], &c)
    });
    // The side tower's input gradient too.
    net.forward(&p, &[&s, &se, &z], &mut cache, Par::Seq);
    let mut dse = Matrix::zeros(b, 2);
    net.backward(&p, &mut cache, &c, None, Some((3, &mut dse)), Par::Seq);
    let mut sev = se.data().to_vec();
    check_gradient("two-tower input s^e", &mut sev, dse.data(), EPS, RTOL, ATOL, |v| {
        loss(&net, &p, &[&s, &Matrix::from_col_major(b, 2, v.to_vec()), &z], &c)
    });
}

#[test]
fn step_conditioned_losses_match_finite_differences() {
    let config = HrlConfig {
        // Finite differences resolve f32 products; bf16's rounding would swamp them.
        sac: SacConfig {
            hidden_width: 8,
            hidden_depth: 2,
            batch_size: 6,
            init_alpha: 0.3,
            precision: Precision::F32,
            ..SacConfig::default()
        },
        task_tower_width: 4,
        ..HrlConfig::default()
    };
    let k = config.k;
    let mut agent = high_level_agent(&HrlRun { config, obs_dim: 3, task_features_dim: 2, skill_dim: 2 }).unwrap();
    let mut r = rng(11);
    let b = 6;
    let mut extra = Matrix::zeros(b, k + 1);
    for row in 0..b {
        for (j, v) in sample_extra(row % k, k, 0.99f64.powi((k - row % k) as i32)).into_iter().enumerate() {
            extra.set(row, j, v);
        }
    }
    let batch = Batch {
        obs: random_matrix(&mut r, b, 5, 1.0),
        action: random_matrix(&mut r, b, 2, 0.9),
        reward: random_vec(&mut r, b, 1.0),
        next_obs: random_matrix(&mut r, b, 5, 1.0),
        terminated: vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        extra,
        indices: (0..b).collect(),
    };
    for i in 0..2 {
        agent.critic_params_mut(i).iter_mut().for_each(|p| *p *= 1.3);
    }
    agent.set_batch(&batch).unwrap();
    agent.set_noise(&random_vec(&mut r, b * 2, 1.0));
    agent.compute_critic_target();
    assert_eq!(agent.critic_targets()[2], batch.reward[2], "terminal: no bootstrap");
    agent.critic_loss_and_grad();
    for i in 0..2 {
        let grad = agent.critic_grad(i).to_vec();
        check_gradient(&format!("critic {i}"), &mut agent.critic_params(i).to_vec(), &grad, EPS, RTOL, ATOL, |q| {
            agent.critic_params_mut(i).copy_from_slice(q);
            agent.critic_loss_and_grad().0
        });
    }
    agent.actor_loss_and_grad();
    let grad = agent.actor_grad().to_vec();
    check_gradient("actor", &mut agent.actor_params().to_vec(), &grad, EPS, RTOL, ATOL, |q| {
        agent.actor_params_mut().copy_from_slice(q);
        agent.actor_loss_and_grad().0
    });
    // A batch without the condition columns is refused.
    let short = Batch { extra: Matrix::zeros(b, 0), ..batch };
    assert!(agent.set_batch(&short).is_err());
}
