//! The command line on published robots' quirks (issue 26): `inspect` prints the derived companion's
//! warnings; `rollout` simulates a robot of one body and names what went first in a blow-up;
//! `pretrain` refuses a robot no update could learn on, saying why, and takes `--package-path`.
//! Fixtures: tests/data/derived/.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/derived").join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-robot-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The `cmsprl` binary run in `dir`: (success, stdout, stderr).
fn cli(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cmsprl")).args(args).current_dir(dir).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn inspect_prints_every_guessed_or_missing_motor() {
    let (ok, out, err) =
        cli(Path::new(env!("CARGO_MANIFEST_DIR")), &["inspect", "--robot", data("motors.urdf").to_str().unwrap()]);
    assert!(ok, "{err}");
    for joint in ["spin", "gazebo", "locked", "ball"] {
        assert!(out.contains(&format!("warning: joint[name={joint}]")), "{joint}: {out}");
    }
}

#[test]
fn rollout_simulates_a_robot_of_one_body_and_pretrain_refuses_it() {
    // It exited 101: "nothing in it moves, so rapier makes no multibody of it".
    let dir = scratch("lone");
    let robot = data("lone_body.urdf");
    let (ok, out, err) = cli(&dir, &["rollout", "--robot", robot.to_str().unwrap(), "--root", "free", "--steps", "20"]);
    assert!(ok && out.contains("physics blow-ups 0"), "{out}{err}");
    // Pre-training refuses it: there is nothing to act on.
    let (ok, _, err) =
        cli(&dir, &["pretrain", "--robot", robot.to_str().unwrap(), "--preset", "quick", "--name", "lone"]);
    assert!(!ok && err.contains("has no actuator"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn rollout_names_what_went_first_in_its_first_blow_up() {
    let dir = scratch("ankle");
    let robot = data("ankle_blowup.toml");
    let (ok, out, err) =
        cli(&dir, &["rollout", "--robot", robot.to_str().unwrap(), "--policy", "zero", "--steps", "3"]);
    assert!(
        ok && out.contains("first blow-up: episode 1, control step 1: joint `ankle` (moving body `foot`)"),
        "{out}{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pretrain_refuses_a_robot_on_which_no_update_could_run() {
    // Its fall rule holds from the start: every episode ends at its first control step. The quick
    // preset "succeeded" on it with 12 env steps and 0 updates.
    let dir = scratch("no-update");
    let robot = data("falls_at_once.toml");
    let (ok, out, err) =
        cli(&dir, &["pretrain", "--robot", robot.to_str().unwrap(), "--preset", "quick", "--name", "f"]);
    assert!(!ok, "{out}");
    assert!(
        err.contains("ended within one control step") && err.contains("5 fell") && err.contains("no update could"),
        "{err}"
    );
    assert!(err.contains("fall rule"), "says why: {err}");
    assert!(!dir.join("runs/f/metrics.csv").exists(), "refused before training");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pretrain_takes_package_path_like_the_other_commands() {
    // A robot whose torso collides as a mesh found through package://blocks (the mesh error says "pass
    // --package-path", which pretrain did not have).
    let dir = scratch("package");
    std::fs::create_dir_all(dir.join("pkgs/blocks/meshes")).unwrap();
    let mut obj = String::new();
    for x in [-0.2, 0.2] {
        for y in [-0.1, 0.1] {
            for z in [-0.05, 0.05] {
                obj.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
    }
    std::fs::write(dir.join("pkgs/blocks/meshes/block.obj"), obj).unwrap();
    let urdf = std::fs::read_to_string(data("bent_quad.urdf")).unwrap().replace(
        r#"<geometry><box size="0.4 0.2 0.1"/></geometry>"#,
        r#"<geometry><mesh filename="package://blocks/meshes/block.obj"/></geometry>"#,
    );
    assert!(urdf.contains("package://blocks"));
    std::fs::write(dir.join("mesh_quad.urdf"), urdf).unwrap();
    let args = ["pretrain", "--robot", "mesh_quad.urdf", "--preset", "quick", "--episodes", "1", "--name", "m"];
    let (ok, _, err) = cli(&dir, &args);
    assert!(!ok && err.contains("package://blocks") && err.contains("--package-path"), "without it: {err}");
    let (ok, out, err) = cli(&dir, &[&args[..], &["--package-path", "pkgs"]].concat());
    assert!(ok, "{out}{err}");
    assert!(out.contains("1 episodes"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn inspect_writes_an_mjcf_robots_companion_that_loads_back_and_refuses_one_that_has_its_own() {
    let dir = scratch("mjcf-companion");
    let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mjcf/walker.xml");
    let out = dir.join("walker-pd.toml");
    let (ok, stdout, err) = cli(
        &dir,
        &["inspect", "--robot", xml.to_str().unwrap(), "--actuation", "pd", "--write-companion", out.to_str().unwrap()],
    );
    assert!(ok && stdout.contains("wrote the companion read from"), "{err}");
    // The written companion names the .xml and is the same robot, on PD servos as asked.
    let back = cmsprl::robot::RobotModel::load(out.to_str().unwrap()).unwrap();
    let direct = cmsprl::robot::RobotModel::load(xml.to_str().unwrap()).unwrap();
    assert_eq!((back.action_dim(), back.obs_dim()), (direct.action_dim(), direct.obs_dim()));
    assert!(back.actuators.iter().all(|a| matches!(a, cmsprl::robot::Actuator::Pd { .. })), "{:?}", back.actuators);
    // A built-in robot has its companion already: refused, saying so, instead of silently ignored.
    let (ok, _, err) = cli(&dir, &["inspect", "--robot", "cheetah", "--write-companion", out.to_str().unwrap()]);
    assert!(!ok && err.contains("--write-companion is for a bare .urdf or a MuJoCo .xml"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
