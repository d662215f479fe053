//! The discriminator q_φ(z | φ(s)): an MLP from features to C logits, trained by cross-entropy on
//! replay batches labelled with the stored discrete skill (eq14), and the mutual-information reward
//! it gives, r^z = log C + log q_φ(z | φ(s_{t+1})) (eq13, with s_{t+1} as docs/method.md decides in
//! "Mutual-information reward r^z").

use super::learner::Learner;
use crate::nn::{Matrix, Mlp, NnError};

/// What one discriminator step saw.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiscriminatorStats {
    /// L(φ) (eq14) on the batch, before the step.
    pub loss: f64,
    /// Fraction of the batch whose most likely skill is its own, before the step.
    pub accuracy: f64,
}

#[derive(Clone, Debug)]
pub struct Discriminator {
    learner: Learner,
    /// ∂L/∂logits scratch.
    d_logits: Vec<f32>,
}

/// log softmax of row `k` of column-major `logits` (`batch × C`) into `out`.
fn log_softmax_row(logits: &Matrix, k: usize, out: &mut [f32]) {
    let c = logits.cols();
    let max = (0..c).map(|j| logits.get(k, j)).fold(f32::NEG_INFINITY, f32::max);
    let lse = max + (0..c).map(|j| (logits.get(k, j) - max).exp()).sum::<f32>().ln();
    for (j, o) in out.iter_mut().enumerate() {
        *o = logits.get(k, j) - lse;
    }
}

fn argmax(v: &[f32]) -> usize {
    v.iter().enumerate().fold((0, f32::NEG_INFINITY), |(bi, bv), (i, &x)| if x > bv { (i, x) } else { (bi, bv) }).0
}

impl Discriminator {
    /// An MLP `feature_dim → hidden… → num_skills`, PyTorch-initialised from `rng`.
    pub fn new(
        feature_dim: usize,
        hidden: &[usize],
        num_skills: usize,
        lr: f64,
        rng: &mut impl rand::Rng,
    ) -> Result<Self, NnError> {
        let learner = Learner::new(Mlp::new(feature_dim, hidden, num_skills)?, lr, rng)?;
        Ok(Self { learner, d_logits: Vec::new() })
    }

    pub fn learner(&self) -> &Learner {
        &self.learner
    }
    pub fn learner_mut(&mut self) -> &mut Learner {
        &mut self.learner
    }
    pub fn num_skills(&self) -> usize {
        self.learner.net().out_dim()
    }
    pub fn feature_dim(&self) -> usize {
        self.learner.net().in_dim()
    }

    /// log q_φ(· | φ) for every row of `features` (`batch × feature_dim`), row-major `batch × C`.
    pub fn log_probs(&mut self, features: &Matrix) -> Vec<f32> {
        let c = self.num_skills();
        let logits = self.learner.forward(features);
        let mut out = vec![0.0; logits.rows() * c];
        for (k, row) in out.chunks_exact_mut(c).enumerate() {
            log_softmax_row(logits, k, row);
        }
        out
    }

    /// r^z = log C + log q_φ(z_k | φ_k) (eq13) for each row into `out`.
    pub fn mi_reward(&mut self, features: &Matrix, skills: &[usize], out: &mut Vec<f32>) {
        let c = self.num_skills();
        let log_c = (c as f32).ln();
        let lp = self.log_probs(features);
        out.clear();
        out.extend(skills.iter().enumerate().map(|(k, &z)| log_c + lp[k * c + z]));
    }

    /// The most likely skill of each row.
    pub fn predict(&mut self, features: &Matrix) -> Vec<usize> {
        let c = self.num_skills();
        self.log_probs(features).chunks_exact(c).map(argmax).collect()
    }

    /// One Adam step on L(φ) = −(1/B) Σ_k log q_φ(z_k | φ_k) (eq14).
    pub fn update(&mut self, features: &Matrix, skills: &[usize]) -> DiscriminatorStats {
        let (b, c) = (features.rows(), self.num_skills());
        let logits = self.learner.forward(features);
        self.d_logits.resize(b * c, 0.0);
        let (mut loss, mut correct) = (0.0f64, 0usize);
        let mut lp = vec![0.0f32; c];
        for (k, &z) in skills.iter().enumerate() {
            log_softmax_row(logits, k, &mut lp);
            loss -= lp[z] as f64;
            correct += usize::from(argmax(&lp) == z);
            // ∂L/∂logit_j = (softmax_j − 𝟙[j = z]) / B.
            for (j, &l) in lp.iter().enumerate() {
                self.d_logits[j * b + k] = (l.exp() - if j == z { 1.0 } else { 0.0 }) / b as f32;
            }
        }
        self.learner.backward_step(&self.d_logits);
        DiscriminatorStats { loss: loss / b as f64, accuracy: correct as f64 / b as f64 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn log_softmax_rows_sum_to_one() {
        let logits = Matrix::from_col_major(2, 3, vec![1.0, 0.0, 2.0, 0.0, -1.0, 0.0]);
        let mut lp = [0.0; 3];
        log_softmax_row(&logits, 0, &mut lp);
        assert!((lp.iter().map(|l| l.exp()).sum::<f32>() - 1.0).abs() < 1e-6);
        assert!((lp[1] - (2.0 - (1f32.exp() + 2f32.exp() + (-1f32).exp()).ln())).abs() < 1e-6);
    }

    #[test]
    fn update_lowers_the_loss_on_a_fixed_batch() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut d = Discriminator::new(2, &[16], 2, 1e-2, &mut rng).unwrap();
        let x = Matrix::from_col_major(4, 2, vec![1.0, 1.0, -1.0, -1.0, 0.5, 0.4, -0.5, -0.4]);
        let z = [0, 0, 1, 1];
        let first = d.update(&x, &z).loss;
        let mut last = first;
        for _ in 0..100 {
            last = d.update(&x, &z).loss;
        }
        assert!(last < first * 0.5, "{last} vs {first}");
    }
}
