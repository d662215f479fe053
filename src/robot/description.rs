//! The engine-independent robot description a URDF is validated into: a tree of links joined by
//! joints, every number finite and checked. All quantities are SI, f64, in URDF frames.

use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// Mass properties of a link, about its centre of mass.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertial {
    /// kg, > 0.
    pub mass: f64,
    /// Centre of mass in the link frame.
    pub com: Vector3<f64>,
    /// Inertia tensor about the COM, in link axes (URDF's inertial `rpy` already applied); positive definite.
    pub inertia: Matrix3<f64>,
}

/// A collision shape. Cylinders and capsules are along the local z axis (URDF convention); a
/// capsule's `half_length` is half its cylindrical part, excluding the caps.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Box {
        half_extents: Vector3<f64>,
    },
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    Capsule {
        radius: f64,
        half_length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// The convex hull of these points (a mesh's vertices, scaled; they span a volume).
    ConvexHull {
        points: Arc<[Point3<f64>]>,
    },
}

impl Shape {
    /// The lowest world z of the shape placed at `pose` (cylinders and capsules along local z).
    pub fn lowest_z(&self, pose: &Isometry3<f64>) -> f64 {
        let c = pose.translation.vector.z;
        let axis_z = (pose.rotation * Vector3::z()).z;
        match *self {
            Shape::ConvexHull { ref points } => points.iter().map(|p| (pose * p).z).fold(f64::INFINITY, f64::min),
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
}

#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    pub name: String,
    /// Pose of the shape in the link frame.
    pub origin: Isometry3<f64>,
    pub shape: Shape,
    /// The mesh file a `ConvexHull` was read from, kept so the companion's `mesh_collision =
    /// "decomposition"` can read it again into parts.
    pub mesh: Option<MeshSource>,
}

/// A collision mesh's file and `scale`, as the URDF gives them (the file resolved).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshSource {
    pub file: std::path::PathBuf,
    pub scale: Vector3<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    pub name: String,
    /// `None` for a link without `<inertial>` (massless, as dm_control's dummy links between two
    /// joints of one body).
    pub inertial: Option<Inertial>,
    pub collisions: Vec<Collision>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Continuous,
    Prismatic,
    Floating,
}

impl JointKind {
    /// Degrees of freedom the joint adds.
    pub fn dofs(self) -> usize {
        match self {
            JointKind::Fixed => 0,
            JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic => 1,
            JointKind::Floating => 6,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Index into `RobotDescription::links`.
    pub parent: usize,
    pub child: usize,
    /// Child frame in the parent frame at q = 0.
    pub origin: Isometry3<f64>,
    /// Joint axis in the child (= joint) frame, unit length.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits `[lower, upper]` (revolute and prismatic joints).
    pub limits: Option<[f64; 2]>,
    /// Maximum effort (N·m or N) when the URDF gives one > 0.
    pub effort: Option<f64>,
    /// Maximum speed (rad/s or m/s) when the URDF's `<limit velocity>` gives one > 0.
    pub velocity: Option<f64>,
    /// Viscous damping (N·m·s/rad or N·s/m), from `<dynamics damping>`.
    pub damping: f64,
    /// Dry friction from `<dynamics friction>`.
    pub friction: f64,
    /// `<mimic>`: this joint follows `q = multiplier · q_leader + offset`.
    pub mimic: Option<Mimic>,
    /// The spherical or planar URDF joint this one is a part of (`urdf::one_dof_parts`).
    pub expanded_from: Option<String>,
}

/// A URDF `<mimic>`: the joint follows another's position.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// Index of the leading joint in `RobotDescription::joints`.
    pub leader: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// A validated kinematic tree. Links are in file order; `root` has no parent joint; every other link
/// has exactly one.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotDescription {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    pub root: usize,
    /// For each link, the index of the joint whose child it is (`None` for the root).
    pub parent_joint: Vec<Option<usize>>,
    /// What the loader changed to make the file simulate, one sentence each naming the element
    /// (a zero inertia given its floor); `inspect` prints them.
    pub warnings: Vec<String>,
}

impl RobotDescription {
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Sum of link masses, kg.
    pub fn total_mass(&self) -> f64 {
        self.links.iter().filter_map(|l| l.inertial.as_ref()).map(|i| i.mass).sum()
    }

    /// Degrees of freedom of all joints.
    pub fn dofs(&self) -> usize {
        self.joints.iter().map(|j| j.kind.dofs()).sum()
    }

    /// Joints ordered so that each comes after the joint of its parent link (a tree traversal from
    /// the root, children in file order).
    pub fn joints_topological(&self) -> Vec<usize> {
        let depth_of_link = |mut link: usize| {
            let mut depth = 0;
            while let Some(j) = self.parent_joint[link] {
                depth += 1;
                link = self.joints[j].parent;
            }
            depth
        };
        let mut order: Vec<usize> = (0..self.joints.len()).collect();
        order.sort_by_key(|&j| (depth_of_link(self.joints[j].parent), j));
        order
    }

    /// World pose of every link at q = 0 with the root at the identity.
    pub fn zero_pose(&self) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for j in self.joints_topological() {
            let joint = &self.joints[j];
            poses[joint.child] = poses[joint.parent] * joint.origin;
        }
        poses
    }

    /// The position joint `j` starts an episode in: 0, or the nearer limit where its range excludes
    /// 0 (a knee that cannot straighten); 0 for a joint without limits.
    pub fn home_position(&self, j: usize) -> f64 {
        self.joints[j].limits.map_or(0.0, |[lo, hi]| 0.0_f64.clamp(lo, hi))
    }

    /// World pose of every link with each one-degree-of-freedom joint `j` at `q(j)` (rad or m) and
    /// the root at the identity (floating joints at rest).
    pub fn pose_at(&self, q: impl Fn(usize) -> f64) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for j in self.joints_topological() {
            let joint = &self.joints[j];
            let motion = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&joint.axis, q(j)))
                }
                JointKind::Prismatic => Isometry3::from_parts(
                    Translation3::from(joint.axis.into_inner() * q(j)),
                    UnitQuaternion::identity(),
                ),
                JointKind::Fixed | JointKind::Floating => Isometry3::identity(),
            };
            poses[joint.child] = poses[joint.parent] * joint.origin * motion;
        }
        poses
    }
}
