//! Every layer's backward pass against central finite differences, and D2RL's wiring against a
//! naive f64 re-implementation.

mod common;

use cmsprl::nn::{GaussianCache, Linear, Matrix, Mlp, MlpCache, TanhGaussian};
use common::{check_gradient, random_matrix, random_vec, rng, weighted_sum};
use faer::{MatRef, Par};

const EPS: f32 = 1e-3;
const RTOL: f64 = 2e-2;
const ATOL: f64 = 2e-3;

#[test]
fn linear_backward_matches_finite_differences() {
    let mut r = rng(1);
    let layer = Linear::new(5, 4);
    let mut p = vec![0.0; layer.param_count()];
    layer.init(&mut p, &mut r);
    let mut x = random_matrix(&mut r, 3, 5, 1.0);
    let c = random_vec(&mut r, 3 * 4, 1.0);
    let loss = |p: &[f32], x: &Matrix| {
        let mut y = vec![0.0; 12];
        layer.forward(p, x.view(), &mut y, Par::Seq);
        weighted_sum(&y, &c)
    };
    let mut grad = vec![0.0; p.len()];
    layer.backward_params(x.view(), &c, &mut grad, Par::Seq);
    let xm = x.clone();
    check_gradient("linear params", &mut p.clone(), &grad, EPS, RTOL, ATOL, |q| loss(q, &xm));
    // Input gradient for columns 1..4 only.
    let mut dx = vec![0.0; 3 * 3];
    layer.backward_input(&p, &c, 1, &mut dx, false, Par::Seq);
    let mut cols = x.cols_slice(1, 3).to_vec();
    check_gradient("linear input", &mut cols, &dx, EPS, RTOL, ATOL, |v| {
        x.cols_slice_mut(1, 3).copy_from_slice(v);
        loss(&p, &x)
    });
}

/// Forward of `net` on `parts` and `Σ c ⊙ output`.
fn net_loss(net: &Mlp, p: &[f32], parts: &[&Matrix], c: &[f32]) -> f64 {
    let mut cache = MlpCache::default();
    weighted_sum(net.forward(p, parts, &mut cache, Par::Seq).data(), c)
}

fn check_network(net: Mlp, seed: u64) {
    let mut r = rng(seed);
    let mut p = vec![0.0; net.param_count()];
    net.init(&mut p, &mut r);
    let batch = 4;
    // The input arrives in two blocks, as (s, a) does for a critic.
    let split = net.in_dim() - 2;
    let mut x0 = random_matrix(&mut r, batch, split, 1.0);
    let x1 = random_matrix(&mut r, batch, 2, 1.0);
    let c = random_vec(&mut r, batch * net.out_dim(), 1.0);
    let mut cache = MlpCache::default();
    net.forward(&p, &[&x0, &x1], &mut cache, Par::Seq);
    let mut grad = vec![0.0; p.len()];
    // Ask for the gradient of input columns 1..split+2 (crossing the block boundary).
    let mut dx = Matrix::zeros(batch, split + 1);
    net.backward(&p, &mut cache, &c, Some(&mut grad), Some((1, &mut dx)), Par::Seq);
    let kind = if net.is_d2rl() { "d2rl" } else { "mlp" };
    check_gradient(&format!("{kind} params"), &mut p.clone(), &grad, EPS, RTOL, ATOL, |q| {
        net_loss(&net, q, &[&x0, &x1], &c)
    });
    let mut x = Matrix::zeros(batch, split + 2);
    x.cols_slice_mut(0, split).copy_from_slice(x0.data());
    x.cols_slice_mut(split, 2).copy_from_slice(x1.data());
    let mut v = x.cols_slice(1, split + 1).to_vec();
    check_gradient(&format!("{kind} input"), &mut v, dx.data(), EPS, RTOL, ATOL, |v| {
        x.cols_slice_mut(1, split + 1).copy_from_slice(v);
        net_loss(&net, &p, &[&x], &c)
    });
    // Backward adds into the gradient: a second pass doubles it.
    let first = grad.clone();
    net.forward(&p, &[&x0, &x1], &mut cache, Par::Seq);
    net.backward(&p, &mut cache, &c, Some(&mut grad), None, Par::Seq);
    assert!(grad.iter().zip(&first).all(|(g, f)| (g - 2.0 * f).abs() <= 1e-6 * (1.0 + f.abs())));
    x0.fill(0.0);
}

#[test]
fn mlp_backward_matches_finite_differences() {
    check_network(Mlp::new(5, &[7, 6], 3).unwrap(), 2);
}

#[test]
fn d2rl_backward_matches_finite_differences() {
    check_network(Mlp::d2rl(5, 6, 3, 2).unwrap(), 3);
}

/// A naive f64 D2RL forward from the flat parameters: h₁ = relu(x W₀ + b₀),
/// h_l = relu([h_{l−1}, x] W_{l−1} + b), out = h_L W_L + b_L.
fn d2rl_reference(net: &Mlp, p: &[f32], x: &[f64]) -> Vec<f64> {
    let mut h: Vec<f64> = Vec::new();
    let mut offset = 0;
    let n = net.layers().len();
    for (l, layer) in net.layers().iter().enumerate() {
        let input: Vec<f64> = if l == 0 {
            x.to_vec()
        } else if l + 1 < n {
            h.iter().chain(x).copied().collect()
        } else {
            h.clone()
        };
        assert_eq!(input.len(), layer.in_dim);
        let w = &p[offset..offset + layer.weight_len()];
        let b = &p[offset + layer.weight_len()..offset + layer.param_count()];
        h = (0..layer.out_dim)
            .map(|o| {
                let z = b[o] as f64 + (0..layer.in_dim).map(|i| input[i] * w[o * layer.in_dim + i] as f64).sum::<f64>();
                if l + 1 < n { z.max(0.0) } else { z }
            })
            .collect();
        offset += layer.param_count();
    }
    h
}

#[test]
fn d2rl_concatenates_the_input_to_every_hidden_layer() {
    let mut r = rng(4);
    let net = Mlp::d2rl(3, 5, 3, 2).unwrap();
    let mut p = vec![0.0; net.param_count()];
    net.init(&mut p, &mut r);
    let x = random_matrix(&mut r, 2, 3, 1.0);
    let mut cache = MlpCache::default();
    let out = net.forward(&p, &[&x], &mut cache, Par::Seq).clone();
    for row in 0..2 {
        let xr: Vec<f64> = (0..3).map(|c| x.get(row, c) as f64).collect();
        let want = d2rl_reference(&net, &p, &xr);
        for (o, w) in want.iter().enumerate() {
            assert!((out.get(row, o) as f64 - w).abs() < 1e-5, "row {row} output {o}");
        }
    }
    // And the same network without the concatenation gives a different answer: the wiring matters.
    assert_eq!(net.layers()[1].in_dim, 5 + 3);
}

#[test]
fn squashed_gaussian_log_prob_matches_f64_and_its_gradient_matches_finite_differences() {
    let mut r = rng(5);
    let (batch, na) = (3, 2);
    let head_fn = TanhGaussian::new(na);
    let mut head = random_vec(&mut r, batch * 2 * na, 1.0);
    let eps = random_vec(&mut r, batch * na, 1.5);
    let ca = random_vec(&mut r, batch * na, 1.0);
    let cl = random_vec(&mut r, batch, 1.0);
    let run = |head: &[f32], cache: &mut GaussianCache| {
        head_fn.sample(MatRef::from_column_major_slice(head, batch, 2 * na), &eps, cache);
        weighted_sum(cache.action().data(), &ca) + weighted_sum(cache.log_prob(), &cl)
    };
    let mut cache = GaussianCache::default();
    run(&head, &mut cache);
    for b in 0..batch {
        let mut want = 0.0f64;
        for j in 0..na {
            let (mu, ls, e) =
                (head[j * batch + b] as f64, head[(na + j) * batch + b] as f64, eps[j * batch + b] as f64);
            let u = mu + ls.exp() * e;
            want += -0.5 * e * e - ls - 0.5 * (2.0 * std::f64::consts::PI).ln() - (1.0 - u.tanh().powi(2)).ln();
        }
        assert!((cache.log_prob()[b] as f64 - want).abs() < 1e-4, "sample {b}");
    }
    let mut d_head = vec![0.0; head.len()];
    head_fn.backward(&cache, &ca, &cl, &mut d_head);
    check_gradient("tanh gaussian", &mut head, &d_head, EPS, RTOL, ATOL, |h| run(h, &mut GaussianCache::default()));
}
