//! The six tasks: dims per robot, seeded courses, geometry within the ranges of docs/tasks.md, the sparse
//! reward with the robot placed by hand, and malformed task files.

use std::path::Path;
use std::sync::Arc;

use cmsprl::env::Env;
use cmsprl::physics::{State, TerrainShape};
use cmsprl::robot::{RobotModel, Shape};
use cmsprl::task::{BUILTIN_TASKS, Layout, RobotEnv, TaskEnv, TaskError, TaskSpec, TerrainKind};

fn env(robot: &str, task: &str) -> TaskEnv {
    TaskEnv::new(Arc::new(RobotModel::load(robot).unwrap()), task).unwrap()
}

/// Moves the robot's root to (x, z) (pitch 0, joints as they are, at rest) and rebuilds the world.
fn teleport(env: &mut TaskEnv, x: f64, z: f64, vx: f64) {
    let world = env.sim().world();
    let model = world.model();
    let mut state: State = world.state();
    state.qvel.iter_mut().for_each(|v| *v = 0.0);
    match &model.root {
        cmsprl::robot::Root::Planar { x: ix, z: iz, pitch, .. } => {
            state.qpos[*ix] = x;
            state.qpos[*iz] = z;
            state.qpos[*pitch] = 0.0;
            state.qvel[*ix] = vx;
        }
        cmsprl::robot::Root::Free { .. } => {
            state.qpos[0] = x;
            state.qpos[1] = 0.0;
            state.qpos[2] = z;
            state.qpos[3..7].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
            state.qvel[0] = vx;
        }
        cmsprl::robot::Root::Fixed { .. } => unreachable!(),
    }
    env.sim_mut().world_mut().set_state(&state).unwrap();
}

#[test]
fn every_task_builds_for_its_robots_with_the_documented_dims() {
    let obs = [("cheetah", 59), ("walker", 59), ("quadruped", 145), ("humanoid", 149)];
    for task in BUILTIN_TASKS {
        let robots = TaskSpec::robots_of(task).unwrap();
        let expected_robots = if task == "limbos" { 2 } else { 4 };
        assert_eq!(robots.len(), expected_robots, "{task}");
        for robot in &robots {
            let mut e = env(robot, task);
            let reset = e.reset(0).unwrap();
            let dim = obs.iter().find(|(r, _)| r == robot).unwrap().1;
            let features = match task {
                "vtrack" => 2,
                "goals" => 4,
                _ => 3,
            };
            assert_eq!((reset.obs.len(), e.obs_dim()), (dim, dim), "{robot} {task}");
            assert_eq!((reset.task_features.len(), e.task_features_dim()), (features, features), "{robot} {task}");
            assert_eq!(e.horizon(), 1000);
            let step = e.step(&vec![0.0; e.action_dim()]).unwrap();
            assert_eq!(step.task_features.len(), features);
        }
    }
    let err = TaskEnv::new(Arc::new(RobotModel::load("cheetah").unwrap()), "limbos").err().unwrap();
    assert!(err.to_string().contains("does not apply to robot cheetah"), "{err}");
}

#[test]
fn the_same_seed_gives_the_same_course_and_another_seed_another() {
    for task in ["hurdles", "limbos", "gaps", "stairs"] {
        let robot = if task == "limbos" { "walker" } else { "cheetah" };
        let mut e = env(robot, task);
        e.reset(5).unwrap();
        let a = e.course().clone();
        e.reset(6).unwrap();
        let b = e.course().clone();
        e.reset(5).unwrap();
        assert_eq!(&a, e.course(), "{task}: same seed, different course");
        assert_ne!(a, b, "{task}: different seeds, same course");
    }
}

#[test]
fn course_geometry_stays_inside_the_task_ranges() {
    for seed in 0..40 {
        let mut h = env("cheetah", "hurdles");
        h.reset(seed).unwrap();
        let Layout::Hurdles { xs, heights } = &h.course().layout else { panic!() };
        assert!(xs[0] >= 4.0 && xs[0] <= 7.0, "first hurdle at {}", xs[0]);
        for w in xs.windows(2) {
            assert!((3.0..=6.0).contains(&(w[1] - w[0])), "spacing {}", w[1] - w[0]);
        }
        assert!(*xs.last().unwrap() <= 192.0);
        assert!(heights.iter().all(|h| (0.1..=0.3).contains(h)));
        // Each box's top is at 1.5 h + 0.01 (bisk), half-size x 0.05, spanning y ±8.
        let boxes: Vec<_> = h
            .course()
            .terrain
            .pieces
            .iter()
            .filter_map(|p| match p.shape {
                TerrainShape::Primitive(Shape::Box { half_extents }) if TerrainKind::of(p) == TerrainKind::Solid => {
                    Some((p.pose.translation.z, half_extents))
                }
                _ => None,
            })
            .collect();
        assert_eq!(boxes.len(), xs.len());
        for ((z, half), hh) in boxes.iter().zip(heights) {
            assert!((z + half.z - (1.5 * hh + 0.01)).abs() < 1e-12 && half.x == 0.05 && half.y == 8.0);
        }

        let mut l = env("humanoid", "limbos");
        l.reset(seed).unwrap();
        let Layout::Limbos { bottoms, .. } = &l.course().layout else { panic!() };
        assert!(bottoms.iter().all(|b| (1.0..=1.3).contains(b)), "humanoid limbo bottoms {bottoms:?}");
        let mut l = env("walker", "limbos");
        l.reset(seed).unwrap();
        let Layout::Limbos { bottoms, .. } = &l.course().layout else { panic!() };
        assert!(bottoms.iter().all(|b| (1.2..=1.5).contains(b)), "walker limbo bottoms {bottoms:?}");

        let mut g = env("humanoid", "gaps");
        g.reset(seed).unwrap();
        let Layout::Gaps { gap_starts, platform_starts } = &g.course().layout else { panic!() };
        assert_eq!(gap_starts[0], 4.0);
        for (i, (&gs, &ps)) in gap_starts.iter().zip(platform_starts).enumerate() {
            assert!((0.2..=0.7).contains(&(ps - gs)), "gap width {}", ps - gs);
            if let Some(&next_gap) = gap_starts.get(i + 1) {
                assert!((1.0..=2.5).contains(&(next_gap - ps)), "humanoid platform length {}", next_gap - ps);
            }
        }
        let lava: Vec<_> =
            g.course().terrain.pieces.iter().filter(|p| TerrainKind::of(p) == TerrainKind::Lava).collect();
        assert_eq!(lava.len(), gap_starts.len());
        for p in lava {
            let TerrainShape::Primitive(Shape::Box { half_extents }) = p.shape else { panic!() };
            assert!((p.pose.translation.z + half_extents.z + 0.05).abs() < 1e-12, "lava top not at -0.05");
        }
        assert!(!g.course().terrain.pieces.iter().any(|p| p.shape == TerrainShape::HalfSpace), "gaps has no floor");

        let mut s = env("walker", "stairs");
        s.reset(seed).unwrap();
        let Layout::Stairs { steps, centres } = &s.course().layout else { panic!() };
        assert_eq!((steps.len(), centres.len()), (20, 20));
        assert_eq!(steps[0][0], 3.0);
        for (i, st) in steps.iter().enumerate() {
            let top = if i < 10 { 0.2 * (i + 1) as f64 } else { 2.0 - 0.2 * (i - 10) as f64 };
            assert!((st[2] - top).abs() < 1e-12, "step {i} top {} vs {top}", st[2]);
            assert!((0.5..=1.0).contains(&(st[1] - st[0])), "step {i} length");
        }
        assert!((steps[10][0] - steps[9][1] - 6.0).abs() < 1e-12, "landing length");
    }
}

#[test]
fn crossing_a_hurdle_pays_once() {
    let mut e = env("cheetah", "hurdles");
    e.reset(0).unwrap();
    let Layout::Hurdles { xs, .. } = e.course().layout.clone() else { panic!() };
    let zeros = [0.0f32; 6];
    assert_eq!(e.step(&zeros).unwrap().reward, 0.0);
    teleport(&mut e, xs[0] + 1.0, 0.7, 0.0);
    let s = e.step(&zeros).unwrap();
    assert_eq!((s.reward, s.info.score), (1.0, 1));
    assert_eq!(e.step(&zeros).unwrap().reward, 0.0, "paid twice for one hurdle");
    teleport(&mut e, xs[0] - 1.0, 0.7, 0.0);
    assert_eq!(e.step(&zeros).unwrap().reward, 0.0);
    teleport(&mut e, xs[0] + 1.0, 0.7, 0.0);
    let s = e.step(&zeros).unwrap();
    assert_eq!((s.reward, s.info.score), (0.0, 1), "re-crossing paid");
    // Features point at the next hurdle.
    let f = s.task_features;
    assert!((f[0] as f64 - (xs[1] - s.info.robot.unwrap().torso_x)).abs() < 1e-4 && f[2] == 1.0, "{f:?}");
}

/// Resets `e` (a walker on Gaps) to a course whose first gap is wide enough for the walker's feet
/// (0.3 m long) and gives the torso x that centres the feet over it (they span x − 0.09 .. x + 0.21).
fn over_a_wide_gap(e: &mut TaskEnv) -> f64 {
    let (gap_start, platform_start) = (0..100)
        .find_map(|seed| {
            e.reset(seed).unwrap();
            let Layout::Gaps { gap_starts, platform_starts } = &e.course().layout else { panic!() };
            (platform_starts[0] - gap_starts[0] > 0.45).then(|| (gap_starts[0], platform_starts[0]))
        })
        .unwrap();
    (gap_start + platform_start) / 2.0 - 0.06
}

#[test]
fn touching_lava_ends_the_episode_with_minus_one() {
    let mut e = env("walker", "gaps");
    // The feet 0.1 m below the platforms, 5 cm into the lava.
    let x = over_a_wide_gap(&mut e);
    teleport(&mut e, x, 1.2, 0.0);
    let s = e.step(&[0.0; 6]).unwrap();
    assert!(s.terminated && s.reward == -1.0 && s.info.score == 0, "{:?} {:?}", s.reward, s.info);
}

#[test]
fn lava_counts_contact_not_rapiers_speculative_points() {
    // Rapier keeps contact points up to its prediction distance (5 cm) apart for the solver; those
    // are not contacts. Feet hanging 3 cm above the lava go on under the shipped rule, and ended the
    // episode under the rule of the Gaps runs before 2026-12-25 (`predicted`).
    let text = std::fs::read_to_string("tasks/gaps.toml").unwrap();
    assert!(text.contains("lava_contact = \"touching\""), "the shipped rule");
    let predicted = std::env::temp_dir().join(format!("cmsprl-gaps-predicted-{}.toml", std::process::id()));
    std::fs::write(&predicted, text.replace("lava_contact = \"touching\"", "lava_contact = \"predicted\"")).unwrap();
    let model = Arc::new(RobotModel::load("walker").unwrap());
    for (task, ends) in [("gaps", false), (predicted.to_str().unwrap(), true)] {
        let mut e = TaskEnv::from_spec(model.clone(), TaskSpec::load(task, "walker").unwrap()).unwrap();
        let x = over_a_wide_gap(&mut e);
        teleport(&mut e, x, 1.2, 0.0);
        let lowest = e.sim().world().lowest_point();
        teleport(&mut e, x, 1.2 + (-0.05 + 0.03 - lowest), 0.0);
        let gap = e.sim().world().lowest_point() + 0.05;
        assert!((gap - 0.03).abs() < 1e-3, "feet {gap} m above the lava");
        let s = e.step(&[0.0; 6]).unwrap();
        assert_eq!(s.terminated, ends, "{task}: reward {} {:?}", s.reward, s.info);
    }
    std::fs::remove_file(&predicted).unwrap();
    // An unknown rule names its value.
    let bad = std::env::temp_dir().join(format!("cmsprl-gaps-bad-{}.toml", std::process::id()));
    std::fs::write(&bad, text.replace("lava_contact = \"touching\"", "lava_contact = \"near\"")).unwrap();
    let err = TaskSpec::load(bad.to_str().unwrap(), "walker").unwrap_err().to_string();
    assert!(err.contains("near") && err.contains("cmsprl-gaps-bad"), "{err}");
    std::fs::remove_file(&bad).unwrap();
}

#[test]
fn each_stair_centre_pays_up_to_twenty() {
    let mut e = env("cheetah", "stairs");
    e.reset(1).unwrap();
    let Layout::Stairs { steps, centres } = e.course().layout.clone() else { panic!() };
    let mut total = 0.0;
    for (i, c) in centres.iter().enumerate() {
        // Just past the centre, standing on that step.
        teleport(&mut e, c + 0.02, steps[i][2] + 0.7, 0.0);
        let s = e.step(&[0.0; 6]).unwrap();
        assert!(!s.terminated, "fell on step {i}");
        total += s.reward;
    }
    teleport(&mut e, steps[19][1] + 2.0, 0.7, 0.0);
    total += e.step(&[0.0; 6]).unwrap().reward;
    assert_eq!(total, 20.0);
    // The height in s is above the step below, not above z = 0.
    teleport(&mut e, centres[9] + 0.02, steps[9][2] + 0.7, 0.0);
    let s = e.step(&[0.0; 6]).unwrap();
    assert!(s.obs[0] < 1.0, "height in s {} should be above the step (~0.6), not above z = 0 (~2.6)", s.obs[0]);
}

#[test]
fn vtrack_pays_steps_within_a_tenth_of_the_target_speed() {
    let mut e = env("cheetah", "vtrack");
    let reset = e.reset(3).unwrap();
    let target = reset.task_features[0] as f64;
    assert!((0.5..=4.0).contains(&target));
    assert_eq!(reset.task_features[1], 1.0);
    // In the air at exactly the target speed: ballistic, so the torso keeps it.
    teleport(&mut e, 0.0, 3.0, target);
    let s = e.step(&[0.0; 6]).unwrap();
    assert_eq!(s.reward, 1.0, "speed {} vs target {target}", s.info.forward_velocity());
    teleport(&mut e, 0.0, 3.0, target + 0.5);
    assert_eq!(e.step(&[0.0; 6]).unwrap().reward, 0.0);
}

#[test]
fn reaching_a_goal_pays_and_a_new_target_appears() {
    let mut e = env("cheetah", "goals");
    e.reset(2).unwrap();
    let target = e.goal().unwrap();
    let distance = target.position.x - e.sim().world().center_of_mass().x;
    assert!((1.0..=3.0 + 0.3).contains(&distance), "target {distance} m ahead");
    assert_eq!(target.velocity.norm(), 0.0, "the first target is still");
    // Place the robot in the air so that its COM sits on the target (no horizontal momentum).
    let root_x = e.sim().world().torso_pose().translation.x;
    teleport(&mut e, root_x, 3.0, 0.0);
    let offset = e.sim().world().center_of_mass().x - root_x;
    teleport(&mut e, target.position.x - offset, 3.0, 0.0);
    let s = e.step(&[0.0; 6]).unwrap();
    assert_eq!((s.reward, s.info.score), (1.0, 1));
    let next = e.goal().unwrap();
    assert_ne!(next.position, target.position);
    assert!(next.position.x > e.sim().world().center_of_mass().x, "planar targets appear ahead");
    assert!((next.velocity.norm() - 0.2).abs() < 1e-12, "every other target drifts at 0.2 m/s");
}

#[test]
fn a_fall_ends_with_minus_one_and_is_not_scored() {
    let mut e = env("walker", "hurdles");
    e.reset(0).unwrap();
    // Torso low: below the walker's fall height of 0.9 m.
    teleport(&mut e, 0.0, 0.6, 0.0);
    let s = e.step(&[0.0; 6]).unwrap();
    assert!(
        s.terminated
            && s.info.robot.unwrap().fell
            && s.reward == -1.0
            && s.info.score == 0
            && s.info.episode_return == -1.0
    );
}

#[test]
fn a_cheetah_resting_on_its_back_has_fallen() {
    // On its back the torso rests at about 0.126 m (MuJoCo and rapier alike), so the rule's height
    // must be above that (docs/robots.md "Fall rules").
    let mut e = env("cheetah", "hurdles");
    e.reset(0).unwrap();
    let mut state: State = e.sim().world().state();
    state.qvel.iter_mut().for_each(|v| *v = 0.0);
    state.qpos[1] = 0.4;
    state.qpos[2] = std::f64::consts::PI;
    e.sim_mut().world_mut().set_state(&state).unwrap();
    let mut fell = false;
    for _ in 0..40 {
        let s = e.step(&[0.0; 6]).unwrap();
        if s.terminated {
            fell = s.info.robot.unwrap().fell && s.reward == -1.0;
            break;
        }
    }
    let z = e.sim().world().torso_pose().translation.z;
    assert!(fell, "a cheetah on its back (torso z {z:.3}) must end the episode");
    // Upright and standing it has not fallen.
    e.reset(0).unwrap();
    teleport(&mut e, 0.0, 0.7, 0.0);
    assert!(!e.step(&[0.0; 6]).unwrap().terminated);
}

#[test]
fn malformed_task_files_name_the_file_key_and_value() {
    let dir = std::env::temp_dir().join(format!("cmsprl-task-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = include_str!("../tasks/hurdles.toml");
    let cases: [(&str, String, &str); 9] = [
        // A mangled robots list: empty, a blank, a repeated or an unknown name (named file-less before).
        ("no_robots", base.replacen("robots = [", "robots = [] # [", 1), "robots"),
        ("blank_robot", base.replacen("robots = [", "robots = [\" \", ", 1), "robots"),
        ("twice", base.replacen("robots = [", "robots = [\"cheetah\", ", 1), "cheetah"),
        ("other_robots", base.replacen("robots = [", "robots = [\"hexapod\"] # [", 1), "hexapod"),
        ("negative", base.replace("half_size_x = 0.05", "half_size_x = -0.05"), "half_size_x"),
        ("empty_range", base.replace("height = [0.1, 0.3]", "height = [0.3, 0.1]"), "height"),
        ("unknown_key", base.replace("half_size_y = 8.0", "half_size_y = 8.0\nbounciness = 2"), "bounciness"),
        ("wrong_type", base.replace("episode_steps = 1000", "episode_steps = \"long\""), "episode_steps"),
        ("bad_override", format!("{base}\n[overrides.cheetah]\nwidth = 3\n"), "overrides.cheetah.width"),
    ];
    for (name, text, key) in cases {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let err = TaskSpec::load(path.to_str().unwrap(), "cheetah").unwrap_err();
        let message = err.to_string();
        assert!(message.contains(&format!("{name}.toml")) && message.contains(key), "{name}: {message}");
        if matches!(name, "negative" | "empty_range" | "bad_override") {
            assert!(matches!(err, TaskError::Field { .. }), "{name}: {err:?}");
        }
    }
    // A valid variant is a new file, not new code.
    let path = dir.join("low_hurdles.toml");
    std::fs::write(&path, base.replace("height = [0.1, 0.3]", "height = [0.05, 0.1]")).unwrap();
    assert!(TaskSpec::load(path.to_str().unwrap(), "cheetah").is_ok());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn task_files_asking_for_more_than_the_machine_holds_are_refused_up_front() {
    let dir = std::env::temp_dir().join(format!("cmsprl-task-sizes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hurdles = include_str!("../tasks/hurdles.toml");
    let stairs = include_str!("../tasks/stairs.toml");
    let gaps = include_str!("../tasks/gaps.toml");
    // (file, text, key the error names, words of its limit)
    let cases: [(&str, String, &str, &str); 8] = [
        ("dense_hurdles", hurdles.replace("spacing = [3.0, 6.0]", "spacing = [0.01, 6.0]"), "course_end", "10000"),
        ("far_hurdles", hurdles.replace("course_end = 192.0", "course_end = 1e12"), "course_end", "10000"),
        ("many_stairs", stairs.replace("\nsteps = 10\n", "\nsteps = 1000000000\n"), "steps", "5000"),
        (
            "dense_gaps",
            gaps.replace("gap = [0.2, 0.7]", "gap = [0.005, 0.7]")
                .replace("platform = [0.5, 2.5]", "platform = [0.005, 2.5]"),
            "course_end",
            "10000",
        ),
        (
            "long_episode",
            hurdles.replace("episode_steps = 1000", "episode_steps = 1000000000000"),
            "episode_steps",
            "1000000",
        ),
        ("huge_hurdle", hurdles.replace("half_size_x = 0.05", "half_size_x = 1e300"), "half_size_x", "10000"),
        // A spacing below the rounding step of the positions it is added to would never advance.
        ("stuck_hurdles", hurdles.replace("spacing = [3.0, 6.0]", "spacing = [5e-13, 5e-13]"), "spacing", "0.001"),
        ("tall_stairs", stairs.replace("step_length = [0.5, 1.0]", "step_length = [0.5, 9000.0]"), "steps", "10000"),
    ];
    for (name, text, key, limit) in cases {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let err = TaskSpec::load(path.to_str().unwrap(), "cheetah").expect_err(name);
        let message = err.to_string();
        assert!(matches!(err, TaskError::Field { .. }), "{name}: {err:?}");
        assert!(
            message.contains(&format!("{name}.toml")) && message.contains(key) && message.contains(limit),
            "{name}: {message}"
        );
    }
    assert!(matches!(TaskSpec::load(Path::new("nope").to_str().unwrap(), "cheetah"), Err(TaskError::UnknownTask(_))));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn make_env_gives_every_environment_the_horizon_it_is_asked_for() {
    let model = Arc::new(RobotModel::load("cheetah").unwrap());
    let make = |task, horizon| cmsprl::task::make_env(model.clone(), task, horizon).unwrap();
    // Their own: the basic environment's default and the task file's `episode_steps`.
    assert_eq!(make("basic", None).horizon(), cmsprl::task::BasicEnvConfig::default().horizon);
    assert_eq!(make("hurdles", None).horizon(), TaskSpec::load("hurdles", "cheetah").unwrap().episode_steps);
    // Asked for: a task's episodes end there too (the parameter once held only for `basic`).
    for task in ["basic", "hurdles"] {
        let mut env = make(task, Some(7));
        assert_eq!(env.horizon(), 7, "{task}");
        env.reset(0).unwrap();
        let zero = vec![0.0f32; env.action_dim()];
        let ends: Vec<bool> = (0..7).map(|_| env.step(&zero).map(|s| s.terminated || s.truncated).unwrap()).collect();
        assert_eq!(ends, [false, false, false, false, false, false, true], "{task}");
    }
    let err = cmsprl::task::make_env(model.clone(), "gaps", Some(0)).err().unwrap();
    assert!(err.to_string().contains("gaps") && err.to_string().contains("0 control steps"), "{err}");
}

#[test]
fn overrides_are_checked_for_every_robot_merged_table_by_table_and_named_in_errors() {
    let dir = std::env::temp_dir().join(format!("cmsprl-task-overrides-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hurdles = include_str!("../tasks/hurdles.toml");
    let gaps = include_str!("../tasks/gaps.toml");
    let load = |name: &str, text: String, robot: &str| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        TaskSpec::load(path.to_str().unwrap(), robot)
    };
    let key_of = |err: TaskError| match err {
        TaskError::Field { key, .. } => key,
        other => panic!("{other:?}"),
    };
    // The Walker's bad override shows when the Cheetah loads the file, not only when the Walker does;
    // its error names the override, not the base key (which is fine).
    let bad_walker = format!("{hurdles}\n[overrides.walker]\nheight = [0.3, 0.1]\n");
    assert_eq!(key_of(load("bad_walker", bad_walker.clone(), "cheetah").unwrap_err()), "overrides.walker.height");
    assert_eq!(key_of(load("bad_walker", bad_walker, "walker").unwrap_err()), "overrides.walker.height");
    // A table is overridden key by key: the Walker's spacing alone, the rest of the layout the file's.
    let spacing = format!("{hurdles}\n[overrides.walker.layout]\nspacing = [4.0, 7.0]\n");
    let cmsprl::task::TaskKind::Hurdles(walker) = load("spacing", spacing.clone(), "walker").unwrap().kind else {
        panic!()
    };
    let cmsprl::task::TaskKind::Hurdles(cheetah) = load("spacing", spacing, "cheetah").unwrap().kind else { panic!() };
    assert_eq!((walker.layout.spacing, walker.layout.course_end), ([4.0, 7.0], cheetah.layout.course_end));
    assert_eq!(cheetah.layout.spacing, [3.0, 6.0]);
    let typo = format!("{hurdles}\n[overrides.walker.layout]\nspasing = [4.0, 7.0]\n");
    assert_eq!(key_of(load("typo", typo, "cheetah").unwrap_err()), "overrides.walker.layout.spasing");
    // The layout's keys are named with their table.
    let short = hurdles.replace("course_end = 192.0", "course_end = 0.5");
    assert_eq!(key_of(load("short", short, "cheetah").unwrap_err()), "layout.course_end");
    // A Gaps start platform must lie under the robot's start (x = 0), and the course go beyond it.
    for (name, text, key) in [
        ("flat_start", gaps.replace("start_platform = [-8.0, 4.0]", "start_platform = [4.0, 4.0]"), "start_platform"),
        ("behind", gaps.replace("start_platform = [-8.0, 4.0]", "start_platform = [-8.0, -1.0]"), "start_platform"),
        ("no_gaps", gaps.replace("course_end = 192.0", "course_end = 0.0"), "course_end"),
    ] {
        assert_eq!(key_of(load(name, text, "cheetah").unwrap_err()), key, "{name}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
