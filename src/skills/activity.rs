//! The skill activity function h(z) (eq11): how strongly discrete skill z is paid the basic motor
//! reward, modelled on the basal ganglia's direct (k1) and indirect (k2) pathways under dopamine D.
//!
//! h(z) = min( H · k1 · (e^{2D} − 1) / (k2 · e^{D}) · z , 1 ),  H = e / ((C − 1)(e² − 1)).
//!
//! Under normal parameters (D = k1 = k2 = 1) this is z / (C − 1): skill 0 is paid nothing for moving,
//! skill C − 1 the full motor reward. k2 = 0 ("severe HD" in Table 5) is outside the paper's range;
//! docs/method.md "Skill activity function h(z)" defines it as the limit k2 → 0⁺: h(0) = 0 and h(z) = 1 for z > 0.

use serde::{Deserialize, Serialize};

/// (D, k1, k2) of eq11.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActivityParams {
    /// D ∈ [0, 1]: dopamine concentration. Paper (Params1): 1.0.
    pub dopamine: f64,
    /// k1 ∈ (0, 1]: activation of the direct pathway. Paper: 1.0.
    pub k1: f64,
    /// k2 ∈ [0, 1]: activation of the indirect pathway (0 only as the severe-HD limit). Paper: 1.0.
    pub k2: f64,
}

impl Default for ActivityParams {
    fn default() -> Self {
        Self::NORMAL
    }
}

impl ActivityParams {
    /// Table 5, "Severe HD": the indirect pathway blocked.
    pub const SEVERE_HD: Self = Self { dopamine: 1.0, k1: 1.0, k2: 0.0 };
    /// Table 5, "Mild HD".
    pub const MILD_HD: Self = Self { dopamine: 1.0, k1: 1.0, k2: 0.5 };
    /// Table 5, "Normal" (and Params1).
    pub const NORMAL: Self = Self { dopamine: 1.0, k1: 1.0, k2: 1.0 };
    /// Table 5, "Mild PD": half the dopamine.
    pub const MILD_PD: Self = Self { dopamine: 0.5, k1: 1.0, k2: 1.0 };
    /// Table 5, "Severe PD": no dopamine, so h(z) = 0 for every z.
    pub const SEVERE_PD: Self = Self { dopamine: 0.0, k1: 1.0, k2: 1.0 };

    /// The five Table 5 sets by name, in the paper's column order.
    pub const TABLE5: [(&'static str, Self); 5] = [
        ("severe-hd", Self::SEVERE_HD),
        ("mild-hd", Self::MILD_HD),
        ("normal", Self::NORMAL),
        ("mild-pd", Self::MILD_PD),
        ("severe-pd", Self::SEVERE_PD),
    ];

    /// A Table 5 set by name (`severe-hd`, `mild-hd`, `normal`, `mild-pd`, `severe-pd`).
    pub fn preset(name: &str) -> Option<Self> {
        Self::TABLE5.iter().find(|(n, _)| *n == name).map(|(_, p)| *p)
    }

    /// Why a set is out of range, as (field, reason), or `None` when valid.
    pub fn check(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(0.0..=1.0).contains(&self.dopamine) {
            return Some(("activity.dopamine", self.dopamine, "D must be in [0, 1]"));
        }
        if !(self.k1 > 0.0 && self.k1 <= 1.0) {
            return Some(("activity.k1", self.k1, "k1 must be in (0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.k2) {
            return Some(("activity.k2", self.k2, "k2 must be in [0, 1] (0 is the severe-HD limit)"));
        }
        None
    }

    /// h(z) (eq11) for discrete skill `z` of `num_skills` = C (C ≥ 2).
    pub fn h(&self, z: usize, num_skills: usize) -> f64 {
        if z == 0 {
            return 0.0;
        }
        if self.k2 == 0.0 {
            // The k2 → 0⁺ limit: the slope grows without bound, so every z > 0 saturates at 1
            // (unless D = 0, where e^{2D} − 1 = 0 and the product is 0 for any k2 > 0).
            return if self.dopamine > 0.0 { 1.0 } else { 0.0 };
        }
        let e = std::f64::consts::E;
        let h_norm = e / ((num_skills as f64 - 1.0) * (e * e - 1.0));
        let d = self.dopamine;
        let slope = h_norm * self.k1 * ((2.0 * d).exp() - 1.0) / (self.k2 * d.exp());
        (slope * z as f64).min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_is_z_over_c_minus_one() {
        for z in 0..10 {
            assert!((ActivityParams::NORMAL.h(z, 10) - z as f64 / 9.0).abs() < 1e-12);
        }
    }

    #[test]
    fn presets_are_found_by_name() {
        assert_eq!(ActivityParams::preset("mild-pd"), Some(ActivityParams::MILD_PD));
        assert_eq!(ActivityParams::preset("nope"), None);
        assert!(ActivityParams::TABLE5.iter().all(|(_, p)| p.check().is_none()));
        assert!(ActivityParams { dopamine: 1.5, ..ActivityParams::NORMAL }.check().is_some());
    }
}
