//! [`Linear`]: `y = x W + b`, with its gradients.
//!
//! The layer is a shape; its numbers are a slice `p` of `in · out + out` floats: the weight `W`
//! (`in × out`, column-major, which is byte-for-byte PyTorch's row-major `[out, in]` weight) then the
//! bias `b` (`out`).

use faer::MatRef;
#[cfg(test)]
use faer::Par;
use rand::RngExt;

use super::matrix::{Compute, gemm};

/// A sum the compiler can vectorise: 16 independent partial sums (a plain `iter().sum()` of f32 is
/// one serial dependency chain, since float addition may not be reordered).
fn sum(v: &[f32]) -> f32 {
    let mut acc = [0.0f32; 16];
    let chunks = v.chunks_exact(16);
    let tail: f32 = chunks.remainder().iter().sum();
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    acc.iter().sum::<f32>() + tail
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Linear {
    pub in_dim: usize,
    pub out_dim: usize,
}

impl Linear {
    pub fn new(in_dim: usize, out_dim: usize) -> Self {
        Self { in_dim, out_dim }
    }

    pub fn weight_len(&self) -> usize {
        self.in_dim * self.out_dim
    }

    pub fn param_count(&self) -> usize {
        self.weight_len() + self.out_dim
    }

    /// The weight as an `in × out` matrix view.
    pub fn weight<'a>(&self, p: &'a [f32]) -> MatRef<'a, f32> {
        MatRef::from_column_major_slice(&p[..self.weight_len()], self.in_dim, self.out_dim)
    }

    pub fn bias<'a>(&self, p: &'a [f32]) -> &'a [f32] {
        &p[self.weight_len()..self.param_count()]
    }

    /// PyTorch's default `nn.Linear` initialisation: `kaiming_uniform_(a = √5)` for the weight, which
    /// is U(−1/√fan_in, 1/√fan_in), and the same bound for the bias.
    pub fn init(&self, p: &mut [f32], rng: &mut impl rand::Rng) {
        let bound = 1.0 / (self.in_dim as f32).sqrt();
        for v in &mut p[..self.param_count()] {
            *v = (2.0 * rng.random::<f32>() - 1.0) * bound;
        }
    }

    /// `y = x W + b` for a batch `x` (`batch × in`) into `y` (`batch × out`, contiguous columns).
    pub fn forward(&self, p: &[f32], x: MatRef<'_, f32>, y: &mut [f32], compute: impl Into<Compute>) {
        let batch = x.nrows();
        debug_assert_eq!(x.ncols(), self.in_dim);
        // Start from the bias, then accumulate the product: one pass, no temporary.
        for (col, &b) in y.chunks_exact_mut(batch).zip(self.bias(p)) {
            col.fill(b);
        }
        let y = faer::MatMut::from_column_major_slice_mut(y, batch, self.out_dim);
        gemm(y, true, x, self.weight(p), compute);
    }

    /// Adds the parameter gradients for upstream `dy` (`batch × out`) at input `x` into `grad`
    /// (laid out like `p`): `dW += xᵀ dy`, `db += Σ_rows dy`.
    pub fn backward_params(&self, x: MatRef<'_, f32>, dy: &[f32], grad: &mut [f32], compute: impl Into<Compute>) {
        let batch = x.nrows();
        let (gw, gb) = grad[..self.param_count()].split_at_mut(self.weight_len());
        let dy_m = MatRef::from_column_major_slice(dy, batch, self.out_dim);
        let gw = faer::MatMut::from_column_major_slice_mut(gw, self.in_dim, self.out_dim);
        gemm(gw, true, x.transpose(), dy_m, compute);
        for (g, col) in gb.iter_mut().zip(dy.chunks_exact(batch)) {
            *g += sum(col);
        }
    }

    /// The gradient with respect to input columns `first..first + n` only: `dx = dy W[first.., :]ᵀ`
    /// into `dx` (`batch × n`, contiguous), replacing or adding. Restricting the columns skips the
    /// work for inputs nobody needs a gradient of (D2RL's repeated input, a critic's observation).
    pub fn backward_input(
        &self,
        p: &[f32],
        dy: &[f32],
        first: usize,
        dx: &mut [f32],
        accumulate: bool,
        compute: impl Into<Compute>,
    ) {
        let batch = dy.len() / self.out_dim;
        let n = dx.len() / batch;
        let w_rows = self.weight(p).subrows(first, n);
        let dy_m = MatRef::from_column_major_slice(dy, batch, self.out_dim);
        let dx = faer::MatMut::from_column_major_slice_mut(dx, batch, n);
        gemm(dx, accumulate, dy_m, w_rows.transpose(), compute);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn forward_matches_a_hand_product() {
        let l = Linear::new(2, 3);
        // W (2×3 col-major): columns (1,2), (3,4), (5,6); b = (0.5, -1, 0).
        let p = vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.5, -1.0, 0.0];
        let x = [1.0f32, -1.0]; // one sample (1, -1)
        let mut y = vec![0.0; 3];
        l.forward(&p, MatRef::from_column_major_slice(&x, 1, 2), &mut y, Par::Seq);
        assert_eq!(y, vec![1.0 - 2.0 + 0.5, 3.0 - 4.0 - 1.0, 5.0 - 6.0]);
    }

    #[test]
    fn init_stays_within_the_pytorch_bound_and_is_seeded() {
        let l = Linear::new(16, 8);
        let mut a = vec![0.0; l.param_count()];
        let mut b = a.clone();
        l.init(&mut a, &mut ChaCha8Rng::seed_from_u64(1));
        l.init(&mut b, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
        assert!(a.iter().all(|v| v.abs() <= 0.25));
        assert!(a.iter().any(|v| v.abs() > 0.2), "draws should fill the range");
    }
}
