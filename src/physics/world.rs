//! `World`: one robot on a terrain in a rapier world of its own: the simple way to simulate a
//! robot, and one user of the builder (`Robot::insert`) that an embedding program can use with
//! its own rapier sets instead. `World` owns the pipeline and sets, inserts the terrain and the
//! robot, and runs the per-step sequence (`before_step`, rapier's step, `after_step`).
//!
//! The world is rebuilt from the model on every reset, so no solver cache survives from one
//! episode to the next: the same state and actions give the same trajectory, bit for bit.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::glamx::Vec3;
use rapier3d::prelude::*;

use super::actuation::ActionError;
use super::build::{GRAVITY, InsertError, Robot, RobotOptions, integration_parameters};
use super::sensing::{ContactRule, RobotView, Wrench};
use super::state::{State, StateError, check_state};
use super::terrain::{Terrain, TerrainTag, insert_terrain};
use crate::robot::{RobotModel, Shape};

/// Switches for what the simulation includes (all on for normal use).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldOptions {
    pub gravity: bool,
    pub contacts: bool,
    pub joint_limits: bool,
}

impl Default for WorldOptions {
    fn default() -> Self {
        WorldOptions { gravity: true, contacts: true, joint_limits: true }
    }
}

pub struct World {
    terrain: Terrain,
    options: WorldOptions,
    pw: PhysicsWorld,
    robot: Robot,
    time: f64,
    /// The generalized velocity before the last physics step (what a blow-up is traced back to).
    previous_qvel: Vec<f32>,
}

/// A fresh rapier world with `terrain` and the robot at its zero pose, inserted in the order the
/// trajectories depend on (handles fix the solver's order): terrain body and colliders, then the
/// robot.
fn build(
    model: Arc<RobotModel>,
    terrain: &Terrain,
    options: WorldOptions,
) -> Result<(PhysicsWorld, Robot), InsertError> {
    let mut pw = PhysicsWorld::new();
    pw.gravity = if options.gravity { GRAVITY } else { Vec3::ZERO };
    pw.integration_parameters = integration_parameters(&model);
    let none = Terrain::none();
    let pieces = if options.contacts { terrain } else { &none };
    insert_terrain(pieces, model.data.contact.friction, &mut pw.bodies, &mut pw.colliders);
    let robot_options = RobotOptions { contacts: options.contacts, joint_limits: options.joint_limits };
    let robot = Robot::insert(model, robot_options, &mut pw.bodies, &mut pw.colliders, &mut pw.multibody_joints)?;
    Ok((pw, robot))
}

impl World {
    /// Builds the robot at its zero pose on `terrain`.
    ///
    /// # Panics
    /// If rapier refuses one of the model's joints (`InsertError`); `try_new` says so instead. A
    /// robot of one body (nothing below its torso) is simulated as that body.
    pub fn new(model: Arc<RobotModel>, terrain: Terrain, options: WorldOptions) -> Self {
        match Self::try_new(model, terrain, options) {
            Ok(world) => world,
            Err(e) => panic!("{e}"),
        }
    }

    /// Builds the robot at its zero pose on `terrain`, or says why rapier cannot take it.
    pub fn try_new(model: Arc<RobotModel>, terrain: Terrain, options: WorldOptions) -> Result<Self, InsertError> {
        let (pw, robot) = build(model, &terrain, options)?;
        Ok(World { terrain, options, pw, robot, time: 0.0, previous_qvel: Vec::new() })
    }

    pub fn model(&self) -> &RobotModel {
        self.robot.model()
    }

    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The robot as the builder inserted it (handles, actuation state).
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The rapier world (read only: a change would break the bit-for-bit rebuilds).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.pw
    }

    /// Simulated time since the last rebuild, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Rebuilds the world from scratch (robot at its zero pose, controls and filters at 0).
    pub fn rebuild(&mut self) {
        let model = self.robot.model_arc().clone();
        // The same model built once already (`try_new`), and the terrain does not change what
        // the insertion can refuse.
        let (pw, robot) = build(model, &self.terrain, self.options).unwrap_or_else(|e| panic!("{e}"));
        self.pw = pw;
        self.robot = robot;
        self.time = 0.0;
        self.previous_qvel.clear();
    }

    /// Replaces the terrain and rebuilds the world (robot at its zero pose).
    pub fn set_terrain(&mut self, terrain: Terrain) {
        self.terrain = terrain;
        self.rebuild();
    }

    /// The robot's state and sensing, read from this world's multibody.
    pub fn view(&self) -> RobotView<'_> {
        // The robot was inserted into this world's own set, which nothing else changes.
        self.robot.view(&self.pw.multibody_joints).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Whether `collider` carries `tag`.
    fn has_tag(&self, collider: ColliderHandle, tag: TerrainTag) -> bool {
        self.pw.colliders.get(collider).and_then(TerrainTag::of) == Some(tag)
    }

    /// Whether any robot collider touches, by `rule`, a terrain piece tagged `tag` (contacts of the
    /// last physics step).
    pub fn touches_tag(&self, tag: TerrainTag, rule: ContactRule) -> bool {
        self.view().touches(&self.pw.narrow_phase, rule, |c| self.has_tag(c, tag))
    }

    /// Marks the links touching a terrain piece tagged `tag` in the last physics step.
    pub fn links_touching_tag(&self, tag: TerrainTag, out: &mut [bool]) {
        self.view().links_touching(&self.pw.narrow_phase, |c| self.has_tag(c, tag), out)
    }

    /// Number of generalized velocities (dm_control's nv).
    pub fn nv(&self) -> usize {
        self.robot.nv()
    }

    /// Number of generalized positions (dm_control's nq: a free root has 7).
    pub fn nq(&self) -> usize {
        self.robot.nq()
    }

    /// Position of one moving joint (rad or m). `joint` indexes the description's joints
    /// (`model().description.joints`, in file order, fixed joints included), not the k-th moving
    /// joint; `None` for a joint that does not move. By name: [`Self::joint_position_by_name`].
    pub fn joint_position(&self, joint: usize) -> Option<f64> {
        self.view().joint_position(joint)
    }

    /// Velocity of one moving joint (rad/s or m/s); `joint` as in [`Self::joint_position`].
    pub fn joint_velocity(&self, joint: usize) -> Option<f64> {
        self.view().joint_velocity(joint)
    }

    /// Joint position by name.
    pub fn joint_position_by_name(&self, name: &str) -> Option<f64> {
        self.joint_position(self.model().description.joint_index(name)?)
    }

    /// Joint velocity by name.
    pub fn joint_velocity_by_name(&self, name: &str) -> Option<f64> {
        self.joint_velocity(self.model().description.joint_index(name)?)
    }

    /// World pose of a link's frame, read from the multibody. `link` indexes the description's
    /// links (`model().description.links`, in file order); by name: [`Self::link_pose_by_name`].
    pub fn link_pose(&self, link: usize) -> Option<Isometry3<f64>> {
        self.view().link_pose(link)
    }

    /// World pose of the link named `name`.
    pub fn link_pose_by_name(&self, name: &str) -> Option<Isometry3<f64>> {
        self.link_pose(self.model().description.link_index(name)?)
    }

    /// World pose of the torso frame.
    pub fn torso_pose(&self) -> Isometry3<f64> {
        self.view().torso_pose()
    }

    /// Torso linear velocity (of the frame origin) and angular velocity, world frame.
    pub fn torso_velocity(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.view().torso_velocity()
    }

    /// Linear velocity of a link frame's origin and angular velocity, world frame, from the
    /// multibody's generalized velocity (the rigid-body copies lag by one step).
    pub fn link_velocity(&self, link: usize) -> Option<(Vector3<f64>, Vector3<f64>)> {
        self.view().link_velocity(link)
    }

    /// Pitch of the torso about world y (planar robots: exactly the root hinge angle).
    pub fn torso_pitch(&self) -> f64 {
        self.view().torso_pitch()
    }

    /// Whole-robot centre of mass, world frame.
    pub fn center_of_mass(&self) -> Vector3<f64> {
        self.view().center_of_mass()
    }

    /// Velocity of the whole-robot centre of mass (dm_control's torso subtreelinvel), world frame.
    pub fn center_of_mass_velocity(&self) -> Vector3<f64> {
        self.view().center_of_mass_velocity()
    }

    /// Kinetic energy of the robot, J (armature excluded).
    pub fn kinetic_energy(&self) -> f64 {
        self.view().kinetic_energy()
    }

    /// Generalized positions in dm_control's layout (see `RobotView::qpos`).
    pub fn qpos(&self) -> Vec<f64> {
        self.view().qpos()
    }

    /// Generalized velocities in dm_control's layout (see `RobotView::qvel`).
    pub fn qvel(&self) -> Vec<f64> {
        self.view().qvel()
    }

    pub fn state(&self) -> State {
        self.view().state()
    }

    /// Rebuilds the world and puts the robot in `state` (layout of `qpos`/`qvel`; a free root's
    /// quaternion is normalised). Controls and servo filters restart at 0.
    pub fn set_state(&mut self, state: &State) -> Result<(), StateError> {
        check_state(self.model(), state)?;
        self.rebuild();
        self.robot.set_state(&mut self.pw.bodies, &mut self.pw.multibody_joints, state)
    }

    /// Sets the actions (one per actuator, clamped to [−1, 1]) used by the following physics steps.
    /// Servo actions are mapped linearly onto their control range. An action of the wrong length
    /// or with a non-finite entry is refused (`Robot::set_action`).
    pub fn set_action(&mut self, action: &[f32]) -> Result<(), ActionError> {
        self.robot.set_action(action)
    }

    /// Servo filter activations (one per actuator; 0 for motors).
    pub fn activations(&self) -> &[f64] {
        self.robot.activations()
    }

    /// Advances one physics step (`physics.dt`).
    pub fn step_physics(&mut self) {
        let dt = self.model().data.physics.dt;
        // Our own sets hold the robot, so its handles are always there.
        let held = "World's sets hold its robot";
        self.previous_qvel.clear();
        let view = self.robot.view(&self.pw.multibody_joints).expect(held);
        self.previous_qvel.extend(view.multibody().generalized_velocity().iter());
        self.robot.before_step(&mut self.pw.bodies, &self.pw.multibody_joints).expect(held);
        self.pw.step();
        self.robot.after_step(&mut self.pw.bodies, &mut self.pw.multibody_joints, dt).expect(held);
        self.time += dt;
    }

    /// The contact wrench on each URDF link from the last physics step (world frame, about the
    /// link's COM).
    pub fn contact_wrenches(&self, out: &mut [Wrench]) {
        let dt = self.model().data.physics.dt;
        self.view().contact_wrenches(&self.pw.narrow_phase, &self.pw.colliders, dt, out)
    }

    /// Links touching the terrain in the last physics step.
    pub fn terrain_contacts(&self, out: &mut [bool]) {
        // Everything in this world that is not the robot is terrain.
        self.view().links_touching(&self.pw.narrow_phase, |_| true, out)
    }

    /// Lowest point of the robot's collision shapes, m, from the multibody's current poses (collider
    /// copies only move at the next step).
    pub fn lowest_point(&self) -> f64 {
        self.view().lowest_point()
    }

    /// Deepest penetration of a robot collider into the terrain in the last physics step, m (0 if none).
    pub fn max_terrain_penetration(&self) -> f64 {
        self.view().max_external_penetration(&self.pw.narrow_phase)
    }

    /// Every robot collider with its world pose (for rendering), read from the multibody.
    pub fn robot_shapes(&self) -> Vec<(usize, Shape, Isometry3<f64>)> {
        self.view().robot_shapes()
    }

    /// The largest |generalized velocity| entry, for blow-up detection.
    pub fn max_speed(&self) -> f64 {
        self.view().max_speed()
    }

    /// True when every generalized coordinate and velocity is finite.
    pub fn is_finite(&self) -> bool {
        self.view().is_finite()
    }

    /// What went first in a blow-up past `bound` (rad/s or m/s): the joint and the body it moves, and
    /// the others past the bound in the same physics step (`RobotView::divergence`, traced back
    /// through the velocities before the last physics step).
    pub fn divergence(&self, bound: f64) -> super::sensing::Divergence {
        let previous = (!self.previous_qvel.is_empty()).then_some(&self.previous_qvel[..]);
        self.view().divergence(previous, bound)
    }

    /// A vertical ray from `from` downward against the terrain only: the height above the surface below.
    pub fn height_above_terrain(&self, from: Point3<f64>) -> Option<f64> {
        self.view().height_above(&self.pw.colliders, from, |_, _| true)
    }
}
