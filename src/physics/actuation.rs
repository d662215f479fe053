//! Actuation: turning an action into joint torques every physics step, and the per-step work
//! rapier needs around its own step. The caller's loop is `before_step`, its pipeline's step, then
//! `after_step` (see `Robot`).
//!
//! - Actuator, spring and coupling forces are true joint torques: equal and opposite body torques
//!   on child and parent about the world joint axis (a force pair at one point for slides), set
//!   every physics step from the multibody's current joint positions. Springs are explicit here
//!   because rapier's implicit joint springs add damping.
//! - Servo filters follow MuJoCo: act_dot = (ctrl − act)/τ, Euler-integrated after the step.
//! - A planar root keeps a y DoF (locking it breaks friction in rapier 0.36); `after_step` resets
//!   its coordinate and velocity to exactly 0.

use rapier3d::prelude::*;

use super::build::{HandleError, PLANAR_Y, Robot};
use super::convert::to_vec;
use crate::robot::{Actuator, JointKind, Root};

/// An action the physics refuses: one that would turn every joint torque, then the whole state,
/// into NaN without a word.
#[derive(Debug, thiserror::Error, Clone, Copy, PartialEq)]
pub enum ActionError {
    #[error("action has {got} entries, the robot has {expected} actuators")]
    Dim { expected: usize, got: usize },
    #[error("action entry {index} is not finite ({value})")]
    NonFinite { index: usize, value: f32 },
}

/// Checks an action's length against `expected` actuators and that every entry is finite: the one
/// guard behind `Robot::set_action` and every environment's `step`.
pub fn check_action(action: &[f32], expected: usize) -> Result<(), ActionError> {
    if action.len() != expected {
        return Err(ActionError::Dim { expected, got: action.len() });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
        return Err(ActionError::NonFinite { index, value });
    }
    Ok(())
}

impl Robot {
    /// Sets the actions (one per actuator, clamped to [−1, 1]) used by the following physics
    /// steps. Servo actions are mapped linearly onto their control range, PD actions onto a target
    /// around the home position. An action of the wrong length or with a non-finite entry is
    /// refused and the controls stay as they were.
    pub fn set_action(&mut self, action: &[f32]) -> Result<(), ActionError> {
        check_action(action, self.model.actuators.len())?;
        for (i, a) in self.model.actuators.iter().enumerate() {
            let u = action[i].clamp(-1.0, 1.0) as f64;
            self.ctrl[i] = match a {
                Actuator::Motor { .. } => u,
                Actuator::Pd { home, action_scale, .. } => home + action_scale * u,
                Actuator::Servo { ctrl_range: [lo, hi], .. } => lo + (u + 1.0) * 0.5 * (hi - lo),
            };
        }
        Ok(())
    }

    /// Current controls, one per actuator, in actuator units (servo targets in their ctrl_range, PD
    /// targets in rad or m).
    pub fn controls(&self) -> &[f64] {
        &self.ctrl
    }

    /// Servo filter activations (one per actuator; 0 for motors).
    pub fn activations(&self) -> &[f64] {
        &self.activation
    }

    /// The generalized force on each URDF joint (N·m or N) that the last `before_step` applied:
    /// actuators, springs and couplings together.
    pub fn joint_forces(&self) -> &[f64] {
        &self.joint_force
    }

    /// Before each physics step: replaces the user forces and torques on every robot body with the
    /// joint torques of the actuators, springs and couplings at the current joint positions.
    /// Call it every step, since rapier keeps user forces until they are reset.
    pub fn before_step(
        &mut self,
        bodies: &mut RigidBodySet,
        multibody_joints: &MultibodyJointSet,
    ) -> Result<(), HandleError> {
        // Taken out for the step so the view can borrow the robot (no allocation: put back below).
        let mut joint_force = std::mem::take(&mut self.joint_force);
        let result = self.apply_joint_forces(&mut joint_force, bodies, multibody_joints);
        self.joint_force = joint_force;
        result
    }

    fn apply_joint_forces(
        &self,
        joint_force: &mut [f64],
        bodies: &mut RigidBodySet,
        multibody_joints: &MultibodyJointSet,
    ) -> Result<(), HandleError> {
        let view = self.view(multibody_joints)?;
        let model = &*self.model;
        joint_force.fill(0.0);
        for (i, a) in model.actuators.iter().enumerate() {
            match a {
                Actuator::Motor { joint, gear, velocity_limit, .. } => {
                    let torque = gear * self.ctrl[i];
                    joint_force[*joint] += match velocity_limit {
                        Some(limit) => along_speed_line(torque, view.joint_velocity(*joint).unwrap_or(0.0), *limit),
                        None => torque,
                    };
                }
                Actuator::Pd { joint, stiffness, damping, effort_limit, velocity_limit, .. } => {
                    let q = view.joint_position(*joint).unwrap_or(0.0);
                    let speed = view.joint_velocity(*joint).unwrap_or(0.0);
                    let torque =
                        (stiffness * (self.ctrl[i] - q) - damping * speed).clamp(-effort_limit, *effort_limit);
                    joint_force[*joint] += velocity_limit.map_or(torque, |limit| along_speed_line(torque, speed, limit));
                }
                Actuator::Servo { joints, gain, force_range, .. } => {
                    let length: f64 = joints.iter().map(|&(j, c)| c * view.joint_position(j).unwrap_or(0.0)).sum();
                    let mut force = gain * (self.activation[i] - length);
                    if let Some([lo, hi]) = force_range {
                        force = force.clamp(*lo, *hi);
                    }
                    for &(j, c) in joints {
                        joint_force[j] += c * force;
                    }
                }
            }
        }
        for &j in &model.joints {
            let k = model.stiffness[j];
            if k != 0.0 {
                joint_force[j] -= k * view.joint_position(j).unwrap_or(0.0);
            }
        }
        for c in &model.couplings {
            let (mut violation, mut rate) = (0.0, 0.0);
            for &(j, coef) in &c.joints {
                violation += coef * view.joint_position(j).unwrap_or(0.0);
                rate += coef * view.joint_velocity(j).unwrap_or(0.0);
            }
            let force = -(c.stiffness * (violation - c.offset) + c.damping * rate);
            for &(j, coef) in &c.joints {
                joint_force[j] += coef * force;
            }
        }
        for &h in self.handles.link_bodies.iter().flatten() {
            let b = bodies.get_mut(h).ok_or(HandleError::Body(h))?;
            b.reset_forces(false);
            b.reset_torques(false);
        }
        let d = &model.description;
        for &j in &model.joints {
            let f = joint_force[j];
            if f == 0.0 {
                continue;
            }
            let joint = &d.joints[j];
            let (Some(parent), Some(child)) =
                (self.handles.link_bodies[joint.parent], self.handles.link_bodies[joint.child])
            else {
                continue;
            };
            // A moving joint's child always has a multibody link (checked at insertion).
            let Some(child_pose) = view.link_pose(joint.child) else { continue };
            let axis = child_pose.rotation * joint.axis.into_inner();
            let v = to_vec(&(axis * f));
            match joint.kind {
                JointKind::Prismatic => {
                    // A force pair at one point does no work on any other DoF.
                    let p = to_vec(&child_pose.translation.vector);
                    bodies.get_mut(child).ok_or(HandleError::Body(child))?.add_force_at_point(v, p, false);
                    bodies.get_mut(parent).ok_or(HandleError::Body(parent))?.add_force_at_point(-v, p, false);
                }
                _ => {
                    bodies.get_mut(child).ok_or(HandleError::Body(child))?.add_torque(v, false);
                    bodies.get_mut(parent).ok_or(HandleError::Body(parent))?.add_torque(-v, false);
                }
            }
        }
        Ok(())
    }

    /// After each physics step of `dt` seconds (the model's `physics.dt` for the filters to match
    /// MuJoCo's): advances the servo filters and holds a planar robot exactly in the x–z plane.
    pub fn after_step(
        &mut self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        dt: f64,
    ) -> Result<(), HandleError> {
        // MuJoCo's filter: act_dot = (ctrl − act)/τ, Euler-integrated after the force is computed.
        for (i, a) in self.model.actuators.iter().enumerate() {
            if let Actuator::Servo { filter_time_constant, .. } = a {
                self.activation[i] += dt * (self.ctrl[i] - self.activation[i]) / filter_time_constant;
            }
        }
        if matches!(self.model.root, Root::Planar { .. }) {
            self.hold_planar(bodies, multibody_joints)?;
        }
        Ok(())
    }

    /// Keeps a planar robot exactly in the x–z plane: rapier's root must keep a y DoF (see the module
    /// comment), which is reset to 0 with its velocity after every step.
    fn hold_planar(
        &mut self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
    ) -> Result<(), HandleError> {
        let torso_mb = self.link_mb[self.model.torso];
        let mb = self.multibody_mut(multibody_joints)?;
        let Some(torso) = mb.link(torso_mb) else { return Ok(()) };
        let y = torso.joint().coords()[PLANAR_Y];
        if y != 0.0 {
            self.displacement.clear();
            self.displacement.resize(mb.ndofs(), 0.0);
            self.displacement[PLANAR_Y] = -y;
            mb.apply_displacements(&self.displacement);
            mb.forward_kinematics(bodies, false);
            mb.update_rigid_bodies(bodies, false);
        }
        mb.generalized_velocity_mut()[PLANAR_Y] = 0.0;
        Ok(())
    }
}

/// A motor's torque on its torque–speed line: along the motion it falls linearly from `torque` at rest
/// to 0 at the no-load speed `limit`; braking against the motion is not limited.
fn along_speed_line(torque: f64, speed: f64, limit: f64) -> f64 {
    if torque * speed > 0.0 { torque * (1.0 - speed.abs() / limit).max(0.0) } else { torque }
}
