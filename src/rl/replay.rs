//! [`ReplayBuffer`]: a fixed-capacity ring of transitions with seeded uniform sampling.
//!
//! Each transition stores `(s, a, r, s', terminated)` plus `extra_dim` free f32 columns that later
//! methods use for what SAC does not know about (a discrete skill index, a step index `i`…). Rows
//! are stored transition-major (one contiguous row per transition), and a sample gathers them into
//! the column-major batch matrices the networks read.

use rand::RngExt;
use thiserror::Error;

use crate::nn::Matrix;

/// Rows a batch gather copies together (16 f32: one 64-byte cache line of a column).
const GATHER_ROWS: usize = 16;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ReplayError {
    #[error("replay capacity must be positive")]
    ZeroCapacity,
    #[error("replay {what} has {got} entries, the buffer stores {expected}")]
    Width { what: &'static str, expected: usize, got: usize },
    #[error("cannot sample {batch} transitions: the buffer is empty")]
    Empty { batch: usize },
    #[error("batch size must be positive")]
    ZeroBatch,
    #[error("replay state is inconsistent: {0}")]
    BadState(String),
}

/// One transition, borrowed from the caller.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    pub obs: &'a [f32],
    pub action: &'a [f32],
    pub reward: f32,
    pub next_obs: &'a [f32],
    /// A terminal state: the target does not bootstrap from `next_obs`.
    pub terminated: bool,
    pub extra: &'a [f32],
}

/// A sampled batch, column-major `batch × width` matrices (one transition per row).
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub obs: Matrix,
    pub action: Matrix,
    pub reward: Vec<f32>,
    pub next_obs: Matrix,
    /// 1.0 where the transition ended in a terminal state.
    pub terminated: Vec<f32>,
    pub extra: Matrix,
    /// Which stored transitions were drawn.
    pub indices: Vec<usize>,
}

impl Batch {
    pub fn len(&self) -> usize {
        self.reward.len()
    }
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }
}

/// The buffer's stored columns, in a fixed order (used by checkpoints).
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    action_dim: usize,
    extra_dim: usize,
    pub(crate) obs: Vec<f32>,
    pub(crate) action: Vec<f32>,
    pub(crate) reward: Vec<f32>,
    pub(crate) next_obs: Vec<f32>,
    pub(crate) terminated: Vec<f32>,
    pub(crate) extra: Vec<f32>,
    /// Next row to overwrite once the buffer is full.
    pub(crate) cursor: usize,
}

impl ReplayBuffer {
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize, extra_dim: usize) -> Result<Self, ReplayError> {
        if capacity == 0 {
            return Err(ReplayError::ZeroCapacity);
        }
        // Storage grows as transitions arrive (a 10⁶-row buffer is not touched up front).
        Ok(Self {
            capacity,
            obs_dim,
            action_dim,
            extra_dim,
            obs: Vec::new(),
            action: Vec::new(),
            reward: Vec::new(),
            next_obs: Vec::new(),
            terminated: Vec::new(),
            extra: Vec::new(),
            cursor: 0,
        })
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }
    pub fn len(&self) -> usize {
        self.reward.len()
    }
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }
    pub fn extra_dim(&self) -> usize {
        self.extra_dim
    }

    /// Stores a transition, overwriting the oldest once full.
    pub fn push(&mut self, t: &Transition<'_>) -> Result<(), ReplayError> {
        let check = |what, expected, got: usize| {
            if got == expected { Ok(()) } else { Err(ReplayError::Width { what, expected, got }) }
        };
        check("observation", self.obs_dim, t.obs.len())?;
        check("next observation", self.obs_dim, t.next_obs.len())?;
        check("action", self.action_dim, t.action.len())?;
        check("extra columns", self.extra_dim, t.extra.len())?;
        let done = if t.terminated { 1.0 } else { 0.0 };
        if self.len() < self.capacity {
            self.obs.extend_from_slice(t.obs);
            self.next_obs.extend_from_slice(t.next_obs);
            self.action.extend_from_slice(t.action);
            self.extra.extend_from_slice(t.extra);
            self.reward.push(t.reward);
            self.terminated.push(done);
        } else {
            let i = self.cursor;
            let row = |v: &mut Vec<f32>, w: usize, src: &[f32]| v[i * w..(i + 1) * w].copy_from_slice(src);
            row(&mut self.obs, self.obs_dim, t.obs);
            row(&mut self.next_obs, self.obs_dim, t.next_obs);
            row(&mut self.action, self.action_dim, t.action);
            row(&mut self.extra, self.extra_dim, t.extra);
            self.reward[i] = t.reward;
            self.terminated[i] = done;
        }
        self.cursor = (self.cursor + 1) % self.capacity;
        Ok(())
    }

    /// Draws `batch_size` transitions uniformly with replacement into `out` (reusing its storage).
    pub fn sample(&self, batch_size: usize, rng: &mut impl rand::Rng, out: &mut Batch) -> Result<(), ReplayError> {
        if batch_size == 0 {
            return Err(ReplayError::ZeroBatch);
        }
        if self.is_empty() {
            return Err(ReplayError::Empty { batch: batch_size });
        }
        let n = self.len();
        out.indices.clear();
        out.indices.extend((0..batch_size).map(|_| rng.random_range(0..n)));
        let b = batch_size;
        out.obs.resize(b, self.obs_dim);
        out.next_obs.resize(b, self.obs_dim);
        out.action.resize(b, self.action_dim);
        out.extra.resize(b, self.extra_dim);
        out.reward.resize(b, 0.0);
        out.terminated.resize(b, 0.0);
        // Row-major rows into a column-major batch, 16 rows at a time: each column then gets a
        // contiguous run of 16 values (a cache line), where row by row every value of a row lands
        // on another line, `b` floats apart.
        let gather = |dst: &mut Matrix, src: &[f32], w: usize, indices: &[usize]| {
            let d = dst.data_mut();
            for (block, rows) in indices.chunks(GATHER_ROWS).enumerate() {
                let k0 = block * GATHER_ROWS;
                for j in 0..w {
                    let column = &mut d[j * b + k0..j * b + k0 + rows.len()];
                    for (slot, &i) in column.iter_mut().zip(rows) {
                        *slot = src[i * w + j];
                    }
                }
            }
        };
        gather(&mut out.obs, &self.obs, self.obs_dim, &out.indices);
        gather(&mut out.next_obs, &self.next_obs, self.obs_dim, &out.indices);
        gather(&mut out.action, &self.action, self.action_dim, &out.indices);
        gather(&mut out.extra, &self.extra, self.extra_dim, &out.indices);
        for (k, &i) in out.indices.iter().enumerate() {
            out.reward[k] = self.reward[i];
            out.terminated[k] = self.terminated[i];
        }
        Ok(())
    }

    /// The stored columns by name, each `len × width` row-major (what a checkpoint saves).
    pub fn columns(&self) -> [(&'static str, usize, &[f32]); 6] {
        [
            ("obs", self.obs_dim, &self.obs),
            ("action", self.action_dim, &self.action),
            ("reward", 1, &self.reward),
            ("next_obs", self.obs_dim, &self.next_obs),
            ("terminated", 1, &self.terminated),
            ("extra", self.extra_dim, &self.extra),
        ]
    }

    /// Rebuilds a buffer from saved columns (in [`Self::columns`] order), checking their lengths.
    pub(crate) fn from_columns(
        capacity: usize,
        dims: (usize, usize, usize),
        cursor: usize,
        mut cols: [Vec<f32>; 6],
    ) -> Result<Self, ReplayError> {
        let mut buf = Self::new(capacity, dims.0, dims.1, dims.2)?;
        let len = cols[2].len();
        let widths = [dims.0, dims.1, 1, dims.0, 1, dims.2];
        for (c, w) in cols.iter().zip(widths) {
            if c.len() != len * w {
                return Err(ReplayError::BadState(format!("a column holds {} values, expected {}", c.len(), len * w)));
            }
        }
        if len > capacity || cursor >= capacity || (len < capacity && cursor != len % capacity) {
            return Err(ReplayError::BadState(format!("len {len}, cursor {cursor}, capacity {capacity}")));
        }
        let take = |c: &mut Vec<f32>| std::mem::take(c);
        buf.obs = take(&mut cols[0]);
        buf.action = take(&mut cols[1]);
        buf.reward = take(&mut cols[2]);
        buf.next_obs = take(&mut cols[3]);
        buf.terminated = take(&mut cols[4]);
        buf.extra = take(&mut cols[5]);
        buf.cursor = cursor;
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn t(x: f32) -> [f32; 2] {
        [x, -x]
    }

    fn push(buf: &mut ReplayBuffer, x: f32) {
        let (o, n) = (t(x), t(x + 0.5));
        buf.push(&Transition {
            obs: &o,
            action: &[x],
            reward: x,
            next_obs: &n,
            terminated: x > 2.0,
            extra: &[10.0 * x],
        })
        .unwrap();
    }

    #[test]
    fn ring_overwrites_the_oldest_and_sampling_gathers_rows() {
        let mut buf = ReplayBuffer::new(3, 2, 1, 1).unwrap();
        for x in 0..5 {
            push(&mut buf, x as f32);
        }
        assert_eq!(buf.len(), 3);
        let mut stored = buf.reward.clone();
        stored.sort_by(f32::total_cmp);
        assert_eq!(stored, vec![2.0, 3.0, 4.0]);
        let mut batch = Batch::default();
        buf.sample(64, &mut ChaCha8Rng::seed_from_u64(0), &mut batch).unwrap();
        for k in 0..64 {
            let r = batch.reward[k];
            assert_eq!(batch.obs.get(k, 0), r);
            assert_eq!(batch.obs.get(k, 1), -r);
            assert_eq!(batch.next_obs.get(k, 0), r + 0.5);
            assert_eq!(batch.action.get(k, 0), r);
            assert_eq!(batch.extra.get(k, 0), 10.0 * r);
            assert_eq!(batch.terminated[k], if r > 2.0 { 1.0 } else { 0.0 });
        }
        assert!([2.0, 3.0, 4.0].iter().all(|v| batch.reward.contains(v)), "all rows get drawn");
    }

    #[test]
    fn sampling_is_seeded_and_errors_are_typed() {
        let mut buf = ReplayBuffer::new(10, 2, 1, 1).unwrap();
        let mut batch = Batch::default();
        assert_eq!(buf.sample(4, &mut ChaCha8Rng::seed_from_u64(0), &mut batch), Err(ReplayError::Empty { batch: 4 }));
        for x in 0..10 {
            push(&mut buf, x as f32);
        }
        let mut other = Batch::default();
        buf.sample(8, &mut ChaCha8Rng::seed_from_u64(7), &mut batch).unwrap();
        buf.sample(8, &mut ChaCha8Rng::seed_from_u64(7), &mut other).unwrap();
        assert_eq!(batch.indices, other.indices);
        assert_eq!(buf.sample(0, &mut ChaCha8Rng::seed_from_u64(0), &mut batch), Err(ReplayError::ZeroBatch));
        let bad = buf.push(&Transition {
            obs: &[1.0],
            action: &[0.0],
            reward: 0.0,
            next_obs: &[1.0, 2.0],
            terminated: false,
            extra: &[0.0],
        });
        assert!(matches!(bad, Err(ReplayError::Width { what: "observation", .. })));
        assert_eq!(ReplayBuffer::new(0, 1, 1, 0), Err(ReplayError::ZeroCapacity));
    }
}
