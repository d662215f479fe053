//! Helpers shared by the integration tests: seeded random data and central finite differences.
#![allow(dead_code)]

use cmsprl::nn::Matrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A `rows × cols` matrix of U(−scale, scale) entries.
pub fn random_matrix(rng: &mut ChaCha8Rng, rows: usize, cols: usize, scale: f32) -> Matrix {
    Matrix::from_col_major(rows, cols, random_vec(rng, rows * cols, scale))
}

pub fn random_vec(rng: &mut ChaCha8Rng, n: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|_| (rng.random::<f32>() * 2.0 - 1.0) * scale).collect()
}

/// `Σ c ⊙ x` in f64: a loss whose gradient with respect to `x` is `c`.
pub fn weighted_sum(x: &[f32], c: &[f32]) -> f64 {
    x.iter().zip(c).map(|(&a, &b)| a as f64 * b as f64).sum()
}

/// Checks `analytic[i] ≈ ∂f/∂x_i` by central differences for every coordinate of `x`, with step
/// `eps` and tolerance `|fd − g| ≤ rtol · max(|fd|, |g|) + atol`. `f` reads the perturbed `x`.
/// Returns the number of coordinates checked.
pub fn check_gradient(
    what: &str,
    x: &mut [f32],
    analytic: &[f32],
    eps: f32,
    rtol: f64,
    atol: f64,
    mut f: impl FnMut(&[f32]) -> f64,
) -> usize {
    assert_eq!(x.len(), analytic.len(), "{what}: gradient length");
    let mut worst = (0.0f64, 0usize, 0.0f64, 0.0f64);
    for i in 0..x.len() {
        let keep = x[i];
        x[i] = keep + eps;
        let up = f(x);
        x[i] = keep - eps;
        let down = f(x);
        x[i] = keep;
        let fd = (up - down) / (2.0 * eps as f64);
        let g = analytic[i] as f64;
        let excess = (fd - g).abs() - (rtol * fd.abs().max(g.abs()) + atol);
        if excess > worst.0 {
            worst = (excess, i, fd, g);
        }
    }
    assert!(worst.0 <= 0.0, "{what}: coordinate {} finite difference {} vs analytic {}", worst.1, worst.2, worst.3);
    assert!(analytic.iter().any(|g| g.abs() > 1e-4), "{what}: gradient is trivially zero");
    x.len()
}

use cmsprl::env::{Env, EnvError, Reset, RobotStep, Step, StepInfo, check_action};

/// A 1-D point mass to be brought to rest at the origin: observation `(x, v)`, action = force.
/// `v ← v + 2a·dt`, `x ← x + v·dt` (dt = 0.1), reward `−|x|` after the step, 40 steps an episode,
/// start `x₀ ~ U(−1, 1)` at rest. Momentum makes it a control problem: a greedy policy overshoots,
/// so the critic's bootstrapped target matters. Doing nothing scores about −20; good control
/// about −3.
pub struct PointMass {
    x: f64,
    v: f64,
    t: usize,
    ret: f64,
    live: bool,
}

impl PointMass {
    pub const HORIZON: usize = 40;
    pub fn new() -> Self {
        Self { x: 0.0, v: 0.0, t: 0, ret: 0.0, live: false }
    }
    fn obs(&self) -> Vec<f32> {
        vec![self.x as f32, self.v as f32]
    }
}

impl Env for PointMass {
    fn obs_dim(&self) -> usize {
        2
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn horizon(&self) -> usize {
        Self::HORIZON
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        let mut r = rng(seed);
        self.x = r.random::<f64>() * 2.0 - 1.0;
        self.v = 0.0;
        self.t = 0;
        self.ret = 0.0;
        self.live = true;
        Ok(Reset { obs: self.obs(), task_features: vec![] })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        check_action(action, 1)?;
        if !self.live {
            return Err(EnvError::NeedsReset);
        }
        let a = (action[0] as f64).clamp(-1.0, 1.0);
        self.v += 2.0 * a * 0.1;
        self.x += self.v * 0.1;
        self.t += 1;
        let reward = -self.x.abs();
        self.ret += reward;
        let truncated = self.t >= Self::HORIZON;
        self.live = !truncated;
        let info = StepInfo {
            robot: Some(RobotStep { forward_velocity: self.v, torso_x: self.x, ..RobotStep::default() }),
            episode_step: self.t,
            episode_return: self.ret,
            ..StepInfo::default()
        };
        Ok(Step { obs: self.obs(), task_features: vec![], reward, terminated: false, truncated, info })
    }
}

/// A pre-training config smaller than `quick`, for tests that need a module or a run to exist.
pub fn tiny_pretrain(method: cmsprl::skills::Method) -> cmsprl::skills::PretrainConfig {
    let mut c = cmsprl::skills::PretrainConfig::preset(cmsprl::run::Preset::Quick, method);
    c.episodes = 3;
    c.horizon = 20;
    c.updates_per_episode = 3;
    c.sac.batch_size = 16;
    c.learning_starts = 16;
    c.sac.hidden_width = 16;
    c.discriminator_hidden = vec![16];
    c.aps_feature_hidden = vec![16];
    c
}

/// A metrics.csv's lines without its wall-clock columns (rates and episode seconds), which are not
/// part of a run's deterministic state.
pub fn deterministic_metrics(path: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<bool> = header.iter().map(|c| !c.ends_with("_per_s") && *c != "episode_seconds").collect();
    let pick = |l: &str| l.split(',').zip(&keep).filter(|(_, k)| **k).map(|(c, _)| c).collect::<Vec<_>>().join(",");
    std::iter::once(pick(&header.join(","))).chain(lines.map(pick)).collect()
}

/// `bytes` with every occurrence of `id` (a run id) replaced by as many `0`s: two runs' files compared
/// bit for bit but for the id that tells them apart.
pub fn without(bytes: &[u8], id: &str) -> Vec<u8> {
    let id = id.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if !id.is_empty() && bytes[i..].starts_with(id) {
            out.extend(std::iter::repeat_n(b'0', id.len()));
            i += id.len();
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    out
}

/// The bytes of the tensor file of the module in `run_dir/motor_primitives` (the one its manifest names).
pub fn module_tensors(run_dir: &std::path::Path) -> Vec<u8> {
    let dir = run_dir.join("motor_primitives");
    let [_, tensors] = cmsprl::skills::PretrainedModule::committed_files(&dir).unwrap();
    std::fs::read(dir.join(tensors)).unwrap()
}
