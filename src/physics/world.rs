//! `World`: one robot as a rapier reduced-coordinate multibody on a terrain of fixed colliders.
//!
//! What follows `rapier-notes.md` (our measurements of rapier against MuJoCo):
//! - Actuator, spring and coupling forces are true joint torques: equal and opposite body torques
//!   on child and parent about the world joint axis, set every physics step.
//! - Damping and armature are the multibody's per-DoF implicit terms; rapier's default 0.1 angular
//!   damping is zeroed first. Springs are explicit torques (rapier's implicit springs add damping).
//! - Planar roots lock only roll and yaw (locking y breaks friction in rapier 0.36); y is held at
//!   exactly 0 by resetting its coordinate and velocity after every physics step.
//! - Poses are read from the multibody links, not from the rigid-body copies.
//!
//! The world is rebuilt from the model on every reset, so no solver cache survives from one
//! episode to the next: the same state and actions give the same trajectory, bit for bit.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rapier3d::glamx::{Mat3, Pose3, Quat, Vec3};
use rapier3d::prelude::*;

use crate::robot::{Actuator, JointKind, RobotModel, Root, Shape};

/// What the terrain is made of: each piece is a fixed collider.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainPiece {
    pub shape: TerrainShape,
    pub pose: Isometry3<f64>,
    /// What touching it means (the task decides; `Lava` contacts are reported separately).
    pub kind: TerrainKind,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TerrainShape {
    /// The plane z = 0 of `pose`, solid below.
    HalfSpace,
    Primitive(Shape),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TerrainKind {
    Solid,
    /// Solid, and touching it ends a task episode.
    Lava,
    /// Solid, bounding the course (not drawn: a side wall would hide the side view).
    Wall,
}

/// The ground the robot stands on.
#[derive(Clone, Debug, PartialEq)]
pub struct Terrain {
    pub pieces: Vec<TerrainPiece>,
}

impl Terrain {
    /// A flat floor at z = 0.
    pub fn flat() -> Self {
        Terrain {
            pieces: vec![TerrainPiece {
                shape: TerrainShape::HalfSpace,
                pose: Isometry3::identity(),
                kind: TerrainKind::Solid,
            }],
        }
    }

    /// No ground at all (fixed-base replays and free fall).
    pub fn none() -> Self {
        Terrain { pieces: Vec::new() }
    }
}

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

/// A state `World::set_state` cannot take.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StateError {
    #[error("state has {positions} positions and {velocities} velocities; the robot has {nq} and {nv}")]
    Dims { positions: usize, velocities: usize, nq: usize, nv: usize },
    #[error("state entry {index} is not finite ({value})")]
    NonFinite { index: usize, value: f64 },
}

/// A generalized-coordinate state of the robot in the model's layout (see `World::qpos`).
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub qpos: Vec<f64>,
    pub qvel: Vec<f64>,
}

/// Where one URDF joint lives in the multibody.
#[derive(Clone, Copy, Debug)]
struct Dof {
    /// Multibody link id of the joint's child.
    link: usize,
    /// Index into the generalized velocity vector.
    index: usize,
    /// Which of the joint's six coordinates is free (3 = angular x for hinges, 0 = linear x for slides).
    coord: usize,
}

/// The contact wrench on one body, world frame, about the body's centre of mass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub torque: Vector3<f64>,
    pub force: Vector3<f64>,
}

pub struct World {
    model: Arc<RobotModel>,
    terrain: Terrain,
    options: WorldOptions,
    pw: PhysicsWorld,
    mb_index: Option<MultibodyIndex>,
    /// Rigid body of each URDF link (`None` for links above the torso: world and root dummies).
    link_body: Vec<Option<RigidBodyHandle>>,
    /// Multibody link id of each URDF link that has a body.
    link_mb: Vec<usize>,
    /// The link whose rigid body carries each link: itself, or for a link welded on by a fixed
    /// joint (a toe, a hand) the nearest moving ancestor, so no multibody link is spent on it.
    host: Vec<usize>,
    /// Each link's frame in its host body's frame (identity, except for welded links and a free
    /// root's torso, whose body frame sits at its COM).
    offset: Vec<Isometry3<f64>>,
    /// Each host body's centre of mass in the body's frame (its own and its welded links' masses).
    host_com: Vec<Vector3<f64>>,
    /// A free root's body COM in the torso link frame (where its body frame sits).
    root_com: Vector3<f64>,
    /// Per URDF joint, for the moving joints outside the root.
    dofs: Vec<Option<Dof>>,
    /// Collider → what it belongs to: URDF link index, or `usize::MAX` for terrain.
    collider_owner: std::collections::HashMap<ColliderHandle, (usize, TerrainKind)>,
    /// Current clamped controls, one per actuator, in actuator units (servo targets mapped to ctrl_range).
    ctrl: Vec<f64>,
    /// Servo filter states (0 for motors).
    activation: Vec<f64>,
    /// Scratch: generalized force per URDF joint.
    joint_force: Vec<f64>,
    /// Scratch: a generalized displacement (the planar hold), so a step allocates nothing of ours.
    displacement: Vec<f32>,
    time: f64,
}

/// Planar-root generalized velocity order in rapier: lin x, lin y, lin z, ang y.
const PLANAR_X: usize = 0;
const PLANAR_Y: usize = 1;
const PLANAR_Z: usize = 2;
const PLANAR_PITCH: usize = 3;

impl World {
    /// Builds the robot at its zero pose on `terrain`.
    pub fn new(model: Arc<RobotModel>, terrain: Terrain, options: WorldOptions) -> Self {
        let n_act = model.actuators.len();
        let n_joints = model.description.joints.len();
        let mut world = World {
            model,
            terrain,
            options,
            pw: PhysicsWorld::new(),
            mb_index: None,
            link_body: Vec::new(),
            link_mb: Vec::new(),
            host: Vec::new(),
            offset: Vec::new(),
            host_com: Vec::new(),
            root_com: Vector3::zeros(),
            dofs: vec![None; n_joints],
            collider_owner: Default::default(),
            ctrl: vec![0.0; n_act],
            activation: vec![0.0; n_act],
            joint_force: vec![0.0; n_joints],
            displacement: Vec::new(),
            time: 0.0,
        };
        world.build();
        world
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// Simulated time since the last rebuild, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Rebuilds the world from scratch (robot at its zero pose, controls and filters at 0).
    pub fn rebuild(&mut self) {
        self.build();
    }

    /// Replaces the terrain and rebuilds the world (robot at its zero pose).
    pub fn set_terrain(&mut self, terrain: Terrain) {
        self.terrain = terrain;
        self.build();
    }

    /// Whether any robot collider touches a lava piece (contacts of the last physics step).
    pub fn touches_lava(&self) -> bool {
        self.pw.narrow_phase.contact_pairs().any(|pair| {
            let kind = |h| self.collider_owner.get(&h).copied();
            let (Some((l1, k1)), Some((l2, k2))) = (kind(pair.collider1), kind(pair.collider2)) else { return false };
            let lava_robot = (l1 == usize::MAX && k1 == TerrainKind::Lava && l2 != usize::MAX)
                || (l2 == usize::MAX && k2 == TerrainKind::Lava && l1 != usize::MAX);
            lava_robot && pair.has_any_active_contact()
        })
    }

    fn build(&mut self) {
        let model = self.model.clone();
        let d = &model.description;
        let data = &model.data;
        let mut pw = PhysicsWorld::new();
        pw.gravity = if self.options.gravity { Vec3::new(0.0, 0.0, -9.81) } else { Vec3::ZERO };
        pw.integration_parameters.dt = data.physics.dt as f32;
        pw.integration_parameters.num_solver_iterations = data.physics.solver_iterations;
        // Contacts are created 5 cm before touching (rapier's default is 2 cm): a foot moving at a
        // few m/s covers 2 cm in one 0.01 s step and otherwise sinks in before its contact exists.
        pw.integration_parameters.normalized_prediction_distance = 0.05;

        let ground = pw.insert_body(RigidBodyBuilder::fixed().build());
        self.collider_owner.clear();
        if self.options.contacts {
            for piece in &self.terrain.pieces {
                let shape = match piece.shape {
                    TerrainShape::HalfSpace => SharedShape::halfspace(Vec3::Z),
                    TerrainShape::Primitive(s) => shared_shape(&s),
                };
                let collider = ColliderBuilder::new(shape)
                    .position(to_pose(&piece.pose))
                    .friction(data.contact.friction as f32)
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    .collision_groups(InteractionGroups::new(Group::GROUP_32, Group::ALL, InteractionTestMode::And))
                    .build();
                let h = pw.insert_collider(collider, Some(ground));
                self.collider_owner.insert(h, (usize::MAX, piece.kind));
            }
        }

        // Links above the torso (world, root dummies) get no body; the torso is the multibody root
        // for free and fixed roots, or hangs from the ground by one planar joint.
        let zero = d.zero_pose();
        let root_joints = model.root.urdf_joints();
        let above_torso: Vec<bool> =
            (0..d.links.len()).map(|l| l != model.torso && is_ancestor(d, l, model.torso)).collect();
        let groups = self_collision_groups(&model);
        // Welded links ride on their parent's body (same rigid motion, fewer multibody links).
        self.host = (0..d.links.len()).collect();
        self.offset = vec![Isometry3::identity(); d.links.len()];
        for j in d.joints_topological() {
            let joint = &d.joints[j];
            if joint.kind == JointKind::Fixed && !root_joints.contains(&j) && joint.child != model.torso {
                self.host[joint.child] = self.host[joint.parent];
                self.offset[joint.child] = self.offset[joint.parent] * joint.origin;
            }
        }
        // rapier takes a free root's generalized linear velocity as its body's COM velocity but moves
        // the body frame with it; both agree only if the frame is at the body's COM (torso and welded
        // links together), so put it there.
        self.root_com = Vector3::zeros();
        if let (Root::Free { .. }, Some((_, com, _))) = (&model.root, self.hosted_mass(d, model.torso)) {
            self.root_com = com;
            let shift = Isometry3::translation(-com.x, -com.y, -com.z);
            for l in 0..d.links.len() {
                if self.host[l] == model.torso {
                    self.offset[l] = shift * self.offset[l];
                }
            }
        }
        self.link_body = vec![None; d.links.len()];
        self.host_com = vec![Vector3::zeros(); d.links.len()];
        for l in 0..d.links.len() {
            if above_torso[l] || self.host[l] != l {
                continue;
            }
            let body_type = if l == model.torso && matches!(model.root, Root::Fixed { .. }) {
                RigidBodyType::Fixed
            } else {
                RigidBodyType::Dynamic
            };
            let body_pose = zero[l] * self.offset[l].inverse();
            let mut rb = RigidBodyBuilder::new(body_type).pose(to_pose(&body_pose)).can_sleep(false);
            if let Some((mass, com, inertia)) = self.hosted_mass(d, l) {
                self.host_com[l] = com;
                let c = Vec3::new(com.x as f32, com.y as f32, com.z as f32);
                let i = inertia;
                let m = Mat3::from_cols_array(&[
                    i[(0, 0)] as f32,
                    i[(1, 0)] as f32,
                    i[(2, 0)] as f32,
                    i[(0, 1)] as f32,
                    i[(1, 1)] as f32,
                    i[(2, 1)] as f32,
                    i[(0, 2)] as f32,
                    i[(1, 2)] as f32,
                    i[(2, 2)] as f32,
                ]);
                rb = rb.additional_mass_properties(MassProperties::with_inertia_matrix(c, mass as f32, m));
            }
            self.link_body[l] = Some(pw.insert_body(rb.build()));
        }
        for (l, link) in d.links.iter().enumerate() {
            if above_torso[l] {
                continue;
            }
            let handle = self.link_body[self.host[l]].expect("host has a body");
            self.link_body[l] = Some(handle);
            if self.options.contacts {
                let friction =
                    data.contact.friction_overrides.get(&link.name).copied().unwrap_or(data.contact.friction);
                for c in &link.collisions {
                    let collider = ColliderBuilder::new(shared_shape(&c.shape))
                        .position(to_pose(&(self.offset[l] * c.origin)))
                        .density(0.0)
                        .friction(friction as f32)
                        .friction_combine_rule(CoefficientCombineRule::Max)
                        .collision_groups(groups[l])
                        .user_data(l as u128)
                        .build();
                    let h = pw.insert_collider(collider, Some(handle));
                    self.collider_owner.insert(h, (l, TerrainKind::Solid));
                }
            }
        }

        // Joints, parents before children.
        let torso_body = self.link_body[model.torso].expect("torso has a body");
        if let Root::Planar { .. } = model.root {
            // Its own anchor: the terrain's body must not join the multibody, or turning self-contacts
            // off would also turn off the floor.
            let anchor = pw.insert_body(RigidBodyBuilder::fixed().build());
            let planar = GenericJointBuilder::new(JointAxesMask::ANG_X | JointAxesMask::ANG_Z)
                .local_frame1(to_pose(model.root.origin()))
                .local_frame2(Pose3::IDENTITY)
                .contacts_enabled(false)
                .build();
            pw.insert_multibody_joint(anchor, torso_body, planar);
        }
        for j in d.joints_topological() {
            let joint = &d.joints[j];
            if root_joints.contains(&j) || self.host[joint.child] != joint.child {
                continue;
            }
            let (Some(parent), Some(child)) = (self.link_body[joint.parent], self.link_body[joint.child]) else {
                continue;
            };
            let axis = joint.axis.into_inner();
            let align = Quat::from_rotation_arc(Vec3::X, Vec3::new(axis.x as f32, axis.y as f32, axis.z as f32));
            let frame2 = Pose3::from_rotation(align);
            let frame1 = to_pose(&(self.offset[joint.parent] * joint.origin)) * frame2;
            let (locked, limit_axis) = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    (JointAxesMask::LOCKED_REVOLUTE_AXES, Some(JointAxis::AngX))
                }
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, Some(JointAxis::LinX)),
                JointKind::Fixed => (JointAxesMask::LOCKED_FIXED_AXES, None),
                JointKind::Floating => unreachable!("floating joints are root joints (checked by RobotModel)"),
            };
            let mut builder =
                GenericJointBuilder::new(locked).local_frame1(frame1).local_frame2(frame2).contacts_enabled(false);
            if let (Some(axis), Some([lo, hi]), true) = (limit_axis, joint.limits, self.options.joint_limits) {
                builder = builder.limits(axis, [lo as f32, hi as f32]);
            }
            pw.insert_multibody_joint(parent, child, builder.build());
        }

        // Collapse the fixed root so DoF indices are final, then zero rapier's default damping and
        // set the tables' damping and armature.
        let link_id = *pw.multibody_joints.rigid_body_link(torso_body).expect("torso is in a multibody");
        self.mb_index = Some(link_id.multibody);
        let mb = pw.multibody_joints.get_multibody_mut(link_id.multibody).expect("multibody exists");
        mb.set_self_contacts_enabled(model.data.contact.self_collision);
        mb.forward_kinematics(&pw.bodies, true);
        mb.update_rigid_bodies(&mut pw.bodies, true);
        mb.damping_mut().fill(0.0);
        self.link_mb = vec![usize::MAX; d.links.len()];
        for link in mb.links() {
            for l in 0..d.links.len() {
                if self.link_body[l] == Some(link.rigid_body_handle()) {
                    self.link_mb[l] = link.link_id();
                }
            }
        }
        self.dofs = vec![None; d.joints.len()];
        for &j in &model.joints {
            let joint = &d.joints[j];
            let link = mb.link(self.link_mb[joint.child]).expect("joint child is a multibody link");
            let coord = if joint.kind == JointKind::Prismatic { 0 } else { 3 };
            let index = link.assembly_id();
            self.dofs[j] = Some(Dof { link: self.link_mb[joint.child], index, coord });
            mb.damping_mut()[index] = joint.damping as f32;
            mb.armature_mut()[index] = model.armature[j] as f32;
        }
        self.pw = pw;
        self.ctrl.fill(0.0);
        self.activation.fill(0.0);
        self.time = 0.0;
    }

    fn multibody(&self) -> &Multibody {
        self.pw.multibody_joints.get_multibody(self.mb_index.expect("world is built")).expect("multibody exists")
    }

    /// Number of generalized velocities (dm_control's nv).
    pub fn nv(&self) -> usize {
        self.model.root_qvel_dim() + self.model.joints.len()
    }

    /// Number of generalized positions (dm_control's nq: a free root has 7).
    pub fn nq(&self) -> usize {
        let root = match self.model.root {
            Root::Planar { .. } => 3,
            Root::Free { .. } => 7,
            Root::Fixed { .. } => 0,
        };
        root + self.model.joints.len()
    }

    /// Position of one moving joint (rad or m).
    pub fn joint_position(&self, joint: usize) -> Option<f64> {
        let dof = self.dofs.get(joint).copied().flatten()?;
        let link = self.multibody().link(dof.link)?;
        Some(link.joint().coords()[dof.coord] as f64)
    }

    /// Velocity of one moving joint (rad/s or m/s).
    pub fn joint_velocity(&self, joint: usize) -> Option<f64> {
        let dof = self.dofs.get(joint).copied().flatten()?;
        Some(self.multibody().generalized_velocity()[dof.index] as f64)
    }

    /// Joint position by name.
    pub fn joint_position_by_name(&self, name: &str) -> Option<f64> {
        self.joint_position(self.model.description.joint_index(name)?)
    }

    /// Joint velocity by name.
    pub fn joint_velocity_by_name(&self, name: &str) -> Option<f64> {
        self.joint_velocity(self.model.description.joint_index(name)?)
    }

    /// World pose of a link's frame, read from the multibody.
    pub fn link_pose(&self, link: usize) -> Option<Isometry3<f64>> {
        let mb_link = *self.link_mb.get(link)?;
        if mb_link == usize::MAX {
            return None;
        }
        Some(from_pose(self.multibody().link(mb_link)?.local_to_world()) * self.offset[link])
    }

    /// World pose of the torso frame.
    pub fn torso_pose(&self) -> Isometry3<f64> {
        self.link_pose(self.model.torso).expect("torso has a body")
    }

    /// Torso linear velocity (of the frame origin) and angular velocity, world frame.
    pub fn torso_velocity(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.link_velocity(self.model.torso).expect("torso has a body")
    }

    /// Linear velocity of a link frame's origin and angular velocity, world frame, from the
    /// multibody's generalized velocity (the rigid-body copies lag by one step).
    pub fn link_velocity(&self, link: usize) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (v_com, w) = self.link_com_velocity(link)?;
        let pose = self.link_pose(link)?;
        let com = pose * Point3::from(self.local_com(link));
        Some((v_com + w.cross(&(pose.translation.vector - com.coords)), w))
    }

    /// Velocity of a link's centre of mass and its angular velocity, world frame.
    fn link_com_velocity(&self, link: usize) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let mb_link = *self.link_mb.get(link)?;
        if mb_link == usize::MAX {
            return None;
        }
        let mb = self.multibody();
        let v = mb.body_jacobian(mb_link) * mb.generalized_velocity();
        let (v_host, w) =
            (Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64), Vector3::new(v[3] as f64, v[4] as f64, v[5] as f64));
        // The Jacobian gives the host body's COM velocity; a welded link's COM is elsewhere on it.
        let host = self.host[link];
        let body_pose = from_pose(mb.link(mb_link)?.local_to_world());
        let host_com = body_pose * Point3::from(self.host_com[host]);
        let link_com = body_pose * self.offset[link] * Point3::from(self.local_com(link));
        Some((v_host + w.cross(&(link_com - host_com)), w))
    }

    /// Mass, COM and inertia about the COM (host frame) of a host link and the links welded to it.
    fn hosted_mass(
        &self,
        d: &crate::robot::RobotDescription,
        host: usize,
    ) -> Option<(f64, Vector3<f64>, nalgebra::Matrix3<f64>)> {
        let parts: Vec<(f64, Vector3<f64>, nalgebra::Matrix3<f64>)> = (0..d.links.len())
            .filter(|&l| self.host[l] == host)
            .filter_map(|l| {
                let i = d.links[l].inertial.as_ref()?;
                let r = self.offset[l].rotation.to_rotation_matrix();
                Some((
                    i.mass,
                    (self.offset[l] * Point3::from(i.com)).coords,
                    r.matrix() * i.inertia * r.matrix().transpose(),
                ))
            })
            .collect();
        let mass: f64 = parts.iter().map(|p| p.0).sum();
        if mass <= 0.0 {
            return None;
        }
        let com = parts.iter().map(|p| p.0 * p.1).sum::<Vector3<f64>>() / mass;
        let inertia = parts
            .iter()
            .map(|(m, c, i)| {
                let r = c - com;
                i + *m * (nalgebra::Matrix3::identity() * r.norm_squared() - r * r.transpose())
            })
            .sum();
        Some((mass, com, inertia))
    }

    /// A link's centre of mass in its own frame (the origin for massless links).
    fn local_com(&self, link: usize) -> Vector3<f64> {
        self.model.description.links[link].inertial.as_ref().map_or(Vector3::zeros(), |i| i.com)
    }

    /// Pitch of the torso about world y (planar robots: exactly the root hinge angle).
    pub fn torso_pitch(&self) -> f64 {
        let r = self.torso_pose().rotation.to_rotation_matrix();
        // For a rotation about y by θ: R[0,2] = sin θ, R[0,0] = cos θ.
        r[(0, 2)].atan2(r[(0, 0)])
    }

    /// Whole-robot centre of mass, world frame.
    pub fn center_of_mass(&self) -> Vector3<f64> {
        let (mut m, mut c) = (0.0, Vector3::zeros());
        for (l, link) in self.model.description.links.iter().enumerate() {
            if let (Some(inertial), Some(pose)) = (&link.inertial, self.link_pose(l)) {
                m += inertial.mass;
                c += inertial.mass * (pose * Point3::from(inertial.com)).coords;
            }
        }
        if m > 0.0 { c / m } else { c }
    }

    /// Velocity of the whole-robot centre of mass (dm_control's torso subtreelinvel), world frame.
    pub fn center_of_mass_velocity(&self) -> Vector3<f64> {
        let (mut m, mut p) = (0.0, Vector3::zeros());
        for (l, link) in self.model.description.links.iter().enumerate() {
            if let (Some(inertial), Some((v, _))) = (&link.inertial, self.link_com_velocity(l)) {
                m += inertial.mass;
                p += inertial.mass * v;
            }
        }
        if m > 0.0 { p / m } else { p }
    }

    /// Kinetic energy of the robot, J (armature excluded).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for (l, link) in self.model.description.links.iter().enumerate() {
            if let (Some(inertial), Some((v, w)), Some(pose)) =
                (&link.inertial, self.link_com_velocity(l), self.link_pose(l))
            {
                let r = pose.rotation.to_rotation_matrix();
                let inertia_world = r.matrix() * inertial.inertia * r.matrix().transpose();
                e += 0.5 * inertial.mass * v.norm_squared() + 0.5 * w.dot(&(inertia_world * w));
            }
        }
        e
    }

    /// Generalized positions in dm_control's layout: the root (planar: the URDF chain's x, z and pitch
    /// in file order; free: position then unit quaternion w, x, y, z), then the moving joints.
    pub fn qpos(&self) -> Vec<f64> {
        let mut q = Vec::with_capacity(self.nq());
        let mb = self.multibody();
        match &self.model.root {
            Root::Planar { x, z, .. } => {
                let root = mb.link(self.link_mb[self.model.torso]).expect("torso link");
                let c = root.joint().coords();
                let origin = self.model.root.origin().translation.vector;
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
        for &j in &self.model.joints {
            q.push(self.joint_position(j).expect("moving joint"));
        }
        q
    }

    /// Generalized velocities in dm_control's layout: the root (planar: x, z, pitch rates in chain
    /// order; free: world linear velocity of the torso origin, then body-frame angular velocity),
    /// then the moving joints.
    pub fn qvel(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.nv());
        let gv = self.multibody().generalized_velocity();
        match &self.model.root {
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
        for &j in &self.model.joints {
            v.push(self.joint_velocity(j).expect("moving joint"));
        }
        v
    }

    pub fn state(&self) -> State {
        State { qpos: self.qpos(), qvel: self.qvel() }
    }

    /// Rebuilds the world and puts the robot in `state` (layout of `qpos`/`qvel`; a free root's
    /// quaternion is normalised). Controls and servo filters restart at 0.
    pub fn set_state(&mut self, state: &State) -> Result<(), StateError> {
        if state.qpos.len() != self.nq() || state.qvel.len() != self.nv() {
            return Err(StateError::Dims {
                positions: state.qpos.len(),
                velocities: state.qvel.len(),
                nq: self.nq(),
                nv: self.nv(),
            });
        }
        if let Some((index, &value)) = state.qpos.iter().chain(&state.qvel).enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(StateError::NonFinite { index, value });
        }
        self.build();
        let model = self.model.clone();
        let nv_total = self.multibody().ndofs();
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
                let torso = self.link_body[model.torso].expect("torso body");
                self.pw.bodies[torso].set_position(to_pose(&(pose * self.offset[model.torso].inverse())), true);
                let ang_world = rotation * Vector3::new(state.qvel[3], state.qvel[4], state.qvel[5]);
                // qvel holds the torso origin's velocity; the multibody's root velocity is its body
                // COM's (see `build`), so shift it by ω × (com − origin).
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
            let dof = self.dofs[j].expect("moving joint");
            disp[dof.index] = state.qpos[root_q + k] as f32;
            vel[dof.index] = state.qvel[model.root_qvel_dim() + k] as f32;
        }
        let pw = &mut self.pw;
        let mb = pw.multibody_joints.get_multibody_mut(self.mb_index.expect("world is built")).expect("multibody");
        let read_root = matches!(model.root, Root::Free { .. });
        mb.forward_kinematics(&pw.bodies, read_root);
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(&vel);
        mb.forward_kinematics(&pw.bodies, false);
        mb.update_rigid_bodies(&mut pw.bodies, true);
        Ok(())
    }

    /// Sets the actions (one per actuator, clamped to [−1, 1]) used by the following physics steps.
    /// Servo actions are mapped linearly onto their control range.
    pub fn set_action(&mut self, action: &[f32]) {
        for (i, a) in self.model.actuators.iter().enumerate() {
            let u = action.get(i).copied().unwrap_or(0.0).clamp(-1.0, 1.0) as f64;
            self.ctrl[i] = match a {
                Actuator::Motor { .. } => u,
                Actuator::Servo { ctrl_range: [lo, hi], .. } => lo + (u + 1.0) * 0.5 * (hi - lo),
            };
        }
    }

    /// Servo filter activations (one per actuator; 0 for motors).
    pub fn activations(&self) -> &[f64] {
        &self.activation
    }

    /// Advances one physics step (`physics.dt`).
    pub fn step_physics(&mut self) {
        self.apply_joint_forces();
        self.pw.step();
        let dt = self.model.data.physics.dt;
        // MuJoCo's filter: act_dot = (ctrl − act)/τ, Euler-integrated after the force is computed.
        for (i, a) in self.model.actuators.iter().enumerate() {
            if let Actuator::Servo { filter_time_constant, .. } = a {
                self.activation[i] += dt * (self.ctrl[i] - self.activation[i]) / filter_time_constant;
            }
        }
        if matches!(self.model.root, Root::Planar { .. }) {
            self.hold_planar();
        }
        self.time += dt;
    }

    /// Keeps a planar robot exactly in the x–z plane: rapier's root must keep a y DoF (see the module
    /// comment), which is reset to 0 with its velocity after every step.
    fn hold_planar(&mut self) {
        let torso_mb = self.link_mb[self.model.torso];
        let pw = &mut self.pw;
        let mb = pw.multibody_joints.get_multibody_mut(self.mb_index.expect("world is built")).expect("multibody");
        let y = mb.link(torso_mb).expect("torso").joint().coords()[PLANAR_Y];
        if y != 0.0 {
            self.displacement.clear();
            self.displacement.resize(mb.ndofs(), 0.0);
            self.displacement[PLANAR_Y] = -y;
            mb.apply_displacements(&self.displacement);
            mb.forward_kinematics(&pw.bodies, false);
            mb.update_rigid_bodies(&mut pw.bodies, false);
        }
        mb.generalized_velocity_mut()[PLANAR_Y] = 0.0;
    }

    /// Sets every body's torques from the actuators, springs and couplings for this physics step.
    fn apply_joint_forces(&mut self) {
        let model = self.model.clone();
        self.joint_force.fill(0.0);
        for (i, a) in model.actuators.iter().enumerate() {
            match a {
                Actuator::Motor { joint, gear, .. } => self.joint_force[*joint] += gear * self.ctrl[i],
                Actuator::Servo { joints, gain, .. } => {
                    let length: f64 = joints.iter().map(|&(j, c)| c * self.joint_position(j).unwrap_or(0.0)).sum();
                    let force = gain * (self.activation[i] - length);
                    for &(j, c) in joints {
                        self.joint_force[j] += c * force;
                    }
                }
            }
        }
        for &j in &model.joints {
            let k = model.stiffness[j];
            if k != 0.0 {
                self.joint_force[j] -= k * self.joint_position(j).unwrap_or(0.0);
            }
        }
        for c in &model.couplings {
            let (mut violation, mut rate) = (0.0, 0.0);
            for &(j, coef) in &c.joints {
                violation += coef * self.joint_position(j).unwrap_or(0.0);
                rate += coef * self.joint_velocity(j).unwrap_or(0.0);
            }
            let force = -(c.stiffness * violation + c.damping * rate);
            for &(j, coef) in &c.joints {
                self.joint_force[j] += coef * force;
            }
        }
        for h in self.link_body.iter().flatten() {
            let b = &mut self.pw.bodies[*h];
            b.reset_forces(false);
            b.reset_torques(false);
        }
        let d = &model.description;
        for &j in &model.joints {
            let f = self.joint_force[j];
            if f == 0.0 {
                continue;
            }
            let joint = &d.joints[j];
            let (Some(parent), Some(child)) = (self.link_body[joint.parent], self.link_body[joint.child]) else {
                continue;
            };
            let child_pose = self.link_pose(joint.child).expect("child pose");
            let axis = child_pose.rotation * joint.axis.into_inner();
            let v = to_vec(&(axis * f));
            match joint.kind {
                JointKind::Prismatic => {
                    // A force pair at one point does no work on any other DoF.
                    let p = to_vec(&child_pose.translation.vector);
                    self.pw.bodies[child].add_force_at_point(v, p, false);
                    self.pw.bodies[parent].add_force_at_point(-v, p, false);
                }
                _ => {
                    self.pw.bodies[child].add_torque(v, false);
                    self.pw.bodies[parent].add_torque(-v, false);
                }
            }
        }
    }

    /// The contact wrench on each URDF link from the last physics step (world frame, about the
    /// link's COM).
    pub fn contact_wrenches(&self, out: &mut [Wrench]) {
        out.iter_mut().for_each(|w| *w = Wrench::default());
        let inv_dt = 1.0 / self.model.data.physics.dt;
        for pair in self.pw.narrow_phase.contact_pairs() {
            let (Some(&(l1, _)), Some(&(l2, _))) =
                (self.collider_owner.get(&pair.collider1), self.collider_owner.get(&pair.collider2))
            else {
                continue;
            };
            if !pair.has_any_active_contact() {
                continue;
            }
            let c1 = &self.pw.colliders[pair.collider1];
            for m in pair.manifolds() {
                let n = from_vec(m.data.normal);
                let t1 = from_vec(rapier3d::utils::OrthonormalBasis::orthonormal_vector(m.data.normal));
                let t2 = n.cross(&t1);
                for p in &m.points {
                    let f_on_1 = -(n * p.data.impulse as f64
                        + t1 * p.data.tangent_impulse[0] as f64
                        + t2 * p.data.tangent_impulse[1] as f64)
                        * inv_dt;
                    let point = from_vec(c1.position().transform_point(p.local_p1));
                    for (link, sign) in [(l1, 1.0), (l2, -1.0)] {
                        if link == usize::MAX || link >= out.len() {
                            continue;
                        }
                        let Some(pose) = self.link_pose(link) else { continue };
                        let com = (pose * Point3::from(self.local_com(link))).coords;
                        let f = f_on_1 * sign;
                        out[link].force += f;
                        out[link].torque += (point - com).cross(&f);
                    }
                }
            }
        }
    }

    /// Links touching the terrain in the last physics step.
    pub fn terrain_contacts(&self, out: &mut [bool]) {
        out.iter_mut().for_each(|c| *c = false);
        for pair in self.pw.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (Some(&(l1, _)), Some(&(l2, _))) =
                (self.collider_owner.get(&pair.collider1), self.collider_owner.get(&pair.collider2))
            else {
                continue;
            };
            if l1 == usize::MAX && l2 < out.len() {
                out[l2] = true;
            }
            if l2 == usize::MAX && l1 < out.len() {
                out[l1] = true;
            }
        }
    }

    /// Lowest point of the robot's collision shapes, m, from the multibody's current poses (collider
    /// copies only move at the next step).
    pub fn lowest_point(&self) -> f64 {
        self.robot_shapes().iter().map(|(_, shape, pose)| lowest_z(shape, pose)).fold(f64::INFINITY, f64::min)
    }

    /// Deepest penetration of a robot collider into the terrain in the last physics step, m (0 if none).
    pub fn max_terrain_penetration(&self) -> f64 {
        let mut depth = 0.0f64;
        for pair in self.pw.narrow_phase.contact_pairs() {
            let owners = (self.collider_owner.get(&pair.collider1), self.collider_owner.get(&pair.collider2));
            let (Some(&(l1, _)), Some(&(l2, _))) = owners else { continue };
            if (l1 == usize::MAX) == (l2 == usize::MAX) {
                continue;
            }
            for m in pair.manifolds() {
                for p in &m.points {
                    depth = depth.max(-p.dist as f64);
                }
            }
        }
        depth
    }

    /// Every robot collider with its world pose (for rendering), read from the multibody.
    pub fn robot_shapes(&self) -> Vec<(usize, Shape, Isometry3<f64>)> {
        let d = &self.model.description;
        let mut out = Vec::new();
        for (l, link) in d.links.iter().enumerate() {
            if let Some(pose) = self.link_pose(l) {
                for c in &link.collisions {
                    out.push((l, c.shape, pose * c.origin));
                }
            }
        }
        out
    }

    /// The largest |generalized velocity| entry, for blow-up detection.
    pub fn max_speed(&self) -> f64 {
        self.multibody().generalized_velocity().iter().fold(0.0f64, |m, v| m.max((*v as f64).abs()))
    }

    /// True when every generalized coordinate and velocity is finite.
    pub fn is_finite(&self) -> bool {
        let mb = self.multibody();
        mb.generalized_velocity().iter().all(|v| v.is_finite())
            && mb.links().all(|l| l.joint().coords().iter().all(|c| c.is_finite()) && l.local_to_world().is_finite())
    }

    /// A vertical ray from `from` downward against the terrain only: the height above the surface below.
    pub fn height_above_terrain(&self, from: Point3<f64>) -> Option<f64> {
        let ray = Ray::new(Vec3::new(from.x as f32, from.y as f32, from.z as f32), -Vec3::Z);
        let mut best: Option<f64> = None;
        for (h, c) in self.pw.colliders.iter() {
            if self.collider_owner.get(&h).is_some_and(|(l, _)| *l == usize::MAX)
                && let Some(toi) = c.shape().cast_ray(c.position(), &ray, 1e4, true)
            {
                best = Some(best.map_or(toi as f64, |b: f64| b.min(toi as f64)));
            }
        }
        best
    }
}

fn is_ancestor(d: &crate::robot::RobotDescription, a: usize, mut link: usize) -> bool {
    while let Some(j) = d.parent_joint[link] {
        link = d.joints[j].parent;
        if link == a {
            return true;
        }
    }
    false
}

/// Collision groups that let a robot's links collide with the terrain and, if the model says so,
/// with each other, except with their parent or child body (dm_control's filterparent). A link's
/// parent body is its nearest ancestor with mass, skipping massless dummy links. Each collidable
/// link gets its own group bit (up to 31); robots with more collidable links collide only with
/// the terrain.
fn self_collision_groups(model: &RobotModel) -> Vec<InteractionGroups> {
    let d = &model.description;
    let terrain = Group::GROUP_32;
    let only_terrain = InteractionGroups::new(Group::GROUP_31, terrain, InteractionTestMode::And);
    let collidable: Vec<usize> = (0..d.links.len()).filter(|&l| !d.links[l].collisions.is_empty()).collect();
    if !model.data.contact.self_collision || collidable.len() > 30 {
        return vec![only_terrain; d.links.len()];
    }
    let bit = |l: usize| collidable.iter().position(|&c| c == l).map(|i| Group::from_bits_truncate(1 << i));
    let parent_body = |l: usize| {
        let mut link = l;
        while let Some(j) = d.parent_joint[link] {
            link = d.joints[j].parent;
            if d.links[link].inertial.is_some() || !d.links[link].collisions.is_empty() {
                return Some(link);
            }
        }
        None
    };
    let mut groups = vec![only_terrain; d.links.len()];
    for &l in &collidable {
        let mut filter = terrain;
        for &other in &collidable {
            if other == l || parent_body(other) == Some(l) || parent_body(l) == Some(other) {
                continue;
            }
            filter |= bit(other).expect("collidable");
        }
        groups[l] = InteractionGroups::new(bit(l).expect("collidable"), filter, InteractionTestMode::And);
    }
    groups
}

/// Lowest world z of a shape at `pose` (cylinders and capsules along local z).
fn lowest_z(shape: &Shape, pose: &Isometry3<f64>) -> f64 {
    let c = pose.translation.vector.z;
    let axis_z = (pose.rotation * Vector3::z()).z;
    match *shape {
        Shape::Sphere { radius } => c - radius,
        Shape::Capsule { radius, half_length } => c - axis_z.abs() * half_length - radius,
        Shape::Cylinder { radius, half_length } => {
            c - axis_z.abs() * half_length - radius * (1.0 - axis_z * axis_z).max(0.0).sqrt()
        }
        Shape::Box { half_extents: h } => {
            let r = pose.rotation.to_rotation_matrix();
            c - (0..3).map(|k| (r[(2, k)] * h[k]).abs()).sum::<f64>()
        }
    }
}

fn shared_shape(s: &Shape) -> SharedShape {
    match *s {
        Shape::Box { half_extents: h } => SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
        Shape::Cylinder { radius, half_length } => {
            // rapier cylinders are along y; URDF's along z.
            let rot = Pose3::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2));
            SharedShape::compound(vec![(rot, SharedShape::cylinder(half_length as f32, radius as f32))])
        }
        Shape::Capsule { radius, half_length } => SharedShape::capsule_z(half_length as f32, radius as f32),
        Shape::Sphere { radius } => SharedShape::ball(radius as f32),
    }
}

pub(crate) fn to_pose(p: &Isometry3<f64>) -> Pose3 {
    let t = p.translation.vector;
    let q = p.rotation;
    Pose3::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

pub(crate) fn from_pose(p: &Pose3) -> Isometry3<f64> {
    let t = p.translation;
    let q = p.rotation;
    Isometry3::from_parts(
        Vector3::new(t.x as f64, t.y as f64, t.z as f64).into(),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q.w as f64, q.x as f64, q.y as f64, q.z as f64)),
    )
}

fn from_vec(v: Vec3) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn to_vec(v: &Vector3<f64>) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}
