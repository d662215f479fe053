//! [`Linear`]: `y = x W + b`, with its gradients.
//!
//! The layer is a shape; its numbers are a slice `p` of `in · out + out` floats: the weight `W`
//! (`in × out`, column-major, which is byte-for-byte PyTorch's row-major `[out, in]` weight) then the
//! bias `b` (`out`).

use faer::MatRef;
#[cfg(test)]
use faer::Par;
use rand::RngExt;

use super::activation::relu_forward;
use super::matrix::{Compute, Precision, gemm};
use super::simd::vectorized;

/// A sum the compiler can vectorise: 16 independent partial sums (a plain `iter().sum()` of f32 is
/// one serial dependency chain, since float addition may not be reordered). The 16 sums are written
/// out, so any vector width gives the same bits (`nn::simd`).
#[inline(always)]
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

/// The depth of one of faer's K blocks on x86 with AVX2 (faer 0.24): a product with more inputs adds
/// into its destination once per block.
const FAER_K_BLOCK: usize = 512;

/// `g[c] += Σ_rows dy[:, c]`: the bias gradient. Always inlined, for [`vectorized`]'s wide copy.
#[inline(always)]
fn add_column_sums(g: &mut [f32], dy: &[f32], batch: usize) {
    for (g, col) in g.iter_mut().zip(dy.chunks_exact(batch)) {
        *g += sum(col);
    }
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
        self.forward_activated(p, x, y, compute.into(), false);
    }

    /// `y = relu(x W + b)`: a hidden layer, with the bias and the ReLU in one pass.
    pub fn forward_relu(&self, p: &[f32], x: MatRef<'_, f32>, y: &mut [f32], compute: impl Into<Compute>) {
        self.forward_activated(p, x, y, compute.into(), true);
    }

    fn forward_activated(&self, p: &[f32], x: MatRef<'_, f32>, y: &mut [f32], compute: Compute, relu: bool) {
        let batch = x.nrows();
        debug_assert_eq!(x.ncols(), self.in_dim);
        let bias = self.bias(p);
        // Where faer adds a product's sum to the destination once, after its loop over K, the
        // product can come first and the bias (and the clamp) follow in one pass: the bits of
        // starting from the bias, without the fill's pass. That holds while K fits one of faer's K
        // blocks (512 on x86 with AVX2); a one-column product (faer's matrix–vector kernel), a one-row
        // K (a fused multiply–add) and the tiles start their sums from the destination. Elsewhere the
        // bias goes in first (docs/machine-time.md, "Bias and ReLU after the product").
        if compute.precision == Precision::F32 && self.out_dim > 1 && (2..=FAER_K_BLOCK).contains(&self.in_dim) {
            gemm(faer::MatMut::from_column_major_slice_mut(y, batch, self.out_dim), false, x, self.weight(p), compute);
            vectorized(|| {
                for (col, &b) in y.chunks_exact_mut(batch).zip(bias) {
                    if relu {
                        col.iter_mut().for_each(|v| *v = (*v + b).max(0.0));
                    } else {
                        col.iter_mut().for_each(|v| *v += b);
                    }
                }
            });
        } else {
            for (col, &b) in y.chunks_exact_mut(batch).zip(bias) {
                col.fill(b);
            }
            gemm(faer::MatMut::from_column_major_slice_mut(y, batch, self.out_dim), true, x, self.weight(p), compute);
            if relu {
                relu_forward(y);
            }
        }
    }

    /// Adds the parameter gradients for upstream `dy` (`batch × out`) at input `x` into `grad`
    /// (laid out like `p`): `dW += xᵀ dy`, `db += Σ_rows dy`.
    pub fn backward_params(&self, x: MatRef<'_, f32>, dy: &[f32], grad: &mut [f32], compute: impl Into<Compute>) {
        let batch = x.nrows();
        let (gw, gb) = grad[..self.param_count()].split_at_mut(self.weight_len());
        let dy_m = MatRef::from_column_major_slice(dy, batch, self.out_dim);
        let gw = faer::MatMut::from_column_major_slice_mut(gw, self.in_dim, self.out_dim);
        gemm(gw, true, x.transpose(), dy_m, compute);
        vectorized(
            #[inline(always)]
            || add_column_sums(gb, dy, batch),
        );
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

    /// The bias added after the product gives the bits of a product accumulated onto the bias (what
    /// every run before the fold computed), with and without the ReLU, at the shapes our networks
    /// use: batch 1 (acting) and 256 (updates), one-column heads, K = 1, and K on both sides of one of
    /// faer's blocks.
    #[test]
    fn bias_after_the_product_keeps_the_bits_of_bias_first() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (batch, in_dim, out_dim) in [
            (1, 66, 128),
            (256, 200, 128),
            (256, 128, 1),
            (3, 1, 6),
            (256, 128, 12),
            (5, 2, 2),
            (256, 512, 64),
            (256, 513, 64),
        ] {
            let l = Linear::new(in_dim, out_dim);
            let mut p = vec![0.0; l.param_count()];
            l.init(&mut p, &mut rng);
            // Half the inputs zero, as after a ReLU.
            let x: Vec<f32> = (0..batch * in_dim).map(|_| (rng.random::<f32>() - 0.5).max(0.0)).collect();
            let x = MatRef::from_column_major_slice(&x, batch, in_dim);
            let mut want = vec![0.0; batch * out_dim];
            for (col, &b) in want.chunks_exact_mut(batch).zip(l.bias(&p)) {
                col.fill(b);
            }
            gemm(faer::MatMut::from_column_major_slice_mut(&mut want, batch, out_dim), true, x, l.weight(&p), Par::Seq);
            let mut y = vec![f32::NAN; batch * out_dim];
            l.forward(&p, x, &mut y, Par::Seq);
            assert!(y.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "{batch}×{in_dim}×{out_dim}");
            relu_forward(&mut want);
            l.forward_relu(&p, x, &mut y, Par::Seq);
            assert!(y.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "relu {batch}×{in_dim}×{out_dim}");
            if want.len() >= 128 {
                assert!(want.iter().any(|&v| v == 0.0) && want.iter().any(|&v| v > 0.0), "the ReLU clamps some");
            }
        }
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
