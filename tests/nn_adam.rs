//! Adam against a sequence of steps computed by hand (in f64) from the PyTorch formula.

use cmsprl::nn::{Adam, AdamConfig};

#[test]
fn adam_follows_the_hand_computed_sequence() {
    let cfg = AdamConfig { lr: 0.01, beta1: 0.9, beta2: 0.999, eps: 1e-8 };
    let mut adam = Adam::new(2, cfg).unwrap();
    let mut p = [0.5f32, -1.0];
    let grads = [[0.2f32, -0.1], [-0.4, 0.3], [0.1, 0.05]];
    // By hand: m_t = β₁m + (1−β₁)g, v_t = β₂v + (1−β₂)g², p −= lr/(1−β₁ᵗ) · m / (√v/√(1−β₂ᵗ) + ε).
    let (mut m, mut v, mut want) = ([0.0f64; 2], [0.0f64; 2], [0.5f64, -1.0]);
    for (t, g) in grads.iter().enumerate() {
        let t = t as i32 + 1;
        for i in 0..2 {
            let g = g[i] as f64;
            m[i] = 0.9 * m[i] + 0.1 * g;
            v[i] = 0.999 * v[i] + 0.001 * g * g;
            let step = 0.01 / (1.0 - 0.9f64.powi(t));
            want[i] -= step * m[i] / (v[i].sqrt() / (1.0 - 0.999f64.powi(t)).sqrt() + 1e-8);
        }
        adam.step(&mut p, g);
        for i in 0..2 {
            assert!((p[i] as f64 - want[i]).abs() < 1e-6, "step {t} param {i}: {} vs {}", p[i], want[i]);
            assert!((adam.m[i] as f64 - m[i]).abs() < 1e-7 && (adam.v[i] as f64 - v[i]).abs() < 1e-9);
        }
    }
    assert_eq!(adam.t, 3);
    // First step values, written out: m = 0.02, v = 4e-5, p = 0.5 − 0.01 · 0.2/0.2 = 0.49.
    let mut fresh = Adam::new(1, cfg).unwrap();
    let mut q = [0.5f32];
    fresh.step(&mut q, &[0.2]);
    assert!((q[0] - 0.49).abs() < 1e-6);
}
