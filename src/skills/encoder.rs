//! The skill encoder E_ξ (eq7) and its skill-diversity objective (eq8).
//!
//! E_ξ is one linear layer from the one-hot v = δ(z) (C entries) to μ (d_z entries), so μ_z is row z
//! of the weight plus the bias. Each time step draws a fresh latent skill z^c = tanh(μ_z + σ ε),
//! ε ~ N(0, I) (Algorithm 1, lines 9–10).
//!
//! The SD objective (eq8) is maximised by one Adam step per update step:
//! L(ξ) = Σ_{i<j} ‖μ̂_i − μ̂_j‖₂. The paper prints μ̂ = tanh(μ) / ‖μ‖₂, which shrinks every code toward
//! the same point; the default spreads the codes themselves, μ̂ = tanh(μ), and the printed form is
//! kept as a named option ([`SdForm`]; docs/method.md "SD objective").

use rand::RngExt;
use rand_distr::StandardNormal;

use super::learner::Learner;
use crate::nn::{Mlp, NnError, TensorSpec};

#[derive(Clone, Debug)]
pub struct SkillEncoder {
    /// One linear layer, no hidden layers: W (C × d_z, column-major) then b (d_z).
    learner: Learner,
    num_skills: usize,
    skill_dim: usize,
    /// σ of the per-step noise.
    std: f32,
    /// Which μ̂ the SD objective spreads apart.
    sd_form: SdForm,
}

/// The point μ̂ of each skill whose pairwise distances the SD objective (eq8) maximises
/// (docs/method.md "SD objective": eq8 as printed shrinks every code to one point, so `tanh` is the
/// default of every preset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum SdForm {
    /// μ̂ = tanh(μ): the codes' own distances, which grow as the codes spread and saturate.
    #[default]
    Tanh,
    /// μ̂ = tanh(μ)/‖tanh(μ)‖₂: unit vectors, Algorithm 1's reading of eq8 (only directions spread).
    Unit,
    /// μ̂ = tanh(μ)/‖μ‖₂, eq8 as printed. Largest for ‖μ‖ → 0, so its ascent shrinks every skill's
    /// code toward the same point. `paper` in configs written before the three forms were named.
    #[serde(alias = "paper")]
    Printed,
}

impl SkillEncoder {
    /// A PyTorch-initialised encoder for `num_skills` = C skills into `skill_dim` = d_z dims.
    pub fn new(
        num_skills: usize,
        skill_dim: usize,
        std: f32,
        lr: f64,
        rng: &mut impl rand::Rng,
    ) -> Result<Self, NnError> {
        if num_skills == 0 || skill_dim == 0 {
            return Err(NnError::ZeroSize { what: "encoder size" });
        }
        let learner = Learner::new(Mlp::new(num_skills, &[], skill_dim)?, lr, rng)?;
        Ok(Self { learner, num_skills, skill_dim, std, sd_form: SdForm::default() })
    }

    pub fn num_skills(&self) -> usize {
        self.num_skills
    }
    pub fn skill_dim(&self) -> usize {
        self.skill_dim
    }
    pub fn learner(&self) -> &Learner {
        &self.learner
    }
    pub fn learner_mut(&mut self) -> &mut Learner {
        &mut self.learner
    }
    /// `encoder.0.weight` `[d_z, C]` and `encoder.0.bias` `[d_z]`, for artifacts.
    pub fn tensors(&self) -> Vec<TensorSpec> {
        self.learner.net().tensors("encoder")
    }

    /// μ_z = E_ξ(δ(z)) (eq7) into `out` (d_z entries).
    pub fn mean(&self, z: usize, out: &mut [f32]) {
        let (c, p) = (self.num_skills, self.learner.params());
        for (d, o) in out.iter_mut().enumerate() {
            *o = p[d * c + z] + p[c * self.skill_dim + d];
        }
    }

    /// A fresh latent skill z^c = tanh(μ_z + σ ε) into `out` (Algorithm 1, lines 9–10).
    pub fn sample(&self, z: usize, rng: &mut impl rand::Rng, out: &mut [f32]) {
        self.mean(z, out);
        for o in out.iter_mut() {
            let eps: f32 = rng.sample(StandardNormal);
            *o = (*o + self.std * eps).tanh();
        }
    }

    /// All C means μ_0 … μ_{C−1}, one per row.
    pub fn means(&self) -> Vec<Vec<f32>> {
        (0..self.num_skills())
            .map(|z| {
                let mut m = vec![0.0; self.skill_dim()];
                self.mean(z, &mut m);
                m
            })
            .collect()
    }

    /// Chooses the SD objective's form (default: `tanh`).
    pub fn set_sd_form(&mut self, form: SdForm) {
        self.sd_form = form;
    }

    /// L(ξ) (eq8) and ∂L/∂ξ (laid out like the parameters) into `grad`.
    pub fn sd_objective_and_grad(&self, grad: &mut [f32]) -> f64 {
        let (c, dz) = (self.num_skills(), self.skill_dim());
        let mu: Vec<Vec<f64>> = self.means().into_iter().map(|m| m.into_iter().map(f64::from).collect()).collect();
        let t: Vec<Vec<f64>> = mu.iter().map(|m| m.iter().map(|x| x.tanh()).collect()).collect();
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        // μ̂_i = tanh(μ_i) / r_i, with r_i = 1 (tanh), ‖tanh(μ_i)‖ (unit) or ‖μ_i‖ (printed).
        let r: Vec<f64> = match self.sd_form {
            SdForm::Tanh => vec![1.0; c],
            SdForm::Unit => t.iter().map(|v| norm(v)).collect(),
            SdForm::Printed => mu.iter().map(|v| norm(v)).collect(),
        };
        let hat: Vec<Vec<f64>> = t.iter().zip(&r).map(|(v, &r)| v.iter().map(|x| x / r).collect()).collect();
        let mut value = 0.0;
        let mut d_hat = vec![vec![0.0; dz]; c];
        for i in 0..c {
            for j in i + 1..c {
                let diff: Vec<f64> = hat[i].iter().zip(&hat[j]).map(|(a, b)| a - b).collect();
                let n = norm(&diff);
                value += n;
                // ‖·‖ has no gradient at 0; two identical skills get none from their pair.
                if n > 0.0 {
                    for d in 0..dz {
                        d_hat[i][d] += diff[d] / n;
                        d_hat[j][d] -= diff[d] / n;
                    }
                }
            }
        }
        grad.fill(0.0);
        for z in 0..c {
            if r[z] == 0.0 {
                continue;
            }
            let (g, t, mu, r) = (&d_hat[z], &t[z], &mu[z], r[z]);
            // ∂L/∂μ by the chain rule through μ̂ = tanh(μ)/r(μ), dtanh = 1 − tanh².
            let g_dot_t: f64 = g.iter().zip(t).map(|(g, t)| g * t).sum();
            for d in 0..dz {
                let dtanh = 1.0 - t[d] * t[d];
                let g_mu = match self.sd_form {
                    SdForm::Tanh => g[d] * dtanh,
                    // ∂r/∂t_d = t_d / r: the part along μ̂ drops out.
                    SdForm::Unit => (g[d] - t[d] * g_dot_t / (r * r)) / r * dtanh,
                    // ∂r/∂μ_d = μ_d / r.
                    SdForm::Printed => g[d] * dtanh / r - mu[d] * g_dot_t / (r * r * r),
                };
                // μ_z[d] = W[z, d] + b[d].
                grad[d * c + z] += g_mu as f32;
                grad[c * dz + d] += g_mu as f32;
            }
        }
        value
    }

    /// L(ξ) (eq8) alone.
    pub fn sd_objective(&self) -> f64 {
        let mut g = vec![0.0; self.learner.params().len()];
        self.sd_objective_and_grad(&mut g)
    }

    /// One Adam *ascent* step on L(ξ) (Algorithm 1, line 23). Returns L before the step.
    pub fn sd_step(&mut self) -> f64 {
        let mut grad = vec![0.0; self.learner.params().len()];
        let value = self.sd_objective_and_grad(&mut grad);
        grad.iter_mut().for_each(|g| *g = -*g);
        self.learner.step_with(&grad);
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn mean_is_the_weight_row_plus_bias_and_samples_are_bounded() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let enc = SkillEncoder::new(4, 3, 0.3, 3e-4, &mut rng).unwrap();
        let mut m = [0.0; 3];
        enc.mean(2, &mut m);
        let p = enc.learner().params();
        for d in 0..3 {
            assert_eq!(m[d], p[d * 4 + 2] + p[12 + d]);
        }
        let mut zc = [0.0; 3];
        for _ in 0..100 {
            enc.sample(1, &mut rng, &mut zc);
            assert!(zc.iter().all(|v| v.abs() < 1.0));
        }
    }

    #[test]
    fn sd_steps_increase_the_objective() {
        let mut enc = SkillEncoder::new(10, 7, 0.3, 1e-2, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        let before = enc.sd_objective();
        for _ in 0..50 {
            enc.sd_step();
        }
        assert!(enc.sd_objective() > before, "{} ≤ {before}", enc.sd_objective());
    }
}
