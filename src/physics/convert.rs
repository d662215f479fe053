//! The boundary between our types (f64 nalgebra poses, URDF shapes) and rapier's (f32 glam poses,
//! parry shapes). Every crossing goes through these few functions, so the rounding to f32 is the
//! same wherever a pose or shape enters or leaves rapier.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::glamx::{Pose3, Quat, Vec3};
use rapier3d::prelude::SharedShape;

use crate::robot::Shape;

/// A URDF shape as a rapier shape, in the same local frame.
pub(crate) fn shared_shape(s: &Shape) -> SharedShape {
    match *s {
        // The loader checked that the points span a volume, so the hull exists.
        Shape::ConvexHull { ref points } => {
            let points: Vec<Vec3> = points.iter().map(|p| Vec3::new(p.x as f32, p.y as f32, p.z as f32)).collect();
            SharedShape::convex_hull(&points).expect("mesh points span a volume (checked at load)")
        }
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

pub(crate) fn from_vec(v: Vec3) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

pub(crate) fn to_vec(v: &Vector3<f64>) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}
