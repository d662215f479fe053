//! APS (Liu & Abbeel 2021) as docs/method.md "APS" describes it, on the same SAC and networks as CMS-PRL:
//! - skills w on the unit sphere in d_z dims, one per episode (in place of z^c);
//! - learned features f(s′) (an MLP over the observation) trained by APS's mutual-information
//!   objective max E[w · f̂(s′)], f̂ = f / ‖f‖ (the von Mises–Fisher log-likelihood up to constants);
//! - reward r = r^ent + r^sf: the particle-based entropy r^ent = log(1 + mean distance from f(s′) to
//!   its k nearest neighbours within the batch, k = 12), and the successor-feature reward
//!   r^sf = w · f̂(s′).
//!
//! Two simplifications against the reference code, both stated here: the k-NN distances are not
//! divided by a running mean, and a sample is not its own neighbour.

use rand_distr::StandardNormal;

use super::learner::Learner;
use crate::nn::{Matrix, Mlp, NnError};

/// A skill w drawn uniformly on the unit sphere (a normalised standard normal) into `out`.
pub fn sample_unit_sphere(rng: &mut impl rand::Rng, out: &mut [f32]) {
    use rand::RngExt;
    loop {
        out.iter_mut().for_each(|v| *v = rng.sample(StandardNormal));
        let n = out.iter().map(|v| v * v).sum::<f32>().sqrt();
        if n > 1e-6 {
            out.iter_mut().for_each(|v| *v /= n);
            return;
        }
    }
}

/// r^ent_i = log(1 + (1/k) Σ_{j ∈ kNN(i)} ‖x_i − x_j‖) for the rows of `x` (`n × dim`, row-major),
/// neighbours taken among the other rows (k is capped at n − 1).
pub fn knn_entropy_reward(x: &[f32], dim: usize, k: usize, out: &mut Vec<f32>) {
    let n = x.len().checked_div(dim).unwrap_or(0);
    let k = k.min(n.saturating_sub(1));
    out.clear();
    let mut dist = Vec::with_capacity(n);
    for i in 0..n {
        let xi = &x[i * dim..(i + 1) * dim];
        dist.clear();
        dist.extend((0..n).filter(|&j| j != i).map(|j| {
            let xj = &x[j * dim..(j + 1) * dim];
            xi.iter().zip(xj).map(|(a, b)| (a - b) * (a - b)).sum::<f32>().sqrt()
        }));
        if k == 0 {
            out.push(0.0);
            continue;
        }
        // Only the k smallest matter: a partial selection, then their sum.
        dist.select_nth_unstable_by(k - 1, f32::total_cmp);
        let mean = dist[..k].iter().sum::<f32>() / k as f32;
        out.push(mean.ln_1p());
    }
}

/// The learned features f(s′) and their optimiser.
#[derive(Clone, Debug)]
pub struct ApsFeatures {
    learner: Learner,
    d_out: Vec<f32>,
}

/// Row `k` of a column-major matrix.
fn row(m: &Matrix, k: usize) -> Vec<f32> {
    (0..m.cols()).map(|j| m.get(k, j)).collect()
}

impl ApsFeatures {
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        skill_dim: usize,
        lr: f64,
        rng: &mut impl rand::Rng,
    ) -> Result<Self, NnError> {
        Ok(Self { learner: Learner::new(Mlp::new(obs_dim, hidden, skill_dim)?, lr, rng)?, d_out: Vec::new() })
    }

    pub fn learner(&self) -> &Learner {
        &self.learner
    }
    pub fn learner_mut(&mut self) -> &mut Learner {
        &mut self.learner
    }

    /// f(s′) for every row of `obs`, row-major `batch × d_z` (not normalised).
    pub fn features(&mut self, obs: &Matrix) -> Vec<f32> {
        let f = self.learner.forward(obs);
        (0..f.rows()).flat_map(|k| row(f, k)).collect()
    }

    /// The APS reward r^ent + r^sf for each row of `next_obs` with skills `w` (`batch × d_z`).
    /// Returns (total, entropy part, successor-feature part).
    pub fn reward(&mut self, next_obs: &Matrix, w: &Matrix, k: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let dz = w.cols();
        let f = self.features(next_obs);
        let mut ent = Vec::new();
        knn_entropy_reward(&f, dz, k, &mut ent);
        let sf: Vec<f32> = f
            .chunks_exact(dz)
            .enumerate()
            .map(|(b, fb)| {
                let n = fb.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-8);
                fb.iter().enumerate().map(|(j, v)| v / n * w.get(b, j)).sum()
            })
            .collect();
        let total = ent.iter().zip(&sf).map(|(a, b)| a + b).collect();
        (total, ent, sf)
    }

    /// One Adam step maximising E[w · f̂(s′)]; returns that mean before the step.
    pub fn update(&mut self, next_obs: &Matrix, w: &Matrix) -> f64 {
        let (b, dz) = (next_obs.rows(), w.cols());
        let f = self.learner.forward(next_obs);
        self.d_out.resize(b * dz, 0.0);
        let mut objective = 0.0f64;
        for k in 0..b {
            let fk = row(f, k);
            let n = fk.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-8);
            let dot: f32 = fk.iter().enumerate().map(|(j, v)| v / n * w.get(k, j)).sum();
            objective += dot as f64;
            // Loss −(1/B) w·f̂; ∂(w·f̂)/∂f = (w − (w·f̂) f̂) / ‖f‖.
            for (j, &f) in fk.iter().enumerate().take(dz) {
                self.d_out[j * b + k] = -(w.get(k, j) - dot * f / n) / n / b as f32;
            }
        }
        self.learner.backward_step(&self.d_out);
        objective / b as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn unit_sphere_samples_have_norm_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut w = [0.0; 7];
        for _ in 0..20 {
            sample_unit_sphere(&mut rng, &mut w);
            assert!((w.iter().map(|v| v * v).sum::<f32>() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn feature_update_aligns_features_with_skills() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut f = ApsFeatures::new(2, &[16], 2, 1e-2, &mut rng).unwrap();
        let obs = Matrix::from_col_major(2, 2, vec![1.0, -1.0, 0.0, 0.0]);
        let w = Matrix::from_col_major(2, 2, vec![1.0, 0.0, 0.0, 1.0]);
        let first = f.update(&obs, &w);
        let mut last = first;
        for _ in 0..200 {
            last = f.update(&obs, &w);
        }
        assert!(last > 0.9 && last > first, "{first} → {last}");
    }
}
