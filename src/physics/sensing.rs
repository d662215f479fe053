//! Sensing: what a robot's multibody and the contact graph say about it, through `RobotView`
//! (the robot plus its multibody, borrowed from the caller's set). Poses and velocities are read
//! from the multibody links and generalized velocity, not from the rigid-body copies, which rapier
//! only updates at the next step. Contact queries take the caller's narrow phase and a predicate
//! saying which other colliders count (terrain with some tag, the caller's own box, anything).

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::glamx::Vec3;
use rapier3d::prelude::*;

use super::build::{HandleError, Robot};
use super::convert::{from_pose, from_vec};
use crate::robot::{RobotModel, Shape};

/// Which of rapier's contact points count as two colliders touching (docs/physics.md "What counts
/// as touching"). Rapier's narrow phase also keeps, for its solver, speculative points up to the
/// prediction distance apart (5 cm here) or closing that gap within a step; those are not contacts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactRule {
    /// A point at or inside the surface, or one the solver pushed on in the step: what MuJoCo
    /// reports as a contact (margin 0).
    #[default]
    Touching,
    /// Every point rapier's solver keeps, the speculative ones included: the lava rule of the runs
    /// before 2026-12-25, kept to reproduce them.
    Predicted,
}

impl ContactRule {
    /// Whether `pair`'s colliders touch under this rule (last physics step).
    pub fn holds(self, pair: &ContactPair) -> bool {
        match self {
            ContactRule::Predicted => pair.has_any_active_contact(),
            ContactRule::Touching => {
                pair.manifolds().iter().any(|m| m.points.iter().any(|p| p.dist <= 0.0 || p.data.impulse > 0.0))
            }
        }
    }
}

/// The contact wrench on one body, world frame, about the body's centre of mass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub torque: Vector3<f64>,
    pub force: Vector3<f64>,
}

/// What went first in a physics blow-up ([`RobotView::divergence`]): the generalized velocity that
/// diverged, the joint it belongs to (none for a root coordinate) and the body that joint moves (the
/// torso for a root coordinate).
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// The joint's name (`None`: a coordinate of the root).
    pub joint: Option<String>,
    /// The link the joint moves (its child), or the torso for the root.
    pub body: String,
    /// |velocity| of that coordinate now (rad/s or m/s; NaN or infinite when it is not finite).
    pub speed: f64,
    /// Its |velocity| the step before, when known and finite: what picked it among several that
    /// are no longer finite.
    pub previous_speed: Option<f64>,
    /// The other coordinates past the bound (or not finite) in the same physics step, fastest
    /// first: (joint, or `None` for the root; the body it moves; |velocity|).
    pub also: Vec<(Option<String>, String, f64)>,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.joint {
            Some(j) => write!(f, "joint `{j}` (moving body `{}`)", self.body)?,
            None => write!(f, "the root of body `{}`", self.body)?,
        }
        if self.speed.is_finite() {
            write!(f, " at |velocity| {:.3e}", self.speed)?;
        } else {
            write!(f, " went non-finite")?;
        }
        if let Some(p) = self.previous_speed.filter(|_| !self.speed.is_finite()) {
            write!(f, " (the fastest of those a step before, at |velocity| {p:.3e})")?;
        }
        for (k, (joint, body, speed)) in self.also.iter().enumerate() {
            let sep = if k == 0 { "; in the same physics step also" } else { "," };
            match joint {
                Some(j) => write!(f, "{sep} joint `{j}` (moving body `{body}`)")?,
                None => write!(f, "{sep} the root of body `{body}`")?,
            }
            if speed.is_finite() {
                write!(f, " at {speed:.3e}")?;
            } else {
                write!(f, " not finite")?;
            }
        }
        Ok(())
    }
}

/// A robot together with its multibody: the read side of `Robot`.
#[derive(Clone, Copy)]
pub struct RobotView<'a> {
    pub(super) robot: &'a Robot,
    pub(super) mb: &'a Multibody,
}

impl Robot {
    /// Reads the robot from the multibody joint set it was inserted into.
    pub fn view<'a>(&'a self, multibody_joints: &'a MultibodyJointSet) -> Result<RobotView<'a>, HandleError> {
        Ok(RobotView { robot: self, mb: self.multibody(multibody_joints)? })
    }
}

impl<'a> RobotView<'a> {
    pub fn robot(&self) -> &'a Robot {
        self.robot
    }

    pub fn model(&self) -> &'a RobotModel {
        &self.robot.model
    }

    pub fn multibody(&self) -> &'a Multibody {
        self.mb
    }

    /// World pose of a link's frame, read from the multibody.
    pub fn link_pose(&self, link: usize) -> Option<Isometry3<f64>> {
        let mb_link = *self.robot.link_mb.get(link)?;
        if mb_link == usize::MAX {
            return None;
        }
        Some(from_pose(self.mb.link(mb_link)?.local_to_world()) * self.robot.offset[link])
    }

    /// World pose of the torso frame.
    pub fn torso_pose(&self) -> Isometry3<f64> {
        // The torso always has a multibody link (`Robot::insert` fails otherwise).
        self.link_pose(self.robot.model.torso).unwrap_or_else(Isometry3::identity)
    }

    /// Torso linear velocity (of the frame origin) and angular velocity, world frame.
    pub fn torso_velocity(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.link_velocity(self.robot.model.torso).unwrap_or_default()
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
    pub fn link_com_velocity(&self, link: usize) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let r = self.robot;
        let mb_link = *r.link_mb.get(link)?;
        if mb_link == usize::MAX {
            return None;
        }
        let mb = self.mb;
        let v = mb.body_jacobian(mb_link) * mb.generalized_velocity();
        let (v_host, w) =
            (Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64), Vector3::new(v[3] as f64, v[4] as f64, v[5] as f64));
        // The Jacobian gives the host body's COM velocity; a welded link's COM is elsewhere on it.
        let host = r.host[link];
        let body_pose = from_pose(mb.link(mb_link)?.local_to_world());
        let host_com = body_pose * Point3::from(r.host_com[host]);
        let link_com = body_pose * r.offset[link] * Point3::from(self.local_com(link));
        Some((v_host + w.cross(&(link_com - host_com)), w))
    }

    /// A link's centre of mass in its own frame (the origin for massless links).
    fn local_com(&self, link: usize) -> Vector3<f64> {
        self.robot.model.description.links[link].inertial.as_ref().map_or(Vector3::zeros(), |i| i.com)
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
        for (l, link) in self.robot.model.description.links.iter().enumerate() {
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
        for (l, link) in self.robot.model.description.links.iter().enumerate() {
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
        for (l, link) in self.robot.model.description.links.iter().enumerate() {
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

    /// Every robot collision shape with its world pose (for rendering), read from the multibody.
    pub fn robot_shapes(&self) -> Vec<(usize, Shape, Isometry3<f64>)> {
        let d = &self.robot.model.description;
        let mut out = Vec::new();
        for (l, link) in d.links.iter().enumerate() {
            if let Some(pose) = self.link_pose(l) {
                for c in &link.collisions {
                    out.push((l, c.shape.clone(), pose * c.origin));
                }
            }
        }
        out
    }

    /// Lowest point of the robot's collision shapes, m, from the multibody's current poses (collider
    /// copies only move at the next step).
    pub fn lowest_point(&self) -> f64 {
        self.robot_shapes().iter().map(|(_, shape, pose)| shape.lowest_z(pose)).fold(f64::INFINITY, f64::min)
    }

    /// The largest |generalized velocity| entry, for blow-up detection.
    pub fn max_speed(&self) -> f64 {
        self.mb.generalized_velocity().iter().fold(0.0f64, |m, v| m.max((*v as f64).abs()))
    }

    /// The coordinate that went first in a blow-up: the first generalized velocity that is not
    /// finite (where `previous`, the generalized velocity a physics step before, is finite, the one
    /// of those that was fastest then), else the fastest one; with the joint it belongs to and the
    /// body that joint moves, and the others past `bound` (rad/s or m/s) in the same step.
    pub fn divergence(&self, previous: Option<&[f32]>, bound: f64) -> Divergence {
        let v = self.mb.generalized_velocity();
        let speeds: Vec<f64> = v.iter().map(|x| (*x as f64).abs()).collect();
        let before = previous.filter(|p| p.len() == speeds.len() && p.iter().all(|x| x.is_finite()));
        let broken: Vec<usize> = (0..speeds.len()).filter(|&k| !speeds[k].is_finite()).collect();
        let pick = if broken.is_empty() {
            (0..speeds.len()).max_by(|&a, &b| speeds[a].total_cmp(&speeds[b]))
        } else if let Some(p) = before {
            broken.iter().copied().max_by(|&a, &b| p[a].abs().total_cmp(&p[b].abs()))
        } else {
            broken.first().copied()
        };
        let model = &self.robot.model;
        let d = &model.description;
        let named = |k: usize| {
            let joint = (0..d.joints.len()).find(|&j| self.robot.dofs[j].is_some_and(|dof| dof.index == k));
            (
                joint.map(|j| d.joints[j].name.clone()),
                d.links[joint.map_or(model.torso, |j| d.joints[j].child)].name.clone(),
            )
        };
        let mut also: Vec<usize> = (0..speeds.len()).filter(|&k| Some(k) != pick && !(speeds[k] <= bound)).collect();
        also.sort_by(|&a, &b| speeds[b].partial_cmp(&speeds[a]).unwrap_or(std::cmp::Ordering::Equal));
        let (joint, body) = pick.map_or((None, d.links[model.torso].name.clone()), named);
        Divergence {
            joint,
            body,
            speed: pick.map_or(0.0, |k| speeds[k]),
            previous_speed: pick.and_then(|k| before.map(|p| (p[k] as f64).abs())),
            also: also
                .into_iter()
                .map(|k| {
                    let (joint, body) = named(k);
                    (joint, body, speeds[k])
                })
                .collect(),
        }
    }

    /// True when every generalized coordinate and velocity is finite.
    pub fn is_finite(&self) -> bool {
        let mb = self.mb;
        mb.generalized_velocity().iter().all(|v| v.is_finite())
            && mb.links().all(|l| l.joint().coords().iter().all(|c| c.is_finite()) && l.local_to_world().is_finite())
    }

    /// The contact wrench on each URDF link from the last physics step (world frame, about the
    /// link's COM), from every active contact of a robot collider: with other robot links (both
    /// sides get their share) and with anything else in `narrow_phase`. `dt` turns the solver's
    /// impulses into forces (the step's `dt`).
    pub fn contact_wrenches(&self, narrow_phase: &NarrowPhase, colliders: &ColliderSet, dt: f64, out: &mut [Wrench]) {
        out.iter_mut().for_each(|w| *w = Wrench::default());
        let inv_dt = 1.0 / dt;
        let owner = |h| self.robot.collider_link(h);
        for pair in narrow_phase.contact_pairs() {
            let (l1, l2) = (owner(pair.collider1), owner(pair.collider2));
            if (l1.is_none() && l2.is_none()) || !pair.has_any_active_contact() {
                continue;
            }
            let Some(c1) = colliders.get(pair.collider1) else { continue };
            for m in pair.manifolds() {
                // The solver's own basis (rapier 0.36, generic contact constraints): collider 1 is
                // pushed along d = −n by the normal impulse and along t1 = orthonormal_vector(d) and
                // t2 = d × t1 by the two tangent impulses. (t1 = −orthonormal_vector(n) and
                // t2 = n × orthonormal_vector(n): negating the whole sum flipped t2, the in-plane
                // friction of a planar robot.)
                let d = -m.data.normal;
                let n = from_vec(d);
                let t1 = from_vec(rapier3d::utils::OrthonormalBasis::orthonormal_vector(d));
                let t2 = n.cross(&t1);
                for p in &m.points {
                    let f_on_1 = (n * p.data.impulse as f64
                        + t1 * p.data.tangent_impulse[0] as f64
                        + t2 * p.data.tangent_impulse[1] as f64)
                        * inv_dt;
                    let point = from_vec(c1.position().transform_point(p.local_p1));
                    for (link, sign) in [(l1, 1.0), (l2, -1.0)] {
                        let Some(link) = link.filter(|&l| l < out.len()) else { continue };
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

    /// Marks in `out` (one per URDF link) the links touching ([`ContactRule::Touching`]), in the
    /// last physics step, a collider outside the robot that `counts` accepts.
    pub fn links_touching(
        &self,
        narrow_phase: &NarrowPhase,
        counts: impl Fn(ColliderHandle) -> bool,
        out: &mut [bool],
    ) {
        out.iter_mut().for_each(|c| *c = false);
        for (link, other) in self.external_contacts(narrow_phase, ContactRule::Touching) {
            if link < out.len() && counts(other) {
                out[link] = true;
            }
        }
    }

    /// Whether any robot link touches, by `rule`, a collider outside the robot that `counts`
    /// accepts (last physics step).
    pub fn touches(
        &self,
        narrow_phase: &NarrowPhase,
        rule: ContactRule,
        counts: impl Fn(ColliderHandle) -> bool,
    ) -> bool {
        self.external_contacts(narrow_phase, rule).any(|(_, other)| counts(other))
    }

    /// (robot link, other collider) for every pair between the robot and a collider that is not
    /// the robot's whose colliders touch by `rule`.
    fn external_contacts<'n>(
        &self,
        narrow_phase: &'n NarrowPhase,
        rule: ContactRule,
    ) -> impl Iterator<Item = (usize, ColliderHandle)> + 'n
    where
        'a: 'n,
    {
        let robot = self.robot;
        narrow_phase.contact_pairs().filter(move |pair| rule.holds(pair)).filter_map(move |pair| {
            match (robot.collider_link(pair.collider1), robot.collider_link(pair.collider2)) {
                (Some(l), None) => Some((l, pair.collider2)),
                (None, Some(l)) => Some((l, pair.collider1)),
                _ => None,
            }
        })
    }

    /// Deepest penetration of a robot collider into a collider outside the robot in the last
    /// physics step, m (0 if none).
    pub fn max_external_penetration(&self, narrow_phase: &NarrowPhase) -> f64 {
        let mut depth = 0.0f64;
        for pair in narrow_phase.contact_pairs() {
            let ours = (self.robot.collider_link(pair.collider1), self.robot.collider_link(pair.collider2));
            if ours.0.is_some() == ours.1.is_some() {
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

    /// A vertical ray from `from` downward against the colliders outside the robot that `counts`
    /// accepts: the height above the surface below.
    pub fn height_above(
        &self,
        colliders: &ColliderSet,
        from: Point3<f64>,
        counts: impl Fn(ColliderHandle, &Collider) -> bool,
    ) -> Option<f64> {
        let ray = Ray::new(Vec3::new(from.x as f32, from.y as f32, from.z as f32), -Vec3::Z);
        let mut best: Option<f64> = None;
        for (h, c) in colliders.iter() {
            if self.robot.collider_link(h).is_none()
                && counts(h, c)
                && let Some(toi) = c.shape().cast_ray(c.position(), &ray, 1e4, true)
            {
                best = Some(best.map_or(toi as f64, |b: f64| b.min(toi as f64)));
            }
        }
        best
    }
}
