//! State: the robot's generalized coordinates in dm_control's layout (`qpos`, `qvel`), read from
//! and written to the multibody. rapier's own layout differs: a planar root is one joint with
//! coordinates lin x, y, z and pitch (y held at 0), a free root's linear velocity is its body
//! COM's, and the moving joints follow in multibody order.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use super::build::{HandleError, PLANAR_PITCH, PLANAR_X, PLANAR_Y, PLANAR_Z, Robot};
use super::convert::to_pose;
use super::sensing::RobotView;
use crate::robot::{RobotModel, Root};

/// A state `set_state` cannot take.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StateError {
    #[error("state has {positions} positions and {velocities} velocities; the robot has {nq} and {nv}")]
    Dims { positions: usize, velocities: usize, nq: usize, nv: usize },
    #[error("state entry {index} is not finite ({value})")]
    NonFinite { index: usize, value: f64 },
    #[error(transparent)]
    Handles(#[from] HandleError),
}

/// A generalized-coordinate state of the robot in the model's layout (see `RobotView::qpos`).
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub qpos: Vec<f64>,
    pub qvel: Vec<f64>,
}

/// Number of generalized velocities (dm_control's nv).
pub fn nv(model: &RobotModel) -> usize {
    model.root_qvel_dim() + model.joints.len()
}

/// Number of generalized positions (dm_control's nq: a free root has 7).
pub fn nq(model: &RobotModel) -> usize {
    let root = match model.root {
        Root::Planar { .. } => 3,
        Root::Free { .. } => 7,
        Root::Fixed { .. } => 0,
    };
    root + model.joints.len()
}

/// Checks a state's dimensions and finiteness against `model`.
pub fn check_state(model: &RobotModel, state: &State) -> Result<(), StateError> {
    let (nq, nv) = (nq(model), nv(model));
    if state.qpos.len() != nq || state.qvel.len() != nv {
        return Err(StateError::Dims { positions: state.qpos.len(), velocities: state.qvel.len(), nq, nv });
    }
    if let Some((index, &value)) = state.qpos.iter().chain(&state.qvel).enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(StateError::NonFinite { index, value });
    }
    Ok(())
}

impl<'a> RobotView<'a> {
    /// Position of one moving joint (rad or m).
    pub fn joint_position(&self, joint: usize) -> Option<f64> {
        let dof = self.robot.dofs.get(joint).copied().flatten()?;
        let link = self.mb.link(dof.link)?;
        Some(link.joint().coords()[dof.coord] as f64)
    }

    /// Velocity of one moving joint (rad/s or m/s).
    pub fn joint_velocity(&self, joint: usize) -> Option<f64> {
        let dof = self.robot.dofs.get(joint).copied().flatten()?;
        self.mb.generalized_velocity().get(dof.index).map(|&v| v as f64)
    }

    /// Generalized positions in dm_control's layout: the root (planar: the URDF chain's x, z and pitch
    /// in file order; free: position then unit quaternion w, x, y, z), then the moving joints.
    pub fn qpos(&self) -> Vec<f64> {
        let model = &*self.robot.model;
        let mut q = Vec::with_capacity(nq(model));
        match &model.root {
            Root::Planar { x, z, .. } => {
                let c = self.mb.link(self.robot.link_mb[model.torso]).map(|l| l.joint().coords()).unwrap_or_default();
                let origin = model.root.origin().translation.vector;
                for k in 0..3 {
                    q.push(if k == *x {
                        c[PLANAR_X] as f64 + origin.x
                    } else if k == *z {
                        c[PLANAR_Z] as f64 + origin.z
                    } else {
                        c[3 + 1] as f64
                    });
                }
                // rapier's angular coordinate accumulates; report it as is (dm_control's rooty is unwrapped too).
            }
            Root::Free { .. } => {
                let p = self.torso_pose();
                let r = p.rotation;
                q.extend_from_slice(&[p.translation.x, p.translation.y, p.translation.z, r.w, r.i, r.j, r.k]);
            }
            Root::Fixed { .. } => {}
        }
        for &j in &model.joints {
            q.push(self.joint_position(j).unwrap_or(0.0));
        }
        q
    }

    /// Generalized velocities in dm_control's layout: the root (planar: x, z, pitch rates in chain
    /// order; free: world linear velocity of the torso origin, then body-frame angular velocity),
    /// then the moving joints.
    pub fn qvel(&self) -> Vec<f64> {
        let model = &*self.robot.model;
        let mut v = Vec::with_capacity(nv(model));
        let gv = self.mb.generalized_velocity();
        match &model.root {
            Root::Planar { x, z, .. } => {
                for k in 0..3 {
                    v.push(if k == *x {
                        gv[PLANAR_X] as f64
                    } else if k == *z {
                        gv[PLANAR_Z] as f64
                    } else {
                        gv[PLANAR_PITCH] as f64
                    });
                }
            }
            Root::Free { .. } => {
                let (lin, ang) = self.torso_velocity();
                let body_ang = self.torso_pose().rotation.inverse() * ang;
                v.extend_from_slice(&[lin.x, lin.y, lin.z, body_ang.x, body_ang.y, body_ang.z]);
            }
            Root::Fixed { .. } => {}
        }
        for &j in &model.joints {
            v.push(self.joint_velocity(j).unwrap_or(0.0));
        }
        v
    }

    pub fn state(&self) -> State {
        State { qpos: self.qpos(), qvel: self.qvel() }
    }
}

impl Robot {
    pub fn nq(&self) -> usize {
        nq(&self.model)
    }

    pub fn nv(&self) -> usize {
        nv(&self.model)
    }

    /// Puts the robot in `state` (layout of `RobotView::qpos`/`qvel`; a free root's quaternion is
    /// normalised) and restarts controls and servo filters at 0.
    ///
    /// Exact on a robot just inserted (every coordinate 0): the same state then gives the same
    /// trajectory, bit for bit, which is why `World` rebuilds before every `set_state`. On a robot
    /// that has moved, its coordinates are first zeroed (exactly, by subtracting them) and the
    /// state applied after; what rapier carries from step to step beyond the coordinates (contact
    /// warm starts) stays, so the following trajectory may differ in the last bits.
    pub fn set_state(
        &mut self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        state: &State,
    ) -> Result<(), StateError> {
        let model = self.model.clone();
        check_state(&model, state)?;
        let nv_total = self.multibody(multibody_joints)?.ndofs();
        let mut disp = vec![0.0f32; nv_total];
        let mut vel = vec![0.0f32; nv_total];
        let root_q = match &model.root {
            Root::Planar { x, z, pitch, origin, .. } => {
                disp[PLANAR_X] = (state.qpos[*x] - origin.translation.x) as f32;
                disp[PLANAR_Z] = (state.qpos[*z] - origin.translation.z) as f32;
                disp[PLANAR_PITCH] = state.qpos[*pitch] as f32;
                vel[PLANAR_X] = state.qvel[*x] as f32;
                vel[PLANAR_Z] = state.qvel[*z] as f32;
                vel[PLANAR_PITCH] = state.qvel[*pitch] as f32;
                3
            }
            Root::Free { .. } => {
                // Set the free root by its rigid-body pose; the multibody reads it back below.
                let q = &state.qpos;
                let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[4], q[5], q[6]));
                let pose = Isometry3::from_parts(Vector3::new(q[0], q[1], q[2]).into(), rotation);
                let torso = self.handles.root;
                let body = bodies.get_mut(torso).ok_or(HandleError::Body(torso))?;
                body.set_position(to_pose(&(pose * self.offset[model.torso].inverse())), true);
                let ang_world = rotation * Vector3::new(state.qvel[3], state.qvel[4], state.qvel[5]);
                // qvel holds the torso origin's velocity; the multibody's root velocity is its body
                // COM's (see `Robot::insert`), so shift it by ω × (com − origin).
                let com_offset = rotation * self.root_com;
                let lin = Vector3::new(state.qvel[0], state.qvel[1], state.qvel[2]) + ang_world.cross(&com_offset);
                for k in 0..3 {
                    vel[k] = lin[k] as f32;
                    vel[3 + k] = ang_world[k] as f32;
                }
                7
            }
            Root::Fixed { .. } => 0,
        };
        for (k, &j) in model.joints.iter().enumerate() {
            let Some(dof) = self.dofs[j] else { continue };
            disp[dof.index] = state.qpos[root_q + k] as f32;
            vel[dof.index] = state.qvel[model.root_qvel_dim() + k] as f32;
        }
        let to_zero = self.coordinates_to_zero(self.multibody(multibody_joints)?);
        let mb = self.multibody_mut(multibody_joints)?;
        let read_root = matches!(model.root, Root::Free { .. });
        mb.forward_kinematics(bodies, read_root);
        if let Some(to_zero) = to_zero {
            mb.apply_displacements(&to_zero);
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(&vel);
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, true);
        self.ctrl.fill(0.0);
        self.activation.fill(0.0);
        Ok(())
    }

    /// The displacement that brings every coordinate `set_state` writes back to exactly 0
    /// (x + (−x) = 0 in floating point), or `None` when they all are 0 already.
    fn coordinates_to_zero(&self, mb: &Multibody) -> Option<Vec<f32>> {
        let mut zero = vec![0.0f32; mb.ndofs()];
        if let Root::Planar { .. } = self.model.root {
            let c = mb.link(self.link_mb[self.model.torso])?.joint().coords();
            // Planar coordinates: lin x, y, z, then the pitch as angular y (coordinate 4).
            for (index, coord) in [(PLANAR_X, 0), (PLANAR_Y, 1), (PLANAR_Z, 2), (PLANAR_PITCH, 4)] {
                zero[index] = -c[coord];
            }
        }
        for dof in self.dofs.iter().flatten() {
            if let Some(link) = mb.link(dof.link) {
                zero[dof.index] = -link.joint().coords()[dof.coord];
            }
        }
        zero.iter().any(|&z| z != 0.0).then_some(zero)
    }
}
