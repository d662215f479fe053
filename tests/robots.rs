//! The four robots against dm_control's numbers (`tests/data/robots-urdf-tables.txt`, a copy of the
//! spec's tables), and the URDF loader's behaviour on good and malformed files.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::robot::{Actuator, RobotError, RobotModel, load_urdf};

const ROBOTS: [&str; 4] = ["cheetah", "walker", "quadruped", "humanoid"];

fn data(path: &str) -> String {
    format!("{}/tests/data/{path}", env!("CARGO_MANIFEST_DIR"))
}

struct TableJoint {
    lim: Option<(f64, f64)>,
    d: f64,
    k: f64,
    arm: f64,
    gear: Option<f64>,
}

/// Joints and link masses of one robot, parsed from the tables.
fn tables(robot: &str) -> (HashMap<String, TableJoint>, HashMap<String, f64>) {
    let text = std::fs::read_to_string(data("robots-urdf-tables.txt")).unwrap();
    let section = text.split("URDF-FRAME TABLES: ").find(|s| s.starts_with(robot)).unwrap();
    let num = |s: &str, key: &str| -> Option<f64> {
        s.split_whitespace().find_map(|w| w.strip_prefix(key)).map(|v| v.parse().unwrap())
    };
    let mut joints = HashMap::new();
    let mut masses = HashMap::new();
    for line in section.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.len() > 2 && ["revolute", "continuous", "prismatic"].contains(&words[0]) {
            let lim = line.find("lim=(").map(|i| {
                let inner = &line[i + 5..line[i..].find(')').unwrap() + i];
                let v: Vec<f64> = inner.split_whitespace().map(|x| x.parse().unwrap()).collect();
                (v[0], v[1])
            });
            joints.insert(
                words[1].to_string(),
                TableJoint {
                    lim,
                    d: num(line, "d=").unwrap(),
                    k: num(line, "k=").unwrap(),
                    arm: num(line, "arm=").unwrap(),
                    gear: num(line, "gear="),
                },
            );
        }
        if let Some(m) = num(line, "mass=") {
            masses.insert(words[0].to_string(), m);
        }
    }
    (joints, masses)
}

#[test]
fn robots_have_the_papers_dims() {
    let expected = [("cheetah", 6, 59, 9), ("walker", 6, 59, 9), ("quadruped", 12, 145, 22), ("humanoid", 21, 149, 27)];
    for (robot, actions, obs, dofs) in expected {
        let m = RobotModel::load(robot).unwrap();
        assert_eq!(m.action_dim(), actions, "{robot} action dim");
        assert_eq!(m.obs_dim(), obs, "{robot} observation dim");
        assert_eq!(m.root_qvel_dim() + m.joints.len(), dofs, "{robot} degrees of freedom");
    }
}

#[test]
fn joints_ranges_damping_springs_armature_and_gears_equal_the_tables() {
    for robot in ROBOTS {
        let m = RobotModel::load(robot).unwrap();
        let (table, _) = tables(robot);
        let root = m.root.urdf_joints();
        let ours: Vec<&str> = m.joints.iter().map(|&j| m.joint_name(j)).collect();
        let theirs: Vec<&str> = table.keys().map(|s| s.as_str()).filter(|n| !n.starts_with("root")).collect();
        assert_eq!(ours.len(), theirs.len(), "{robot}: moving joints {ours:?} vs {theirs:?}");
        for (name, t) in &table {
            let j = m.description.joint_index(name).unwrap_or_else(|| panic!("{robot}: joint {name} missing"));
            if root.contains(&j) {
                continue;
            }
            let joint = &m.description.joints[j];
            let (lo, hi) = t.lim.unwrap();
            let [our_lo, our_hi] = joint.limits.unwrap();
            // The tables print 5 significant digits.
            assert!((our_lo - lo).abs() < 1e-4 && (our_hi - hi).abs() < 1e-4, "{robot} {name} range");
            assert_eq!(joint.damping, t.d, "{robot} {name} damping");
            assert_eq!(m.stiffness[j], t.k, "{robot} {name} stiffness");
            assert_eq!(m.armature[j], t.arm, "{robot} {name} armature");
            if let Some(gear) = t.gear {
                let motor = m.actuators.iter().find_map(|a| match a {
                    Actuator::Motor { joint, gear, .. } if *joint == j => Some(*gear),
                    _ => None,
                });
                if let Some(g) = motor {
                    assert_eq!(g, gear, "{robot} {name} gear");
                }
            }
        }
    }
}

#[test]
fn masses_equal_dm_control_within_half_a_percent() {
    let totals = [("cheetah", 14.0), ("walker", 28.5403), ("quadruped", 107.118), ("humanoid", 40.844)];
    for (robot, total) in totals {
        let m = RobotModel::load(robot).unwrap();
        let (_, masses) = tables(robot);
        for (link, mass) in &masses {
            let l = m.description.link_index(link).unwrap_or_else(|| panic!("{robot}: link {link} missing"));
            let ours = m.description.links[l].inertial.as_ref().unwrap().mass;
            assert!((ours - mass).abs() <= 0.005 * mass, "{robot} {link}: {ours} vs {mass}");
        }
        let ours = m.description.total_mass();
        assert!((ours - total).abs() <= 0.005 * total, "{robot} total mass {ours} vs {total}");
    }
}

#[test]
fn zero_pose_body_origins_equal_the_tables() {
    for robot in ROBOTS {
        let model = Arc::new(RobotModel::load(robot).unwrap());
        let world = World::new(model.clone(), Terrain::none(), WorldOptions::default());
        let text = std::fs::read_to_string(data(&format!("{robot}_zero_pose_links.csv"))).unwrap();
        for line in text.lines().skip(1) {
            let v: Vec<&str> = line.split(',').collect();
            let expected: Vec<f64> = v[1..4].iter().map(|x| x.parse().unwrap()).collect();
            let l = model.description.link_index(v[0]).unwrap();
            // The description's forward kinematics (f64) must be exact ...
            let fk = model.root.origin()
                * model.description.zero_pose()[model.torso].inverse()
                * model.description.zero_pose()[l];
            for k in 0..3 {
                assert!((fk.translation.vector[k] - expected[k]).abs() < 1e-6, "{robot} {} FK", v[0]);
            }
            // ... and the rapier multibody (f32) must agree with it.
            let p = world.link_pose(l).unwrap();
            for k in 0..3 {
                assert!((p.translation.vector[k] - expected[k]).abs() < 1e-5, "{robot} {} multibody pose", v[0]);
            }
        }
    }
}

#[test]
fn actuators_follow_dm_controls_action_order() {
    let m = RobotModel::load("humanoid").unwrap();
    let names: Vec<&str> = m.actuators.iter().map(|a| a.name()).collect();
    assert_eq!(&names[..3], ["abdomen_y", "abdomen_z", "abdomen_x"]);
    assert_eq!(names[7], "right_ankle_x");
    let q = RobotModel::load("quadruped").unwrap();
    let names: Vec<&str> = q.actuators.iter().map(|a| a.name()).collect();
    assert_eq!(&names[..3], ["yaw_front_left", "lift_front_left", "extend_front_left"]);
}

#[test]
fn a_third_party_style_urdf_loads() {
    let d = load_urdf(Path::new(&data("malformed/ok_robot.urdf"))).unwrap();
    assert_eq!(d.links.len(), 2);
    assert_eq!(d.dofs(), 1);
    let m = RobotModel::from_toml_file(Path::new(&data("malformed/ok_robot.toml"))).unwrap();
    assert_eq!(m.action_dim(), m.data.actuators.len());
}

fn field_error(e: RobotError) -> (String, String, String) {
    match e {
        RobotError::Field { path, element, value, .. } => (path.display().to_string(), element, value),
        other => panic!("expected a field error, got {other}"),
    }
}

#[test]
fn malformed_urdfs_give_their_specific_errors() {
    // (file, words the element must contain, the value)
    let cases: [(&str, &str, &str); 15] = [
        ("missing_link", "joint[name=wrist].child", "hand"),
        ("duplicate_link", "link[name=arm]", "arm"),
        ("two_parents", "joint[name=", "tip"),
        ("cycle", "link[name=loop_", "loop_"),
        ("unknown_joint_type", "joint[name=hinge].type", "hinge"),
        ("zero_axis", "joint[name=hinge].axis.xyz", "0 0 0"),
        ("negative_mass", "link[name=arm].inertial.mass", "-1"),
        // Mass 0 is a massless link whatever its inertia; a joint moving only it is refused.
        ("zero_mass_with_inertia", "joint[name=hinge].child", "arm"),
        ("inertia_not_pd", "link[name=arm].inertial.inertia", "ixy=0.03"),
        ("nan_value", "joint[name=hinge].origin.xyz", "NaN"),
        ("inf_value", "link[name=arm].collision[0].origin.xyz", "inf"),
        ("limit_lower_above_upper", "joint[name=hinge].limit", "lower=1.5 upper=-1.5"),
        ("capsule_negative_radius", "link[name=arm].collision[0].capsule.radius", "-0.05"),
        ("massless_arm", "joint[name=hinge].child", "arm"),
        ("massless_robot", "robot", "ok_robot"),
    ];
    for (file, element, value) in cases {
        let path = data(&format!("malformed/{file}.urdf"));
        let err = load_urdf(Path::new(&path)).expect_err(file);
        let message = err.to_string();
        assert!(message.contains(&format!("{file}.urdf")), "{file}: message does not name the file: {message}");
        let (_, el, val) = field_error(err);
        assert!(el.contains(element), "{file}: element {el:?} does not contain {element:?}");
        assert!(val.contains(value), "{file}: value {val:?} does not contain {value:?}");
    }
    let err = load_urdf(Path::new(&data("malformed/no_root.urdf"))).unwrap_err();
    assert!(err.to_string().contains("no root link"), "{err}");
    let err = load_urdf(Path::new(&data("malformed/bad_xml.urdf"))).unwrap_err();
    assert!(matches!(err, RobotError::Xml { .. }) && err.to_string().contains("bad_xml.urdf"), "{err}");
}

#[test]
fn malformed_companion_files_give_their_specific_errors() {
    let toml_error = |file: &str| {
        let err = RobotModel::from_toml_file(Path::new(&data(&format!("malformed/{file}.toml")))).unwrap_err();
        assert!(err.to_string().contains(&format!("{file}.toml")), "{file}: {err}");
        err
    };
    let err = toml_error("toml_unknown_key");
    assert!(matches!(err, RobotError::Toml { .. }) && err.to_string().contains("restitution"), "{err}");
    let err = toml_error("toml_wrong_type");
    assert!(matches!(err, RobotError::Toml { .. }) && err.to_string().contains("boolean"), "{err}");
    for (file, element, value) in [
        ("toml_negative_dt", "physics.dt", "-0.01"),
        ("toml_interval_not_multiple", "physics.control_interval", "0.025"),
        ("toml_bad_ctrl_range", "actuator[1].ctrl_range", "[1.0, -1.0]"),
        ("toml_unknown_joint", "actuator[0].joint", "elbow"),
        ("toml_missing_torso", "torso", "pelvis"),
    ] {
        let (_, el, val) = field_error(toml_error(file));
        assert_eq!((el.as_str(), val.as_str()), (element, value), "{file}");
    }
}

#[test]
fn no_input_makes_the_loader_panic() {
    // Every fixture truncated at every 7th byte: errors, never panics.
    let dir = std::fs::read_dir(data("malformed")).unwrap();
    for entry in dir {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "urdf") {
            let text = std::fs::read_to_string(&path).unwrap();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            for cut in (0..text.len()).step_by(7) {
                if text.is_char_boundary(cut) {
                    // A cut that still parses is fine; a refusal names the file.
                    if let Err(e) = cmsprl::robot::parse_urdf(&text[..cut], &path) {
                        assert!(e.to_string().contains(&name), "{name} cut at {cut}: {e}");
                    }
                }
            }
        }
    }
}

#[test]
fn physics_steps_a_machine_cannot_run_are_refused_up_front() {
    let dir = std::env::temp_dir().join(format!("cmsprl-robot-steps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy("models/cheetah.urdf", dir.join("cheetah.urdf")).unwrap();
    let companion = std::fs::read_to_string("models/cheetah.toml").unwrap();
    // (replacement, key the error names): a step of 10⁻⁹ s, and a control step of 10⁵ physics steps.
    for (with, key) in [
        ("dt = 1e-9\ncontrol_interval = 0.05", "physics.dt"),
        ("dt = 0.01\ncontrol_interval = 1000.0", "physics.control_interval"),
    ] {
        let path = dir.join("cheetah.toml");
        std::fs::write(&path, companion.replace("dt = 0.01\ncontrol_interval = 0.05", with)).unwrap();
        let (file, element, _) = field_error(RobotModel::from_toml_file(&path).unwrap_err());
        assert!(file.ends_with("cheetah.toml") && element == key, "{file}: {element}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_massive_link_with_a_zero_inertia_gets_a_floor_and_a_warning() {
    let text = std::fs::read_to_string(data("malformed/ok_robot.urdf")).unwrap().replace(
        r#"<inertia ixx="0.0208" ixy="0" ixz="0" iyy="0.0208" iyz="0" izz="0.0012"/>"#,
        r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
    );
    let d = cmsprl::robot::parse_urdf(&text, Path::new("tiny.urdf")).unwrap();
    let arm = &d.links[d.link_index("arm").unwrap()];
    let inertia = arm.inertial.as_ref().unwrap().inertia;
    // A solid sphere of 1 kg and 1 cm: 2/5 · 1 · 0.01² on the diagonal.
    assert!((inertia - nalgebra::Matrix3::from_diagonal_element(4e-5)).norm() < 1e-12, "{inertia}");
    assert_eq!(d.warnings.len(), 1);
    assert!(d.warnings[0].contains("link[name=arm].inertial.inertia"), "{:?}", d.warnings);
    assert!(load_urdf(Path::new(&data("malformed/ok_robot.urdf"))).unwrap().warnings.is_empty());
}

#[test]
fn a_mimic_naming_no_joint_or_itself_is_refused_naming_it() {
    let ok = std::fs::read_to_string(data("malformed/ok_robot.urdf")).unwrap();
    for (mimic, why) in [
        (r#"<mimic joint="nope"/>"#, "does not exist"),
        (r#"<mimic joint="hinge"/>"#, "two one-degree-of-freedom joints"),
        (r#"<mimic joint="hinge" multiplier="1e9"/>"#, "within ±1000"),
    ] {
        let text = ok.replace(r#"<dynamics damping="0.1"/>"#, &format!(r#"<dynamics damping="0.1"/>{mimic}"#));
        let err = cmsprl::robot::parse_urdf(&text, Path::new("mimic.urdf")).unwrap_err().to_string();
        assert!(err.contains("mimic.urdf") && err.contains("joint[name=hinge].mimic") && err.contains(why), "{err}");
    }
}

#[test]
fn an_exporters_placeholder_inertia_is_raised_and_an_indefinite_one_refused() {
    let ok = std::fs::read_to_string(data("malformed/ok_robot.urdf")).unwrap();
    let arm = r#"<inertia ixx="0.0208" ixy="0" ixz="0" iyy="0.0208" iyz="0" izz="0.0012"/>"#;
    // All six entries equal (rank one: semi-definite): raised, with a warning.
    let placeholder =
        ok.replace(arm, r#"<inertia ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" izz="1e-6"/>"#);
    let d = cmsprl::robot::parse_urdf(&placeholder, Path::new("p.urdf")).unwrap();
    let inertia = d.links[d.link_index("arm").unwrap()].inertial.as_ref().unwrap().inertia;
    let eigen = inertia.symmetric_eigen().eigenvalues;
    assert!(eigen.iter().all(|&l| l >= 4e-5 * (1.0 - 1e-9)), "every principal moment at the floor: {eigen}");
    assert!(d.warnings.iter().any(|w| w.contains("link[name=arm]") && w.contains("singular")), "{:?}", d.warnings);
    // A negative principal moment is a mistake, not a placeholder.
    let indefinite = ok.replace(arm, r#"<inertia ixx="0.01" ixy="0.05" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#);
    let err = cmsprl::robot::parse_urdf(&indefinite, Path::new("i.urdf")).unwrap_err().to_string();
    assert!(err.contains("link[name=arm].inertial.inertia") && err.contains("negative"), "{err}");
}

#[test]
fn visuals_are_not_read_so_their_oddities_do_not_matter() {
    // A texture without a file (urdf-rs refuses it) in a visual and in a robot-level material.
    let ok = std::fs::read_to_string(data("malformed/ok_robot.urdf")).unwrap();
    let odd = ok
        .replace(
            r#"<collision name="arm_capsule">"#,
            r#"<visual><geometry><mesh filename="package://nowhere/arm.dae"/></geometry><material name="m"><texture/></material></visual>
    <collision name="arm_capsule">"#,
        )
        .replace("<link name=\"base\">", "<material name=\"grey\"><texture/></material>\n  <link name=\"base\">");
    let d = cmsprl::robot::parse_urdf(&odd, Path::new("odd.urdf")).unwrap();
    assert_eq!(d, cmsprl::robot::parse_urdf(&ok, Path::new("odd.urdf")).unwrap());
}

#[test]
fn an_axis_whose_length_overflows_keeps_its_direction() {
    // |(1e308, 1e308, 0)| overflows to ∞: normalised naively it became a zero axis, past the
    // non-zero check. Scaled first, it is the diagonal it names; a vanishing axis is still refused.
    let ok = std::fs::read_to_string(data("malformed/ok_robot.urdf")).unwrap();
    let huge = ok.replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="1e308 1e308 0"/>"#);
    let d = cmsprl::robot::parse_urdf(&huge, Path::new("huge.urdf")).unwrap();
    let axis = d.joints[d.joint_index("hinge").unwrap()].axis;
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!((axis.x - h).abs() < 1e-12 && (axis.y - h).abs() < 1e-12 && axis.z == 0.0, "{axis:?}");
    let tiny = ok.replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="1e-12 0 0"/>"#);
    let err = cmsprl::robot::parse_urdf(&tiny, Path::new("tiny.urdf")).unwrap_err().to_string();
    assert!(err.contains("joint[name=hinge].axis.xyz") && err.contains("non-zero"), "{err}");
}

#[test]
fn a_reset_that_blows_up_ends_the_first_step_naming_the_robot_and_joint() {
    use cmsprl::env::Env;
    // tests/data/blowup/tiny.toml: 1 mg links, a 1e9 spring, gear 1e6; its reset's zero-action
    // step diverges. The reset used to ignore that and hand the diverged state on.
    let model = Arc::new(RobotModel::from_toml_file(Path::new(&data("blowup/tiny.toml"))).unwrap());
    let mut env = cmsprl::task::BasicEnv::new(model, Default::default()).unwrap();
    for seed in 0..3 {
        let reset = env.reset(seed).unwrap();
        assert!(reset.obs.iter().all(|&o| o == 0.0), "a diverged state is no observation: {:?}", reset.obs);
        let step = env.step(&[0.0]).unwrap();
        assert!(step.terminated && step.info.robot.unwrap().physics_blowup, "{step:?}");
        let diverged = step.info.diverged.expect("what diverged");
        // The hip's spring diverges, and the 1 mg torso it throws may be the fastest coordinate.
        let named = diverged.contains("joint `hip` (moving body") || diverged.contains("the root of body `torso`");
        assert!(diverged.contains("robot `tiny`") && named, "{diverged}");
        assert!(matches!(env.step(&[0.0]), Err(cmsprl::env::EnvError::NeedsReset)));
    }
}

#[test]
fn a_sac_run_on_a_robot_that_blows_up_stops_naming_it() {
    use cmsprl::rl::{EpisodeRow, SacConfig, TrainConfig, TrainError, train};
    let model = Arc::new(RobotModel::from_toml_file(Path::new(&data("blowup/tiny.toml"))).unwrap());
    let mut env = cmsprl::task::BasicEnv::new(model, Default::default()).unwrap();
    let sac = SacConfig { batch_size: 4, hidden_width: 8, hidden_depth: 1, ..SacConfig::default() };
    let config = TrainConfig {
        sac,
        total_steps: 100,
        random_steps: 5,
        learning_starts: 5,
        run: cmsprl::run::RunSettings { eval_every: 0, ..TrainConfig::default().run },
        ..Default::default()
    };
    let mut rows: Vec<EpisodeRow> = Vec::new();
    let err = train(&mut env, &config, None, false, &mut |row| {
        rows.push(row.clone());
        Ok(())
    })
    .err()
    .expect("the run stops");
    assert!(matches!(err, TrainError::Run(cmsprl::run::RunError::Blowups { .. })), "{err}");
    let message = err.to_string();
    let named = message.contains("joint `hip` (moving body") || message.contains("the root of body `torso`");
    assert!(message.contains("robot `tiny`") && named, "{message}");
    // The default limit: more than 10 of the last 20 episodes; each one's blow-up in its row.
    assert_eq!(rows.len(), 10);
    assert!(rows.iter().all(|r| r.physics_blowups == 1 && r.episode_length == 1), "{rows:?}");
}
