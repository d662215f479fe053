//! Physics: robots from a `RobotModel` as rapier reduced-coordinate multibodies, their actuation
//! (joint torques every physics step) and their sensing (joint state, body poses, contact
//! wrenches). No learning code and no task rules live here: terrain pieces carry opaque tags that
//! the task layer gives meaning to.
//!
//! - `build`: `Robot::insert` puts a robot into rapier sets the caller owns and returns its handles.
//! - `actuation`: actions to joint torques, and the work around each rapier step.
//! - `state`: qpos/qvel in dm_control's layout, read and set.
//! - `sensing`: poses, velocities, contacts (`RobotView`).
//! - `terrain`: fixed colliders with tags, and the collision groups a robot touches.
//! - `world`: `World`, one robot on a terrain in a rapier world of its own.

pub mod actuation;
pub mod build;
mod convert;
pub mod observation;
pub mod sensing;
pub mod state;
pub mod terrain;
pub mod world;

pub use actuation::{ActionError, check_action};
pub use build::{GRAVITY, HandleError, InsertError, Robot, RobotHandles, RobotOptions, integration_parameters};
pub use observation::ObservationBuffers;
pub use sensing::{ContactRule, Divergence, RobotView, Wrench};
pub use state::{State, StateError};
pub use terrain::{
    TERRAIN_GROUP, TERRAIN_GROUPS, Terrain, TerrainHandles, TerrainPiece, TerrainShape, TerrainTag, insert_terrain,
    terrain_collider,
};
pub use world::{World, WorldOptions};
