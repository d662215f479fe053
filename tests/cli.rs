//! The command line end to end, as a user runs it: pre-train a module (`quick`), train a task on it
//! and the SAC baseline, evaluate both, and the inspection commands. Runs in a temporary folder.

use std::path::Path;
use std::process::Command;

fn run(dir: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cmsprl")).args(args).current_dir(dir).output().expect("run cmsprl");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "cmsprl {args:?} failed:\n{text}");
    text
}

/// Runs a command that must fail; returns its error output.
fn fails(dir: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cmsprl")).args(args).current_dir(dir).output().expect("run cmsprl");
    assert!(!out.status.success(), "cmsprl {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn pretrain_train_and_eval_end_to_end() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pretrained = run(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--name", "pre"]);
    // Off a terminal (here, a pipe) progress comes as plain lines, the last at 100 %.
    assert!(pretrained.contains(" episodes (100.0 %)"), "{pretrained}");
    // The end of a run sums its blow-ups (a cheetah has none).
    assert!(pretrained.contains("physics blow-ups: 0 in 0 of 12 episodes"), "{pretrained}");
    assert!(dir.join("runs/pre/motor_primitives").is_dir());
    // Every run folder gets its charts; `plot` draws chosen columns.
    assert!(dir.join("runs/pre/discriminator_accuracy.png").is_file() && dir.join("runs/pre/returns.png").is_file());
    let plotted = run(&dir, &["plot", "--run", "runs/pre", "--y", "sd_objective", "--out", "sd.png"]);
    assert!(plotted.contains("sd.png") && dir.join("sd.png").is_file(), "{plotted}");
    let report = run(&dir, &["skills", "--run", "runs/pre", "--latent-skills", "4", "--episodes-per-skill", "1"]);
    assert!(report.contains("Spearman") && dir.join("runs/pre/skills.csv").is_file(), "{report}");
    run(
        &dir,
        &[
            "train", "--robot", "cheetah", "--task", "hurdles", "--skills", "runs/pre", "--preset", "quick", "--name",
            "hrl",
        ],
    );
    let eval = run(&dir, &["eval", "--run", "runs/hrl", "--episodes", "2"]);
    assert!(eval.contains("2 episodes: score"), "{eval}");
    let eval_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("runs/hrl/eval.json")).unwrap()).unwrap();
    assert_eq!(eval_json["scores"].as_array().unwrap().len(), 2);
    // The baseline on a task file of the user's (the shipped Gaps, copied).
    let gaps = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/gaps.toml")).unwrap();
    std::fs::write(dir.join("my-gaps.toml"), &gaps).unwrap();
    let sac: Vec<&str> =
        "train --robot walker --task my-gaps.toml --method sac --preset quick --name sac".split(' ').collect();
    let baseline = run(&dir, &sac);
    assert!(baseline.contains(" steps (100.0 %)"), "{baseline}");
    run(&dir, &["eval", "--run", "runs/sac", "--episodes", "2"]);
    // The task file edited since the run trained: its evaluation would be of another environment.
    std::fs::write(dir.join("my-gaps.toml"), gaps.replace("\"touching\"", "\"predicted\"")).unwrap();
    let err = fails(&dir, &["eval", "--run", "runs/sac", "--episodes", "2"]);
    assert!(err.contains("was trained on the task file") && err.contains("the environment changed"), "{err}");
    std::fs::write(dir.join("my-gaps.toml"), &gaps).unwrap();
    assert!(["return", "speed", "score"].iter().all(|c| dir.join(format!("runs/sac/{c}.png")).is_file()));
    // A module pre-trained on one robot is refused for another.
    let err =
        fails(&dir, &["train", "--robot", "walker", "--task", "hurdles", "--skills", "runs/pre", "--preset", "quick"]);
    assert!(err.contains("pre-trained on cheetah"), "{err}");
    // A trained run is neither overwritten nor continued as another run.
    let err = fails(&dir, &sac);
    assert!(err.contains("already holds a trained run") && err.contains("--resume"), "{err}");
    let mut other_task = sac.to_vec();
    other_task[4] = "hurdles";
    other_task.push("--resume");
    let err = fails(&dir, &other_task);
    assert!(err.contains("run.json: task is my-gaps.toml, not hurdles"), "{err}");
    let mut resumed = sac.to_vec();
    resumed.push("--resume");
    run(&dir, &resumed);
    // --episodes changes a preset's budget: one metrics row per episode.
    let rows = |run_name: &str| {
        std::fs::read_to_string(dir.join(format!("runs/{run_name}/metrics.csv"))).unwrap().lines().count() - 1
    };
    run(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--episodes", "3", "--name", "pre3"]);
    assert_eq!(rows("pre3"), 3);
    // A pre-trained module is not overwritten; a changed budget gets its own default folder.
    let err = fails(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--name", "pre"]);
    assert!(err.contains("already holds a pre-training run") && err.contains("--name"), "{err}");
    run(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--episodes", "2"]);
    assert_eq!(rows("cms-prl-cheetah-quick-2ep-seed0"), 2);
    let hrl3 = [
        "train", "--robot", "cheetah", "--task", "gaps", "--skills", "runs/pre", "--preset", "quick", "--name", "hrl3",
    ];
    run(&dir, &[&hrl3[..], &["--episodes", "3"]].concat());
    assert_eq!(rows("hrl3"), 3);
    let mut hrl0 = hrl3.to_vec();
    hrl0[10] = "hrl0";
    let err = fails(&dir, &[&hrl0[..], &["--episodes", "0"]].concat());
    assert!(err.contains("episodes"), "{err}");
    // `train-sac` protects its runs the same way, and a resumed run keeps its first config.json.
    let sac_basic = [
        "train-sac",
        "--robot",
        "cheetah",
        "--steps",
        "60",
        "--horizon",
        "20",
        "--random-steps",
        "20",
        "--hidden-width",
        "8",
        "--hidden-depth",
        "1",
        "--batch-size",
        "8",
        "--eval-every",
        "0",
        "--name",
        "basic",
    ];
    run(&dir, &sac_basic);
    let err = fails(&dir, &sac_basic);
    assert!(err.contains("already holds a trained run") && err.contains("--resume"), "{err}");
    let config_before = std::fs::read_to_string(dir.join("runs/basic/config.json")).unwrap();
    let mut longer = sac_basic.to_vec();
    longer[4] = "80";
    longer.push("--resume");
    run(&dir, &longer);
    assert_eq!(std::fs::read_to_string(dir.join("runs/basic/config.json")).unwrap(), config_before);
    assert_eq!(rows("basic"), 4);
    // Pre-training resumes and extends; a --config file sets any field, and a typo names file and key.
    run(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--episodes", "2", "--name", "pr"]);
    run(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--episodes", "3", "--name", "pr", "--resume"]);
    assert_eq!(rows("pr"), 3);
    let err = fails(&dir, &["pretrain", "--robot", "walker", "--preset", "quick", "--name", "pr", "--resume"]);
    assert!(err.contains("run.json: robot is cheetah, not walker"), "{err}");
    std::fs::write(dir.join("two.toml"), "episodes = 2\nhorizon = 10\n").unwrap();
    run(&dir, &["pretrain", "--robot", "cheetah", "--preset", "quick", "--config", "two.toml", "--name", "cfg"]);
    assert_eq!(rows("cfg"), 2);
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("runs/cfg/config.json")).unwrap()).unwrap();
    assert_eq!(config["pretrain"]["horizon"], 10);
    // A run records its arithmetic: the fastest this CPU has unless --precision says otherwise.
    let fastest = cmsprl::nn::Precision::fastest().name();
    assert_eq!(config["pretrain"]["sac"]["precision"], fastest);
    let said = run(&dir, &["pretrain", "--preset", "quick", "--episodes", "2", "--precision", "f32", "--name", "f32"]);
    assert!(said.contains("arithmetic: f32"), "{said}");
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("runs/f32/config.json")).unwrap()).unwrap();
    assert_eq!(config["pretrain"]["sac"]["precision"], "f32");
    let err = fails(&dir, &["train-sac", "--precision", "f16", "--name", "f16"]);
    assert!(err.contains("--precision") && err.contains("(f32, bf16)"), "{err}");
    // A Table 5 activity set by name, in the config and the default folder name; a wrong name lists them.
    run(&dir, &["pretrain", "--preset", "quick", "--episodes", "2", "--activity", "severe-pd"]);
    let path = dir.join("runs/cms-prl-cheetah-quick-2ep-severe-pd-seed0/config.json");
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(config["pretrain"]["activity"], serde_json::json!({"dopamine": 0.0, "k1": 1.0, "k2": 1.0}));
    let err = fails(&dir, &["pretrain", "--preset", "quick", "--activity", "parkinson"]);
    assert!(err.contains("--activity") && err.contains("severe-hd, mild-hd, normal, mild-pd, severe-pd"), "{err}");
    // A flag the method does not use is refused, not recorded in the folder's name.
    let err = fails(&dir, &["pretrain", "--preset", "quick", "--method", "diayn-c", "--activity", "severe-pd"]);
    assert!(err.contains("--activity: diayn-c does not weigh r^m by h(z)"), "{err}");
    let err = fails(&dir, &["pretrain", "--preset", "quick", "--method", "aps", "--sd-form", "unit"]);
    assert!(err.contains("--sd-form: aps has no SD objective"), "{err}");
    std::fs::write(dir.join("typo.toml"), "episodez = 2\n").unwrap();
    let err = fails(&dir, &["pretrain", "--preset", "quick", "--config", "typo.toml", "--name", "typo"]);
    assert!(err.contains("typo.toml") && err.contains("episodez"), "{err}");
    // Sizes a machine cannot hold are errors naming the setting, not aborts.
    for (flag, value, setting) in
        [("--batch-size", "1000000000", "batch_size"), ("--hidden-depth", "100000", "hidden_depth")]
    {
        let err = fails(&dir, &["train-sac", "--robot", "cheetah", flag, value, "--name", "huge"]);
        assert!(err.contains(setting), "{flag}: {err}");
    }
    let err = fails(&dir, &["eval", "--run", "runs/hrl", "--episodes", "0"]);
    assert!(err.contains("--episodes 0"), "{err}");
    // A run name is one folder under runs/.
    let err = fails(&dir, &["pretrain", "--preset", "quick", "--name", "../outside"]);
    assert!(err.contains("one folder name under runs/"), "{err}");
    assert!(!dir.join("outside").exists() && !dir.join("runs/typo").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn inspection_commands_describe_robots_and_tasks() {
    let dir = std::env::temp_dir();
    let inspect = run(&dir, &["inspect", "--robot", "humanoid"]);
    assert!(inspect.contains("observation dim 149") && inspect.contains("actuators (21)"), "{inspect}");
    let tasks = run(&dir, &["tasks"]);
    assert!(tasks.contains("limbos") && tasks.contains("walker, humanoid"), "{tasks}");
    let task = run(&dir, &["inspect", "--robot", "walker", "--task", "limbos"]);
    assert!(task.contains("s^e dim 3"), "{task}");
    let bad = Command::new(env!("CARGO_BIN_EXE_cmsprl")).args(["inspect", "--robot", "nosuchrobot"]).output().unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("unknown robot"));
}

/// A two-legged walker-to-be with no floating joint in its URDF (as many published legged robots):
/// a box torso and two legs on hips about y.
const BIPED: &str = r#"<robot name="biped">
  <link name="torso"><inertial><mass value="3"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><geometry><box size="0.3 0.2 0.1"/></geometry></collision></link>
  <link name="left"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <link name="right"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><capsule radius="0.02" length="0.2"/></geometry></collision></link>
  <joint name="left_hip" type="revolute"><origin xyz="0 0.08 -0.05"/><parent link="torso"/><child link="left"/>
    <axis xyz="0 1 0"/><limit lower="-0.8" upper="0.8" effort="8" velocity="10"/></joint>
  <joint name="right_hip" type="revolute"><origin xyz="0 -0.08 -0.05"/><parent link="torso"/><child link="right"/>
    <axis xyz="0 1 0"/><limit lower="-0.8" upper="0.8" effort="8" velocity="10"/></joint>
</robot>"#;

#[test]
fn pretrain_takes_a_bare_urdf_with_the_root_it_is_told() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-bare-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("biped.urdf"), BIPED).unwrap();
    let args = ["pretrain", "--robot", "biped.urdf", "--root", "free", "--preset", "quick", "--episodes", "2"];
    run(&dir, &args);
    // The run is named by the file's stem; its derived companion, written beside the module, holds the
    // root free and names the URDF by its absolute path, and the module names the companion.
    let folder = dir.join("runs/cms-prl-biped-quick-2ep-seed0");
    let companion = std::fs::read_to_string(folder.join("robot.toml")).unwrap();
    assert!(companion.contains("kind = \"free\""), "{companion}");
    let urdf = dir.join("biped.urdf").canonicalize().unwrap();
    assert!(companion.contains(&format!("urdf = \"{}\"", urdf.display())), "{companion}");
    let manifest = std::fs::read_to_string(folder.join("motor_primitives/manifest.json")).unwrap();
    assert!(manifest.contains("runs/cms-prl-biped-quick-2ep-seed0/robot.toml"), "{manifest}");
    // Later stages load the same robot from the module's record.
    run(
        &dir,
        &["skills", "--run", "runs/cms-prl-biped-quick-2ep-seed0", "--latent-skills", "2", "--episodes-per-skill", "1"],
    );
    // Resuming with another root would be another robot; --root is for a bare URDF only.
    let mut other = args.to_vec();
    other[4] = "fixed";
    other.extend(["--resume", "--name", "cms-prl-biped-quick-2ep-seed0"]);
    let err = fails(&dir, &other);
    assert!(err.contains("robot.toml holds another robot's companion"), "{err}");
    let err = fails(&dir, &["pretrain", "--robot", "cheetah", "--root", "free", "--preset", "quick"]);
    assert!(err.contains("--root is for a bare .urdf"), "{err}");
    // `inspect --task` describes the robot the flags make: a free root observes its height, attitude
    // and velocities, so s grows past the fixed root's. (The built-in tasks name their robots; a
    // user's robot runs a copy that names it.)
    let hurdles = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tasks/hurdles.toml")).unwrap();
    let robots = hurdles.lines().find(|l| l.starts_with("robots = ")).unwrap();
    std::fs::write(dir.join("hurdles.toml"), hurdles.replace(robots, "robots = [\"biped\"]")).unwrap();
    let s_dim = |root: &str| {
        let out = run(&dir, &["inspect", "--robot", "biped.urdf", "--root", root, "--task", "hurdles.toml"]);
        let dim = out.split("s dim ").nth(1).and_then(|t| t.split(',').next()).map(str::to_string);
        dim.and_then(|d| d.parse::<usize>().ok()).unwrap_or_else(|| panic!("{out}"))
    };
    assert!(s_dim("free") > s_dim("fixed"), "free {} fixed {}", s_dim("free"), s_dim("fixed"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn runs_on_a_robot_that_blows_up_stop_naming_the_robot_and_joint() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-blowup-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Every reset of this robot blows up (tests/data/blowup/tiny.toml). Pre-training and SAC used to
    // train on it without a word; now each stops once more than half of 20 episodes blew up.
    let robot = format!("{}/tests/data/blowup/tiny.toml", env!("CARGO_MANIFEST_DIR"));
    let small = ["--batch-size", "4", "--hidden-width", "8", "--random-steps", "4", "--eval-every", "0"];
    for (name, args) in [
        ("p", vec!["pretrain", "--robot", &robot, "--preset", "quick", "--name", "p"]),
        ("s", [vec!["train-sac", "--robot", &robot, "--steps", "100", "--name", "s"], small.to_vec()].concat()),
    ] {
        let err = fails(&dir, &args);
        assert!(err.contains("physics blew up in 11 of the last 20 episodes"), "{name}: {err}");
        let named = err.contains("joint `hip` (moving body") || err.contains("the root of body `torso`");
        assert!(err.contains("robot `tiny`") && named, "{name}: {err}");
        // Each episode's blow-up is in its row.
        let metrics = dir.join("runs").join(name).join("metrics.csv");
        let blowups = cmsprl::run::metrics::column(&metrics, "physics_blowups");
        assert_eq!(blowups, vec![1.0; 10], "{name}");
    }
    // A config file may tolerate more: with max_fraction = 1 the quick pre-training runs to its end.
    std::fs::write(dir.join("tolerant.toml"), "[blowups]\nmax_fraction = 1.0\n").unwrap();
    let args = ["pretrain", "--robot", &robot, "--preset", "quick", "--config", "tolerant.toml", "--name", "t"];
    let out = run(&dir, &args);
    assert!(out.contains("physics blow-ups: 12 in 12 of 12 episodes"), "{out}");
    // A rollout counts the blow-up and not where the blown-up body flew ("torso distance 1460 m").
    let out = run(&dir, &["rollout", "--robot", &robot, "--policy", "zero", "--steps", "1"]);
    assert!(out.contains("physics blow-ups 1, torso distance 0.000 m (episodes that blew up not counted)"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn config_files_are_bounded_as_flags_are_and_errors_name_file_and_field() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-bounds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // An evaluation of 2⁶³ − 1 episodes used to hang train-sac; a learning rate of 1e300 validated
    // and ended in a NaN critic loss. Each is refused up front, naming the file, the field, the value.
    let huge = "9223372036854775807";
    for (command, text, field, value) in [
        ("train-sac", format!("eval_episodes = {huge}\n"), "eval_episodes", huge),
        ("train-sac", "[sac]\nactor_lr = 1e300\n".to_string(), "actor_lr", "1000000"),
        ("train-sac", "[schedule.every_steps]\nevery = 1\nupdates = 10000000\n".into(), "schedule.updates", "10000000"),
        ("train-sac", "[blowups]\nwindow = 0\n".into(), "blowups.window", "0"),
        ("pretrain", "encoder_lr = 2.0\n".into(), "encoder_lr", "2"),
        ("pretrain", format!("episodes = {huge}\n"), "episodes", huge),
        ("train", format!("eval_episodes = {huge}\n"), "eval_episodes", huge),
        ("train", "updates_per_episode = 100000000\n".into(), "updates_per_episode", "100000000"),
    ] {
        std::fs::write(dir.join("c.toml"), text).unwrap();
        let mut args = vec![command, "--config", "c.toml"];
        if command == "train" {
            args.extend(["--robot", "cheetah", "--task", "hurdles", "--method", "sac"]);
        }
        let err = fails(&dir, &args);
        assert!(err.contains("c.toml") && err.contains(field) && err.contains(value), "{command} {field}: {err}");
    }
    // A method the file names and --method contradicts is refused (it ran the file's method in a
    // folder named after the flag's); alone, the file's method names the folder.
    std::fs::write(dir.join("c.toml"), "method = \"aps\"\nepisodes = 1\n").unwrap();
    let err = fails(&dir, &["pretrain", "--preset", "quick", "--config", "c.toml", "--method", "diayn-c"]);
    assert!(err.contains("--method diayn-c, but c.toml says method = aps"), "{err}");
    run(&dir, &["pretrain", "--preset", "quick", "--config", "c.toml"]);
    assert!(dir.join("runs/aps-cheetah-quick-seed0/motor_primitives").is_dir());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_resume_keeps_collect_ahead_and_says_when_its_budget_is_already_spent() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let args = |episodes: &'static str| ["pretrain", "--preset", "quick", "--episodes", episodes, "--name", "ca"];
    run(&dir, &[&args("2")[..], &["--collect-ahead"]].concat());
    // Without the flag a resume keeps the run's setting, as --collect-ahead's help says (it was refused).
    run(&dir, &[&args("3")[..], &["--resume"]].concat());
    let manifest = std::fs::read_to_string(dir.join("runs/ca/checkpoint/manifest.json")).unwrap();
    assert!(manifest.contains("\"collect_ahead\": true"), "{manifest}");
    // A smaller budget does not shorten the run, and says so (it showed "0/2 episodes (0.0 %)").
    let out = run(&dir, &[&args("2")[..], &["--resume"]].concat());
    assert!(out.contains("already done 3 episodes, more than the 2 asked for"), "{out}");
    assert!(out.contains("3/2 episodes"), "{out}");
    // With no budget given a resume goes on to the budget the run recorded (2), not the preset's 12;
    // so does the SAC baseline's (its steps), not the preset's episodes.
    run(&dir, &args("2").map(|a| if a == "ca" { "kb" } else { a }));
    let out = run(&dir, &["pretrain", "--preset", "quick", "--name", "kb", "--resume"]);
    assert!(out.contains("resuming to the budget the run recorded (episodes = 2)"), "{out}");
    let manifest = cmsprl::rl::checkpoint::read_manifest(&dir.join("runs/kb/checkpoint")).unwrap();
    assert_eq!(manifest.progress.episodes, 2);
    let sac = ["train", "--robot", "walker", "--task", "gaps", "--method", "sac", "--preset", "quick", "--name", "s"];
    run(&dir, &[&sac[..], &["--steps", "40"]].concat());
    let out = run(&dir, &[&sac[..], &["--resume"]].concat());
    assert!(out.contains("resuming to the budget the run recorded (total_steps = 40)"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_resume_refuses_another_runs_checkpoint_and_an_edited_robot_file() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-identity-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let small = ["--steps", "40", "--horizon", "20", "--random-steps", "20", "--hidden-width", "8"];
    let sac = |robot: &'static str, name: &'static str| {
        [&["train-sac", "--robot", robot, "--name", name][..], &small].concat()
    };
    // A Walker run's checkpoint copied into a Cheetah run's folder: the checkpoint names its robot
    // (this continued the walker under the cheetah's name).
    run(&dir, &sac("walker", "w"));
    run(&dir, &sac("cheetah", "c"));
    let (from, to) = (dir.join("runs/w/checkpoint"), dir.join("runs/c/checkpoint"));
    std::fs::remove_dir_all(&to).unwrap();
    std::fs::create_dir_all(&to).unwrap();
    for e in std::fs::read_dir(&from).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    let err = fails(&dir, &[&sac("cheetah", "c")[..], &["--resume"]].concat());
    assert!(err.contains("checkpoint/manifest.json: robot is walker, not cheetah"), "{err}");
    // A robot companion file edited in place between start and resume: named.
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    for f in ["walker.toml", "walker.urdf"] {
        std::fs::copy(models.join(f), dir.join(f)).unwrap();
    }
    run(&dir, &sac("walker.toml", "mine"));
    run(&dir, &[&sac("walker.toml", "mine")[..], &["--resume"]].concat());
    let text = std::fs::read_to_string(dir.join("walker.toml")).unwrap();
    std::fs::write(dir.join("walker.toml"), format!("{text}\n# edited\n")).unwrap();
    let err = fails(&dir, &[&sac("walker.toml", "mine")[..], &["--resume"]].concat());
    assert!(err.contains("run.json: robot_digest is walker.toml crc32") && err.contains("walker.urdf"), "{err}");
    // A task file edited in place between start and resume: named too.
    let tasks = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
    std::fs::copy(tasks.join("gaps.toml"), dir.join("gaps.toml")).unwrap();
    let task_run = ["train", "--robot", "walker", "--task", "gaps.toml", "--method", "sac", "--preset", "quick"];
    let task_run = [&task_run[..], &["--steps", "60", "--name", "task"]].concat();
    run(&dir, &task_run);
    let text = std::fs::read_to_string(dir.join("gaps.toml")).unwrap();
    std::fs::write(
        dir.join("gaps.toml"),
        format!(
            "{text}
# edited
"
        ),
    )
    .unwrap();
    let err = fails(&dir, &[&task_run[..], &["--resume"]].concat());
    assert!(err.contains("run.json: task_digest is gaps.toml crc32"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_flag_left_out_keeps_the_config_files_value() {
    let dir = std::env::temp_dir().join(format!("cmsprl-cli-layers-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // `--seed` and `--threads` used to overwrite the file's values with their defaults (0 and 2).
    // This file sets them at its top level, as files did before the `[run]` block: still read.
    std::fs::write(dir.join("c.toml"), "seed = 7\nthreads = 1\n").unwrap();
    let config = |folder: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join("runs").join(folder).join("config.json")).unwrap()).unwrap()
    };
    let settings = |c: &serde_json::Value| (c["run"]["seed"].as_u64(), c["run"]["threads"].as_u64());
    let small = ["--steps", "40", "--horizon", "20", "--random-steps", "20", "--hidden-width", "8"];
    run(&dir, &[&["train-sac", "--config", "c.toml"][..], &small].concat());
    let c = config("sac-cheetah-seed7");
    assert_eq!(settings(&c["train"]), (Some(7), Some(1)), "{c}");
    // A flag given wins over the file.
    run(&dir, &[&["train-sac", "--config", "c.toml", "--seed", "3", "--threads", "2"][..], &small].concat());
    let c = config("sac-cheetah-seed3");
    assert_eq!(settings(&c["train"]), (Some(3), Some(2)), "{c}");
    // Without the file, the defaults: seed 0, 2 threads.
    run(&dir, &[&["train-sac", "--name", "plain"][..], &small].concat());
    let c = config("plain");
    assert_eq!(settings(&c["train"]), (Some(0), Some(2)), "{c}");
    // Pre-training and task training take the file's seed and threads too, here in the block.
    std::fs::write(dir.join("p.toml"), "[run]\nseed = 5\nthreads = 1\n").unwrap();
    run(&dir, &["pretrain", "--preset", "quick", "--config", "p.toml", "--name", "pre"]);
    assert_eq!(settings(&config("pre")["pretrain"]), (Some(5), Some(1)));
    let task =
        ["train", "--robot", "walker", "--task", "gaps", "--method", "sac", "--preset", "quick", "--steps", "60"];
    run(&dir, &[&task[..], &["--config", "c.toml", "--name", "task"]].concat());
    let c = config("task");
    assert_eq!(settings(&c), (Some(7), Some(1)), "{c}");
    // --episodes wins over a file's budget in steps, which would otherwise stop the run; the two
    // flags together are refused.
    std::fs::write(dir.join("steps.toml"), "total_steps = 120\n").unwrap();
    let task = &task[..task.len() - 2];
    run(&dir, &[task, &["--config", "steps.toml", "--episodes", "1", "--name", "by-episode"]].concat());
    let c = config("by-episode");
    // The SAC baseline's record is its own config: one episode of the task's T steps, not 120.
    assert_eq!(c["total_steps"].as_u64(), c["episode_steps"].as_u64(), "{c}");
    assert_ne!(c["total_steps"].as_u64(), Some(120), "{c}");
    let err = fails(&dir, &[task, &["--episodes", "1", "--steps", "60"]].concat());
    assert!(err.contains("--steps") && err.contains("--episodes"), "{err}");
    // A file that gives a setting both ways is refused, naming it.
    std::fs::write(dir.join("both.toml"), "seed = 1\n[run]\nseed = 2\n").unwrap();
    let err = fails(&dir, &[&["train-sac", "--config", "both.toml"][..], &small].concat());
    assert!(err.contains("both.toml") && err.contains("run.seed"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
