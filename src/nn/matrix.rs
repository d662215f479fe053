//! [`Matrix`]: an owned, contiguous, column-major f32 matrix, and the one GEMM call everything uses,
//! in the arithmetic a [`Compute`] asks for.
//!
//! Owning the storage (instead of `faer::Mat`, whose columns may be padded) keeps every column a
//! plain slice: element-wise work is a loop over `data`, and safetensors bytes are `data` itself.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// A `rows × cols` column-major matrix; element `(r, c)` is `data[c * rows + r]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f32>,
}

impl Matrix {
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }

    /// Wraps column-major data. Panics if `data.len() != rows * cols` (a programming error).
    pub fn from_col_major(rows: usize, cols: usize, data: Vec<f32>) -> Self {
        assert_eq!(data.len(), rows * cols, "Matrix::from_col_major: length is not rows * cols");
        Self { rows, cols, data }
    }

    /// Reshapes to `rows × cols`, keeping the allocation when it is large enough (no allocation
    /// once a workspace has seen its largest size). Contents are unspecified afterwards.
    pub fn resize(&mut self, rows: usize, cols: usize) {
        self.rows = rows;
        self.cols = cols;
        self.data.resize(rows * cols, 0.0);
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
    pub fn cols(&self) -> usize {
        self.cols
    }
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }
    pub fn get(&self, r: usize, c: usize) -> f32 {
        self.data[c * self.rows + r]
    }
    pub fn set(&mut self, r: usize, c: usize, v: f32) {
        self.data[c * self.rows + r] = v;
    }
    pub fn col(&self, c: usize) -> &[f32] {
        &self.data[c * self.rows..(c + 1) * self.rows]
    }
    pub fn col_mut(&mut self, c: usize) -> &mut [f32] {
        &mut self.data[c * self.rows..(c + 1) * self.rows]
    }
    /// Columns `start..start + n` as a contiguous slice.
    pub fn cols_slice(&self, start: usize, n: usize) -> &[f32] {
        &self.data[start * self.rows..(start + n) * self.rows]
    }
    pub fn cols_slice_mut(&mut self, start: usize, n: usize) -> &mut [f32] {
        &mut self.data[start * self.rows..(start + n) * self.rows]
    }
    pub fn view(&self) -> MatRef<'_, f32> {
        MatRef::from_column_major_slice(&self.data, self.rows, self.cols)
    }
    pub fn view_mut(&mut self) -> MatMut<'_, f32> {
        MatMut::from_column_major_slice_mut(&mut self.data, self.rows, self.cols)
    }
    pub fn fill(&mut self, v: f32) {
        self.data.fill(v);
    }
}

/// The arithmetic of the networks' products. `Default` is f32, the arithmetic of a record that
/// names none (one written before bf16 existed); a new run starts from [`Precision::fastest`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// f32 products (faer): the reference, and every CPU's.
    #[default]
    F32,
    /// bf16 operands, f32 sums, on the CPU's matrix tiles or AVX-512 BF16 vectors ([`super::tile`]);
    /// f32 weights, gradients and optimiser state all the same. Needs a CPU with one of them
    /// ([`super::tile::available`]).
    Bf16,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Self::F32 => "f32",
            Self::Bf16 => "bf16",
        }
    }

    /// The default arithmetic of a new run on this CPU: bf16 where it has matrix tiles (about twice
    /// f32's update rate), f32 elsewhere, AVX-512 BF16 vectors included (docs/machine-time.md
    /// "bf16 on AVX-512 vectors" says why). A run records the one it used, so a resume never
    /// depends on the machine.
    pub fn fastest() -> Self {
        if super::tile::tiles_available() { Self::Bf16 } else { Self::F32 }
    }

    /// Whether this CPU runs this arithmetic; the reason when it does not (what a bf16 run, or a
    /// benchmark asked for bf16, is refused with).
    pub fn check_available(self) -> Result<(), &'static str> {
        match self {
            Self::Bf16 if !super::tile::available() => {
                Err("needs a CPU with AMX matrix tiles or AVX-512 BF16, which this one lacks (use f32)")
            }
            _ => Ok(()),
        }
    }
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "f32" => Ok(Self::F32),
            "bf16" => Ok(Self::Bf16),
            _ => Err(format!("unknown precision {s:?} (f32, bf16)")),
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a pass's products run: faer's parallelism and the arithmetic. A bare `Par` means f32.
#[derive(Clone, Copy, Debug)]
pub struct Compute {
    pub par: Par,
    pub precision: Precision,
}

impl Compute {
    /// One thread in `precision`.
    pub fn seq(precision: Precision) -> Self {
        Self { par: Par::Seq, precision }
    }
    /// The same arithmetic on one thread (a product inside a pass that parallelises around it).
    pub fn sequential(self) -> Self {
        Self { par: Par::Seq, ..self }
    }
}

impl From<Par> for Compute {
    fn from(par: Par) -> Self {
        Self { par, precision: Precision::F32 }
    }
}

/// `dst = lhs · rhs`, or `dst += lhs · rhs` when `accumulate`. In bf16 (tiles or vectors) when asked
/// and the destination is a contiguous matrix (always, for this crate's own); in f32 otherwise.
pub fn gemm(
    mut dst: MatMut<'_, f32>,
    accumulate: bool,
    lhs: MatRef<'_, f32>,
    rhs: MatRef<'_, f32>,
    compute: impl Into<Compute>,
) {
    let Compute { par, precision } = compute.into();
    if precision == Precision::Bf16 && super::tile::gemm_bf16(dst.as_mut(), accumulate, lhs, rhs, par.degree()) {
        return;
    }
    let beta = if accumulate { Accum::Add } else { Accum::Replace };
    matmul(dst, beta, lhs, rhs, 1.0f32, par);
    // faer's kernels leave the vector registers' upper halves in use, which slows every SSE
    // instruction after them on the thread that ran them (see `tile::clear_upper_state`); with
    // several threads, each of them may have run one.
    if par.degree() > 1 {
        rayon::broadcast(|_| super::tile::clear_upper_state());
    }
    super::tile::clear_upper_state();
}
