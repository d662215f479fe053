//! A bare URDF simulates with no companion file: an arm on a fixed base and a four-legged robot on a
//! floating base, each with the companion derived from the URDF (motors from `<limit effort>`, the
//! root from the floating joint, spawned on the floor), run 1,000 control steps and come to rest where
//! they should; the derived companion written out loads back to the same model.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::robot::{ModelData, PackagePath, RobotModel, Root};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-bare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const INERTIA: &str = r#"<inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>"#;

/// An arm: a base block, a shoulder turning about z (limits ±1 rad, effort 2 N·m), a 0.3 m link.
fn arm() -> String {
    format!(
        r#"<robot name="arm">
  <link name="base"><inertial><mass value="5"/>{INERTIA}</inertial>
    <collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="upper"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>{INERTIA}</inertial>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><origin xyz="0 0 0.1"/><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="2" velocity="3"/><dynamics damping="0.2"/></joint>
</robot>"#
    )
}

/// A four-legged robot: a 0.4 × 0.2 × 0.1 m torso on a floating joint, four 0.2 m legs on hips
/// about y (limits ±0.05 rad, effort 10 N·m), sphere feet.
fn quadruped() -> String {
    let mut legs = String::new();
    for (name, x, y) in [("fl", 0.15, 0.1), ("fr", 0.15, -0.1), ("hl", -0.15, 0.1), ("hr", -0.15, -0.1)] {
        legs.push_str(&format!(
            r#"<link name="{name}_leg"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/>{INERTIA}</inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision>
    <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.03"/></geometry></collision></link>
  <joint name="{name}_hip" type="revolute"><origin xyz="{x} {y} -0.05"/><parent link="torso"/><child link="{name}_leg"/>
    <axis xyz="0 1 0"/><limit lower="-0.05" upper="0.05" effort="10" velocity="5"/><dynamics damping="0.5"/></joint>
"#
        ));
    }
    format!(
        r#"<robot name="quad">
  <link name="world"/>
  <link name="torso"><inertial><mass value="4"/>{INERTIA}</inertial>
    <collision><geometry><box size="0.4 0.2 0.1"/></geometry></collision></link>
  <joint name="root" type="floating"><origin xyz="0 0 0"/><parent link="world"/><child link="torso"/></joint>
  {legs}
</robot>"#
    )
}

fn load(dir: &Path, name: &str, text: &str) -> RobotModel {
    let path = dir.join(format!("{name}.urdf"));
    std::fs::write(&path, text).unwrap();
    RobotModel::load(path.to_str().unwrap()).unwrap()
}

/// Runs `control_steps` control steps of `action`; returns the world after them.
fn run(model: RobotModel, action: &[f32], control_steps: usize) -> World {
    let frame_skip = model.frame_skip();
    let mut world = World::new(Arc::new(model), Terrain::flat(), WorldOptions::default());
    for _ in 0..control_steps {
        world.set_action(action).unwrap();
        for _ in 0..frame_skip {
            world.step_physics();
        }
        assert!(world.is_finite(), "the state stays finite");
    }
    world
}

#[test]
fn a_bare_urdf_arm_turns_to_its_limit_and_stays_on_its_base() {
    let dir = scratch("arm");
    let model = load(&dir, "arm", &arm());
    assert!(matches!(model.root, Root::Fixed { .. }), "no floating joint: a fixed base");
    assert_eq!(model.action_dim(), 1);
    // Spawned with the base's bottom on the floor (1 mm above it).
    assert!((model.root.origin().translation.z - 0.051).abs() < 1e-9, "{:?}", model.root.origin());
    let mut world = run(model, &[1.0], 990);
    let q = world.qpos();
    let shoulder = *q.last().unwrap();
    assert!((shoulder - 1.0).abs() < 0.05, "full torque turns the shoulder to its upper limit, at {shoulder}");
    // And it rests there: over 10 more control steps it does not move. (The generalized velocity rapier
    // reports against the limit is not exactly 0: with the derived armature of 0.01 kg·m² it holds a
    // fixed point at 1.00013 rad with 0.10 rad/s, the limit's correction undoing it each step.)
    for _ in 0..10 {
        world.set_action(&[1.0]).unwrap();
        for _ in 0..world.model().frame_skip() {
            world.step_physics();
        }
        let now = *world.qpos().last().unwrap();
        assert!((now - shoulder).abs() < 1e-4, "it rests at the limit: {now} after {shoulder}");
    }
    assert!(world.max_speed() < 0.2, "{}", world.max_speed());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bare_urdf_quadruped_lands_on_its_feet_and_stands() {
    let dir = scratch("quad");
    let model = load(&dir, "quad", &quadruped());
    assert!(matches!(model.root, Root::Free { joint: Some(_), .. }), "the floating joint is the root");
    assert_eq!(model.action_dim(), 4);
    // A link with mass hung from the world beside the floating joint has no body to be part of, so
    // it would not be simulated: refused by name.
    let stand = r#"<link name="world"/>
  <link name="stand"><inertial><mass value="1"/>{INERTIA}</inertial>
    <collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
  <joint name="stand_mount" type="fixed"><parent link="world"/><child link="stand"/></joint>"#;
    let with_stand = quadruped().replacen(r#"<link name="world"/>"#, &stand.replace("{INERTIA}", INERTIA), 1);
    std::fs::write(dir.join("stand.urdf"), with_stand).unwrap();
    let err = RobotModel::from_urdf(&dir.join("stand.urdf"), None, &PackagePath::default()).unwrap_err().to_string();
    assert!(err.contains("link[name=stand]") && err.contains("hangs from link world"), "{err}");
    // Feet (sphere bottoms 0.28 m below the torso's centre) 1 mm above the floor.
    let spawn = model.root.origin().translation.z;
    assert!((spawn - 0.281).abs() < 1e-9, "spawned at {spawn}");
    let world = run(model, &[0.0; 4], 1000);
    let pose = world.torso_pose();
    let up = (pose.rotation * nalgebra::Vector3::z()).z;
    assert!((pose.translation.z - 0.28).abs() < 0.02, "stands on its legs, torso at {}", pose.translation.z);
    assert!(up > 0.99, "upright ({up})");
    assert!(world.max_speed() < 0.05, "at rest (max speed {}, qvel {:?})", world.max_speed(), world.qvel());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_derived_companion_written_out_loads_back_to_the_same_model() {
    let dir = scratch("companion");
    let model = load(&dir, "quad", &quadruped());
    let text = model.data.to_toml();
    let path = dir.join("quad.toml");
    std::fs::write(&path, &text).unwrap();
    let back = RobotModel::from_toml_file_with(&path, &PackagePath::default()).unwrap();
    assert_eq!(back.root.origin(), model.root.origin());
    assert_eq!(back.action_dim(), model.action_dim());
    assert_eq!(back.frame_skip(), model.frame_skip());
    assert_eq!(ModelData::from_str(&text, &path).unwrap().to_toml(), text, "the text round-trips");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A hand: a fixed palm, a finger turning about z (limits ±1 rad) and a second finger whose
/// `<mimic>` makes it follow −0.5 q + 0.2.
fn hand() -> String {
    let finger = |name: &str, y: f64, mimic: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0.05 0 0"/><mass value="0.05"/>{INERTIA}</inertial>
    <collision><origin xyz="0.05 0 0" rpy="0 1.5707963 0"/><geometry><capsule radius="0.01" length="0.08"/></geometry></collision></link>
  <joint name="{name}_joint" type="revolute"><origin xyz="0.05 {y} 0.05"/><parent link="palm"/><child link="{name}"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0.5" velocity="3"/><dynamics damping="0.01"/>{mimic}</joint>
"#
        )
    };
    format!(
        r#"<robot name="hand">
  <link name="palm"><inertial><mass value="1"/>{INERTIA}</inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  {}{}
</robot>"#,
        finger("index", 0.03, ""),
        finger("thumb", -0.03, r#"<mimic joint="index_joint" multiplier="-0.5" offset="0.2"/>"#)
    )
}

#[test]
fn a_mimic_joint_follows_its_leader() {
    let dir = scratch("mimic");
    let model = load(&dir, "hand", &hand());
    assert_eq!(model.action_dim(), 1, "the mimicking finger is driven by its leader, not by an action");
    for action in [0.6f32, -1.0] {
        let world = run(model.clone(), &[action], 150);
        let q = world.qpos();
        let (index, thumb) = (q[q.len() - 2], q[q.len() - 1]);
        assert!((thumb - (-0.5 * index + 0.2)).abs() < 0.01, "thumb {thumb} for index {index}");
        assert!(index.abs() > 0.5, "the index finger moved ({index})");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A rod spinning about z on a fixed base (a continuous joint, effort 2 N·m, `<limit velocity>`
/// given or 0 for none), with a sensor frame of mass 0 and a non-zero inertia fixed to its end.
fn spinner(velocity: f64) -> String {
    format!(
        r#"<robot name="spinner">
  <link name="base"><inertial><mass value="5"/>{INERTIA}</inertial>
    <collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="rod"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>{INERTIA}</inertial></link>
  <joint name="spin" type="continuous"><origin xyz="0 0 0.1"/><parent link="base"/><child link="rod"/>
    <axis xyz="0 0 1"/><limit effort="2" velocity="{velocity}"/></joint>
  <link name="sensor"><inertial><mass value="0"/>{INERTIA}</inertial></link>
  <joint name="mount" type="fixed"><origin xyz="0.3 0 0"/><parent link="rod"/><child link="sensor"/></joint>
</robot>"#
    )
}

#[test]
fn a_motor_gives_no_torque_past_its_urdf_velocity_limit() {
    let dir = scratch("spinner");
    let speed = |velocity: f64| {
        let model = load(&dir, &format!("spinner-{velocity}"), &spinner(velocity));
        // The mass-0 frame is massless, said in a warning; the joint still moves the rod.
        assert!(model.description.warnings.iter().any(|w| w.contains("link[name=sensor]") && w.contains("massless")));
        let world = run(model, &[1.0], 50);
        world.joint_velocity(0).unwrap()
    };
    // Full torque for 1 s: the torque-speed line (τ (1 − |q̇| / 1.5)) holds it just under 1.5 rad/s.
    let limited = speed(1.5);
    assert!(limited > 1.45 && limited <= 1.5, "{limited} rad/s");
    // Without a limit the same torque spins it far faster (2 N·m on ≈ 0.014 kg·m² for 1 s).
    let free = speed(0.0);
    assert!(free > 50.0, "{free} rad/s");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_joint_whose_range_excludes_zero_starts_at_its_nearer_limit() {
    // The arm with a shoulder that cannot reach 0: its range is [0.3, 1] rad.
    let dir = scratch("bent");
    let text = arm().replace(r#"lower="-1" upper="1""#, r#"lower="0.3" upper="1""#);
    let model = Arc::new(load(&dir, "bent", &text));
    assert_eq!(model.home_joint_positions().collect::<Vec<_>>(), vec![0.3]);
    // A reset starts there (± the reset noise of 0.1 rad), inside the range, not against the limit's push.
    let mut sim = cmsprl::task::RobotSim::new(model, Terrain::flat(), cmsprl::task::SimConfig::default());
    for seed in 0..5 {
        sim.reset(seed).unwrap();
        let q = sim.world().joint_position(0).unwrap();
        assert!((0.19..=0.41).contains(&q), "seed {seed}: shoulder at {q}");
    }
    // The built-in robots start at 0, as dm_control's do.
    for name in ["cheetah", "walker", "quadruped", "humanoid"] {
        assert!(RobotModel::load(name).unwrap().home_joint_positions().all(|q| q == 0.0), "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A rod on a ball joint (`spherical`) under a fixed base, its mass 0.3 m out along x, so gravity
/// swings it down about the joint's y axis; and a puck on a `planar` joint normal to z, pushed by its
/// motors (effort 5 N).
fn ball_and_puck() -> String {
    format!(
        r#"<robot name="joints">
  <link name="base"><inertial><mass value="5"/>{INERTIA}</inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="rod"><inertial><origin xyz="0.3 0 0"/><mass value="0.5"/>{INERTIA}</inertial></link>
  <joint name="ball" type="spherical"><origin xyz="0 0 1.5"/><parent link="base"/><child link="rod"/>
    <dynamics damping="0.05"/></joint>
  <link name="puck"><inertial><mass value="1"/>{INERTIA}</inertial></link>
  <joint name="slide" type="planar"><origin xyz="2 0 1"/><parent link="base"/><child link="puck"/>
    <axis xyz="0 0 1"/><limit effort="5" velocity="10"/></joint>
</robot>"#
    )
}

#[test]
fn spherical_and_planar_joints_move_as_their_hinges_and_sliders() {
    let dir = scratch("multi-dof");
    let model = load(&dir, "joints", &ball_and_puck());
    let names: Vec<&str> = model.joints.iter().map(|&j| model.description.joints[j].name.as_str()).collect();
    assert_eq!(names, ["ball_x", "ball_y", "ball_z", "slide_x", "slide_y", "slide_rot"]);
    // The ball is passive (no effort given); the planar joint's three parts get its effort.
    let actuated: Vec<&str> = model.actuators.iter().map(|a| a.name()).collect();
    assert_eq!(actuated, ["slide_x_motor", "slide_y_motor", "slide_rot_motor"]);
    // Pushing the puck along the plane's first slider (+x here), with gravity normal to the plane.
    let world = run(model, &[1.0, 0.0, 0.0], 50);
    let q = world.qpos();
    let (ball, puck) = (&q[..3], &q[3..]);
    // The rod swung down about y (positive pitch lowers +x), not about x or z.
    assert!(ball[1] > 0.5, "the rod swings down: {ball:?}");
    assert!(ball[0].abs() < 0.05 && ball[2].abs() < 0.05, "and only about y: {ball:?}");
    // 5 N on 1 kg for 1 s: about 2.5 m along x; nothing along y, no turning, no falling.
    assert!(puck[0] > 1.5 && puck[1].abs() < 1e-3 && puck[2].abs() < 1e-3, "{puck:?}");
    // A joint already named as one of the expansion's parts is refused by name.
    let clash = ball_and_puck().replace(r#"<joint name="slide" type="planar""#, r#"<joint name="ball_y" type="planar""#);
    std::fs::write(dir.join("clash.urdf"), clash).unwrap();
    let err = RobotModel::load(dir.join("clash.urdf").to_str().unwrap()).unwrap_err().to_string();
    assert!(err.contains("ball_y") && (err.contains("duplicate joint name") || err.contains("exists already")), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn joint_friction_holds_below_its_torque_and_brakes_above() {
    // The spinner's rod under full effort (2 N·m): a friction of 3 N·m holds it still; one of 1 N·m
    // lets it go, at the speed of the 1 N·m left (velocity limit off, so no other brake).
    let dir = scratch("friction");
    let speed = |friction: f64| {
        let text = spinner(0.0).replace(r#"velocity="0"/></joint>"#, &format!(r#"velocity="0"/><dynamics friction="{friction}"/></joint>"#));
        let model = load(&dir, &format!("friction-{friction}"), &text);
        assert_eq!(model.description.joints[model.joints[0]].friction, friction);
        run(model, &[1.0], 25).joint_velocity(0).unwrap()
    };
    let free = speed(0.0);
    let held = speed(3.0);
    let braked = speed(1.0);
    assert!(held.abs() < 1e-3, "friction above the torque holds it: {held} rad/s");
    // 0.5 s of 2 N·m vs 1 N·m net: half the speed.
    assert!((braked / free - 0.5).abs() < 0.05, "{braked} vs {free} rad/s");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_planar_root_is_the_urdfs_own_chain_of_two_slides_and_a_hinge() {
    // The Cheetah's URDF alone: rootx, rootz, rooty from its root link, then the torso.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/cheetah.urdf");
    let bare = RobotModel::from_urdf(&path, Some(cmsprl::robot::RootKind::Planar), &PackagePath::default()).unwrap();
    assert!(matches!(bare.root, Root::Planar { .. }), "{:?}", bare.root);
    assert_eq!(bare.data.torso, "torso");
    // Motors on the six leg joints, none on the root's three.
    assert_eq!(bare.action_dim(), 6);
    let z = run(bare, &[0.0; 6], 100).torso_pose().translation.z;
    // It lands on its legs; without the companion's joint springs they fold lower than the built-in's.
    let sprung = run(RobotModel::load("cheetah").unwrap(), &[0.0; 6], 100).torso_pose().translation.z;
    assert!(z > 0.1 && z < sprung, "bare torso at {z} m, built-in at {sprung} m");
    // A robot without such a chain is told what a planar root needs.
    let dir = scratch("planar");
    // The hinge about world +y, but through a turned frame (roll 90°, axis 0 0 −1): the torso's frame
    // is not the world's, which the planar root reads its axes from.
    let text = std::fs::read_to_string(&path).unwrap();
    let (origin, axis) = (
        r#"<joint name="rooty" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>"#,
        r#"<child link="torso"/>
    <axis xyz="0 1 0"/>"#,
    );
    assert!(text.contains(origin) && text.contains(axis));
    let turned = text
        .replace(origin, &origin.replace(r#"rpy="0 0 0""#, r#"rpy="1.5707963267948966 0 0""#))
        .replace(axis, &axis.replace("0 1 0", "0 0 -1"));
    let turned_file = dir.join("turned.urdf");
    std::fs::write(&turned_file, turned).unwrap();
    let planar = Some(cmsprl::robot::RootKind::Planar);
    let err = RobotModel::from_urdf(&turned_file, planar, &PackagePath::default()).unwrap_err().to_string();
    assert!(err.contains("torso's frame at the zero pose is turned") && err.contains("turned.urdf"), "{err}");
    let arm_file = dir.join("arm.urdf");
    std::fs::write(&arm_file, arm()).unwrap();
    let err = RobotModel::from_urdf(&arm_file, Some(cmsprl::robot::RootKind::Planar), &PackagePath::default()).unwrap_err();
    assert!(err.to_string().contains("three joints"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
