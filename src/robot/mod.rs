//! Robot descriptions: a general URDF loader (links, inertials, collision shapes, joints, limits,
//! damping) validated into a `RobotDescription`, plus the companion TOML (`model_data`) that says
//! what URDF cannot (gears, armature, springs, servos, fall rule, step rates, contact rules).
//! Nothing here knows about rapier: `physics` builds the simulation from these types.

pub mod model_data;
