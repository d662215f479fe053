//! Physics: builds a rapier multibody world from a robot description and a terrain, applies joint
//! torques, and reads back the state (joint positions and velocities, body poses, contact wrenches).
//! No learning code lives here.

pub mod observation;
pub mod world;

pub use observation::ObservationBuffers;
pub use world::{State, StateError, Terrain, TerrainKind, TerrainPiece, TerrainShape, World, WorldOptions, Wrench};
