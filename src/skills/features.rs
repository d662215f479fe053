//! The feature function φ(s) the discriminator reads (docs/method.md "Feature function φ"):
//! - Cheetah, Walker (and any robot without a rule): the proprioceptive observation itself;
//! - Quadruped: torso roll, pitch, yaw and the four toe positions relative to the torso, in the torso
//!   frame (15 values);
//! - Humanoid: the position of every body with mass relative to the pelvis, in the pelvis frame.
//!
//! The non-identity features need poses, which the observation does not carry, so φ is computed from
//! the `World` right after each step and stored with the transition (replay extra columns).

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::physics::World;
use crate::robot::RobotModel;

use super::SkillError;

/// Which φ a robot uses (saved by name in a motor primitive module).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeatureKind {
    Identity,
    TorsoAnglesAndToes,
    BodiesInPelvisFrame,
    /// An environment's own φ (`PretrainEnv::features` of an environment outside the crate).
    Env,
}

/// φ for one robot: the kind and the links it reads.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureFn {
    kind: FeatureKind,
    /// Frame link (torso or pelvis) and the links whose positions are expressed in it.
    frame: usize,
    links: Vec<usize>,
    obs_dim: usize,
}

impl FeatureFn {
    /// φ by robot name: `quadruped` and `humanoid` have their own rules, every other robot identity.
    pub fn for_robot(model: &RobotModel) -> Result<Self, SkillError> {
        let d = &model.description;
        let missing = |what: &str| SkillError::Features { robot: model.name.clone(), why: format!("no link {what}") };
        let (kind, frame, links) = match model.name.as_str() {
            "quadruped" => {
                let toes = ["toe_front_left", "toe_front_right", "toe_back_right", "toe_back_left"];
                let links =
                    toes.iter().map(|n| d.link_index(n).ok_or_else(|| missing(n))).collect::<Result<Vec<_>, _>>()?;
                (FeatureKind::TorsoAnglesAndToes, model.torso, links)
            }
            "humanoid" => {
                let pelvis = d.link_index("pelvis").ok_or_else(|| missing("pelvis"))?;
                let links = model.bodies.iter().copied().filter(|&b| b != pelvis).collect();
                (FeatureKind::BodiesInPelvisFrame, pelvis, links)
            }
            _ => (FeatureKind::Identity, model.torso, Vec::new()),
        };
        Ok(Self { kind, frame, links, obs_dim: model.obs_dim() })
    }

    pub fn kind(&self) -> FeatureKind {
        self.kind
    }

    /// Length of φ(s).
    pub fn dim(&self) -> usize {
        match self.kind {
            // `for_robot` never picks `Env` (an outside environment's own φ); as identity if it did.
            FeatureKind::Identity | FeatureKind::Env => self.obs_dim,
            FeatureKind::TorsoAnglesAndToes => 3 + 3 * self.links.len(),
            FeatureKind::BodiesInPelvisFrame => 3 * self.links.len(),
        }
    }

    /// φ(s) of the world's current state, whose observation is `obs`, into `out` (cleared first).
    /// Non-finite values (a physics blow-up ends the episode on that step) are written as 0.
    pub fn compute(&self, world: &World, obs: &[f32], out: &mut Vec<f32>) {
        out.clear();
        match self.kind {
            FeatureKind::Identity | FeatureKind::Env => out.extend_from_slice(obs),
            FeatureKind::TorsoAnglesAndToes | FeatureKind::BodiesInPelvisFrame => {
                let frame = world.link_pose(self.frame).unwrap_or_else(Isometry3::identity);
                if self.kind == FeatureKind::TorsoAnglesAndToes {
                    let (roll, pitch, yaw) = frame.rotation.euler_angles();
                    out.extend([roll, pitch, yaw].map(|a| a as f32));
                }
                for &l in &self.links {
                    let p = world.link_pose(l).map_or(Point3::origin(), |pose| Point3::from(pose.translation.vector));
                    let local = frame.inverse_transform_point(&p);
                    out.extend([local.x, local.y, local.z].map(|v| v as f32));
                }
            }
        }
        out.iter_mut().filter(|v| !v.is_finite()).for_each(|v| *v = 0.0);
    }
}
