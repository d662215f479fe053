//! [`Adam`] (Kingma & Ba 2015) with bias correction, exactly PyTorch's `torch.optim.Adam` update:
//!
//! m ← β₁ m + (1 − β₁) g,  v ← β₂ v + (1 − β₂) g²,
//! p ← p − (lr / (1 − β₁ᵗ)) · m / (√v / √(1 − β₂ᵗ) + ε).
//!
//! The moments and the step count `t` are state: a checkpoint saves them so a resumed run continues
//! the same update sequence.
//!
//! One departure, for speed: no number in the step is allowed to become subnormal. The moments of a
//! parameter whose gradient stays zero or tiny (a dead ReLU, a rarely active input) decay
//! geometrically, and below 1.18·10⁻³⁸ every operation on them costs an x86 core a microcode assist
//! of about 25 normal ones: a Walker SAC run at 207k updates held 28 % of its moments there, and the
//! Adam steps had become a quarter of its update time. So gradients below [`GRAD_FLUSH`] count as 0
//! and moments below [`MOMENT_FLUSH`] are set to 0, thresholds chosen so that nothing downstream of
//! them can underflow either. (Flush-to-zero CPU modes would do the same in hardware, but Rust
//! assumes the default floating-point environment: changing it is undefined behaviour.) What this
//! drops moves a weight by less than 10⁻²⁰ per step.

use faer::Par;
use serde::{Deserialize, Serialize};

use super::NnError;

/// Gradients smaller than this count as 0: (1 − β₂) g² then stays a normal float.
pub const GRAD_FLUSH: f32 = 1e-17;
/// Moments smaller than this are set to 0: β m, √v and lr · m then stay normal floats.
pub const MOMENT_FLUSH: f32 = 1e-30;

#[inline]
fn flush(x: f32, below: f32) -> f32 {
    if x.abs() < below { 0.0 } else { x }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Learning rate (paper: 3·10⁻⁴).
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self { lr: 3e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

impl AdamConfig {
    pub fn with_lr(lr: f64) -> Self {
        Self { lr, ..Self::default() }
    }

    pub fn validate(&self) -> Result<(), NnError> {
        let bad = |name, value: f64, why| Err(NnError::BadAdam { name, value, why });
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad("lr", self.lr, "must be finite and > 0");
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return bad(name, b, "must be in [0, 1)");
            }
        }
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return bad("eps", self.eps, "must be finite and > 0");
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    pub config: AdamConfig,
    /// First moment, one per parameter.
    pub m: Vec<f32>,
    /// Second moment, one per parameter.
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
}

impl Adam {
    pub fn new(n_params: usize, config: AdamConfig) -> Result<Self, NnError> {
        config.validate()?;
        Ok(Self { config, m: vec![0.0; n_params], v: vec![0.0; n_params], t: 0 })
    }

    /// One update of `params` with gradient `grads` (same length as the moments).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        self.step_par(params, grads, Par::Seq);
    }

    /// [`Self::step`], with the parameters split in halves over two threads when `par` has them
    /// (element-wise, so the result is the same).
    pub fn step_par(&mut self, params: &mut [f32], grads: &[f32], par: Par) {
        assert!(params.len() == self.m.len() && grads.len() == self.m.len(), "Adam: length mismatch");
        self.t = self.t.saturating_add(1);
        let c = &self.config;
        // Past 2^31 steps β^t is 0 in f64 either way; a checkpoint may give any count.
        let t = self.t.min(i32::MAX as u64) as i32;
        let step_size = (c.lr / (1.0 - c.beta1.powi(t))) as f32;
        let inv_sqrt_bc2 = (1.0 / (1.0 - c.beta2.powi(t)).sqrt()) as f32;
        // 1 − β in f64 first: `1.0 - 0.999f32` is off by 5·10⁻⁵ relative.
        let (b1, b2, eps) = (c.beta1 as f32, c.beta2 as f32, c.eps as f32);
        let (one_b1, one_b2) = ((1.0 - c.beta1) as f32, (1.0 - c.beta2) as f32);
        // One pass over the four slices, vectorized for the CPU at hand (`nn::simd`: the same bits).
        let apply = |params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]| {
            super::simd::vectorized(|| {
                for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m).zip(v) {
                    let g = flush(g, GRAD_FLUSH);
                    *m = flush(b1 * *m + one_b1 * g, MOMENT_FLUSH);
                    *v = flush(b2 * *v + one_b2 * g * g, MOMENT_FLUSH);
                    *p -= step_size * *m / (v.sqrt() * inv_sqrt_bc2 + eps);
                }
            })
        };
        if par.degree() > 1 {
            let half = params.len() / 2;
            let (p0, p1) = params.split_at_mut(half);
            let (g0, g1) = grads.split_at(half);
            let (m0, m1) = self.m.split_at_mut(half);
            let (v0, v1) = self.v.split_at_mut(half);
            rayon::join(|| apply(p0, g0, m0, v0), || apply(p1, g1, m1, v1));
        } else {
            apply(params, grads, &mut self.m, &mut self.v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_are_errors() {
        assert!(Adam::new(1, AdamConfig::with_lr(-1.0)).is_err());
        assert!(Adam::new(1, AdamConfig::with_lr(f64::NAN)).is_err());
        assert!(Adam::new(1, AdamConfig { beta1: 1.0, ..AdamConfig::default() }).is_err());
        assert!(Adam::new(1, AdamConfig { eps: 0.0, ..AdamConfig::default() }).is_err());
    }

    #[test]
    fn first_step_moves_by_lr_times_sign() {
        // With bias correction, step 1 is lr · g/(|g| + ε′) ≈ lr · sign(g).
        let mut a = Adam::new(2, AdamConfig::with_lr(0.1)).unwrap();
        let mut p = vec![1.0, 1.0];
        a.step(&mut p, &[3.0, -0.5]);
        assert!((p[0] - 0.9).abs() < 1e-6 && (p[1] - 1.1).abs() < 1e-6);
        assert_eq!(a.t, 1);
    }

    /// No moment is left subnormal, whatever it held before and however small the gradient, and
    /// normal-sized numbers are Adam's own.
    #[test]
    fn moments_never_stay_subnormal() {
        let mut a = Adam::new(4, AdamConfig::default()).unwrap();
        a.m = vec![1e-39, 2e-30, 0.5, 1e-39];
        a.v = vec![5e-39, 2e-30, 0.25, 1e-39];
        let mut p = vec![1.0f32; 4];
        let grads = [0.0, 0.0, 0.1, 1e-20];
        a.step(&mut p, &grads);
        assert_eq!(a.m[0], 0.0);
        assert_eq!(a.v[0], 0.0);
        assert_eq!(p[0], 1.0, "a parameter with no moment and no gradient stays put");
        // 0.9 · 2e-30 = 1.8e-30 stays; 0.999 · 2e-30 stays.
        assert_eq!(a.m[1], 0.9 * 2e-30);
        assert_eq!(a.v[1], 0.999 * 2e-30);
        assert_eq!(a.m[2], 0.9 * 0.5 + 0.1 * 0.1);
        assert_eq!((a.m[3], a.v[3]), (0.0, 0.0), "a 1e-20 gradient counts as none");
        let subnormal = |x: f32| x != 0.0 && x.abs() < f32::MIN_POSITIVE;
        for _ in 0..2000 {
            a.step(&mut p, &[0.0, 0.0, 0.0, 3e-18]);
            assert!(!a.m.iter().chain(&a.v).chain(&p).any(|&x| subnormal(x)), "m {:?} v {:?}", a.m, a.v);
        }
        assert_eq!(a.m[1], 0.0, "a decaying moment reaches 0 instead of the subnormals");
    }

    #[test]
    fn the_two_thread_step_equals_the_sequential_step() {
        let grads: Vec<f32> = (0..1001).map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.01).collect();
        let (mut seq, mut par) =
            (Adam::new(1001, AdamConfig::default()).unwrap(), Adam::new(1001, AdamConfig::default()).unwrap());
        let (mut p_seq, mut p_par) = (vec![0.5f32; 1001], vec![0.5f32; 1001]);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        for _ in 0..3 {
            seq.step(&mut p_seq, &grads);
            pool.install(|| par.step_par(&mut p_par, &grads, Par::rayon(2)));
        }
        assert_eq!(p_seq, p_par);
        assert_eq!((seq.m, seq.v), (par.m, par.v));
    }
}
