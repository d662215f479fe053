//! [`Network`]: what a learner needs from a network (shape, init, named tensors, forward, backward),
//! implemented by [`Mlp`] and by [`TwoTower`].
//!
//! [`TwoTower`] is the paper's task-training network (docs/method.md "Two-tower networks"): the
//! proprioceptive columns of the input go through a D2RL tower, the task-feature columns `s^e`
//! through a small plain tower, the two towers' (ReLU) outputs are concatenated, and a head (an MLP)
//! maps them to the output. The head needs hidden layers: a linear head would make the output a sum
//! f(s, z) + g(s^e), unable to express that which skill pays depends on the task features. Which input columns are `s^e` is a contiguous range fixed at build time,
//! so callers keep passing the input as column blocks in their natural order (`[s, s^e, z, i]`).

use std::ops::Range;


use super::NnError;
use super::activation::{relu_backward, relu_forward};
use super::matrix::{Compute, Matrix};
use super::mlp::{Mlp, MlpCache, TensorSpec};

/// What a forward pass keeps for its backward pass, and its output.
pub trait NetworkCache: Clone + std::fmt::Debug + Default + Send + Sync {
    /// The last forward pass's output (`batch × out`).
    fn output(&self) -> &Matrix;
}

/// A differentiable network over a flat parameter slice (see the `nn` module conventions).
pub trait Network: Clone + std::fmt::Debug + Send + Sync {
    type Cache: NetworkCache;
    fn in_dim(&self) -> usize;
    fn out_dim(&self) -> usize;
    fn param_count(&self) -> usize;
    /// PyTorch-default initialisation of every layer.
    fn init<R: rand::Rng>(&self, p: &mut [f32], rng: &mut R);
    /// Names, shapes and ranges of the tensors in the flat slice, for checkpoints.
    fn tensors(&self, prefix: &str) -> Vec<TensorSpec>;
    /// Forward pass on the input given as column blocks `parts`; returns the output.
    fn forward<'c>(&self, p: &[f32], parts: &[&Matrix], cache: &'c mut Self::Cache, compute: impl Into<Compute>) -> &'c Matrix;
    /// Backward pass for the last forward through `cache` (same contract as [`Mlp::backward`]).
    fn backward(
        &self,
        p: &[f32],
        cache: &mut Self::Cache,
        d_out: &[f32],
        grad: Option<&mut [f32]>,
        d_input: Option<(usize, &mut Matrix)>,
        compute: impl Into<Compute>,
    );
}

impl NetworkCache for MlpCache {
    fn output(&self) -> &Matrix {
        MlpCache::output(self)
    }
}

impl NetworkCache for TwoTowerCache {
    fn output(&self) -> &Matrix {
        self.head.output()
    }
}

impl Network for Mlp {
    type Cache = MlpCache;
    fn in_dim(&self) -> usize {
        Mlp::in_dim(self)
    }
    fn out_dim(&self) -> usize {
        Mlp::out_dim(self)
    }
    fn param_count(&self) -> usize {
        Mlp::param_count(self)
    }
    fn init<R: rand::Rng>(&self, p: &mut [f32], rng: &mut R) {
        Mlp::init(self, p, rng)
    }
    fn tensors(&self, prefix: &str) -> Vec<TensorSpec> {
        Mlp::tensors(self, prefix)
    }
    fn forward<'c>(&self, p: &[f32], parts: &[&Matrix], cache: &'c mut MlpCache, compute: impl Into<Compute>) -> &'c Matrix {
        let compute = compute.into();
        Mlp::forward(self, p, parts, cache, compute)
    }
    fn backward(
        &self,
        p: &[f32],
        cache: &mut MlpCache,
        d_out: &[f32],
        grad: Option<&mut [f32]>,
        d_input: Option<(usize, &mut Matrix)>,
        compute: impl Into<Compute>,
    ) {
        let compute = compute.into();
        Mlp::backward(self, p, cache, d_out, grad, d_input, compute)
    }
}

/// Width and depth of one tower: `depth` layers of `width` units, each followed by ReLU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TowerShape {
    pub width: usize,
    pub depth: usize,
}

/// Two towers and an MLP head (see the module comment). Parameters: `[main | side | head]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TwoTower {
    in_dim: usize,
    /// Input columns read by the side tower; every other column goes to the main tower, in order.
    side_cols: Range<usize>,
    /// D2RL; its output layer is the tower's last layer (ReLU applied here).
    main: Mlp,
    /// Plain MLP; `None` when `side_cols` is empty (an environment without task features).
    side: Option<Mlp>,
    head: Mlp,
}

#[derive(Clone, Debug, Default)]
pub struct TwoTowerCache {
    main_in: Matrix,
    side_in: Matrix,
    main: MlpCache,
    side: MlpCache,
    /// `[relu(main out), relu(side out)]`, the head's input.
    head_in: Matrix,
    head: MlpCache,
    d_head_in: Matrix,
}

/// A tower as an [`Mlp`]: `depth − 1` hidden layers and an output layer of `width` (ReLU added by
/// the caller), dense-input (D2RL) when asked.
fn tower(in_dim: usize, shape: TowerShape, d2rl: bool) -> Result<Mlp, NnError> {
    if shape.depth == 0 {
        return Err(NnError::ZeroSize { what: "tower depth" });
    }
    match (d2rl, shape.depth) {
        (true, d) if d > 1 => Mlp::d2rl(in_dim, shape.width, d - 1, shape.width),
        _ => Mlp::new(in_dim, &vec![shape.width; shape.depth - 1], shape.width),
    }
}

impl TwoTower {
    /// `in_dim` input columns, of which `side_cols` feed the plain `side` tower and the rest the D2RL
    /// `main` tower; the head (hidden layers `head_hidden`, ReLU) maps both towers' outputs to
    /// `out_dim`.
    pub fn new(
        in_dim: usize,
        side_cols: Range<usize>,
        main: TowerShape,
        side: TowerShape,
        head_hidden: &[usize],
        out_dim: usize,
    ) -> Result<Self, NnError> {
        if side_cols.end > in_dim || side_cols.start > side_cols.end || side_cols.len() == in_dim {
            return Err(NnError::ZeroSize {
                what: "main tower input (side columns cover the input or lie outside it)",
            });
        }
        let main_net = tower(in_dim - side_cols.len(), main, true)?;
        let side_net = if side_cols.is_empty() { None } else { Some(tower(side_cols.len(), side, false)?) };
        let head_in = main.width + side_net.as_ref().map_or(0, |s| s.out_dim());
        let head = Mlp::new(head_in, head_hidden, out_dim)?;
        Ok(Self { in_dim, side_cols, main: main_net, side: side_net, head })
    }

    pub fn side_cols(&self) -> Range<usize> {
        self.side_cols.clone()
    }

    fn side_params(&self) -> usize {
        self.side.as_ref().map_or(0, Mlp::param_count)
    }

    /// Splits `[main | side | head]`.
    fn split<'a>(&self, p: &'a [f32]) -> (&'a [f32], &'a [f32], &'a [f32]) {
        let (main, rest) = p.split_at(self.main.param_count());
        let (side, head) = rest.split_at(self.side_params());
        (main, side, head)
    }

    fn split_mut<'a>(&self, p: &'a mut [f32]) -> (&'a mut [f32], &'a mut [f32], &'a mut [f32]) {
        let (main, rest) = p.split_at_mut(self.main.param_count());
        let (side, head) = rest.split_at_mut(self.side_params());
        (main, side, head)
    }
}

impl Network for TwoTower {
    type Cache = TwoTowerCache;

    fn in_dim(&self) -> usize {
        self.in_dim
    }
    fn out_dim(&self) -> usize {
        self.head.out_dim()
    }
    fn param_count(&self) -> usize {
        self.main.param_count() + self.side_params() + self.head.param_count()
    }

    fn init<R: rand::Rng>(&self, p: &mut [f32], rng: &mut R) {
        let (main, side, head) = self.split_mut(p);
        self.main.init(main, rng);
        if let Some(s) = &self.side {
            s.init(side, rng);
        }
        self.head.init(head, rng);
    }

    fn tensors(&self, prefix: &str) -> Vec<TensorSpec> {
        let shift = |specs: Vec<TensorSpec>, by: usize| {
            specs.into_iter().map(move |s| TensorSpec { range: s.range.start + by..s.range.end + by, ..s })
        };
        let pm = self.main.param_count();
        let mut out: Vec<TensorSpec> = shift(self.main.tensors(&format!("{prefix}.main")), 0).collect();
        if let Some(s) = &self.side {
            out.extend(shift(s.tensors(&format!("{prefix}.task")), pm));
        }
        out.extend(shift(self.head.tensors(&format!("{prefix}.head")), pm + self.side_params()));
        out
    }

    fn forward<'c>(&self, p: &[f32], parts: &[&Matrix], cache: &'c mut TwoTowerCache, compute: impl Into<Compute>) -> &'c Matrix {
        let compute = compute.into();
        let batch = parts[0].rows();
        debug_assert_eq!(parts.iter().map(|m| m.cols()).sum::<usize>(), self.in_dim, "input width");
        let side_dim = self.side_cols.len();
        cache.main_in.resize(batch, self.in_dim - side_dim);
        cache.side_in.resize(batch, side_dim);
        // Route each input column to its tower (column-major: each column is a contiguous copy).
        let mut col = 0;
        for part in parts {
            for c in 0..part.cols() {
                let dst = match col {
                    x if self.side_cols.contains(&x) => cache.side_in.col_mut(x - self.side_cols.start),
                    x if x < self.side_cols.start => cache.main_in.col_mut(x),
                    x => cache.main_in.col_mut(x - side_dim),
                };
                dst.copy_from_slice(part.col(c));
                col += 1;
            }
        }
        let (pm, ps, ph) = self.split(p);
        let mw = self.main.out_dim();
        let sw = self.side.as_ref().map_or(0, Mlp::out_dim);
        cache.head_in.resize(batch, mw + sw);
        let main_out = self.main.forward(pm, &[&cache.main_in], &mut cache.main, compute);
        cache.head_in.cols_slice_mut(0, mw).copy_from_slice(main_out.data());
        if let Some(s) = &self.side {
            let side_out = s.forward(ps, &[&cache.side_in], &mut cache.side, compute);
            cache.head_in.cols_slice_mut(mw, sw).copy_from_slice(side_out.data());
        }
        relu_forward(cache.head_in.data_mut());
        self.head.forward(ph, &[&cache.head_in], &mut cache.head, compute)
    }

    fn backward(
        &self,
        p: &[f32],
        cache: &mut TwoTowerCache,
        d_out: &[f32],
        grad: Option<&mut [f32]>,
        d_input: Option<(usize, &mut Matrix)>,
        compute: impl Into<Compute>,
    ) {
        let compute = compute.into();
        let (pm, ps, ph) = self.split(p);
        let (mut gm, mut gs, mut gh) = match grad {
            Some(g) => {
                let (a, b, c) = self.split_mut(g);
                (Some(a), Some(b), Some(c))
            }
            None => (None, None, None),
        };
        let batch = cache.head_in.rows();
        cache.d_head_in.resize(batch, cache.head_in.cols());
        self.head.backward(ph, &mut cache.head, d_out, gh.take(), Some((0, &mut cache.d_head_in)), compute);
        relu_backward(cache.d_head_in.data_mut(), cache.head_in.data());
        // Which tower holds the requested input columns (a range may not straddle the towers).
        let side = self.side_cols.clone();
        let (in_side, first) = match &d_input {
            Some((first, dst)) => {
                let range = *first..*first + dst.cols();
                let inside = side.contains(&range.start);
                assert!(
                    range.is_empty()
                        || (inside && range.end <= side.end)
                        || range.end <= side.start
                        || range.start >= side.end,
                    "TwoTower::backward: input gradient range {range:?} straddles the side columns {side:?}"
                );
                (
                    inside,
                    if inside {
                        range.start - side.start
                    } else if range.start < side.start {
                        range.start
                    } else {
                        range.start - side.len()
                    },
                )
            }
            None => (false, 0),
        };
        let mw = self.main.out_dim();
        let mut d_input = d_input;
        let main_d_input = if in_side { None } else { d_input.as_mut().map(|(_, dst)| (first, &mut **dst)) };
        self.main.backward(pm, &mut cache.main, cache.d_head_in.cols_slice(0, mw), gm.take(), main_d_input, compute);
        if let Some(s) = &self.side {
            let side_d_input = if in_side { d_input.as_mut().map(|(_, dst)| (first, &mut **dst)) } else { None };
            if gs.is_some() || side_d_input.is_some() {
                let sw = s.out_dim();
                s.backward(ps, &mut cache.side, cache.d_head_in.cols_slice(mw, sw), gs.take(), side_d_input, compute);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn towers_split_the_input_and_tile_the_parameters() {
        let shape = |width, depth| TowerShape { width, depth };
        let net = TwoTower::new(10, 4..7, shape(8, 4), shape(5, 2), &[6], 3).unwrap();
        // Main tower: 7 columns (s then z, i), D2RL 3 hidden + output layer of 8.
        let main: Vec<_> = net.main.layers().iter().map(|l| (l.in_dim, l.out_dim)).collect();
        assert_eq!(main, vec![(7, 8), (15, 8), (15, 8), (8, 8)]);
        let side: Vec<_> = net.side.as_ref().unwrap().layers().iter().map(|l| (l.in_dim, l.out_dim)).collect();
        assert_eq!(side, vec![(3, 5), (5, 5)]);
        let t = net.tensors("q");
        assert_eq!(t[0].name, "q.main.0.weight");
        assert!(t.iter().any(|s| s.name == "q.task.1.bias"));
        assert_eq!(t.last().unwrap().name, "q.head.1.bias");
        assert_eq!(t.last().unwrap().range.end, Network::param_count(&net));
        assert!(t.windows(2).all(|w| w[0].range.end == w[1].range.start));
        let no_side = TwoTower::new(4, 4..4, shape(8, 1), shape(5, 2), &[], 1).unwrap();
        assert!(no_side.side.is_none());
        assert!(TwoTower::new(3, 0..3, shape(8, 1), shape(5, 2), &[], 1).is_err());
    }
}
