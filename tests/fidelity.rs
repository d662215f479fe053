//! Fidelity against MuJoCo: replay dm_control's fixed-base trajectories (`tests/data/mujoco/`, root
//! welded, contacts and limits off) through our rapier robots and compare every joint.
//!
//! This is the test that says our robots are dm_control's robots: masses, inertias, axes, gears,
//! damping, springs, armature and the quadruped's servos all enter the joint trajectories.

use std::collections::HashMap;
use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::robot::RobotModel;

struct Replay {
    times: Vec<f64>,
    actions: Vec<Vec<f32>>,
    /// Per row, joint name → position.
    positions: Vec<HashMap<String, f64>>,
    action_names: Vec<String>,
}

fn read_csv(robot: &str) -> Replay {
    let path = format!("{}/tests/data/mujoco/{robot}_fixedbase_seed0.csv", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("reference csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let mut replay = Replay { times: vec![], actions: vec![], positions: vec![], action_names: vec![] };
    for h in &header {
        if let Some(a) = h.strip_prefix("a:") {
            replay.action_names.push(a.to_string());
        }
    }
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let values: Vec<f64> = line.split(',').map(|v| v.parse().expect("number")).collect();
        let mut actions = vec![];
        let mut q = HashMap::new();
        for (h, v) in header.iter().zip(&values) {
            if h.starts_with("a:") {
                actions.push(*v as f32);
            } else if let Some(j) = h.strip_prefix("q:") {
                q.insert(j.to_string(), *v);
            }
        }
        replay.times.push(values[0]);
        replay.actions.push(actions);
        replay.positions.push(q);
    }
    replay
}

/// Max and RMS joint error (rad) over the whole replay, and max over the first `early` seconds.
fn replay_errors(robot: &str, early: f64) -> (f64, f64, f64) {
    let model = RobotModel::load(robot).expect("model").with_fixed_root();
    let names: Vec<String> = model.actuators.iter().map(|a| a.name().to_string()).collect();
    let replay = read_csv(robot);
    assert_eq!(names, replay.action_names, "{robot}: actuator order differs from MuJoCo's");
    let frame_skip = model.frame_skip();
    let model = Arc::new(model);
    let options = WorldOptions { gravity: true, contacts: false, joint_limits: false };
    let mut world = World::new(model.clone(), Terrain::none(), options);
    let (mut max_err, mut max_early, mut sum_sq, mut n) = (0.0f64, 0.0f64, 0.0, 0usize);
    let mut per_joint: std::collections::BTreeMap<String, f64> = Default::default();
    for (row, t) in replay.times.iter().enumerate() {
        for (joint, reference) in &replay.positions[row] {
            let ours = world.joint_position_by_name(joint).unwrap_or_else(|| panic!("{robot}: no joint {joint}"));
            let e = (ours - reference).abs();
            let j = per_joint.entry(joint.clone()).or_insert(0.0);
            *j = j.max(e);
            max_err = max_err.max(e);
            if *t <= early + 1e-9 {
                max_early = max_early.max(e);
            }
            sum_sq += e * e;
            n += 1;
        }
        world.set_action(&replay.actions[row]);
        for _ in 0..frame_skip {
            world.step_physics();
        }
    }
    if std::env::var("CMSPRL_PER_JOINT").is_ok() {
        println!("{robot} per-joint max error: {per_joint:?}");
    }
    (max_err, (sum_sq / n as f64).sqrt(), max_early)
}

fn check(robot: &str, max_early_bound: f64, max_bound: f64, rms_bound: f64) {
    let (max_err, rms, early) = replay_errors(robot, 0.5);
    println!(
        "{robot}: fixed-base replay vs MuJoCo: max {max_err:.5} rad, RMS {rms:.5} rad, max over first 0.5 s {early:.5} rad"
    );
    assert!(early < max_early_bound, "{robot}: first-0.5 s error {early} >= {max_early_bound}");
    assert!(max_err < max_bound, "{robot}: max error {max_err} >= {max_bound}");
    assert!(rms < rms_bound, "{robot}: RMS error {rms} >= {rms_bound}");
}

#[test]
fn cheetah_matches_mujoco() {
    check("cheetah", 0.005, 0.005, 0.002);
}

#[test]
fn walker_matches_mujoco() {
    check("walker", 0.004, 0.01, 0.003);
}

#[test]
fn quadruped_matches_mujoco() {
    check("quadruped", 0.01, 0.01, 0.003);
}

#[test]
fn humanoid_matches_mujoco() {
    check("humanoid", 0.03, 0.03, 0.007);
}
