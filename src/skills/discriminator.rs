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
    /// log q_φ(· | φ) scratch (`batch × C`).
    log_p: Matrix,
}

/// log softmax of every row of column-major `logits` (`batch × C`) into `out` (same layout). Each
/// pass runs down whole columns, where a row at a time strides across them; each row's max and sum
/// still run over j in ascending order, so the values are those of a row at a time.
fn log_softmax_rows(logits: &Matrix, out: &mut Matrix) {
    let (b, c) = (logits.rows(), logits.cols());
    let mut max = vec![f32::NEG_INFINITY; b];
    for j in 0..c {
        max.iter_mut().zip(logits.col(j)).for_each(|(m, &x)| *m = m.max(x));
    }
    let mut lse = vec![0.0f32; b];
    for j in 0..c {
        lse.iter_mut().zip(&max).zip(logits.col(j)).for_each(|((s, &m), &x)| *s += (x - m).exp());
    }
    lse.iter_mut().zip(&max).for_each(|(s, &m)| *s = m + s.ln());
    out.resize(b, c);
    for j in 0..c {
        out.col_mut(j).iter_mut().zip(logits.col(j)).zip(&lse).for_each(|((o, &x), &l)| *o = x - l);
    }
}

/// The column of the largest entry of row `k` (the first, on ties).
fn argmax_row(m: &Matrix, k: usize) -> usize {
    (0..m.cols()).fold((0, f32::NEG_INFINITY), |(bi, bv), j| if m.get(k, j) > bv { (j, m.get(k, j)) } else { (bi, bv) }).0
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
        Ok(Self { learner, d_logits: Vec::new(), log_p: Matrix::default() })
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

    /// log q_φ(· | φ) for every row of `features` (`batch × feature_dim`), `batch × C`.
    fn log_probs(&mut self, features: &Matrix) -> &Matrix {
        let logits = self.learner.forward(features);
        log_softmax_rows(logits, &mut self.log_p);
        &self.log_p
    }

    /// r^z = log C + log q_φ(z_k | φ_k) (eq13) for each row into `out`.
    pub fn mi_reward(&mut self, features: &Matrix, skills: &[usize], out: &mut Vec<f32>) {
        let log_c = (self.num_skills() as f32).ln();
        let lp = self.log_probs(features);
        out.clear();
        out.extend(skills.iter().enumerate().map(|(k, &z)| log_c + lp.get(k, z)));
    }

    /// The most likely skill of each row.
    pub fn predict(&mut self, features: &Matrix) -> Vec<usize> {
        let lp = self.log_probs(features);
        (0..lp.rows()).map(|k| argmax_row(lp, k)).collect()
    }

    /// One Adam step on L(φ) = −(1/B) Σ_k log q_φ(z_k | φ_k) (eq14).
    pub fn update(&mut self, features: &Matrix, skills: &[usize]) -> DiscriminatorStats {
        let (b, c) = (features.rows(), self.num_skills());
        self.log_probs(features);
        let lp = &self.log_p;
        let (mut loss, mut correct) = (0.0f64, 0usize);
        for (k, &z) in skills.iter().enumerate() {
            loss -= lp.get(k, z) as f64;
            correct += usize::from(argmax_row(lp, k) == z);
        }
        // ∂L/∂logit_j = (softmax_j − 𝟙[j = z]) / B.
        self.d_logits.resize(b * c, 0.0);
        for (j, d) in self.d_logits.chunks_exact_mut(b).enumerate() {
            for ((d, &l), &z) in d.iter_mut().zip(lp.col(j)).zip(skills) {
                *d = (l.exp() - if j == z { 1.0 } else { 0.0 }) / b as f32;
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
        let mut lp = Matrix::default();
        log_softmax_rows(&logits, &mut lp);
        for k in 0..2 {
            assert!(((0..3).map(|j| lp.get(k, j).exp()).sum::<f32>() - 1.0).abs() < 1e-6);
        }
        assert!((lp.get(0, 1) - (2.0 - (1f32.exp() + 2f32.exp() + (-1f32).exp()).ln())).abs() < 1e-6);
        assert_eq!(argmax_row(&lp, 0), 1);
        assert_eq!(argmax_row(&lp, 1), 0, "a tie goes to the first");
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
