//! [`TanhGaussian`]: the squashed diagonal Gaussian policy head of SAC.
//!
//! The network emits `[μ, log σ]` (`batch × 2|A|`). With noise ε ~ N(0, I) given by the caller
//! (reparameterisation), `u = μ + σ ε` and the action is `a = tanh(u)`. Its log-density is
//!
//! log π(a|s) = Σ_j [ −ε_j²/2 − log σ_j − log(2π)/2 − log(1 − tanh²(u_j)) ],
//!
//! the last term being the change of variables through tanh. `1 − tanh²(u)` underflows for large
//! `|u|`, so it is computed as `log(1 − tanh²(u)) = 2 (log 2 − u − softplus(−2u))`, exact and stable.

use faer::MatRef;

use super::matrix::Matrix;

/// log σ is clamped to `[LOG_STD_MIN, LOG_STD_MAX]` (as in SAC reference code); the clamp's gradient
/// is zero outside.
pub const LOG_STD_MIN: f32 = -20.0;
pub const LOG_STD_MAX: f32 = 2.0;

const HALF_LOG_2PI: f32 = 0.918_938_5;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TanhGaussian {
    pub action_dim: usize,
}

/// What a sample keeps for its backward pass; column-major `batch × |A|` unless noted.
#[derive(Clone, Debug, Default)]
pub struct GaussianCache {
    batch: usize,
    /// σ after the clamp.
    std: Vec<f32>,
    /// Whether log σ was inside the clamp range (gradient passes).
    log_std_free: Vec<bool>,
    eps: Vec<f32>,
    action: Matrix,
    /// log π(a|s) per sample (`batch`).
    log_prob: Vec<f32>,
}

impl GaussianCache {
    /// The sampled actions, `batch × |A|`.
    pub fn action(&self) -> &Matrix {
        &self.action
    }
    pub fn log_prob(&self) -> &[f32] {
        &self.log_prob
    }
    pub fn batch(&self) -> usize {
        self.batch
    }
}

/// `softplus(x) = log(1 + eˣ)`, without overflow.
fn softplus(x: f32) -> f32 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// `log(1 − tanh²(u))`, stable for any `u`.
pub(crate) fn log_one_minus_tanh_sq(u: f32) -> f32 {
    2.0 * (std::f32::consts::LN_2 - u - softplus(-2.0 * u))
}

impl TanhGaussian {
    pub fn new(action_dim: usize) -> Self {
        Self { action_dim }
    }

    /// The network output width this head reads: `2 |A|`.
    pub fn input_dim(&self) -> usize {
        2 * self.action_dim
    }

    /// Draws `a = tanh(μ + σ ε)` with the given noise `eps` (`batch × |A|`, column-major) and computes
    /// log π(a|s), keeping what [`Self::backward`] needs.
    pub fn sample(&self, head: MatRef<'_, f32>, eps: &[f32], cache: &mut GaussianCache) {
        let (batch, na) = (head.nrows(), self.action_dim);
        debug_assert_eq!(head.ncols(), 2 * na);
        debug_assert_eq!(eps.len(), batch * na);
        cache.batch = batch;
        cache.std.resize(batch * na, 0.0);
        cache.log_std_free.resize(batch * na, false);
        cache.action.resize(batch, na);
        cache.eps.clear();
        cache.eps.extend_from_slice(eps);
        cache.log_prob.clear();
        cache.log_prob.resize(batch, -(na as f32) * HALF_LOG_2PI);
        for j in 0..na {
            for r in 0..batch {
                let k = j * batch + r;
                let mean = head[(r, j)];
                let raw = head[(r, na + j)];
                let log_std = raw.clamp(LOG_STD_MIN, LOG_STD_MAX);
                let std = log_std.exp();
                let e = eps[k];
                let u = mean + std * e;
                cache.std[k] = std;
                cache.log_std_free[k] = raw == log_std;
                cache.action.data_mut()[k] = u.tanh();
                cache.log_prob[r] += -0.5 * e * e - log_std - log_one_minus_tanh_sq(u);
            }
        }
    }

    /// The deterministic action `tanh(μ)` into `out` (`batch × |A|`, column-major).
    pub fn mean_action(&self, head: MatRef<'_, f32>, out: &mut [f32]) {
        let batch = head.nrows();
        for j in 0..self.action_dim {
            for r in 0..batch {
                out[j * batch + r] = head[(r, j)].tanh();
            }
        }
    }

    /// Backward through the reparameterised sample: given `∂L/∂a` (`d_action`, may be empty for
    /// zero) and `∂L/∂log π` per sample (`d_log_prob`), writes `∂L/∂[μ, log σ]` into `d_head`
    /// (`batch × 2|A|`, column-major).
    ///
    /// With `u = μ + σ ε`: ∂a/∂u = 1 − a², ∂log π/∂u = 2a (from the tanh term; −ε²/2 is constant
    /// under reparameterisation), ∂u/∂μ = 1, ∂u/∂log σ = σ ε, and ∂log π/∂log σ has an extra −1.
    pub fn backward(&self, cache: &GaussianCache, d_action: &[f32], d_log_prob: &[f32], d_head: &mut [f32]) {
        let (batch, na) = (cache.batch, self.action_dim);
        let (d_mean, d_log_std) = d_head[..2 * na * batch].split_at_mut(na * batch);
        for k in 0..na * batch {
            let r = k % batch;
            let a = cache.action.data()[k];
            let ga = if d_action.is_empty() { 0.0 } else { d_action[k] };
            let gl = d_log_prob[r];
            let du = ga * (1.0 - a * a) + gl * 2.0 * a;
            d_mean[k] = du;
            d_log_std[k] = if cache.log_std_free[k] { du * cache.std[k] * cache.eps[k] - gl } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_correction_is_stable_and_exact() {
        for u in [-30.0f32, -3.0, -0.5, 0.0, 0.7, 4.0, 50.0] {
            let direct = (1.0f64 - (u as f64).tanh().powi(2)).ln();
            let stable = log_one_minus_tanh_sq(u) as f64;
            if direct.is_finite() {
                assert!((direct - stable).abs() < 1e-4 * (1.0 + direct.abs()), "u = {u}");
            }
            assert!(stable.is_finite());
        }
    }

    #[test]
    fn log_prob_of_a_one_dimensional_sample_matches_the_formula() {
        let head = [0.3f32, -0.5]; // μ = 0.3, log σ = -0.5, one sample
        let eps = [0.8f32];
        let mut c = GaussianCache::default();
        TanhGaussian::new(1).sample(MatRef::from_column_major_slice(&head, 1, 2), &eps, &mut c);
        let (mu, ls, e) = (0.3f64, -0.5f64, 0.8f64);
        let u = mu + ls.exp() * e;
        let want = -0.5 * e * e - ls - 0.5 * (2.0 * std::f64::consts::PI).ln() - (1.0 - u.tanh().powi(2)).ln();
        assert!((c.log_prob()[0] as f64 - want).abs() < 1e-5);
        assert!((c.action().data()[0] as f64 - u.tanh()).abs() < 1e-6);
    }

    #[test]
    fn clamped_log_std_has_no_gradient() {
        let head = [0.0f32, 5.0]; // log σ above the clamp
        let mut c = GaussianCache::default();
        let g = TanhGaussian::new(1);
        g.sample(MatRef::from_column_major_slice(&head, 1, 2), &[0.1], &mut c);
        let mut d = [0.0f32; 2];
        g.backward(&c, &[1.0], &[1.0], &mut d);
        assert_eq!(d[1], 0.0);
    }
}
