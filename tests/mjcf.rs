//! MJCF robots (docs/robots.md "MJCF"): dm_control's own XML files (`tests/data/mjcf/`, Apache-2.0,
//! dm_control at 985d0940) load into the same robots as the built-in conversions (joints, actuators,
//! masses, inertias, frames, step rates, contact) and replay MuJoCo's reference trajectories within
//! tests/fidelity.rs's bounds on every seed; Menagerie's idioms (position servos, visual meshes,
//! keyframes) load; a malformed file is an error naming the file, the element and the value.
//!
//! What dm_control's files say and the companion cannot, and so is not compared: the Quadruped's
//! leg coupling is a tendon equality, a soft constraint in MuJoCo; here it is the coupling spring
//! sized from its solref and solimp the way models/quadruped.toml was (the same spring: compared
//! below), not MuJoCo's constraint. The torso ellipsoid collides as a hull of points on it (the
//! built-in uses two capsules); contacts are off in the replay, so collision shapes do not enter it.

#[path = "common/replay.rs"]
mod replay;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cmsprl::physics::Terrain;
use cmsprl::robot::{Actuator, RobotError, RobotModel, Root};
use cmsprl::task::{RobotSim, SimConfig};

const ROBOTS: [&str; 4] = ["cheetah", "walker", "quadruped", "humanoid"];

fn mjcf(robot: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mjcf").join(format!("{robot}.xml"))
}

fn load(robot: &str) -> RobotModel {
    RobotModel::load(mjcf(robot).to_str().unwrap()).unwrap_or_else(|e| panic!("{robot}: {e}"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-mjcf-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

#[test]
fn dm_control_files_are_the_built_in_robots() {
    for robot in ROBOTS {
        let ours = load(robot);
        let theirs = RobotModel::load(robot).unwrap();
        assert_eq!(ours.action_dim(), theirs.action_dim(), "{robot}: actuators");
        assert_eq!(ours.obs_dim(), theirs.obs_dim(), "{robot}: observation");
        assert_eq!(ours.joints.len(), theirs.joints.len(), "{robot}: moving joints");
        assert_eq!(
            std::mem::discriminant(&ours.root),
            std::mem::discriminant(&theirs.root),
            "{robot}: root {:?} vs {:?}",
            ours.root,
            theirs.root
        );
        let (p, q) = (&ours.data.physics, &theirs.data.physics);
        assert_eq!(
            (p.dt, p.control_interval, p.solver_iterations),
            (q.dt, q.control_interval, q.solver_iterations),
            "{robot}"
        );

        // Bodies with mass: the same names in the same order, masses within 1e-3, COMs and
        // inertias in the same link frames.
        let (od, td) = (&ours.description, &theirs.description);
        let names =
            |m: &RobotModel| -> Vec<String> { m.bodies.iter().map(|&l| m.description.links[l].name.clone()).collect() };
        assert_eq!(names(&ours), names(&theirs), "{robot}: bodies with mass");
        assert!(
            close(od.total_mass(), td.total_mass(), 1e-3, 0.0),
            "{robot}: total mass {} vs {}",
            od.total_mass(),
            td.total_mass()
        );
        for (&a, &b) in ours.bodies.iter().zip(&theirs.bodies) {
            let (x, y) = (od.links[a].inertial.as_ref().unwrap(), td.links[b].inertial.as_ref().unwrap());
            let link = &od.links[a].name;
            assert!(close(x.mass, y.mass, 1e-3, 0.0), "{robot} {link}: mass {} vs {}", x.mass, y.mass);
            assert!((x.com - y.com).norm() < 1e-5, "{robot} {link}: COM {} vs {}", x.com, y.com);
            let scale = y.inertia.norm();
            assert!(
                (x.inertia - y.inertia).norm() < 1e-3 * scale,
                "{robot} {link}: inertia {} vs {}",
                x.inertia,
                y.inertia
            );
        }
        // Every body where the built-in puts it relative to the torso at the zero pose (joint
        // anchors, several joints in one body, body rotations composed).
        let (oz, tz) = (od.zero_pose(), td.zero_pose());
        let (ot, tt) = (oz[ours.torso].inverse(), tz[theirs.torso].inverse());
        for (l, link) in td.links.iter().enumerate() {
            if let Some(k) = od.link_index(&link.name) {
                let (a, b) = (ot * oz[k], tt * tz[l]);
                assert!(
                    (a.translation.vector - b.translation.vector).norm() < 1e-5,
                    "{robot} {}: at {a} vs {b}",
                    link.name
                );
                assert!(a.rotation.angle_to(&b.rotation) < 1e-5, "{robot} {}: turned {a} vs {b}", link.name);
            }
        }

        // Joints: ranges, damping, springs, armature, axes, by name.
        for &j in &theirs.joints {
            let name = theirs.joint_name(j);
            let k = od.joint_index(name).unwrap_or_else(|| panic!("{robot}: no joint {name}"));
            assert!(ours.joints.contains(&k), "{robot}: {name} does not move");
            let (x, y) = (&od.joints[k], &td.joints[j]);
            match (x.limits, y.limits) {
                (Some(a), Some(b)) => {
                    assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6, "{robot} {name}: {a:?} vs {b:?}")
                }
                (a, b) => assert_eq!(a, b, "{robot} {name}: range"),
            }
            assert!(close(x.damping, y.damping, 1e-9, 1e-12), "{robot} {name}: damping {} vs {}", x.damping, y.damping);
            assert!(close(ours.stiffness[k], theirs.stiffness[j], 1e-9, 1e-12), "{robot} {name}: stiffness");
            assert!(close(ours.armature[k], theirs.armature[j], 1e-9, 1e-12), "{robot} {name}: armature");
            let (ax, ay) = (oz[x.child].rotation * x.axis.into_inner(), tz[y.child].rotation * y.axis.into_inner());
            let (ax, ay) = (oz[ours.torso].rotation.inverse() * ax, tz[theirs.torso].rotation.inverse() * ay);
            assert!((ax - ay).norm() < 1e-6, "{robot} {name}: axis {ax} vs {ay}");
        }

        // Actuators in the same order with the same gears (motors) or gains, ranges, filters and
        // transmissions (servos).
        for (a, b) in ours.actuators.iter().zip(&theirs.actuators) {
            assert_eq!(a.name(), b.name(), "{robot}: action order");
            match (a, b) {
                (Actuator::Motor { joint: ja, gear: ga, .. }, Actuator::Motor { joint: jb, gear: gb, .. }) => {
                    assert_eq!(ours.joint_name(*ja), theirs.joint_name(*jb), "{robot} {}", a.name());
                    assert_eq!(ga, gb, "{robot} {}: gear", a.name());
                }
                (
                    Actuator::Servo { joints: ca, gain: ka, filter_time_constant: fa, ctrl_range: ra, .. },
                    Actuator::Servo { joints: cb, gain: kb, filter_time_constant: fb, ctrl_range: rb, .. },
                ) => {
                    let named = |m: &RobotModel, c: &[(usize, f64)]| -> Vec<(String, f64)> {
                        let mut v: Vec<(String, f64)> =
                            c.iter().map(|&(j, x)| (m.joint_name(j).to_string(), x)).collect();
                        v.sort_by(|p, q| p.0.cmp(&q.0));
                        v
                    };
                    assert_eq!(named(&ours, ca), named(&theirs, cb), "{robot} {}: transmission", a.name());
                    assert_eq!((ka, fa, ra), (kb, fb, rb), "{robot} {}", a.name());
                }
                _ => panic!("{robot} {}: {a:?} vs {b:?}", a.name()),
            }
        }

        // Contact: the floor friction MuJoCo's mixing gives, the toes' own, self-collision.
        let (oc, tc) = (&ours.data.contact, &theirs.data.contact);
        assert_eq!(
            (oc.friction, &oc.friction_overrides, oc.self_collision),
            (tc.friction, &tc.friction_overrides, tc.self_collision),
            "{robot}: contact"
        );

        // The Quadruped's coupling: dm_control's tendon (coefficients 0.333) with its solref and
        // solimp is the built-in spring on pitch + knee + ankle (stiffness 3855, damping 20.1):
        // the force c_i k (c · q) on each joint is the same within the built-in's rounding.
        assert_eq!(ours.couplings.len(), theirs.couplings.len(), "{robot}: couplings");
        for (a, b) in ours.couplings.iter().zip(&theirs.couplings) {
            let c2 = |c: &[(usize, f64)]| c[0].1 * c[0].1;
            let (ka, kb) = (a.stiffness * c2(&a.joints), b.stiffness * c2(&b.joints));
            let (da, db) = (a.damping * c2(&a.joints), b.damping * c2(&b.joints));
            println!(
                "{robot}: coupling stiffness {ka:.1} vs {kb:.1}, damping {da:.2} vs {db:.2} (per unit of the joints' sum)"
            );
            assert!(close(ka, kb, 0.01, 0.0) && close(da, db, 0.01, 0.0), "{robot}: coupling {a:?} vs {b:?}");
        }
    }
}

/// The replay of tests/fidelity.rs on the MJCF-loaded robot, within the same bounds on every seed.
fn matches_mujoco(robot: &str) {
    replay::check(robot, &format!("{robot} (MJCF)"), || load(robot));
}

#[test]
fn cheetah_xml_matches_mujoco() {
    matches_mujoco("cheetah");
}

#[test]
fn walker_xml_matches_mujoco() {
    matches_mujoco("walker");
}

#[test]
fn quadruped_xml_matches_mujoco() {
    matches_mujoco("quadruped");
}

#[test]
fn humanoid_xml_matches_mujoco() {
    matches_mujoco("humanoid");
}

/// Menagerie's idioms on an arm: classes, `<position kp kv forcerange>` servos, visual meshes
/// whose files are not there (never read), a geom-weighed body, a `home` keyframe.
const ARM: &str = r#"<mujoco model="arm">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>
  <default>
    <joint axis="0 1 0" damping="2" armature="0.1"/>
    <position kp="100" kv="5" forcerange="-50 50" ctrlrange="-1.5 1.5"/>
    <default class="visual"><geom type="mesh" contype="0" conaffinity="0" density="0"/></default>
  </default>
  <asset><mesh file="missing.stl"/></asset>
  <worldbody>
    <light pos="0 0 2"/>
    <body name="base" pos="0 0 0.1">
      <inertial mass="2" pos="0 0 0" diaginertia="0.01 0.01 0.01"/>
      <geom type="cylinder" size="0.05 0.05"/>
      <geom class="visual" mesh="missing"/>
      <body name="upper" pos="0 0 0.1">
        <inertial mass="0.5" pos="0 0 0.15" diaginertia="0.004 0.004 0.0005"/>
        <joint name="shoulder" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
        <body name="fore" pos="0 0 0.3">
          <joint name="elbow" range="-2 2"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.25" size="0.025"/>
          <site name="tip" pos="0 0 0.25"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="shoulder" joint="shoulder"/>
    <position name="elbow" joint="elbow" kp="50"/>
  </actuator>
  <keyframe><key name="home" qpos="0.5 -1"/></keyframe>
</mujoco>
"#;

#[test]
fn menagerie_idioms_load_and_hold() {
    let dir = scratch("arm");
    let path = dir.join("arm.xml");
    std::fs::write(&path, ARM).unwrap();
    let model = RobotModel::load(path.to_str().unwrap()).unwrap();
    assert!(matches!(model.root, Root::Fixed { .. }), "{:?}", model.root);
    let d = &model.description;
    let warnings = d.warnings.join("\n");
    assert!(warnings.contains("1 visual geoms (contype = conaffinity = 0) do not collide"), "{warnings}");
    // The forearm weighs as its capsule at MuJoCo's density, 1000 kg/m³.
    let fore = d.links[d.link_index("fore").unwrap()].inertial.as_ref().unwrap();
    let (r, l) = (0.025f64, 0.25);
    let expected = 1000.0 * std::f64::consts::PI * (r * r * l + 4.0 / 3.0 * r.powi(3));
    assert!(close(fore.mass, expected, 1e-12, 0.0) && (fore.com.z - 0.125).abs() < 1e-12, "{fore:?}");
    // Position servos: gain kp, the action onto the control range, no filter but one physics
    // step, kv as joint damping.
    let dt = model.data.physics.dt;
    assert_eq!(dt, 0.002);
    assert_eq!(model.frame_skip(), 10);
    match &model.actuators[1] {
        Actuator::Servo { gain, filter_time_constant, ctrl_range, joints, force_range, .. } => {
            assert_eq!((*gain, *filter_time_constant, *ctrl_range), (50.0, dt, [-1.5, 1.5]));
            assert_eq!(*force_range, Some([-50.0, 50.0]), "its forcerange clamps its force");
            assert_eq!(model.joint_name(joints[0].0), "elbow");
        }
        other => panic!("{other:?}"),
    }
    let elbow = d.joint_index("elbow").unwrap();
    assert_eq!(d.joints[elbow].damping, 7.0);
    assert_eq!(model.home[elbow], -1.0);
    // Its companion written out beside it loads back to the same robot (the companion's `urdf`
    // naming the .xml).
    let companion = dir.join("arm.toml");
    std::fs::write(&companion, model.data.to_toml()).unwrap();
    let back = RobotModel::load(companion.to_str().unwrap()).unwrap();
    assert_eq!((&back.actuators, &back.home, &back.joints), (&model.actuators, &model.home, &model.joints));
    assert_eq!(back.description.joints, model.description.joints);
    // A reset starts at the keyframe's pose; a zero action holds the middle of the control range.
    let quiet = SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() };
    let mut sim = RobotSim::new(Arc::new(model), Terrain::flat(), quiet);
    assert_eq!(sim.reset(0).unwrap(), None, "the reset does not blow up");
    let elbow = sim.world().joint_position_by_name("elbow").unwrap();
    assert!((elbow + 1.0).abs() < 0.15, "starts at {elbow} (the reset's control step pulls it toward 0)");
    for t in 0..300 {
        assert!(!sim.control_step(&[0.0, 0.0]).unwrap().blowup, "no blow-up at control step {t}");
    }
    for joint in ["shoulder", "elbow"] {
        let q = sim.world().joint_position_by_name(joint).unwrap();
        assert!(q.abs() < 0.05, "{joint} at {q}");
    }
}

/// MuJoCo idioms mjcf-rs 0.36 reads wrongly or not at all (`tests/data/mjcf/class_defaults.xml`,
/// MuJoCo 4.2's numbers): a class's geom `pos` beside the geom's own `quat` (mjcf-rs kept the
/// geom's pose whole, so Berkeley Humanoid's feet sat on their ankles), `inheritrange` (it refused
/// Berkeley Humanoid: a servo without a control range), `dampratio` (Unitree G1's servos had no
/// damping) and joints' `actuatorfrcrange` (neither robot's torque limits were applied).
#[test]
fn class_defaults_mujoco_reads() {
    let model = RobotModel::load(mjcf("class_defaults").to_str().unwrap()).unwrap();
    let d = &model.description;
    // The sole: the class's pos, the geom's quat; the heel: its own pos, no turn.
    let foot = &d.links[d.link_index("foot").unwrap()];
    let (sole, heel) = (&foot.collisions[0], &foot.collisions[1]);
    assert_eq!((sole.name.as_str(), heel.name.as_str()), ("sole", "heel"));
    assert!((sole.origin.translation.vector - nalgebra::Vector3::new(0.03, 0.0, -0.05)).norm() < 1e-12, "{sole:?}");
    let quarter = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), std::f64::consts::FRAC_PI_4);
    assert!(sole.origin.rotation.angle_to(&quarter) < 1e-6, "{:?}", sole.origin.rotation);
    assert!((heel.origin.translation.vector - nalgebra::Vector3::new(-0.05, 0.0, -0.02)).norm() < 1e-12, "{heel:?}");
    assert!(heel.origin.rotation.angle() < 1e-12);
    // The knee servo: its control range the joint's [−1, 0.5] scaled by 0.8 about −0.25, its force
    // the joint's ±7.
    match &model.actuators[0] {
        Actuator::Servo { gain, ctrl_range, force_range, .. } => {
            assert_eq!(*gain, 50.0);
            assert!((ctrl_range[0] + 0.85).abs() < 1e-12 && (ctrl_range[1] - 0.35).abs() < 1e-12, "{ctrl_range:?}");
            assert_eq!(*force_range, Some([-7.0, 7.0]));
        }
        other => panic!("{other:?}"),
    }
    // The ankle motor: gear 10 at a control of ±1, capped by the joint's ±7 (scaled, with a warning).
    assert!(matches!(model.actuators[1], Actuator::Motor { gear: 7.0, .. }), "{:?}", model.actuators[1]);
    let warnings = d.warnings.join("\n");
    assert!(warnings.contains("joint[name=ankle].actuatorfrcrange"), "{warnings}");
    // The shoulder servo: kv = 2 √(kp m) at dampratio 1, m the shoulder's effective inertia with the
    // free root and every other joint free (MuJoCo: 0.91185252), as the joint's damping; ±3 N·m.
    match &model.actuators[2] {
        Actuator::Servo { force_range, .. } => assert_eq!(*force_range, Some([-3.0, 3.0])),
        other => panic!("{other:?}"),
    }
    let shoulder = d.joint_index("shoulder").unwrap();
    assert!(close(d.joints[shoulder].damping, 0.911_852_522_773_671_6, 1e-9, 0.0), "{}", d.joints[shoulder].damping);
}

/// A file with one thing changed; the error names the file, the element and the value.
fn refused(name: &str, xml: &str, element: &str, value: &str) {
    let dir = scratch(name);
    let path = dir.join(format!("{name}.xml"));
    std::fs::write(&path, xml).unwrap();
    let e = RobotModel::load(path.to_str().unwrap()).expect_err(name);
    let shown = e.to_string();
    assert!(matches!(e, RobotError::Field { .. }), "{name}: {shown}");
    for part in [path.to_str().unwrap(), element, value] {
        assert!(shown.contains(part), "{name}: {part:?} not in {shown}");
    }
}

#[test]
fn malformed_files_name_the_file_element_and_value() {
    let walker = std::fs::read_to_string(mjcf("walker")).unwrap();
    // Written elsewhere, so its includes name dm_control's common files where they are.
    let walker = walker.replace("./common/", &format!("{}/tests/data/mjcf/common/", env!("CARGO_MANIFEST_DIR")));
    let edit = |from: &str, to: &str| {
        assert!(walker.contains(from), "{from}");
        walker.replacen(from, to, 1)
    };
    refused(
        "damping",
        &edit(r#"name="right_knee" pos="0 0 0.25""#, r#"name="right_knee" damping="abc" pos="0 0 0.25""#),
        "joint[name=right_knee].damping",
        "abc",
    );
    refused(
        "class",
        &edit(r#"<joint name="right_hip" range"#, r#"<joint name="right_hip" class="nope" range"#),
        "joint[name=right_hip].class",
        "nope",
    );
    refused(
        "joint_type",
        &edit(r#"name="rootz" axis="0 0 1" type="slide""#, r#"name="rootz" axis="0 0 1" type="twist""#),
        "joint[name=rootz].type",
        "twist",
    );
    refused(
        "pos",
        &edit(r#"name="right_leg" pos="0 0 -0.7""#, r#"name="right_leg" pos="0 -0.7""#),
        "body[name=right_leg].pos",
        "0 -0.7",
    );
    refused(
        "size",
        &edit(r#"name="right_leg" size="0.04 0.25""#, r#"name="right_leg" size="-0.04 0.25""#),
        "geom[name=right_leg].size",
        "-0.04",
    );
    refused(
        "plane",
        &edit(r#"name="left_foot" zaxis="1 0 0""#, r#"name="left_foot" type="plane" zaxis="1 0 0""#),
        "geom[name=left_foot].type",
        "plane",
    );
    refused(
        "actuator",
        &edit(
            r#"<motor name="left_ankle" joint="left_ankle" gear="20"/>"#,
            r#"<velocity name="left_ankle" joint="left_ankle" kv="2"/>"#,
        ),
        "actuator.velocity[name=left_ankle]",
        "velocity",
    );
    refused(
        "joint_name",
        &edit(r#"<motor name="left_ankle" joint="left_ankle""#, r#"<motor name="left_ankle" joint="left_heel""#),
        "actuator.motor[name=left_ankle].joint",
        "left_heel",
    );
    refused(
        "weld",
        &edit("</worldbody>", r#"</worldbody><equality><weld body1="left_foot" body2="right_foot"/></equality>"#),
        "equality.weld[0]",
        "left_foot",
    );
    let deep = format!("<mujoco><worldbody>{}{}</worldbody></mujoco>", "<body>".repeat(300), "</body>".repeat(300));
    refused("deep", &deep, "body", "<body>");
    // An include that is not there: the file it names.
    let dir = scratch("include");
    let path = dir.join("robot.xml");
    std::fs::write(&path, r#"<mujoco><include file="nowhere.xml"/></mujoco>"#).unwrap();
    let e = RobotModel::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(e.contains("nowhere.xml"), "{e}");
}

#[test]
fn the_command_line_takes_an_xml_robot() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let walker = mjcf("walker");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cmsprl"))
        .args(["rollout", "--robot", walker.to_str().unwrap(), "--policy", "random", "--steps", "50", "--seed", "0"])
        .current_dir(root)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stderr.contains("warning: worldbody's geoms floor"), "{stderr}");
}
