//! The proprioceptive observation `s` in the bisk layout (the paper's dims: Cheetah 59, Walker 59,
//! Quadruped 145, Humanoid 149): joint positions (root x, and y for 3D robots, removed; a free root as
//! position + unit quaternion), joint velocities (a free root as world linear and body-frame angular
//! velocity), then for every body with mass its contact wrench (torque xyz, force xyz about its
//! COM, world frame), each entry clipped to [−1, 1].

use super::sensing::Wrench;
use super::world::World;
use crate::robot::Root;

/// Reusable buffers for building observations without allocating per step.
#[derive(Clone, Debug, Default)]
pub struct ObservationBuffers {
    wrenches: Vec<Wrench>,
}

impl ObservationBuffers {
    /// Writes `s` into `out` (cleared first).
    pub fn proprioception(&mut self, world: &World, out: &mut Vec<f32>) {
        let model = world.model();
        out.clear();
        let qpos = world.qpos();
        let qvel = world.qvel();
        let skip = match model.root {
            Root::Planar { x, .. } => vec![x],
            Root::Free { .. } => vec![0, 1],
            Root::Fixed { .. } => vec![],
        };
        out.extend(qpos.iter().enumerate().filter(|(i, _)| !skip.contains(i)).map(|(_, &q)| q as f32));
        out.extend(qvel.iter().map(|&v| v as f32));
        self.wrenches.resize(model.description.links.len(), Wrench::default());
        world.contact_wrenches(&mut self.wrenches);
        for &b in &model.bodies {
            let w = &self.wrenches[b];
            for v in w.torque.iter().chain(w.force.iter()) {
                out.push(v.clamp(-1.0, 1.0) as f32);
            }
        }
    }
}
