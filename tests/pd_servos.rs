//! PD servos (`[actuation] kind = "pd"`) and the home pose (`[home]`): a servo holds a pendulum where
//! its gain balances gravity (the balance solved by hand), its torque is clamped at the motor's limit,
//! the gains default from the torque limit, a home pose moves the spawn height, bad values are refused
//! naming the key; and the Unitree Go2 of `models/go2` falls at zero torque but stands on its servos.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::robot::{ActuationData, ActuationKind, Actuator, RobotError, RobotModel};
use cmsprl::task::{RobotSim, SimConfig};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-pd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const G: f64 = 9.81;

/// The test pendulum (1 kg, 1 m below a hinge about +y: gravity's torque is −m g l sin q) with one
/// motor of `gear` N·m on the hinge, and `extra` (an `[actuation]`, a `[home]`) after it.
fn pendulum(dir: &Path, gear: f64, extra: &str) -> Result<RobotModel, RobotError> {
    let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pendulum.urdf")).unwrap();
    std::fs::write(dir.join("pendulum.urdf"), urdf).unwrap();
    let companion = format!(
        r#"urdf = "pendulum.urdf"
torso = "world"

[physics]
dt = 0.001
control_interval = 0.01
solver_iterations = 1

[root]
kind = "fixed"

[contact]
friction = 1.0
self_collision = false

[fall]
combine = "any"
torso_z_below = -100.0

[[actuator]]
kind = "motor"
name = "hinge_motor"
joint = "hinge"
gear = {gear}

{extra}
"#
    );
    let path = dir.join("pendulum.toml");
    std::fs::write(&path, companion).unwrap();
    RobotModel::load(path.to_str().unwrap())
}

/// Holds `action` for `seconds` of simulated time; the world after it.
fn hold(model: RobotModel, action: f32, seconds: f64) -> World {
    let steps = (seconds / model.data.physics.control_interval).round() as usize;
    let frame_skip = model.frame_skip();
    let mut world = World::new(Arc::new(model), Terrain::flat(), WorldOptions::default());
    for _ in 0..steps {
        world.set_action(&[action]).unwrap();
        for _ in 0..frame_skip {
            world.step_physics();
        }
    }
    world
}

/// The q in [0, π/2] where k (target − q) = m g l sin q, by bisection (the left side falls, the right
/// rises, so there is one crossing).
fn balance(k: f64, target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if k * (target - mid) > G * mid.sin() { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

#[test]
fn a_pd_servo_holds_a_pendulum_where_its_gain_balances_gravity() {
    let dir = scratch("balance");
    let actuation =
        "[actuation]\nkind = \"pd\"\nstiffness = 20.0\ndamping = 8.0\naction_scale = 0.5\n\n[home]\nhinge = 0.1\n";
    let model = pendulum(&dir, 50.0, actuation).unwrap();
    assert!(
        matches!(
            model.actuators[0],
            Actuator::Pd { stiffness: 20.0, damping: 8.0, home: 0.1, action_scale: 0.5, effort_limit: 50.0, .. }
        ),
        "{:?}",
        model.actuators[0]
    );
    // Action 0.8: target 0.1 + 0.5 · 0.8 = 0.5 rad; after 10 s (ζ ≈ 0.8) it rests where 20 (0.5 − q) = 9.81 sin q.
    let world = hold(model, 0.8, 10.0);
    let q = world.joint_position(0).unwrap();
    let expected = balance(20.0, 0.5);
    assert!((q - expected).abs() < 1e-4, "rests at {q} rad, the balance is at {expected}");
    assert!(world.joint_velocity(0).unwrap().abs() < 1e-4, "at rest");
    // The torque it holds there is the servo's: k_p (target − q), equal to gravity's.
    let torque = world.robot().joint_forces()[0];
    assert!((torque - 20.0 * (0.5 - q)).abs() < 1e-3 && (torque - G * q.sin()).abs() < 1e-3, "{torque} N·m");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_pd_servo_is_clamped_at_its_motors_torque_limit() {
    let dir = scratch("clamp");
    // A 3 N·m motor asked for 1 rad without damping: 20 · (1 − q) > 3 below 0.85 rad, so it pushes
    // with exactly 3 N·m the whole swing, and from rest at q = 0 the pendulum swings up to where that
    // torque's work equals the bob's rise: 3 q = m g l (1 − cos q).
    let actuation = "[actuation]\nkind = \"pd\"\nstiffness = 20.0\ndamping = 0.0\naction_scale = 1.0\n";
    let model = Arc::new(pendulum(&dir, 3.0, actuation).unwrap());
    let mut world = World::new(model.clone(), Terrain::flat(), WorldOptions::default());
    let mut highest = 0.0_f64;
    for _ in 0..100 {
        world.set_action(&[1.0]).unwrap();
        for _ in 0..model.frame_skip() {
            world.step_physics();
            assert_eq!(world.robot().joint_forces()[0], 3.0, "the torque is the limit, not 20 · (1 − q)");
            highest = highest.max(world.joint_position(0).unwrap());
        }
    }
    let (mut lo, mut hi) = (0.1_f64, 1.5_f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if 3.0 * mid > G * (1.0 - mid.cos()) { lo = mid } else { hi = mid }
    }
    assert!((highest - lo).abs() < 2e-3, "swings up to {highest} rad; the work balance says {lo}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pd_gains_default_from_the_torque_limit_and_the_home_pose() {
    let dir = scratch("defaults");
    let model = pendulum(&dir, 24.0, "[actuation]\nkind = \"pd\"\n\n[home]\nhinge = -0.3\n").unwrap();
    let Actuator::Pd { stiffness, damping, home, action_scale, effort_limit, .. } = model.actuators[0] else {
        panic!("{:?}", model.actuators[0])
    };
    assert_eq!((stiffness, damping, home, action_scale, effort_limit), (24.0, 24.0 / 40.0, -0.3, 0.25, 24.0));
    // The reset starts at the home pose (no noise), and an action of 0 asks for exactly it.
    let mut sim = RobotSim::new(
        Arc::new(model),
        Terrain::flat(),
        SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() },
    );
    sim.reset(0).unwrap();
    let q = sim.world().joint_position(0).unwrap();
    assert!((q + 0.3).abs() < 1e-3, "starts at {q} (a reset's first control step of 10 ms sags it under gravity)");
    // `with_actuation(None)` gives the torque motor back; a torque motor gets no target.
    let torque = pendulum(&dir, 24.0, "").unwrap();
    assert!(matches!(torque.actuators[0], Actuator::Motor { gear: 24.0, .. }));
    let back = pendulum(&dir, 24.0, "[actuation]\nkind = \"pd\"\n").unwrap().with_actuation(None).unwrap();
    assert!(matches!(back.actuators[0], Actuator::Motor { gear: 24.0, .. }));
    let pd = torque.with_actuation(Some(ActuationData::pd())).unwrap();
    assert!(matches!(pd.actuators[0], Actuator::Pd { stiffness: 24.0, home: 0.0, .. }));
    assert_eq!(pd.data.actuation.as_ref().map(|a| a.kind), Some(ActuationKind::Pd), "the companion data says it");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_actuation_and_home_values_are_refused_naming_the_key() {
    let dir = scratch("bad");
    for (extra, key, value) in [
        ("[actuation]\nkind = \"pd\"\nstiffness = -1.0\n", "actuation.stiffness", "-1"),
        ("[actuation]\nkind = \"pd\"\ndamping = nan\n", "actuation.damping", "NaN"),
        ("[actuation]\nkind = \"pd\"\naction_scale = 0.0\n", "actuation.action_scale", "0"),
        ("[actuation]\nkind = \"torque\"\nstiffness = 5.0\n", "actuation.stiffness", "5"),
        ("[home]\nelbow = 0.2\n", "home.elbow", "elbow"),
        ("[home]\nhinge = inf\n", "home.hinge", "inf"),
    ] {
        let e = pendulum(&dir, 10.0, extra).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains(key) && message.contains(value) && message.contains("pendulum.toml"),
            "{extra}: {message}"
        );
    }
    let e = pendulum(&dir, 10.0, "[actuation]\nkind = \"position\"\n").unwrap_err().to_string();
    assert!(e.contains("pendulum.toml") && e.contains("position"), "{e}");
    // PD actuation on a robot of position servos (dm_control's Quadruped) is refused, naming the
    // servo: it used to leave the servos as they were and run.
    let quadruped = cmsprl::robot::RobotModel::load("quadruped").unwrap();
    let e = quadruped.with_actuation(Some(ActuationData::pd())).unwrap_err().to_string();
    assert!(e.contains("actuator[0]") && e.contains("yaw_front_left") && e.contains("position servo"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Control steps the Go2 (`bare`: its URDF alone, torque motors) lasts under `policy` before its fall
/// rule holds (at most `steps`), its torso's lowest height meanwhile and its spawn height, m.
fn go2(companion: &str, policy: impl Fn(usize) -> Vec<f32>, steps: usize) -> (usize, f64, f64) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/go2/");
    let model = match companion {
        "bare" => RobotModel::from_urdf(
            Path::new(&format!("{path}go2.urdf")),
            Some(cmsprl::robot::RootKind::Free),
            &cmsprl::robot::PackagePath::from_env(),
        )
        .unwrap(),
        file => RobotModel::load(&format!("{path}{file}")).unwrap(),
    };
    // Without reset noise, so that the reset's pose is the home pose.
    let quiet = SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() };
    let mut sim = RobotSim::new(Arc::new(model), Terrain::flat(), quiet);
    assert_eq!(sim.reset(0).unwrap(), None, "the reset does not blow up");
    // Spawned on its feet in the pose it starts in (go2-pd.toml has a [home] and no spawn_z; the bare
    // URDF's derived companion its calves at their nearer limit): after the reset's first 20 ms its
    // lowest point is on the floor, not dropped from the height of another pose.
    let lowest_point = sim.world().lowest_point();
    assert!(lowest_point.abs() < 1e-3, "lowest point at {lowest_point} m after the reset");
    let spawn = sim.world().model().root.origin().translation.z;
    let mut lowest = f64::INFINITY;
    for t in 0..steps {
        assert!(!sim.control_step(&policy(t)).unwrap().blowup, "no blow-up at control step {t}");
        let z = sim.world().torso_pose().translation.z;
        lowest = lowest.min(z);
        if sim.has_fallen(z) {
            return (t + 1, lowest, spawn);
        }
    }
    (steps, lowest, spawn)
}

#[test]
fn the_go2_falls_at_zero_torque_and_stands_on_its_pd_servos() {
    // Motors at zero torque cannot hold it: it falls (torso below half its height) within a second.
    let (steps, _, straight) = go2("bare", |_| vec![0.0; 12], 250);
    assert!(steps < 50, "at zero torque it fell after {steps} control steps");
    // legged_gym's servos at zero action hold legged_gym's standing pose for 10 s: its torso stays
    // near the 0.27–0.30 m that pose stands at.
    let (steps, lowest, crouched) = go2("go2-pd.toml", |_| vec![0.0; 12], 500);
    assert_eq!(steps, 500, "it stands");
    assert!(lowest > 0.22, "torso no lower than {lowest} m");
    // Its spawn height is its home pose's, below the near-straight legs of the bare URDF's pose.
    assert!(crouched > 0.22 && crouched < straight - 0.03, "spawned at {crouched} m (bare URDF: {straight} m)");
    // And under random targets (±0.25 rad around the pose, a new one every step) it does not blow up.
    let (steps, ..) =
        go2("go2-pd.toml", |t| (0..12).map(|j| ((t * 12 + j) as f32 * 0.618_034).fract() * 2.0 - 1.0).collect(), 500);
    assert_eq!(steps, 500, "it stays up under random targets");
}

/// Control steps `model` lasts at zero action from a reset without noise before its fall rule
/// holds (at most `steps`), and its torso's lowest height meanwhile.
fn quiet_stand(model: RobotModel, steps: usize) -> (usize, f64) {
    let quiet = SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() };
    let mut sim = RobotSim::new(Arc::new(model), Terrain::flat(), quiet);
    assert_eq!(sim.reset(0).unwrap(), None, "the reset does not blow up");
    let zeros = vec![0.0; sim.model().action_dim()];
    let mut lowest = f64::INFINITY;
    for t in 0..steps {
        assert!(!sim.control_step(&zeros).unwrap().blowup, "no blow-up at control step {t}");
        let z = sim.world().torso_pose().translation.z;
        lowest = lowest.min(z);
        if sim.has_fallen(z) {
            return (t + 1, lowest);
        }
    }
    (steps, lowest)
}

fn menagerie(file: &str) -> RobotModel {
    RobotModel::load(&format!("{}/models/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// Menagerie's Unitree H1 and Berkeley Humanoid (models/unitree_h1, models/berkeley_humanoid: their
/// MJCF files unchanged) on PD servos (docs/robots.md "Menagerie humanoids"). H1 held at its `home`
/// keyframe tips back over its heels (its centre of mass is 3.8 cm in front of them; MuJoCo's H1
/// does the same); with its centre of mass over the middle of its feet (h1-stand.toml) it stands.
/// Berkeley Humanoid loads from its own file (its servos' control ranges are `inheritrange`d, its
/// feet placed by their class's `pos`) and stands on berkeley-pd.toml's servos.
#[test]
fn menagerie_humanoids_stand_on_pd_servos_from_a_quiet_reset() {
    let h1 = menagerie("unitree_h1/scene.xml").with_actuation(Some(ActuationData::pd())).unwrap();
    let home = h1.home.clone();
    let (steps, _) = quiet_stand(h1, 500);
    assert!(steps < 100, "at Menagerie's home pose it falls within 2 s; it lasted {steps} control steps");
    let stand = menagerie("unitree_h1/h1-stand.toml");
    assert_ne!(stand.home, home, "a pose of its own");
    let (steps, lowest) = quiet_stand(stand, 500);
    assert_eq!(steps, 500, "h1-stand.toml stands");
    assert!(lowest > 0.95, "pelvis no lower than {lowest} m (it stands at about 1.0 m)");

    let bh = menagerie("berkeley_humanoid/scene.xml");
    assert!(matches!(bh.actuators[3], Actuator::Servo { ctrl_range: [0.0, _], .. }), "{:?}", bh.actuators[3]);
    let (steps, lowest) = quiet_stand(menagerie("berkeley_humanoid/berkeley-pd.toml"), 500);
    assert_eq!(steps, 500, "berkeley-pd.toml stands");
    assert!(lowest > 0.45, "torso no lower than {lowest} m (it stands at about 0.51 m)");
}
