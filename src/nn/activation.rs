//! ReLU, in place on contiguous slices (vectorized for the CPU at hand: `nn::simd`).

use super::simd::vectorized;

/// `x ← max(x, 0)`.
pub fn relu_forward(x: &mut [f32]) {
    vectorized(|| {
        for v in x {
            *v = v.max(0.0);
        }
    })
}

/// Given `y = relu(x)`, turns `dy` into `dx`: the gradient passes where `y > 0` and is 0 elsewhere
/// (the subgradient at 0 is taken as 0, as PyTorch does).
pub fn relu_backward(dy: &mut [f32], y: &[f32]) {
    debug_assert_eq!(dy.len(), y.len());
    vectorized(|| {
        for (d, &out) in dy.iter_mut().zip(y) {
            // A select, not a branch, so the loop vectorises.
            *d = if out > 0.0 { *d } else { 0.0 };
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_clamps_negatives_and_backward_masks() {
        let mut x = vec![-1.0, 0.0, 2.0];
        relu_forward(&mut x);
        assert_eq!(x, vec![0.0, 0.0, 2.0]);
        let mut d = vec![5.0, 5.0, 5.0];
        relu_backward(&mut d, &x);
        assert_eq!(d, vec![0.0, 0.0, 5.0]);
    }
}
