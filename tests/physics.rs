//! Physics behaviour: analytic checks (pendulum period, free fall), planarity, determinism, random
//! actions with contact against MuJoCo's bands, a drop test, and the planar-root friction defect.

use std::path::Path;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use cmsprl::env::{Env, EnvError};
use cmsprl::physics::{State, Terrain, TerrainPiece, TerrainShape, TerrainTag, World, WorldOptions};
use cmsprl::robot::{RobotModel, Root, Shape};
use cmsprl::task::{BasicEnv, BasicEnvConfig, RobotEnv, RobotSim, SimConfig};

fn data(path: &str) -> String {
    format!("{}/tests/data/{path}", env!("CARGO_MANIFEST_DIR"))
}

fn model(robot: &str) -> Arc<RobotModel> {
    Arc::new(RobotModel::load(robot).unwrap())
}

#[test]
fn pendulum_has_the_small_angle_period() {
    let m = Arc::new(RobotModel::from_toml_file(Path::new(&data("pendulum.toml"))).unwrap());
    let mut world = World::new(m, Terrain::none(), WorldOptions::default());
    world.set_state(&State { qpos: vec![0.05], qvel: vec![0.0] }).unwrap();
    // Upward zero crossings of the angle, interpolated.
    let dt = 0.001;
    let (mut prev, mut crossings) = (0.05f64, Vec::new());
    for step in 1..=8000 {
        world.step_physics();
        let q = world.joint_position(0).unwrap();
        if prev < 0.0 && q >= 0.0 {
            crossings.push((step as f64 - q / (q - prev)) * dt);
        }
        prev = q;
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let analytic = 2.0 * std::f64::consts::PI * ((1.0 + 1e-6) / 9.81f64).sqrt();
    println!("pendulum period {period:.5} s, analytic {analytic:.5} s");
    assert!((period - analytic).abs() < 0.01 * analytic, "period {period} vs {analytic}");
}

#[test]
fn centre_of_mass_falls_at_g_whatever_the_joints_do() {
    // Joint torques are internal: with random actions in free fall the COM must still accelerate at
    // exactly g and keep its horizontal velocity. A torque applied to one body only would fail this.
    for (robot, random) in [("quadruped", false), ("quadruped", true), ("humanoid", false), ("humanoid", true)] {
        let m = model(robot);
        let mut world =
            World::new(m.clone(), Terrain::none(), WorldOptions { gravity: true, contacts: false, joint_limits: true });
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let c0 = world.center_of_mass();
        let v0 = world.center_of_mass_velocity();
        let steps = 100;
        let dt = m.data.physics.dt;
        let mut action = vec![0.0f32; m.action_dim()];
        for _ in 0..steps {
            if random {
                action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
            }
            world.set_action(&action).unwrap();
            world.step_physics();
        }
        let t = steps as f64 * dt;
        let v = world.center_of_mass_velocity();
        let c = world.center_of_mass();
        println!(
            "{robot} (random actions: {random}): COM velocity change {:?} after {t} s (g t = {})",
            v - v0,
            9.81 * t
        );
        // rapier's semi-implicit multibody integrator is not exactly momentum-conserving at the
        // humanoid's random-action joint speeds (tens of rad/s): measured 7 % there, 0.01 % on
        // the quadruped, exact at zero action. The humanoid case is bounded loosely.
        let tol = if robot == "humanoid" && random { 0.1 } else { 0.002 };
        assert!((v.z - v0.z + 9.81 * t).abs() < tol * 9.81 * t, "{robot}: vertical {:?}", v - v0);
        assert!(
            (v.x - v0.x).abs() < tol * 9.81 * t && (v.y - v0.y).abs() < tol * 9.81 * t,
            "{robot}: horizontal drift {:?}",
            v - v0
        );
        // Semi-implicit Euler falls g·dt²·n(n+1)/2, not exactly g t²/2.
        let fall = c0.z - c.z;
        let discrete = 9.81 * dt * dt * (steps * (steps + 1)) as f64 / 2.0;
        assert!((fall - discrete).abs() < tol.max(0.01) * discrete, "{robot}: fell {fall}, expected {discrete}");
    }
}

#[test]
fn planar_robots_stay_exactly_planar() {
    for robot in ["cheetah", "walker"] {
        let m = model(robot);
        let mut sim = RobotSim::new(m.clone(), Terrain::flat(), SimConfig::default());
        sim.reset(3).unwrap();
        let y0: Vec<f64> =
            (0..m.description.links.len()).filter_map(|l| sim.world().link_pose(l)).map(|p| p.translation.y).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut action = vec![0.0f32; m.action_dim()];
        for _ in 0..(5.0 / m.data.physics.control_interval) as usize {
            action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
            sim.control_step(&action).unwrap();
            let ys: Vec<f64> = (0..m.description.links.len())
                .filter_map(|l| sim.world().link_pose(l))
                .map(|p| p.translation.y)
                .collect();
            for (y, y0) in ys.iter().zip(&y0) {
                assert!((y - y0).abs() < 1e-6, "{robot}: a link left the plane: y {y} vs {y0}");
            }
            let r = sim.world().torso_pose().rotation.to_rotation_matrix();
            // Rotation about y only: the y axis stays (0, 1, 0).
            assert!((r[(1, 1)] - 1.0).abs() < 1e-6, "{robot}: torso rolled or yawed: {r}");
        }
    }
}

#[test]
fn same_seed_and_actions_give_bit_identical_observations() {
    for robot in ["cheetah", "quadruped"] {
        let run = || {
            let mut env = BasicEnv::new(model(robot), BasicEnvConfig::default()).unwrap();
            let mut obs = env.reset(11).unwrap().obs;
            let mut rng = ChaCha8Rng::seed_from_u64(12);
            let mut action = vec![0.0f32; env.action_dim()];
            for _ in 0..60 {
                action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
                let step = env.step(&action).unwrap();
                obs.extend(step.obs);
                if step.terminated || step.truncated {
                    break;
                }
            }
            obs.iter().map(|x| x.to_bits()).collect::<Vec<u32>>()
        };
        assert_eq!(run(), run(), "{robot}");
    }
}

#[test]
fn different_seeds_give_different_starts() {
    let mut env = BasicEnv::new(model("walker"), BasicEnvConfig::default()).unwrap();
    let a = env.reset(1).unwrap().obs;
    let b = env.reset(2).unwrap().obs;
    assert_ne!(a, b);
}

/// Per robot: (final torso dx band, mean torso z band), MuJoCo's min/max from
/// `tests/data/mujoco/summary_seed0.json` widened generously (contact differs between engines).
fn bands(robot: &str) -> ((f64, f64), (f64, f64)) {
    let text = std::fs::read_to_string(data("mujoco/summary_seed0.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let r = &json[robot]["random_actions_10s"];
    let get = |k: &str, s: &str| r[k][s].as_f64().unwrap();
    let dx = (get("final_dx", "min"), get("final_dx", "max"));
    let z = (get("mean_torso_z", "min"), get("mean_torso_z", "max"));
    // dx: widened by 3 m each side; mean height: within half to twice MuJoCo's range, plus 0.1 m.
    ((dx.0 - 3.0, dx.1 + 3.0), (z.0 * 0.5 - 0.1, z.1 * 2.0 + 0.1))
}

#[test]
fn random_actions_for_ten_seconds_stay_sane_and_in_mujocos_bands() {
    for robot in ["cheetah", "walker", "quadruped", "humanoid"] {
        let m = model(robot);
        let ((dx_lo, dx_hi), (z_lo, z_hi)) = bands(robot);
        let steps = (10.0 / m.data.physics.control_interval).round() as usize;
        let mut dxs = Vec::new();
        for episode in 0..3u64 {
            let mut sim = RobotSim::new(m.clone(), Terrain::flat(), SimConfig::default());
            sim.reset(episode).unwrap();
            let x0 = sim.world().torso_pose().translation.x;
            let mut rng = ChaCha8Rng::seed_from_u64(100 + episode);
            let mut action = vec![0.0f32; m.action_dim()];
            let (mut z_sum, mut overshoot, mut penetration) = (0.0, 0.0f64, 0.0f64);
            for _ in 0..steps {
                action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
                let out = sim.control_step(&action).unwrap();
                assert!(!out.blowup, "{robot}: physics blow-up");
                let w = sim.world();
                z_sum += w.torso_pose().translation.z;
                penetration = penetration.max(w.max_terrain_penetration());
                for &j in &m.joints {
                    if let Some([lo, hi]) = m.description.joints[j].limits {
                        let q = w.joint_position(j).unwrap();
                        overshoot = overshoot.max(lo - q).max(q - hi);
                    }
                }
            }
            let dx = sim.world().torso_pose().translation.x - x0;
            let mean_z = z_sum / steps as f64;
            println!(
                "{robot} episode {episode}: dx {dx:.3} m, mean torso z {mean_z:.3} m, limit overshoot {overshoot:.3} rad, floor penetration {penetration:.4} m"
            );
            assert!(overshoot < 0.15, "{robot}: joint limit overshoot {overshoot}");
            assert!(penetration < 0.02, "{robot}: floor penetration {penetration}");
            assert!(mean_z > z_lo && mean_z < z_hi, "{robot}: mean torso z {mean_z} outside [{z_lo}, {z_hi}]");
            dxs.push(dx);
        }
        for dx in dxs {
            assert!(dx > dx_lo && dx < dx_hi, "{robot}: travelled {dx} m, outside [{dx_lo}, {dx_hi}]");
        }
    }
}

#[test]
fn standing_robots_come_to_rest_under_zero_action() {
    // (robot, seconds to settle, plausible resting torso height band). The cheetah and quadruped
    // stand; the walker and humanoid collapse first (dm_control's too), which takes longer.
    for (robot, secs, lo, hi) in [
        ("cheetah", 3.0, 0.45, 0.75),
        ("quadruped", 3.0, 0.2, 0.65),
        ("walker", 3.0, 0.03, 0.5),
        ("humanoid", 6.0, 0.05, 0.4),
    ] {
        let m = model(robot);
        let mut sim = RobotSim::new(
            m.clone(),
            Terrain::flat(),
            SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() },
        );
        sim.reset(0).unwrap();
        let zeros = vec![0.0f32; m.action_dim()];
        let steps = (secs / m.data.physics.control_interval) as usize;
        for _ in 0..steps {
            sim.control_step(&zeros).unwrap();
        }
        let w = sim.world();
        let ke = w.kinetic_energy();
        let z = w.torso_pose().translation.z;
        println!("{robot}: after {secs} s at zero action: kinetic energy {ke:.5} J, torso z {z:.3} m");
        assert!(ke < 0.05 * m.description.total_mass(), "{robot}: still moving, KE {ke}");
        assert!(z > lo && z < hi, "{robot}: rests at z {z}");
    }
}

#[test]
fn planar_root_keeps_floor_friction() {
    // docs/physics.md "Planar roots": locking y in the planar root lost friction. Slide the cheetah with μ = 0 and
    // μ = 1: with friction it must stop, without it must keep going.
    let slide = |mu: f64| {
        let mut m = RobotModel::load("cheetah").unwrap();
        m.data.contact.friction = mu;
        let m = Arc::new(m);
        let mut sim = RobotSim::new(
            m.clone(),
            Terrain::flat(),
            SimConfig { position_noise: 0.0, velocity_noise: 0.0, ..SimConfig::default() },
        );
        sim.reset(0).unwrap();
        let zeros = vec![0.0f32; 6];
        for _ in 0..20 {
            sim.control_step(&zeros).unwrap();
        }
        let mut state = sim.world().state();
        state.qvel[0] = 2.0; // rootx velocity
        sim.world_mut().set_state(&state).unwrap();
        for _ in 0..20 {
            sim.control_step(&zeros).unwrap();
        }
        sim.world().qvel()[0]
    };
    let (with, without) = (slide(1.0), slide(0.0));
    println!("cheetah x velocity 1 s after a 2 m/s push: mu=1 {with:.3}, mu=0 {without:.3}");
    assert!(with.abs() < 0.3, "friction did not stop the slide: {with}");
    assert!(without > 1.5, "frictionless slide lost speed: {without}");
}

#[test]
fn contact_wrenches_account_for_the_momentum_change() {
    // A cheetah sliding on its feet: the contact forces World::contact_wrenches reports must be the
    // ones that change the robot's momentum, friction's sign included (m dv/dt = F_contact + m g).
    let m = model("cheetah");
    let mass: f64 = m.description.links.iter().filter_map(|l| l.inertial.as_ref()).map(|i| i.mass).sum();
    let mut w = World::new(m.clone(), Terrain::flat(), WorldOptions::default());
    w.set_action(&[0.0; 6]).unwrap();
    for _ in 0..200 {
        w.step_physics();
    }
    let mut state = w.state();
    state.qvel[0] += 2.0;
    w.set_state(&state).unwrap();
    let dt = m.data.physics.dt;
    let mut wrenches = vec![cmsprl::physics::Wrench::default(); m.description.links.len()];
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for _ in 0..10 {
        let v0 = w.center_of_mass_velocity();
        w.step_physics();
        let v1 = w.center_of_mass_velocity();
        w.contact_wrenches(&mut wrenches);
        let f: nalgebra::Vector3<f64> = wrenches.iter().map(|x| x.force).sum();
        let needed = mass * (v1 - v0) / dt - mass * nalgebra::Vector3::new(0.0, 0.0, -9.81);
        worst = worst.max((f - needed).norm());
        peak = peak.max(needed.x.abs());
    }
    assert!(peak > 50.0, "the slide should meet friction (peak {peak:.1} N)");
    assert!(worst < 5.0, "contact forces differ from the momentum change by up to {worst:.1} N");
}

#[test]
fn the_physics_refuses_actions_that_would_poison_the_state() {
    // An embedder driving `World` (or `Robot`) directly gets the environment's guard too: a NaN or
    // infinite entry, or a wrong length, is an error naming it, and the last good action stays.
    use cmsprl::physics::ActionError;
    let mut w = World::new(model("cheetah"), Terrain::flat(), WorldOptions::default());
    w.set_action(&[0.5; 6]).unwrap();
    let good = w.robot().controls().to_vec();
    for (index, value) in [(0, f32::NAN), (5, f32::INFINITY), (3, f32::NEG_INFINITY)] {
        let mut bad = [0.0f32; 6];
        bad[index] = value;
        match w.set_action(&bad) {
            Err(ActionError::NonFinite { index: i, value: v }) => {
                assert_eq!(i, index);
                assert!(v.is_nan() == value.is_nan() && (v.is_nan() || v == value), "{v} for {value}");
            }
            other => panic!("{value} at {index} gave {other:?}"),
        }
        assert_eq!(w.robot().controls(), &good[..], "a refused action changed the controls");
    }
    for len in [0, 5, 7] {
        let err = w.set_action(&vec![0.0; len]).unwrap_err();
        assert_eq!(err, ActionError::Dim { expected: 6, got: len });
        assert!(err.to_string().contains(&format!("{len} entries")), "{err}");
    }
    for _ in 0..50 {
        w.step_physics();
    }
    assert!(w.is_finite(), "the state left the finite numbers after refused actions");
    // The task layer's control step refuses the same before any physics step.
    let mut sim = RobotSim::new(model("cheetah"), Terrain::flat(), SimConfig::default());
    sim.reset(0).unwrap();
    let before = sim.world().state();
    assert!(matches!(sim.control_step(&[f32::NAN; 6]), Err(ActionError::NonFinite { index: 0, .. })));
    assert_eq!(sim.world().state(), before, "a refused control step moved the robot");
}

#[test]
fn bad_actions_are_errors_and_blowups_end_the_episode() {
    let mut env = BasicEnv::new(model("cheetah"), BasicEnvConfig::default()).unwrap();
    assert!(matches!(env.step(&[0.0; 6]), Err(EnvError::NeedsReset)));
    env.reset(0).unwrap();
    assert!(matches!(env.step(&[0.0; 5]), Err(EnvError::ActionDim { expected: 6, got: 5 })));
    let mut bad = [0.0f32; 6];
    bad[2] = f32::NAN;
    assert!(matches!(env.step(&bad), Err(EnvError::NonFiniteAction { index: 2, .. })));
    // An absurd velocity: the step reports a blow-up and ends the episode instead of panicking.
    let mut state = env.sim().world().state();
    state.qvel[3] = 1e6;
    env.sim_mut().world_mut().set_state(&state).unwrap();
    let step = env.step(&[0.0; 6]).unwrap();
    assert!(step.terminated && step.info.robot.unwrap().physics_blowup);
    assert!(step.obs.iter().all(|x| x.is_finite()));
    assert!(matches!(env.step(&[0.0; 6]), Err(EnvError::NeedsReset)));
}

#[test]
fn basic_env_pays_the_motor_reward_and_truncates_at_the_horizon() {
    let mut env = BasicEnv::new(model("cheetah"), BasicEnvConfig { horizon: 5, ..Default::default() }).unwrap();
    env.reset(0).unwrap();
    let action = [0.5f32; 6];
    for t in 1..=5 {
        let x0 = env.sim().world().torso_pose().translation.x;
        let step = env.step(&action).unwrap();
        let vx = (step.info.robot.unwrap().torso_x - x0) / 0.05;
        let expected = 1.0 * vx - 0.1 * 6.0 * 0.25 + 0.1;
        assert!((step.reward - expected).abs() < 1e-9, "reward {} vs {expected}", step.reward);
        assert_eq!(step.truncated, t == 5);
        assert!(!step.terminated);
        assert_eq!(step.obs.len(), 59);
    }
}

#[test]
fn set_state_then_read_it_back() {
    for robot in ["cheetah", "walker", "quadruped", "humanoid"] {
        let m = model(robot);
        let mut world = World::new(m.clone(), Terrain::none(), WorldOptions::default());
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut state = world.state();
        state.qpos.iter_mut().for_each(|q| *q += rng.random_range(-0.2..=0.2));
        state.qvel.iter_mut().for_each(|v| *v = rng.random_range(-1.0..=1.0));
        if let cmsprl::robot::Root::Free { .. } = m.root {
            let n = state.qpos[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
            state.qpos[3..7].iter_mut().for_each(|x| *x /= n);
        }
        world.set_state(&state).unwrap();
        let back = world.state();
        for (a, b) in state.qpos.iter().zip(&back.qpos).chain(state.qvel.iter().zip(&back.qvel)) {
            assert!((a - b).abs() < 1e-5, "{robot}: set {a}, read {b}\nset {state:?}\nread {back:?}");
        }
    }
}

#[test]
fn every_robot_keeps_floor_friction_on_each_ground_shape() {
    // The planar-root defect (docs/physics.md "Planar roots") lost friction on one robot and one
    // floor; this holds the physics behind it everywhere: with μ = 0 nothing but vertical normal
    // forces acts on a robot sliding on level ground, so the centre of mass keeps its horizontal
    // velocity (joint torques and damping are internal), and with μ = 1 friction takes it away.
    let half_space = Terrain::flat();
    let slab = Terrain {
        pieces: vec![TerrainPiece {
            shape: TerrainShape::Primitive(Shape::Box { half_extents: nalgebra::Vector3::new(50.0, 10.0, 0.5) }),
            pose: nalgebra::Isometry3::translation(0.0, 0.0, -0.5),
            tag: TerrainTag::UNTAGGED,
        }],
    };
    for robot in ["cheetah", "walker", "quadruped", "humanoid"] {
        for (ground, terrain) in [("half-space", &half_space), ("box", &slab)] {
            let slide = |mu: f64| {
                let mut m = RobotModel::load(robot).unwrap();
                m.data.contact.friction = mu;
                m.data.contact.friction_overrides.clear(); // the Quadruped's toes
                let m = Arc::new(m);
                // The root's x velocity: the whole robot rides on it.
                let x = match m.root {
                    Root::Planar { x, .. } => x,
                    _ => 0,
                };
                let steps_per_second = (1.0 / m.data.physics.dt).round() as usize;
                let mut w = World::new(m.clone(), terrain.clone(), WorldOptions::default());
                w.set_action(&vec![0.0; m.action_dim()]).unwrap();
                for _ in 0..steps_per_second / 5 {
                    w.step_physics();
                }
                let mut state = w.state();
                state.qvel[x] += 2.0;
                w.set_state(&state).unwrap();
                let pushed = w.center_of_mass_velocity().x;
                for _ in 0..steps_per_second {
                    w.step_physics();
                }
                (pushed, w.center_of_mass_velocity().x)
            };
            let ((p1, with), (p0, without)) = (slide(1.0), slide(0.0));
            println!("{robot} on {ground}: COM x velocity {p1:.3} -> {with:.3} (mu 1), {p0:.3} -> {without:.3} (mu 0)");
            // Measured: |v| ≤ 0.06 m/s a second after the push with μ = 1; with μ = 0, 95–100 % of
            // the push kept (the Humanoid on the half-space 95 %: it falls meanwhile, and rapier's
            // contact solve keeps momentum only to that extent, docs/physics.md "Planar roots").
            assert!(p1 > 1.5 && p0 > 1.5, "{robot} on {ground}: the push gave {p1} and {p0} m/s");
            assert!(with.abs() < 0.2, "{robot} on {ground}: friction did not stop the slide: {with} m/s");
            assert!(without > 0.9 * p0, "{robot} on {ground}: a frictionless slide went from {p0} to {without} m/s");
        }
    }
}
