//! Fidelity against MuJoCo: replay dm_control's fixed-base trajectories (`tests/data/mujoco/`, root
//! welded, contacts and limits off; every reference seed) through our rapier robots and compare every
//! joint. The bounds hold on every seed: the absolute error early on (before small differences have
//! grown), and over the whole replay the error relative to the joint's travel in that replay (at
//! least 1 rad), since a joint that swings far accumulates more of the same relative error
//! (`common/replay.rs`, shared with the MJCF files' replay in tests/mjcf.rs).
//!
//! This is the test that says our robots are dm_control's robots: masses, inertias, axes, gears,
//! damping, springs, armature and the quadruped's servos all enter the joint trajectories.

#[path = "common/replay.rs"]
mod replay;

use cmsprl::robot::RobotModel;

fn builtin(robot: &str) {
    replay::check(robot, robot, || RobotModel::load(robot).expect("model"));
}

#[test]
fn cheetah_matches_mujoco() {
    builtin("cheetah");
}

#[test]
fn walker_matches_mujoco() {
    builtin("walker");
}

#[test]
fn quadruped_matches_mujoco() {
    builtin("quadruped");
}

#[test]
fn humanoid_matches_mujoco() {
    builtin("humanoid");
}
