//! The builder: inserts one robot (a `RobotModel`) into rapier sets the caller owns, as a
//! reduced-coordinate multibody, and returns a `Robot`: the handles of what it inserted plus the
//! layout and actuation state needed to drive and read it every physics step
//! (`actuation`, `state`, `sensing`). `World` is one user of it; `examples/embed_rapier.rs` another.
//!
//! What the insertion does, after `docs/physics.md` (our measurements of rapier against MuJoCo):
//! - Links welded on by fixed joints (toes, hands) ride on their nearest moving ancestor's body, so
//!   no multibody link is spent on them; a free root's body frame sits at its COM (see `insert`).
//! - A planar root is one joint locking only roll and yaw, hung from its own fixed anchor body:
//!   locking y too breaks friction in rapier 0.36, so y is held at 0 by `Robot::after_step`.
//! - rapier's default 0.1 angular damping is zeroed; the model's damping and armature are set as
//!   the multibody's per-DoF implicit terms. Springs are not rapier springs (those add damping):
//!   `Robot::before_step` applies them as explicit torques with the actuators and couplings.
//! - Robot colliders are massless (masses come from the URDF inertials) and collide with members
//!   of `TERRAIN_GROUP` and, if the model says so, with each other except parent and child.

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use rapier3d::glamx::{Mat3, Pose3, Quat, Vec3};
use rapier3d::prelude::*;

use super::convert::{shared_shape, to_pose};

/// Velocity gain of the motor that models a joint's dry friction (N·m·s/rad): large, so the force it
/// asks for reaches the friction cap at any speed worth the name, and the cap decides.
const FRICTION_MOTOR_GAIN: f32 = 1e6;
use super::terrain::TERRAIN_GROUP;
use crate::robot::{JointKind, RobotDescription, RobotModel, Root};

/// Gravity the robots are made for: z is up.
pub const GRAVITY: Vec3 = Vec3::new(0.0, 0.0, -9.81);

/// The integration parameters `World` steps with: the model's `physics.dt` and solver iterations,
/// contacts predicted 5 cm ahead, and no CCD pass. A caller stepping a robot in its own pipeline
/// should use these (or at least the same `dt`: actuation and servo filters assume it); one that
/// enables CCD on bodies of its own must set `max_ccd_substeps` back to 1 or more.
pub fn integration_parameters(model: &RobotModel) -> IntegrationParameters {
    IntegrationParameters {
        dt: model.data.physics.dt as f32,
        num_solver_iterations: model.data.physics.solver_iterations,
        // Contacts are created 5 cm before touching (rapier's default is 2 cm): a foot moving at a
        // few m/s covers 2 cm in one 0.01 s step and otherwise sinks in before its contact exists.
        normalized_prediction_distance: 0.05,
        // No CCD pass (rapier's default runs one): no body of ours enables CCD, so the pass never
        // acts, yet it still walks the bodies after every solve. Off, the trajectories are the same
        // bits and the Cheetah's step about 5 % cheaper (docs/physics.md "Speed of a control step").
        max_ccd_substeps: 0,
        ..IntegrationParameters::default()
    }
}

/// What the inserted robot includes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotOptions {
    /// Give the links their collision shapes (off: the robot touches nothing).
    pub contacts: bool,
    /// Give the joints the model's limits.
    pub joint_limits: bool,
}

impl Default for RobotOptions {
    fn default() -> Self {
        RobotOptions { contacts: true, joint_limits: true }
    }
}

/// Why a robot could not be inserted.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum InsertError {
    #[error("robot {robot}: nothing in it moves, so rapier makes no multibody of it")]
    NoMultibody { robot: String },
    #[error("robot {robot}: rapier refused joint {joint} as a multibody joint")]
    JointRefused { robot: String, joint: String },
}

/// A handle of the robot is missing from the sets it was given (the robot was removed, or these
/// are another world's sets).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum HandleError {
    #[error("the multibody joint set holds no multibody {0:?}")]
    Multibody(MultibodyIndex),
    #[error("the rigid-body set holds no body {0:?}")]
    Body(RigidBodyHandle),
}

/// Everything `Robot::insert` put into the caller's sets.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotHandles {
    /// The robot's multibody.
    pub multibody: MultibodyIndex,
    /// The torso's body: the multibody's root for free and fixed roots, the first link under the
    /// anchor for planar ones.
    pub root: RigidBodyHandle,
    /// A planar root's fixed anchor body (its own, so turning self-contacts off does not also turn
    /// off contacts with a ground body that joined the multibody).
    pub anchor: Option<RigidBodyHandle>,
    /// Per URDF link, the body carrying it: its own, or for a link welded on by a fixed joint its
    /// host's (`None` for the world and root dummy links above the torso).
    pub link_bodies: Vec<Option<RigidBodyHandle>>,
    /// Per URDF link, its colliders (in `collisions` order; empty without contacts).
    pub link_colliders: Vec<Vec<ColliderHandle>>,
    /// The multibody joints inserted, parents before children (the planar root's first).
    pub joints: Vec<MultibodyJointHandle>,
    /// For a robot with no joint below its torso (a single rigid body): the massless body, without
    /// colliders, welded to the torso so that rapier makes a multibody of it (it makes none of one
    /// body). Its weld is the last of `joints`.
    pub weld: Option<RigidBodyHandle>,
}

/// Where one URDF joint lives in the multibody.
#[derive(Clone, Copy, Debug)]
pub(super) struct Dof {
    /// Multibody link id of the joint's child.
    pub(super) link: usize,
    /// Index into the generalized velocity vector.
    pub(super) index: usize,
    /// Which of the joint's six coordinates is free (3 = angular x for hinges, 0 = linear x for slides).
    pub(super) coord: usize,
}

/// Planar-root generalized velocity order in rapier: lin x, lin y, lin z, ang y.
pub(super) const PLANAR_X: usize = 0;
pub(super) const PLANAR_Y: usize = 1;
pub(super) const PLANAR_Z: usize = 2;
pub(super) const PLANAR_PITCH: usize = 3;

/// One robot inserted into caller-owned rapier sets: its handles, how its URDF maps onto the
/// multibody, and its actuation state (controls and servo filters).
///
/// Per physics step the caller does, in this order (what `World::step_physics` does):
/// 1. `robot.before_step(&mut bodies, &multibody_joints)`: sets the joint torques of the actuators,
///    springs and couplings as body torques (it resets the robot bodies' user forces first).
/// 2. its own `PhysicsPipeline::step` (z up: `GRAVITY`; the model's dt: `integration_parameters`).
/// 3. `robot.after_step(&mut bodies, &mut multibody_joints, dt)`: advances the servo filters and
///    holds a planar robot at y = 0.
///
/// Reading goes through `robot.view(&multibody_joints)` (state and sensing), which reads the
/// multibody links rather than the rigid-body copies (those lag by one step).
#[derive(Debug)]
pub struct Robot {
    pub(super) model: Arc<RobotModel>,
    pub(super) handles: RobotHandles,
    /// Collider → URDF link it belongs to.
    pub(super) collider_link: HashMap<ColliderHandle, usize>,
    /// Multibody link id of each URDF link that has a body (`usize::MAX` above the torso).
    pub(super) link_mb: Vec<usize>,
    /// The link whose rigid body carries each link: itself, or for a link welded on by a fixed
    /// joint (a toe, a hand) the nearest moving ancestor, so no multibody link is spent on it.
    pub(super) host: Vec<usize>,
    /// Each link's frame in its host body's frame (identity, except for welded links and a free
    /// root's torso, whose body frame sits at its COM).
    pub(super) offset: Vec<Isometry3<f64>>,
    /// Each host body's centre of mass in the body's frame (its own and its welded links' masses).
    pub(super) host_com: Vec<Vector3<f64>>,
    /// A free root's body COM in the torso link frame (where its body frame sits).
    pub(super) root_com: Vector3<f64>,
    /// Per URDF joint, for the moving joints outside the root.
    pub(super) dofs: Vec<Option<Dof>>,
    /// Current clamped controls, one per actuator, in actuator units (servo targets mapped to ctrl_range).
    pub(super) ctrl: Vec<f64>,
    /// Servo filter states (0 for motors).
    pub(super) activation: Vec<f64>,
    /// Scratch: generalized force per URDF joint.
    pub(super) joint_force: Vec<f64>,
    /// Scratch: a generalized displacement (the planar hold), so a step allocates nothing of ours.
    pub(super) displacement: Vec<f32>,
}

impl Robot {
    /// Inserts `model` at its zero pose (torso at the root origin, every joint at 0) into the given
    /// sets: one rigid body per moving link, its collision shapes, and the multibody joints.
    /// Nothing else in the sets is touched; a terrain the robot should stand on is the caller's
    /// (`insert_terrain`, or any collider with `TERRAIN_GROUPS`). Place the robot with
    /// `set_state` afterwards.
    pub fn insert(
        model: Arc<RobotModel>,
        options: RobotOptions,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
    ) -> Result<Robot, InsertError> {
        let d = &model.description;
        let data = &model.data;
        let n_links = d.links.len();

        // Links above the torso (world, root dummies) get no body; the torso is the multibody root
        // for free and fixed roots, or hangs from its anchor by one planar joint.
        let zero = d.zero_pose();
        let root_joints = model.root.urdf_joints();
        let above_torso: Vec<bool> = (0..n_links).map(|l| l != model.torso && is_ancestor(d, l, model.torso)).collect();
        let groups = self_collision_groups(&model);
        // Welded links ride on their parent's body (same rigid motion, fewer multibody links).
        let mut host: Vec<usize> = (0..n_links).collect();
        let mut offset = vec![Isometry3::identity(); n_links];
        for j in d.joints_topological() {
            let joint = &d.joints[j];
            if joint.kind == JointKind::Fixed && !root_joints.contains(&j) && joint.child != model.torso {
                host[joint.child] = host[joint.parent];
                offset[joint.child] = offset[joint.parent] * joint.origin;
            }
        }
        // rapier takes a free root's generalized linear velocity as its body's COM velocity but moves
        // the body frame with it; both agree only if the frame is at the body's COM (torso and welded
        // links together), so put it there.
        let mut root_com = Vector3::zeros();
        if let (Root::Free { .. }, Some((_, com, _))) = (&model.root, hosted_mass(d, &host, &offset, model.torso)) {
            root_com = com;
            let shift = Isometry3::translation(-com.x, -com.y, -com.z);
            for l in 0..n_links {
                if host[l] == model.torso {
                    offset[l] = shift * offset[l];
                }
            }
        }
        // The root's origin may differ from the URDF's zero pose (a companion's `spawn_z`): the whole
        // robot moves with it.
        let rise = model.root.origin().translation.z - zero[model.torso].translation.z;
        let spawn = Isometry3::translation(0.0, 0.0, rise);
        let mut link_body: Vec<Option<RigidBodyHandle>> = vec![None; n_links];
        let mut host_com = vec![Vector3::zeros(); n_links];
        for l in 0..n_links {
            if above_torso[l] || host[l] != l {
                continue;
            }
            let body_type = if l == model.torso && matches!(model.root, Root::Fixed { .. }) {
                RigidBodyType::Fixed
            } else {
                RigidBodyType::Dynamic
            };
            let body_pose = spawn * zero[l] * offset[l].inverse();
            let mut rb = RigidBodyBuilder::new(body_type).pose(to_pose(&body_pose)).can_sleep(false);
            if let Some((mass, com, inertia)) = hosted_mass(d, &host, &offset, l) {
                host_com[l] = com;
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
            link_body[l] = Some(bodies.insert(rb.build()));
        }
        let mut link_colliders = vec![Vec::new(); n_links];
        let mut collider_link = HashMap::new();
        for (l, link) in d.links.iter().enumerate() {
            if above_torso[l] {
                continue;
            }
            // Hosts come first in `link_body`, so every link below the torso has one.
            let Some(handle) = link_body[host[l]] else { continue };
            link_body[l] = Some(handle);
            if options.contacts {
                let friction =
                    data.contact.friction_overrides.get(&link.name).copied().unwrap_or(data.contact.friction);
                for c in &link.collisions {
                    let collider = ColliderBuilder::new(shared_shape(&c.shape))
                        .position(to_pose(&(offset[l] * c.origin)))
                        .density(0.0)
                        .friction(friction as f32)
                        .friction_combine_rule(CoefficientCombineRule::Max)
                        .collision_groups(groups[l])
                        .user_data(l as u128)
                        .build();
                    let h = colliders.insert_with_parent(collider, handle, bodies);
                    link_colliders[l].push(h);
                    collider_link.insert(h, l);
                }
            }
        }

        // Joints, parents before children.
        let Some(torso_body) = link_body[model.torso] else {
            return Err(InsertError::NoMultibody { robot: model.name.clone() });
        };
        let refused = |joint: &str| InsertError::JointRefused { robot: model.name.clone(), joint: joint.to_string() };
        let mut joints = Vec::new();
        let mut anchor = None;
        if let Root::Planar { .. } = model.root {
            // Its own anchor: a terrain body must not join the multibody, or turning self-contacts
            // off would also turn off the floor.
            let a = bodies.insert(RigidBodyBuilder::fixed().build());
            anchor = Some(a);
            let planar = GenericJointBuilder::new(JointAxesMask::ANG_X | JointAxesMask::ANG_Z)
                .local_frame1(to_pose(model.root.origin()))
                .local_frame2(Pose3::IDENTITY)
                .contacts_enabled(false)
                .build();
            joints.push(multibody_joints.insert(a, torso_body, planar, true).ok_or_else(|| refused("planar root"))?);
        }
        for j in d.joints_topological() {
            let joint = &d.joints[j];
            if root_joints.contains(&j) || host[joint.child] != joint.child {
                continue;
            }
            let (Some(parent), Some(child)) = (link_body[joint.parent], link_body[joint.child]) else {
                continue;
            };
            let axis = joint.axis.into_inner();
            let align = Quat::from_rotation_arc(Vec3::X, Vec3::new(axis.x as f32, axis.y as f32, axis.z as f32));
            let frame2 = Pose3::from_rotation(align);
            let frame1 = to_pose(&(offset[joint.parent] * joint.origin)) * frame2;
            let (locked, limit_axis) = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    (JointAxesMask::LOCKED_REVOLUTE_AXES, Some(JointAxis::AngX))
                }
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, Some(JointAxis::LinX)),
                JointKind::Fixed => (JointAxesMask::LOCKED_FIXED_AXES, None),
                // RobotModel admits floating joints only as the root (skipped above).
                JointKind::Floating => return Err(refused(&joint.name)),
            };
            let mut builder =
                GenericJointBuilder::new(locked).local_frame1(frame1).local_frame2(frame2).contacts_enabled(false);
            if let (Some(axis), Some([lo, hi]), true) = (limit_axis, joint.limits, options.joint_limits) {
                builder = builder.limits(axis, [lo as f32, hi as f32]);
            }
            // Dry friction (`<dynamics friction>`, MuJoCo's frictionloss): a velocity motor toward rest
            // whose force is capped at the friction, solved with the contacts, so it holds the joint
            // still below that torque and brakes it by exactly that much above (docs/robots.md).
            if let (Some(axis), true) = (limit_axis, joint.friction > 0.0) {
                builder = builder
                    .motor_model(axis, MotorModel::ForceBased)
                    .motor_velocity(axis, 0.0, FRICTION_MOTOR_GAIN)
                    .motor_max_force(axis, joint.friction as f32);
            }
            joints.push(
                multibody_joints.insert(parent, child, builder.build(), true).ok_or_else(|| refused(&joint.name))?,
            );
        }

        // rapier makes no multibody of a lone body (a robot with nothing below its torso, as a
        // quadrotor's one link): a massless body welded to it makes one, which adds no degree of
        // freedom, mass or contact.
        let mut weld = None;
        if multibody_joints.rigid_body_link(torso_body).is_none() {
            let pose = bodies.get(torso_body).map(|b| *b.position()).unwrap_or(Pose3::IDENTITY);
            let w = bodies.insert(RigidBodyBuilder::dynamic().pose(pose).can_sleep(false).build());
            weld = Some(w);
            let fixed = GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES).contacts_enabled(false).build();
            joints.push(multibody_joints.insert(torso_body, w, fixed, true).ok_or_else(|| refused("weld"))?);
        }
        // Collapse the fixed root so DoF indices are final, then zero rapier's default damping and
        // set the tables' damping and armature.
        let Some(&link_id) = multibody_joints.rigid_body_link(torso_body) else {
            return Err(InsertError::NoMultibody { robot: model.name.clone() });
        };
        let Some(mb) = multibody_joints.get_multibody_mut(link_id.multibody) else {
            return Err(InsertError::NoMultibody { robot: model.name.clone() });
        };
        mb.set_self_contacts_enabled(model.data.contact.self_collision);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
        mb.damping_mut().fill(0.0);
        let mut link_mb = vec![usize::MAX; n_links];
        for link in mb.links() {
            for l in 0..n_links {
                if link_body[l] == Some(link.rigid_body_handle()) {
                    link_mb[l] = link.link_id();
                }
            }
        }
        let mut dofs = vec![None; d.joints.len()];
        for &j in &model.joints {
            let joint = &d.joints[j];
            // A moving joint's child is a host with its own body, hence a multibody link.
            let Some(link) = mb.link(link_mb[joint.child]) else { return Err(refused(&joint.name)) };
            let coord = if joint.kind == JointKind::Prismatic { 0 } else { 3 };
            let index = link.assembly_id();
            dofs[j] = Some(Dof { link: link_mb[joint.child], index, coord });
            mb.damping_mut()[index] = joint.damping as f32;
            mb.armature_mut()[index] = model.armature[j] as f32;
        }
        let n_act = model.actuators.len();
        let n_joints = d.joints.len();
        let handles = RobotHandles {
            multibody: link_id.multibody,
            root: torso_body,
            anchor,
            link_bodies: link_body,
            link_colliders,
            joints,
            weld,
        };
        Ok(Robot {
            handles,
            collider_link,
            link_mb,
            host,
            offset,
            host_com,
            root_com,
            dofs,
            ctrl: vec![0.0; n_act],
            activation: vec![0.0; n_act],
            joint_force: vec![0.0; n_joints],
            displacement: Vec::new(),
            model,
        })
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The shared model (to build another robot or world from the same one).
    pub fn model_arc(&self) -> &Arc<RobotModel> {
        &self.model
    }

    /// What `insert` put into the sets.
    pub fn handles(&self) -> &RobotHandles {
        &self.handles
    }

    /// The URDF link a collider belongs to, if it is one of this robot's.
    pub fn collider_link(&self, collider: ColliderHandle) -> Option<usize> {
        self.collider_link.get(&collider).copied()
    }

    /// The robot's multibody in `multibody_joints`.
    pub(super) fn multibody<'a>(&self, multibody_joints: &'a MultibodyJointSet) -> Result<&'a Multibody, HandleError> {
        multibody_joints.get_multibody(self.handles.multibody).ok_or(HandleError::Multibody(self.handles.multibody))
    }

    pub(super) fn multibody_mut<'a>(
        &self,
        multibody_joints: &'a mut MultibodyJointSet,
    ) -> Result<&'a mut Multibody, HandleError> {
        multibody_joints.get_multibody_mut(self.handles.multibody).ok_or(HandleError::Multibody(self.handles.multibody))
    }
}

fn is_ancestor(d: &RobotDescription, a: usize, mut link: usize) -> bool {
    while let Some(j) = d.parent_joint[link] {
        link = d.joints[j].parent;
        if link == a {
            return true;
        }
    }
    false
}

/// Mass, COM and inertia about the COM (host frame) of a host link and the links welded to it.
fn hosted_mass(
    d: &RobotDescription,
    host_of: &[usize],
    offset: &[Isometry3<f64>],
    host: usize,
) -> Option<(f64, Vector3<f64>, Matrix3<f64>)> {
    let parts: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = (0..d.links.len())
        .filter(|&l| host_of[l] == host)
        .filter_map(|l| {
            let i = d.links[l].inertial.as_ref()?;
            let r = offset[l].rotation.to_rotation_matrix();
            Some((i.mass, (offset[l] * Point3::from(i.com)).coords, r.matrix() * i.inertia * r.matrix().transpose()))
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
            i + *m * (Matrix3::identity() * r.norm_squared() - r * r.transpose())
        })
        .sum();
    Some((mass, com, inertia))
}

/// Collision groups that let a robot's links collide with the terrain and, if the model says so,
/// with each other, except with their parent or child body (dm_control's filterparent). A link's
/// parent body is its nearest ancestor with mass, skipping massless dummy links. Each collidable
/// link gets its own group bit (up to 30: bit 31 marks links without one, bit 32 is the terrain);
/// robots with more collidable links collide only with the terrain.
fn self_collision_groups(model: &RobotModel) -> Vec<InteractionGroups> {
    let d = &model.description;
    let terrain = TERRAIN_GROUP;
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
    for (i, &l) in collidable.iter().enumerate() {
        let mut filter = terrain;
        for &other in &collidable {
            if other == l || parent_body(other) == Some(l) || parent_body(l) == Some(other) {
                continue;
            }
            filter |= bit(other).unwrap_or(Group::NONE);
        }
        groups[l] = InteractionGroups::new(Group::from_bits_truncate(1 << i), filter, InteractionTestMode::And);
    }
    groups
}
