//! [`Mlp`]: a stack of [`Linear`] layers with ReLU between them, plain or D2RL.
//!
//! D2RL (Sinha et al. 2020) feeds the network input to every hidden layer: hidden layer `l > 0` sees
//! `[h_{l-1}, x]` (its output then goes through ReLU), while the first layer sees `x` and the output
//! layer sees only the last hidden `h`. This is the paper's 4 × 256 network for actors and critics.

use std::ops::Range;

#[cfg(test)]
use faer::Par;

use super::NnError;
use super::activation::relu_backward;
use super::linear::Linear;
use super::matrix::{Compute, Matrix};

/// Where one named tensor lives in a network's flat parameter slice, for checkpoints.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TensorSpec {
    pub name: String,
    /// PyTorch's convention: `[out, in]` for a weight, `[out]` for a bias.
    pub shape: Vec<usize>,
    pub range: Range<usize>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mlp {
    in_dim: usize,
    out_dim: usize,
    /// D2RL: the input is concatenated to every hidden layer's input.
    dense_input: bool,
    layers: Vec<Linear>,
    /// Start of each layer's parameters in the flat slice.
    offsets: Vec<usize>,
}

/// Activations a forward pass keeps for its backward pass, plus backward scratch. Sized by the first
/// forward at a batch size, then reused without allocation.
#[derive(Clone, Debug, Default)]
pub struct MlpCache {
    /// `inputs[l]`: what layer `l` read (`batch × in_l`); for hidden layers `l > 0` its first columns
    /// are the previous layer's ReLU output, written there directly by the forward pass.
    inputs: Vec<Matrix>,
    output: Matrix,
    /// Gradient with respect to each hidden layer's output (backward scratch).
    d_hidden: Vec<Matrix>,
}

impl MlpCache {
    /// The last forward pass's output (`batch × out`).
    pub fn output(&self) -> &Matrix {
        &self.output
    }
    /// The last hidden layer's post-ReLU activations (`batch × width`), e.g. for feature analyses.
    pub fn last_hidden(&self) -> &[f32] {
        let last = self.inputs.last().expect("forward ran");
        last.data()
    }
}

impl Mlp {
    /// A plain MLP `in → hidden[0] → … → out`.
    pub fn new(in_dim: usize, hidden: &[usize], out_dim: usize) -> Result<Self, NnError> {
        Self::build(in_dim, hidden, out_dim, false)
    }

    /// A D2RL network with `depth` hidden layers of `width` units.
    pub fn d2rl(in_dim: usize, width: usize, depth: usize, out_dim: usize) -> Result<Self, NnError> {
        if depth == 0 {
            return Err(NnError::ZeroSize { what: "depth" });
        }
        Self::build(in_dim, &vec![width; depth], out_dim, true)
    }

    fn build(in_dim: usize, hidden: &[usize], out_dim: usize, dense_input: bool) -> Result<Self, NnError> {
        if in_dim == 0 {
            return Err(NnError::ZeroSize { what: "input dimension" });
        }
        if out_dim == 0 {
            return Err(NnError::ZeroSize { what: "output dimension" });
        }
        if hidden.contains(&0) {
            return Err(NnError::ZeroSize { what: "hidden width" });
        }
        let mut layers = Vec::with_capacity(hidden.len() + 1);
        let mut prev = in_dim;
        for (l, &h) in hidden.iter().enumerate() {
            let extra = if dense_input && l > 0 { in_dim } else { 0 };
            layers.push(Linear::new(prev + extra, h));
            prev = h;
        }
        layers.push(Linear::new(prev, out_dim));
        let mut offsets = Vec::with_capacity(layers.len());
        let mut at = 0;
        for l in &layers {
            offsets.push(at);
            at += l.param_count();
        }
        Ok(Self { in_dim, out_dim, dense_input, layers, offsets })
    }

    pub fn in_dim(&self) -> usize {
        self.in_dim
    }
    pub fn out_dim(&self) -> usize {
        self.out_dim
    }
    pub fn is_d2rl(&self) -> bool {
        self.dense_input
    }
    pub fn layers(&self) -> &[Linear] {
        &self.layers
    }

    pub fn param_count(&self) -> usize {
        self.layers.iter().map(Linear::param_count).sum()
    }

    fn layer_params<'a>(&self, p: &'a [f32], l: usize) -> &'a [f32] {
        &p[self.offsets[l]..self.offsets[l] + self.layers[l].param_count()]
    }

    /// The column where the network input starts in layer `l`'s input, if that layer sees it.
    fn input_offset(&self, l: usize) -> Option<usize> {
        let hidden = self.layers.len() - 1;
        match l {
            0 => Some(0),
            l if self.dense_input && l < hidden => Some(self.layers[l - 1].out_dim),
            _ => None,
        }
    }

    /// PyTorch-default initialisation of every layer, in order.
    pub fn init(&self, p: &mut [f32], rng: &mut impl rand::Rng) {
        for (l, layer) in self.layers.iter().enumerate() {
            layer.init(&mut p[self.offsets[l]..], rng);
        }
    }

    /// Names, shapes and ranges of the tensors in the flat slice: `{prefix}.{l}.weight` / `.bias`.
    pub fn tensors(&self, prefix: &str) -> Vec<TensorSpec> {
        let mut out = Vec::with_capacity(2 * self.layers.len());
        for (l, layer) in self.layers.iter().enumerate() {
            let w = self.offsets[l]..self.offsets[l] + layer.weight_len();
            let b = w.end..w.end + layer.out_dim;
            out.push(TensorSpec {
                name: format!("{prefix}.{l}.weight"),
                shape: vec![layer.out_dim, layer.in_dim],
                range: w,
            });
            out.push(TensorSpec { name: format!("{prefix}.{l}.bias"), shape: vec![layer.out_dim], range: b });
        }
        out
    }

    /// Multiply-adds of one forward pass per sample (× 2 × batch for FLOPs).
    pub fn macs_per_sample(&self) -> usize {
        self.layers.iter().map(Linear::weight_len).sum()
    }

    fn ensure_cache(&self, cache: &mut MlpCache, batch: usize) {
        let n = self.layers.len();
        cache.inputs.resize_with(n, Matrix::default);
        cache.d_hidden.resize_with(n - 1, Matrix::default);
        for (l, layer) in self.layers.iter().enumerate() {
            cache.inputs[l].resize(batch, layer.in_dim);
            if l + 1 < n {
                cache.d_hidden[l].resize(batch, layer.out_dim);
            }
        }
        cache.output.resize(batch, self.out_dim);
    }

    /// Forward pass on the input given as column blocks `parts` (concatenated along features, e.g.
    /// `[obs, action]` for a critic; all with the same number of rows). Returns the output.
    pub fn forward<'c>(&self, p: &[f32], parts: &[&Matrix], cache: &'c mut MlpCache, compute: impl Into<Compute>) -> &'c Matrix {
        let compute = compute.into();
        let batch = parts[0].rows();
        debug_assert_eq!(parts.iter().map(|m| m.cols()).sum::<usize>(), self.in_dim, "input width");
        self.ensure_cache(cache, batch);
        for l in 0..self.layers.len() {
            if let Some(off) = self.input_offset(l) {
                let mut col = off;
                for part in parts {
                    debug_assert_eq!(part.rows(), batch);
                    cache.inputs[l].cols_slice_mut(col, part.cols()).copy_from_slice(part.data());
                    col += part.cols();
                }
            }
        }
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            let (done, rest) = cache.inputs.split_at_mut(l + 1);
            let y = if l < last { rest[0].cols_slice_mut(0, layer.out_dim) } else { cache.output.data_mut() };
            if l < last {
                layer.forward_relu(self.layer_params(p, l), done[l].view(), y, compute);
            } else {
                layer.forward(self.layer_params(p, l), done[l].view(), y, compute);
            }
        }
        &cache.output
    }

    /// Backward pass for the last forward through `cache`, given `d_out = ∂L/∂output`.
    /// Adds `∂L/∂p` into `grad` when given (a critic seen from the actor needs none). When `d_input`
    /// is `(first, dst)`, writes `∂L/∂x` for input columns `first..first + dst.cols()` into `dst`.
    ///
    /// With `compute.par` of two or more threads, each layer's weight gradient runs beside the gradient it
    /// sends down (both read only that layer's upstream gradient): two products of about the same
    /// size, so two cores halve the time where faer alone gains little at these sizes. Every
    /// product itself stays sequential, so the result is the same for every thread count.
    pub fn backward(
        &self,
        p: &[f32],
        cache: &mut MlpCache,
        d_out: &[f32],
        mut grad: Option<&mut [f32]>,
        mut d_input: Option<(usize, &mut Matrix)>,
        compute: impl Into<Compute>,
    ) {
        let compute = compute.into();
        let parallel = compute.par.degree() > 1;
        let last = self.layers.len() - 1;
        let mut input_written = false;
        for l in (0..=last).rev() {
            let layer = &self.layers[l];
            let pl = self.layer_params(p, l);
            let (before, from_l) = cache.d_hidden.split_at_mut(l.min(last));
            let dy: &[f32] = if l == last { d_out } else { from_l[0].data() };
            let x = &cache.inputs[l];
            let weights = grad.as_deref_mut().map(|g| &mut g[self.offsets[l]..]);
            let has_weight_grad = weights.is_some();
            let weight_grad = move || {
                if let Some(g) = weights {
                    layer.backward_params(x.view(), dy, g, compute.sequential());
                }
            };
            let to_input = self.input_offset(l).zip(d_input.as_mut()).map(|(off, (first, dst))| (off + *first, dst));
            let below = (l > 0).then(|| (before[l - 1].data_mut(), self.layers[l - 1].out_dim));
            let has_data_grad = to_input.is_some() || below.is_some();
            let accumulate_input = input_written;
            input_written |= to_input.is_some();
            let data_grad = move || {
                if let Some((first, dst)) = to_input {
                    layer.backward_input(pl, dy, first, dst.data_mut(), accumulate_input, compute.sequential());
                }
                if let Some((dh, width)) = below {
                    layer.backward_input(pl, dy, 0, dh, false, compute.sequential());
                    relu_backward(dh, x.cols_slice(0, width));
                }
            };
            // Only two halves with work are worth a second thread (the first layer has nothing to
            // send down unless an input gradient is asked for; a critic seen from the actor has no
            // weight gradient).
            if parallel && has_data_grad && has_weight_grad {
                rayon::join(weight_grad, data_grad);
            } else {
                weight_grad();
                data_grad();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d2rl_layer_shapes_concatenate_the_input() {
        let net = Mlp::d2rl(66, 256, 4, 12).unwrap();
        let dims: Vec<_> = net.layers().iter().map(|l| (l.in_dim, l.out_dim)).collect();
        assert_eq!(dims, vec![(66, 256), (322, 256), (322, 256), (322, 256), (256, 12)]);
        let plain = Mlp::new(5, &[8, 8], 2).unwrap();
        let dims: Vec<_> = plain.layers().iter().map(|l| (l.in_dim, l.out_dim)).collect();
        assert_eq!(dims, vec![(5, 8), (8, 8), (8, 2)]);
    }

    #[test]
    fn zero_sizes_are_errors() {
        assert!(Mlp::new(0, &[4], 1).is_err());
        assert!(Mlp::new(3, &[0], 1).is_err());
        assert!(Mlp::d2rl(3, 4, 0, 1).is_err());
    }

    #[test]
    fn tensors_tile_the_flat_parameters() {
        let net = Mlp::d2rl(3, 4, 2, 1).unwrap();
        let t = net.tensors("q");
        assert_eq!(t[0].name, "q.0.weight");
        assert_eq!(t[0].shape, vec![4, 3]);
        assert_eq!(t.last().unwrap().range.end, net.param_count());
        assert!(t.windows(2).all(|w| w[0].range.end == w[1].range.start));
    }

    #[test]
    fn the_two_thread_backward_gives_the_same_bits() {
        use rand::SeedableRng;
        let net = Mlp::d2rl(7, 16, 3, 4).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut p = vec![0.0; net.param_count()];
        net.init(&mut p, &mut rng);
        let x = Matrix::from_col_major(9, 7, (0..63).map(|i| ((i * 13 % 17) as f32 - 8.0) * 0.1).collect());
        let d_out: Vec<f32> = (0..36).map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.1).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let run = |par: Par| {
            let mut cache = MlpCache::default();
            let (mut grad, mut dx) = (vec![0.0f32; net.param_count()], Matrix::zeros(9, 3));
            net.forward(&p, &[&x], &mut cache, Par::Seq);
            pool.install(|| net.backward(&p, &mut cache, &d_out, Some(&mut grad), Some((2, &mut dx)), par));
            (grad, dx.data().to_vec())
        };
        let (seq, compute) = (run(Par::Seq), run(Par::rayon(2)));
        assert!(seq.0.iter().any(|&g| g != 0.0) && seq.1.iter().any(|&g| g != 0.0));
        assert_eq!(seq, compute);
    }
}
