//! Robot descriptions: a general URDF loader (links, inertials, collision shapes, joints, limits,
//! damping) validated into a `RobotDescription`, MuJoCo's MJCF read into the same (`mjcf`), plus
//! the companion TOML (`model_data`) that says what URDF cannot (gears, armature, springs, servos,
//! fall rule, step rates, contact rules), and `RobotModel`, the two checked against each other.
//! Nothing here knows about rapier: `physics` builds the simulation from these types.

pub mod description;
pub mod mesh;
pub mod mjcf;
pub mod model;
pub mod model_data;
pub mod urdf;
mod xml_scan;

use std::path::PathBuf;

use thiserror::Error;

pub use description::{Collision, Inertial, Joint, JointKind, Link, MeshSource, RobotDescription, Shape};
pub use mesh::PackagePath;
pub use mjcf::{MjcfRobot, load_mjcf};
pub use model::{Actuator, RobotModel, Root};
pub use model_data::{ActuationData, ActuationKind, DEFAULT_ARMATURE, MeshCollision, ModelData, RootKind};
pub use urdf::{load_urdf, load_urdf_with, parse_urdf, parse_urdf_with};

/// Everything that can be wrong with a robot's files. Each variant names the file; `Field` also
/// names the element or key and the offending value.
#[derive(Debug, Error)]
pub enum RobotError {
    #[error("{path}: cannot read: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{path}: malformed XML: {message}")]
    Xml { path: PathBuf, message: String },
    #[error("{path}: malformed TOML: {message}")]
    Toml { path: PathBuf, message: String },
    #[error("{path}: {element} = {value}: {why}")]
    Field { path: PathBuf, element: String, value: String, why: String },
    #[error("unknown robot {0:?} (built in: cheetah, walker, quadruped, humanoid; or give a path to a .toml, .urdf or MuJoCo .xml)")]
    UnknownRobot(String),
}
