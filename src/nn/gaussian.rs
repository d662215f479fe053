//! [`TanhGaussian`]: the squashed diagonal Gaussian policy head of SAC.
//!
//! The network emits `[μ, log σ]` (`batch × 2|A|`). With noise ε ~ N(0, I) given by the caller
//! (reparameterisation), `u = μ + σ ε` and the action is `a = tanh(u)`. Its log-density is
//!
//! log π(a|s) = Σ_j [ −ε_j²/2 − log σ_j − log(2π)/2 − log(1 − tanh²(u_j)) ],
//!
//! the last term being the change of variables through tanh. `1 − tanh²(u)` underflows for large
//! `|u|`, so it is computed as `log(1 − tanh²(u)) = 2 (log 2 − |u| − log(1 + e^{−2|u|}))`, exact and
//! stable.
//!
//! A sample runs on every row of every update, so its exponentials and logarithms are our own
//! branch-free polynomials ([`exp_clamped`], [`ln_1p_unit`]) that the compiler vectorizes
//! (`nn::simd`), not libm's scalar calls: within 3 · 10⁻⁷ relative of the exact values
//! (`the_vector_functions_are_within_a_few_ulps`). docs/machine-time.md, "The policy head in vector
//! registers".

use faer::MatRef;

use super::matrix::Matrix;
use super::simd::vectorized;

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

/// `eˣ` for `x` in `[−87, 88]`, where it is a normal f32, branch-free: `x = n ln 2 + r` with
/// `|r| ≤ ln 2 / 2` (ln 2 split in two so that `n ln 2` is exact), a degree-7 Taylor polynomial for `eʳ`
/// (truncation under 10⁻⁸), and `2ⁿ` built from its exponent bits. Outside that range `x` is clamped:
/// below −87 the result is e⁻⁸⁷ (not smaller, not 0), above 88 it is e⁸⁸ (not ∞). NaN stays NaN.
/// Enough for the head, whose σ has log σ ≥ −20 and whose e^{−2|u|} below e⁻⁸⁷ changes nothing.
#[inline(always)]
fn exp_clamped(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_359_375; // 355/512: n · LN2_HI is exact for every n here
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E + 0.5).floor();
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (1.0 / 2.0
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // NaN casts to 0; the polynomial carries it.
    p * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// `log(1 + y)` for `y` in `[0, 1]`, branch-free: `w = 1 + y` brought to `m ∈ [√½, √2)`, then
/// `log m = 2 atanh((m − 1)/(m + 1))` by its odd series to s⁹ (truncation under 10⁻⁹), and the rounding
/// of `1 + y` corrected as in Goldberg's `log1p` (exact for tiny `y`, where `w` rounds to 1).
#[inline(always)]
fn ln_1p_unit(y: f32) -> f32 {
    let w = 1.0 + y;
    let big = w > std::f32::consts::SQRT_2;
    let m = if big { 0.5 * w } else { w };
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let t = 2.0 * s;
    let log_m = t + t * s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0))));
    let log_w = if big { log_m + std::f32::consts::LN_2 } else { log_m };
    let d = w - 1.0;
    if d == 0.0 { y } else { log_w * (y / d) }
}

/// `tanh(u)` and `log(1 − tanh²(u))` together, from one `e^{−2|u|}`. Near 0, where `1 − e^{−2|u|}`
/// would cancel, tanh is its Taylor polynomial to u⁹ (truncation under 10⁻⁸ relative for |u| < 0.25).
#[inline(always)]
fn tanh_and_log_one_minus_sq(u: f32) -> (f32, f32) {
    let a = u.abs();
    let e = exp_clamped(-2.0 * a);
    let u2 = u * u;
    let series = u * (1.0 + u2 * (-1.0 / 3.0 + u2 * (2.0 / 15.0 + u2 * (-17.0 / 315.0 + u2 * (62.0 / 2835.0)))));
    let ratio = ((1.0 - e) / (1.0 + e)).copysign(u);
    let tanh = if a < 0.25 { series } else { ratio };
    (tanh, 2.0 * (std::f32::consts::LN_2 - a - ln_1p_unit(e)))
}

/// One action dimension of [`TanhGaussian::sample`] over the batch. Always inlined, so that it is
/// compiled into [`vectorized`]'s wide copy (a closure that large would be called, not inlined).
#[inline(always)]
fn sample_column(
    means: &[f32],
    raws: &[f32],
    eps: &[f32],
    std: &mut [f32],
    free: &mut [bool],
    action: &mut [f32],
    log_prob: &mut [f32],
) {
    let n = means.len();
    let (raws, eps, std, free, action, log_prob) =
        (&raws[..n], &eps[..n], &mut std[..n], &mut free[..n], &mut action[..n], &mut log_prob[..n]);
    for r in 0..n {
        let log_std = raws[r].clamp(LOG_STD_MIN, LOG_STD_MAX);
        let sigma = exp_clamped(log_std);
        let u = means[r] + sigma * eps[r];
        let (tanh, log_jacobian) = tanh_and_log_one_minus_sq(u);
        std[r] = sigma;
        free[r] = raws[r] == log_std;
        action[r] = tanh;
        log_prob[r] += -0.5 * eps[r] * eps[r] - log_std - log_jacobian;
    }
}

/// `log(1 − tanh²(u))`, stable for any `u`.
#[cfg(test)]
fn log_one_minus_tanh_sq(u: f32) -> f32 {
    tanh_and_log_one_minus_sq(u).1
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
        // A network's output has contiguous columns; any other view is copied a column at a time.
        let column = |c: usize| match head.col(c).try_as_col_major() {
            Some(col) => std::borrow::Cow::Borrowed(col.as_slice()),
            None => std::borrow::Cow::Owned((0..batch).map(|r| head[(r, c)]).collect::<Vec<f32>>()),
        };
        for j in 0..na {
            let (means, raws) = (column(j), column(na + j));
            let (means, raws) = (&means[..], &raws[..]);
            let cols = j * batch..(j + 1) * batch;
            let std = &mut cache.std[cols.clone()];
            let free = &mut cache.log_std_free[cols.clone()];
            let action = &mut cache.action.data_mut()[cols.clone()];
            let log_prob = &mut cache.log_prob[..];
            let eps = &eps[cols];
            vectorized(
                #[inline(always)]
                || sample_column(means, raws, eps, std, free, action, log_prob),
            );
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
        vectorized(|| {
            for k in 0..na * batch {
                let r = k % batch;
                let a = cache.action.data()[k];
                let ga = if d_action.is_empty() { 0.0 } else { d_action[k] };
                let gl = d_log_prob[r];
                let du = ga * (1.0 - a * a) + gl * 2.0 * a;
                d_mean[k] = du;
                d_log_std[k] = if cache.log_std_free[k] { du * cache.std[k] * cache.eps[k] - gl } else { 0.0 };
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative error against f64's libm, over dense grids (finest where the errors peak: log1p near
    /// 0.01, tanh just above the series' threshold) and the edges.
    #[test]
    fn the_vector_functions_are_within_a_few_ulps() {
        let rel = |got: f32, want: f64| ((got as f64 - want) / want.abs().max(f64::MIN_POSITIVE)).abs();
        let mut worst = [0.0f64; 4];
        let n = 400_000;
        for i in 0..=n {
            let f = i as f32 / n as f32;
            let x = -87.0 + 175.0 * f;
            worst[0] = worst[0].max(rel(exp_clamped(x), (x as f64).exp()));
            for y in [f, 0.02 * f] {
                if y > 0.0 {
                    worst[1] = worst[1].max(rel(ln_1p_unit(y), (y as f64).ln_1p()));
                }
            }
            for u in [-20.0 + 40.0 * f, 0.5 * f - 0.25 * (i % 2) as f32, 0.2 + 0.1 * f] {
                let (t, l) = tanh_and_log_one_minus_sq(u);
                if u != 0.0 {
                    worst[2] = worst[2].max(rel(t, (u as f64).tanh()));
                }
                let a = (u as f64).abs();
                let exact = 2.0 * (std::f64::consts::LN_2 - a - (-2.0 * a).exp().ln_1p());
                worst[3] = worst[3].max((l as f64 - exact).abs() / (1.0 + exact.abs()));
            }
        }
        for tiny in [1e-40f32, 1e-30, 1e-12, 3e-8, 1e-6, 1e-3] {
            worst[1] = worst[1].max(rel(ln_1p_unit(tiny), (tiny as f64).ln_1p()));
            worst[2] = worst[2].max(rel(tanh_and_log_one_minus_sq(-tiny).0, -(tiny as f64).tanh()));
        }
        assert!(worst[0] < 1.5e-7 && worst[1] < 3e-7 && worst[2] < 3e-7, "exp, log1p, tanh: {worst:?}");
        assert!(worst[3] < 3e-7, "log(1 − tanh²): {}", worst[3]);
        assert!(exp_clamped(f32::NAN).is_nan() && exp_clamped(-1e4) > 0.0 && exp_clamped(1e4).is_finite());
        assert_eq!(tanh_and_log_one_minus_sq(60.0).0, 1.0);
        assert_eq!(tanh_and_log_one_minus_sq(-60.0).0, -1.0);
        assert_eq!(tanh_and_log_one_minus_sq(f32::INFINITY).0, 1.0);
    }

    /// A batch of several rows and action dimensions against the log-density written out in f64, from a
    /// contiguous head and from a row-major view of the same numbers (copied, not refused).
    #[test]
    fn a_batch_sample_matches_the_formula_row_by_row() {
        let (batch, na) = (5, 3);
        let head: Vec<f32> = (0..batch * 2 * na).map(|i| ((i as f32) * 0.77).sin() * 1.5).collect();
        let eps: Vec<f32> = (0..batch * na).map(|i| ((i as f32) * 1.31).cos()).collect();
        let g = TanhGaussian::new(na);
        let mut c = GaussianCache::default();
        g.sample(MatRef::from_column_major_slice(&head, batch, 2 * na), &eps, &mut c);
        for r in 0..batch {
            let mut want = -(na as f64) * 0.5 * (2.0 * std::f64::consts::PI).ln();
            for j in 0..na {
                let (mu, ls, e) =
                    (head[j * batch + r] as f64, head[(na + j) * batch + r] as f64, eps[j * batch + r] as f64);
                let ls = ls.clamp(LOG_STD_MIN as f64, LOG_STD_MAX as f64);
                let u = mu + ls.exp() * e;
                want += -0.5 * e * e - ls - (1.0 - u.tanh().powi(2)).ln();
                assert!((c.action().get(r, j) as f64 - u.tanh()).abs() < 1e-6, "action ({r}, {j})");
            }
            assert!((c.log_prob()[r] as f64 - want).abs() < 1e-5 * (1.0 + want.abs()), "row {r}");
        }
        // The same head stored row-major: a view whose columns are not contiguous.
        let row_major: Vec<f32> =
            (0..batch).flat_map(|r| (0..2 * na).map(move |k| (r, k))).map(|(r, k)| head[k * batch + r]).collect();
        let view = MatRef::from_row_major_slice(&row_major, batch, 2 * na);
        let mut d = GaussianCache::default();
        g.sample(view, &eps, &mut d);
        assert_eq!(c.log_prob(), d.log_prob());
        assert_eq!(c.action().data(), d.action().data());
    }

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
