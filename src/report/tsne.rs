//! Exact t-SNE (van der Maaten & Hinton 2008): a 2-D embedding of points that keeps their
//! neighbourhoods, for pictures such as the paper's Fig. 8.
//!
//! 1. Affinities: for each point i, a Gaussian over the others, p_{j|i} ∝ exp(−β_i ‖x_i − x_j‖²),
//!    with β_i found by binary search so that the entropy of p_{·|i} is ln(perplexity).
//! 2. Symmetrised joint P: p_ij = (p_{j|i} + p_{i|j}) / 2N.
//! 3. Student-t joint Q of the embedding: q_ij ∝ (1 + ‖y_i − y_j‖²)⁻¹.
//! 4. Gradient descent on KL(P ‖ Q), ∂C/∂y_i = 4 Σ_j (p_ij − q_ij)(y_i − y_j)(1 + ‖y_i − y_j‖²)⁻¹,
//!    with early exaggeration (P × 12 for the first 250 iterations), momentum (0.5, then 0.8) and
//!    the per-coordinate adaptive gains of Jacobs (1988) the paper uses; the embedding is re-centred
//!    after each step. It starts from N(0, 10⁻⁴ I) drawn from the seed.
//!
//! Exact, so O(N²) time and memory per iteration: fine to a few thousand points (N = 2000 takes
//! seconds per 100 iterations on one core). Rows are computed in parallel, each in a fixed order and
//! the sums over rows added sequentially, so the result is the same bits for a seed whatever the
//! number of threads.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use thiserror::Error;

/// What t-SNE refuses, naming the offending value.
#[derive(Debug, Error, PartialEq)]
pub enum TsneError {
    #[error("t-SNE needs at least one point, got none")]
    Empty,
    #[error("t-SNE input point {row} has {found} coordinates, point 0 has {expected}")]
    Ragged { row: usize, expected: usize, found: usize },
    #[error("t-SNE input point {row}, coordinate {col} is {value}, not a finite number")]
    NonFinite { row: usize, col: usize, value: f64 },
    #[error(
        "t-SNE perplexity {perplexity} is invalid for {points} points: it must be at least 1 and 3 × perplexity < points − 1 (at most {max:.2} here)"
    )]
    Perplexity { perplexity: f64, points: usize, max: f64 },
    #[error("t-SNE setting {field} = {value} is invalid: {why}")]
    BadConfig { field: &'static str, value: String, why: &'static str },
}

/// The optimisation's settings; the defaults are the paper's and scikit-learn's.
#[derive(Clone, Debug, PartialEq)]
pub struct TsneConfig {
    /// The effective number of neighbours each point's Gaussian covers (5 to 50 typical).
    pub perplexity: f64,
    /// Gradient-descent iterations in all.
    pub iterations: usize,
    /// Step size; `None`: max(N / exaggeration / 4, 50) (scikit-learn's "auto").
    pub learning_rate: Option<f64>,
    /// Factor on P during the first `exaggeration_iterations`.
    pub early_exaggeration: f64,
    pub exaggeration_iterations: usize,
    /// Momentum during the exaggeration phase, then after it.
    pub initial_momentum: f64,
    pub final_momentum: f64,
    /// Seed of the initial embedding.
    pub seed: u64,
}

impl Default for TsneConfig {
    fn default() -> Self {
        Self {
            perplexity: 30.0,
            iterations: 1000,
            learning_rate: None,
            early_exaggeration: 12.0,
            exaggeration_iterations: 250,
            initial_momentum: 0.5,
            final_momentum: 0.8,
            seed: 0,
        }
    }
}

/// The embedding: one 2-D point per input point, in input order, centred on the origin.
#[derive(Clone, Debug, PartialEq)]
pub struct Embedding {
    pub points: Vec<[f64; 2]>,
    /// KL(P ‖ Q) at the end (lower is a more faithful embedding).
    pub kl_divergence: f64,
}

/// The largest perplexity `points` allow (3 × perplexity < points − 1).
pub fn max_perplexity(points: usize) -> f64 {
    (points as f64 - 1.0) / 3.0
}

impl TsneConfig {
    fn check(&self, n: usize) -> Result<(), TsneError> {
        let max = max_perplexity(n);
        if !(self.perplexity.is_finite() && self.perplexity >= 1.0 && self.perplexity < max) {
            return Err(TsneError::Perplexity { perplexity: self.perplexity, points: n, max });
        }
        let bad = |field, value: f64, why| TsneError::BadConfig { field, value: value.to_string(), why };
        if self.iterations == 0 {
            return Err(bad("iterations", 0.0, "must be > 0"));
        }
        if let Some(lr) = self.learning_rate.filter(|lr| !(lr.is_finite() && *lr > 0.0)) {
            return Err(bad("learning_rate", lr, "must be finite and > 0"));
        }
        if !(self.early_exaggeration.is_finite() && self.early_exaggeration >= 1.0) {
            return Err(bad("early_exaggeration", self.early_exaggeration, "must be finite and >= 1"));
        }
        for (field, m) in [("initial_momentum", self.initial_momentum), ("final_momentum", self.final_momentum)] {
            if !(0.0..1.0).contains(&m) {
                return Err(bad(field, m, "must be in [0, 1)"));
            }
        }
        Ok(())
    }
}

/// Embeds `points` (all of one dimension) in 2-D (see the module comment).
pub fn tsne<P: AsRef<[f64]> + Sync>(points: &[P], config: &TsneConfig) -> Result<Embedding, TsneError> {
    let n = points.len();
    let Some(first) = points.first() else {
        return Err(TsneError::Empty);
    };
    let dim = first.as_ref().len();
    for (row, p) in points.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != dim {
            return Err(TsneError::Ragged { row, expected: dim, found: p.len() });
        }
        if let Some((col, &value)) = p.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(TsneError::NonFinite { row, col, value });
        }
    }
    config.check(n)?;

    let p = joint_probabilities(points, config.perplexity);
    let lr = config.learning_rate.unwrap_or((n as f64 / config.early_exaggeration / 4.0).max(50.0));
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut y: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            use rand::RngExt;
            let a: f64 = rng.sample(StandardNormal);
            let b: f64 = rng.sample(StandardNormal);
            [1e-2 * a, 1e-2 * b]
        })
        .collect();
    let mut velocity = vec![[0.0f64; 2]; n];
    let mut gains = vec![[1.0f64; 2]; n];
    let mut grad = vec![[0.0f64; 2]; n];
    for it in 0..config.iterations {
        let exaggerating = it < config.exaggeration_iterations;
        let scale = if exaggerating { config.early_exaggeration } else { 1.0 };
        let momentum = if exaggerating { config.initial_momentum } else { config.final_momentum };
        gradient(&p, &y, scale, &mut grad);
        for i in 0..n {
            for d in 0..2 {
                // Jacobs' gains: grow where the step keeps its direction, shrink where it reverses.
                let g = &mut gains[i][d];
                *g = if (grad[i][d] > 0.0) != (velocity[i][d] > 0.0) { *g + 0.2 } else { *g * 0.8 };
                *g = g.max(0.01);
                velocity[i][d] = momentum * velocity[i][d] - lr * *g * grad[i][d];
                y[i][d] += velocity[i][d];
            }
        }
        let mean = y.iter().fold([0.0; 2], |m, p| [m[0] + p[0], m[1] + p[1]]);
        let mean = [mean[0] / n as f64, mean[1] / n as f64];
        for p in &mut y {
            p[0] -= mean[0];
            p[1] -= mean[1];
        }
    }
    let kl_divergence = kl(&p, &y);
    Ok(Embedding { points: y, kl_divergence })
}

/// Squared Euclidean distances from point `i` to every point.
fn distances_from<P: AsRef<[f64]>>(points: &[P], i: usize) -> Vec<f64> {
    let xi = points[i].as_ref();
    points.iter().map(|xj| xi.iter().zip(xj.as_ref()).map(|(a, b)| (a - b) * (a - b)).sum()).collect()
}

/// Row i of the conditional p_{·|i} at precision β (p_{i|i} = 0), and its entropy (nats). Distances
/// are shifted by their minimum before exponentiating, which changes neither.
fn conditional(d: &[f64], i: usize, beta: f64, row: &mut [f64]) -> f64 {
    let dmin = d.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, v)| *v).fold(f64::INFINITY, f64::min);
    let mut sum = 0.0;
    let mut weighted = 0.0;
    for (j, (&dj, r)) in d.iter().zip(row.iter_mut()).enumerate() {
        *r = if j == i { 0.0 } else { (-(dj - dmin) * beta).exp() };
        sum += *r;
        weighted += (dj - dmin) * *r;
    }
    for r in row.iter_mut() {
        *r /= sum;
    }
    sum.ln() + beta * weighted / sum
}

/// Row i of p_{·|i} with β found by binary search so that its entropy is `target` nats; returns
/// the entropy reached (within 10⁻⁵ of the target unless the distances cannot reach it).
fn calibrated_row(d: &[f64], i: usize, target: f64, row: &mut [f64]) -> f64 {
    let n = d.len();
    // Start at the scale of the distances, so that few halvings or doublings are needed.
    let mean: f64 = d.iter().sum::<f64>() / (n - 1) as f64;
    let (mut beta, mut lo, mut hi) = (if mean > 0.0 { 1.0 / mean } else { 1.0 }, 0.0f64, f64::INFINITY);
    let mut h = conditional(d, i, beta, row);
    for _ in 0..200 {
        if (h - target).abs() < 1e-5 {
            break;
        }
        if h > target {
            // Too flat: sharpen.
            lo = beta;
            beta = if hi.is_finite() { (beta + hi) / 2.0 } else { beta * 2.0 };
        } else {
            hi = beta;
            beta = (beta + lo) / 2.0;
        }
        h = conditional(d, i, beta, row);
    }
    h
}

/// The symmetrised joint P (row-major N × N), each row calibrated to the perplexity.
fn joint_probabilities<P: AsRef<[f64]> + Sync>(points: &[P], perplexity: f64) -> Vec<f64> {
    let n = points.len();
    let target = perplexity.ln();
    let mut cond = vec![0.0; n * n];
    cond.par_chunks_mut(n).enumerate().for_each(|(i, row)| {
        calibrated_row(&distances_from(points, i), i, target, row);
    });
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            p[i * n + j] = ((cond[i * n + j] + cond[j * n + i]) / (2.0 * n as f64)).max(1e-12);
        }
        p[i * n + i] = 0.0;
    }
    p
}

/// ∂KL/∂y into `grad`, with P multiplied by `scale` (early exaggeration). With k_ij = (1 + ‖y_i −
/// y_j‖²)⁻¹ and q_ij = k_ij / Z, the term (p_ij − q_ij) k_ij splits into p_ij k_ij − k_ij² / Z, so one
/// pass over the pairs gathers both sums and Z's share of each row; Z is then added in row order.
fn gradient(p: &[f64], y: &[[f64; 2]], scale: f64, grad: &mut [[f64; 2]]) {
    let n = y.len();
    let rows: Vec<([f64; 2], [f64; 2], f64)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (mut attract, mut repel, mut z) = ([0.0; 2], [0.0; 2], 0.0);
            let pi = &p[i * n..(i + 1) * n];
            for j in (0..n).filter(|&j| j != i) {
                let (dx, dy) = (y[i][0] - y[j][0], y[i][1] - y[j][1]);
                let k = 1.0 / (1.0 + dx * dx + dy * dy);
                let pk = pi[j] * k;
                let kk = k * k;
                attract[0] += pk * dx;
                attract[1] += pk * dy;
                repel[0] += kk * dx;
                repel[1] += kk * dy;
                z += k;
            }
            (attract, repel, z)
        })
        .collect();
    let z: f64 = rows.iter().map(|r| r.2).sum();
    for (g, (attract, repel, _)) in grad.iter_mut().zip(&rows) {
        *g = [4.0 * (scale * attract[0] - repel[0] / z), 4.0 * (scale * attract[1] - repel[1] / z)];
    }
}

/// KL(P ‖ Q) of the embedding `y`.
fn kl(p: &[f64], y: &[[f64; 2]]) -> f64 {
    let n = y.len();
    let kernel = |i: usize, j: usize| {
        let (dx, dy) = (y[i][0] - y[j][0], y[i][1] - y[j][1]);
        1.0 / (1.0 + dx * dx + dy * dy)
    };
    let z: f64 = (0..n).map(|i| (0..n).filter(|&j| j != i).map(|j| kernel(i, j)).sum::<f64>()).sum();
    let mut total = 0.0;
    for i in 0..n {
        for j in (0..n).filter(|&j| j != i) {
            let pij = p[i * n + j];
            total += pij * (pij / (kernel(i, j) / z).max(1e-12)).ln();
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_binary_search_reaches_the_perplexity() {
        let points: Vec<Vec<f64>> = (0..40).map(|i| vec![(i as f64).sin() * 3.0, (i as f64 * 0.7).cos()]).collect();
        let n = points.len();
        let p = joint_probabilities(&points, 8.0);
        let total: f64 = p.iter().sum();
        assert!((total - 1.0).abs() < 1e-6, "P sums to {total}");
        for i in 0..n {
            assert!((p[i * n + 3] - p[3 * n + i]).abs() < 1e-15, "P is symmetric");
        }
        // Each conditional row has entropy ln(8): the Gaussian covers about 8 neighbours.
        for i in [0, 5, 39] {
            let mut row = vec![0.0; n];
            let h = calibrated_row(&distances_from(&points, i), i, 8f64.ln(), &mut row);
            assert!((h - 8f64.ln()).abs() < 1e-4, "row {i}: entropy {h}");
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12 && row[i] == 0.0);
        }
    }

    #[test]
    fn the_gradient_matches_finite_differences_of_the_kl() {
        let points: Vec<Vec<f64>> = (0..12).map(|i| vec![i as f64 % 3.0, (i / 3) as f64, (i * 7 % 5) as f64]).collect();
        let p = joint_probabilities(&points, 3.0);
        let mut y: Vec<[f64; 2]> = (0..12).map(|i| [(i as f64 * 1.3).sin(), (i as f64 * 0.4).cos()]).collect();
        let mut g = vec![[0.0; 2]; 12];
        gradient(&p, &y, 1.0, &mut g);
        let eps = 1e-6;
        for (i, d) in [(0, 0), (4, 1), (11, 0)] {
            let keep = y[i][d];
            y[i][d] = keep + eps;
            let up = kl(&p, &y);
            y[i][d] = keep - eps;
            let down = kl(&p, &y);
            y[i][d] = keep;
            let fd = (up - down) / (2.0 * eps);
            assert!((fd - g[i][d]).abs() < 1e-5 * fd.abs().max(1.0), "{fd} vs {}", g[i][d]);
        }
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let c = TsneConfig::default();
        assert_eq!(tsne::<Vec<f64>>(&[], &c), Err(TsneError::Empty));
        let pts: Vec<Vec<f64>> = (0..10).map(|i| vec![i as f64]).collect();
        assert!(matches!(tsne(&pts, &c), Err(TsneError::Perplexity { points: 10, .. })));
        let mut bad = pts.clone();
        bad[4] = vec![f64::NAN];
        let c2 = TsneConfig { perplexity: 2.0, ..c.clone() };
        assert!(matches!(tsne(&bad, &c2), Err(TsneError::NonFinite { row: 4, col: 0, .. })));
        bad[4] = vec![1.0, 2.0];
        assert!(matches!(tsne(&bad, &c2), Err(TsneError::Ragged { row: 4, expected: 1, found: 2 })));
        let c3 = TsneConfig { iterations: 0, ..c2 };
        assert!(matches!(tsne(&pts, &c3), Err(TsneError::BadConfig { field: "iterations", .. })));
    }
}
