//! The fixed-base replay of MuJoCo's reference trajectories (`tests/data/mujoco/`: root welded,
//! contacts and joint limits off) and its bounds, for any model of the four robots: tests/fidelity.rs
//! runs it on the built-in robots, tests/mjcf.rs on the same robots read from dm_control's XML.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::robot::RobotModel;

/// The reference seeds in tests/data/mujoco.
pub const SEEDS: [u32; 4] = [0, 3, 4, 5];

/// The bounds every seed's replay holds, per robot: the max error over the first 0.5 s (rad), the
/// max error relative to the joint's travel, and the RMS error (rad).
pub fn bounds(robot: &str) -> (f64, f64, f64) {
    match robot {
        "cheetah" => (0.005, 0.005, 0.002),
        "walker" => (0.008, 0.015, 0.006),
        "quadruped" => (0.01, 0.01, 0.003),
        "humanoid" => (0.03, 0.03, 0.007),
        other => panic!("no reference trajectories for {other}"),
    }
}

/// Every seed of `robot`'s reference replayed through `model()` (a fresh model per seed) within
/// [`bounds`]; `label` names the model in the printed errors.
pub fn check(robot: &str, label: &str, model: impl Fn() -> RobotModel) {
    let (max_early_bound, max_relative_bound, rms_bound) = bounds(robot);
    for seed in SEEDS {
        let (early, rel, rms) = replay_errors(model(), robot, seed, 0.5);
        println!(
            "{label} seed {seed}: fixed-base replay vs MuJoCo: max over first 0.5 s {early:.5} rad, max {rel:.5} of travel, RMS {rms:.5} rad"
        );
        assert!(early < max_early_bound, "{label} seed {seed}: first-0.5 s error {early} >= {max_early_bound}");
        assert!(rel < max_relative_bound, "{label} seed {seed}: error {rel} of travel >= {max_relative_bound}");
        assert!(rms < rms_bound, "{label} seed {seed}: RMS error {rms} >= {rms_bound}");
    }
}

pub struct Replay {
    pub times: Vec<f64>,
    pub actions: Vec<Vec<f32>>,
    /// Per row, joint name → position.
    pub positions: Vec<HashMap<String, f64>>,
    pub action_names: Vec<String>,
}

pub fn read_csv(robot: &str, seed: u32) -> Replay {
    let path = format!("{}/tests/data/mujoco/{robot}_fixedbase_seed{seed}.csv", env!("CARGO_MANIFEST_DIR"));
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

/// Errors of `model` (its root welded) replaying `robot`'s reference for `seed`: the max over the
/// first `early` seconds (rad), the max relative to each joint's travel in the replay (at least 1
/// rad), and the RMS (rad).
pub fn replay_errors(model: RobotModel, robot: &str, seed: u32, early: f64) -> (f64, f64, f64) {
    let model = model.with_fixed_root();
    let names: Vec<String> = model.actuators.iter().map(|a| a.name().to_string()).collect();
    let replay = read_csv(robot, seed);
    assert_eq!(names, replay.action_names, "{robot}: actuator order differs from MuJoCo's");
    let mut travel: HashMap<String, (f64, f64)> = HashMap::new();
    for q in &replay.positions {
        for (j, &v) in q {
            let t = travel.entry(j.clone()).or_insert((v, v));
            *t = (t.0.min(v), t.1.max(v));
        }
    }
    let frame_skip = model.frame_skip();
    let model = Arc::new(model);
    let options = WorldOptions { gravity: true, contacts: false, joint_limits: false };
    let mut world = World::new(model.clone(), Terrain::none(), options);
    let (mut max_rel, mut max_early, mut sum_sq, mut n) = (0.0f64, 0.0f64, 0.0, 0usize);
    let mut per_joint: BTreeMap<String, f64> = Default::default();
    for (row, t) in replay.times.iter().enumerate() {
        for (joint, reference) in &replay.positions[row] {
            let ours = world.joint_position_by_name(joint).unwrap_or_else(|| panic!("{robot}: no joint {joint}"));
            let e = (ours - reference).abs();
            let (lo, hi) = travel[joint];
            let j = per_joint.entry(joint.clone()).or_insert(0.0);
            *j = j.max(e);
            max_rel = max_rel.max(e / (hi - lo).max(1.0));
            if *t <= early + 1e-9 {
                max_early = max_early.max(e);
            }
            sum_sq += e * e;
            n += 1;
        }
        world.set_action(&replay.actions[row]).unwrap();
        for _ in 0..frame_skip {
            world.step_physics();
        }
    }
    if std::env::var("CMSPRL_PER_JOINT").is_ok() {
        println!("{robot} seed {seed} per-joint max error: {per_joint:?}");
    }
    (max_early, max_rel, (sum_sq / n as f64).sqrt())
}
