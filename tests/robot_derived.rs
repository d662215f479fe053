//! A bare URDF's derived companion gives motors a user can use and says which it had to guess or
//! leave out; published files' quirks load (Gazebo's effort = -1, a `<mimic>` on a fixed joint, a
//! robot of one body) or are refused naming the link (two `<inertial>`); a robot whose joint ranges
//! exclude 0 spawns on its feet; a blow-up names the joint and body that went first (issue 26).
//! Fixtures: tests/data/derived/. The command line's side: tests/robot_cli.rs.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cmsprl::physics::Terrain;
use cmsprl::robot::{Actuator, DEFAULT_ARMATURE, PackagePath, RobotError, RobotModel, RootKind};
use cmsprl::task::{RobotSim, SimConfig};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived").join(name)
}

fn data_path(name: &str) -> String {
    data(name).display().to_string()
}

fn bare(name: &str, root: Option<RootKind>) -> Result<RobotModel, RobotError> {
    RobotModel::from_urdf(&data(name), root, &PackagePath::default())
}

#[test]
fn every_guessed_or_missing_motor_is_named_in_a_warning() {
    // Gazebo's effort="-1" (unlimited) used to be refused; it is an unknown effort now.
    let model = bare("motors.urdf", None).unwrap();
    let loader = &model.description.warnings;
    assert!(
        loader.iter().any(|w| w.contains("joint[name=gazebo].limit.effort = -1") && w.contains("not enforced")),
        "{loader:?}"
    );
    let warned = |joint: &str, what: &str| {
        model.warnings.iter().any(|w| w.contains(&format!("joint[name={joint}]")) && w.contains(what))
    };
    assert!(warned("spin", "a guess"), "no <limit> at all: {:?}", model.warnings);
    assert!(warned("gazebo", "a guess"), "{:?}", model.warnings);
    assert!(warned("locked", "locked to [0, 0]") && warned("locked", "no motor"), "{:?}", model.warnings);
    assert!(warned("ball", "ball_x, ball_y, ball_z get no motor"), "{:?}", model.warnings);
    assert!(
        !model.warnings.iter().any(|w| w.contains("driven")),
        "the file gives all of driven's: {:?}",
        model.warnings
    );
    assert_eq!(model.warnings.len(), 4, "{:?}", model.warnings);

    // Motors: none on the locked joint (it was a 100 N·m motor that could only push on its limits)
    // or the passive ball; the guesses are the weight each joint moves at its reach.
    let motors: Vec<(&str, f64, Option<f64>)> = model
        .actuators
        .iter()
        .map(|a| match a {
            Actuator::Motor { joint, gear, velocity_limit, .. } => (model.joint_name(*joint), *gear, *velocity_limit),
            other => panic!("a derived companion has only torque motors: {other:?}"),
        })
        .collect();
    assert_eq!(motors.iter().map(|m| m.0).collect::<Vec<_>>(), ["spin", "gazebo", "driven"]);
    // spin: 0.5 kg at 0.15 m from its axis (the base is fixed, so only what it moves counts): 0.736 N·m
    // (it was 1 N·m whatever the robot). gazebo: 1 kg at 0.2 m: 1.96 N·m, and no speed limit (-1).
    assert_eq!(motors[0], ("spin", 0.736, None));
    assert_eq!(motors[1], ("gazebo", 1.96, None));
    assert_eq!(motors[2], ("driven", 3.0, Some(4.0)), "effort and velocity from the file");

    // Every moving joint has an armature: 0.01, or more for a ball joint's parts.
    assert_eq!(DEFAULT_ARMATURE, 0.01);
    for &j in &model.joints {
        let name = model.joint_name(j);
        let armature = model.armature[j];
        assert!(armature >= DEFAULT_ARMATURE, "{name}: {armature}");
        if !name.starts_with("ball_") {
            assert_eq!(armature, DEFAULT_ARMATURE, "{name}");
        }
    }
    assert_eq!(model.joints.len(), 7, "spin, locked, gazebo, three ball parts, driven");
    // The companion written out says the same and loads back (`inspect --write-companion`).
    let text = model.data.to_toml();
    assert!(text.contains("[joints.spin]") && text.contains("armature = 0.01"), "{text}");
    assert!(!text.contains("\"locked_motor\""), "{text}");
}

#[test]
fn a_mimic_on_a_fixed_joint_is_ignored_with_a_warning() {
    // It was refused ("a mimic joint and its leader must be two one-degree-of-freedom joints"), so
    // Unitree H1-2 12-DoF, eve_r3 and TALOS did not load.
    let model = bare("fixed_mimic.urdf", None).unwrap();
    let w = &model.description.warnings;
    assert!(w.iter().any(|w| w.contains("joint[name=camera_mount].mimic") && w.contains("ignored")), "{w:?}");
    assert_eq!(model.action_dim(), 1);
    assert!(model.couplings.is_empty(), "nothing is coupled");
    // A mimic between two moving joints is still kept, and one on a moving joint naming itself refused.
    let text = std::fs::read_to_string(data("fixed_mimic.urdf")).unwrap();
    let onto_itself = text.replace(
        r#"<limit lower="-1" upper="1" effort="2" velocity="3"/>"#,
        r#"<limit lower="-1" upper="1" effort="2" velocity="3"/><mimic joint="shoulder"/>"#,
    );
    let err = cmsprl::robot::parse_urdf(&onto_itself, Path::new("self.urdf")).unwrap_err().to_string();
    assert!(err.contains("joint[name=shoulder].mimic"), "{err}");
}

#[test]
fn a_link_with_two_inertials_is_refused_naming_the_link() {
    let err = bare("two_inertials.urdf", None).unwrap_err();
    let RobotError::Field { path, element, value, why } = &err else { panic!("{err}") };
    assert!(path.ends_with("two_inertials.urdf"), "{err}");
    assert_eq!(element, "link[name=arm].inertial", "{err}");
    assert!(value.contains("2 <inertial>") && why.contains("at most one"), "{err}");
}

#[test]
fn a_robot_with_no_moving_joint_is_one_body_that_simulates() {
    // A single link (a quadrotor's file): rapier makes no multibody of one body, and RobotSim::new
    // used to panic ("nothing in it moves"), `rollout` exiting 101.
    for (root, rests_at) in [(RootKind::Free, 0.05), (RootKind::Fixed, 0.051)] {
        let model = Arc::new(bare("lone_body.urdf", Some(root)).unwrap());
        assert_eq!(model.action_dim(), 0);
        assert!(model.joints.is_empty());
        let config = SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() };
        let mut sim = RobotSim::new(model.clone(), Terrain::flat(), config);
        assert_eq!(sim.reset(0).unwrap(), None, "{root:?}: no blow-up");
        for _ in 0..100 {
            assert!(!sim.control_step(&[]).unwrap().blowup, "{root:?}");
        }
        // Free, it falls onto the floor and rests on it (the box is 0.1 m tall); fixed, it stays put.
        let z = sim.world().torso_pose().translation.z;
        assert!((z - rests_at).abs() < 2e-3, "{root:?}: torso at {z}");
        assert!(sim.world().max_speed() < 1e-2, "{root:?}: at rest ({})", sim.world().max_speed());
    }
}

#[test]
fn a_robot_whose_joint_ranges_exclude_zero_starts_with_its_feet_on_the_floor() {
    // The knees' range is [-1.5, -1.0] rad: each starts at -1.0, where the feet are 0.092 m above
    // where they are at the zero pose. The spawn height was computed at the zero pose, so every reset
    // dropped the robot by that much (Unitree Go1's calves: about 0.1 m).
    let model = Arc::new(bare("bent_quad.urdf", None).unwrap());
    let knees: Vec<f64> = model.home_joint_positions().collect();
    assert_eq!(knees, [0.0, -1.0, 0.0, -1.0, 0.0, -1.0, 0.0, -1.0]);
    // Torso half height 0.05, thigh 0.2, calf 0.2 · cos(1.0), foot radius 0.02, 1 mm of clearance.
    let expected = 0.05 + 0.2 + 0.2 * 1.0f64.cos() + 0.02 + 0.001;
    let spawn = model.data.root.spawn_z.unwrap();
    assert!((spawn - expected).abs() < 2e-6, "spawned at {spawn}, the bent legs' feet want {expected}");
    // A reset without noise: after its zero-action control step (0.02 s) the feet are on the floor.
    let config = SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() };
    let mut sim = RobotSim::new(model, Terrain::flat(), config);
    sim.reset(0).unwrap();
    let lowest = sim.world().lowest_point();
    assert!(lowest.abs() < 1e-3, "the feet are {lowest} m from the floor at reset");
}

#[test]
fn a_blow_up_names_the_joint_and_the_body_that_went_first() {
    // The ankle's 1 mg foot on a 100 N·m/rad spring diverges in the reset's first physics steps; the
    // knee above it is thrown only after.
    let model = Arc::new(RobotModel::from_toml_file(&data("ankle_blowup.toml")).unwrap());
    let mut sim = RobotSim::new(model, Terrain::flat(), SimConfig::default());
    for seed in 0..3 {
        let diverged = sim.reset(seed).unwrap().expect("the reset blows up");
        let first = sim.world().divergence(SimConfig::default().max_speed);
        assert_eq!(first.joint.as_deref(), Some("ankle"), "seed {seed}: {first} ({diverged})");
        assert_eq!(first.body, "foot", "seed {seed}: {first}");
        let said = first.to_string();
        assert!(said.contains("joint `ankle` (moving body `foot`)"), "{said}");
    }
}

/// Physics blow-ups in `steps` control steps of random actions on `model`, episodes restarting, and
/// what went first in the first one.
fn random_blowups(model: RobotModel, steps: usize) -> (usize, Option<cmsprl::physics::Divergence>) {
    use cmsprl::env::{Env, Policy};
    use cmsprl::task::RobotEnv;
    let mut env = cmsprl::task::BasicEnv::new(Arc::new(model), Default::default()).unwrap();
    let mut policy = cmsprl::env::RandomPolicy::new(7);
    let mut action = vec![0.0f32; env.action_dim()];
    let (mut blowups, mut first, mut obs, mut episode) = (0, None, None, 0);
    for _ in 0..steps {
        let o = match obs.take() {
            Some(o) => o,
            None => {
                episode += 1;
                env.reset(episode).unwrap().obs
            }
        };
        policy.act(&o, &mut action).unwrap();
        let step = env.step(&action).unwrap();
        if step.info.robot.is_some_and(|r| r.physics_blowup) {
            blowups += 1;
            first = first.or_else(|| Some(env.sim().world().divergence(SimConfig::default().max_speed)));
        }
        if !(step.terminated || step.truncated) {
            obs = Some(step.obs);
        }
    }
    (blowups, first)
}

#[test]
fn the_default_armature_keeps_light_links_under_full_torque_from_blowing_up() {
    let derived = bare("light_ankles.urdf", Some(RootKind::Free)).unwrap();
    assert!(derived.joints.iter().all(|&j| derived.armature[j] == DEFAULT_ARMATURE));
    // The same companion with no armature, as the derived one was.
    let dir = std::env::temp_dir().join(format!("cmsprl-derived-armature-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut data = derived.data.clone();
    data.urdf = data_path("light_ankles.urdf");
    data.joints.values_mut().for_each(|j| j.armature = 0.0);
    let companion = dir.join("no_armature.toml");
    std::fs::write(&companion, data.to_toml()).unwrap();
    let bare_armature = RobotModel::from_toml_file_with(&companion, &PackagePath::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();

    let (without, first) = random_blowups(bare_armature, 300);
    assert!(without > 10, "without armature the ankles blow up ({without} blow-ups)");
    let first = first.unwrap();
    assert!(first.joint.as_deref().is_some_and(|j| j.contains("ankle")), "{first}");
    let (with, _) = random_blowups(derived, 300);
    assert_eq!(with, 0, "with the derived armature none does");
}
