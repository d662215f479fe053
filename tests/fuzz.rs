//! Seeded, bounded fuzzing of every file a user hands the project: the shipped URDFs and their
//! companion files, the task files, config files (`--config`), grid files, a SAC checkpoint and a
//! motor primitive module. Each case mutates one file once (truncation, a flipped bit, a deleted or
//! duplicated span, a number replaced by a huge, tiny or non-finite one) and loads it. The promise
//! kept: no panic and no abort; the load either fails with an error naming the file, or gives a
//! result that is usable (a robot that steps, a course that generates, a config that validates) and,
//! for checkpoints and modules (whose every byte is checksummed), identical to the unmutated one.

mod common;

use cmsprl::run::JobConfig;
use std::fs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use cmsprl::experiment::{Grid, StageKind};
use cmsprl::hrl::HrlConfig;
use cmsprl::physics::Terrain;
use cmsprl::rl::{Sac, TrainConfig, UpdateSchedule};
use cmsprl::robot::RobotModel;
use cmsprl::run::{Preset, config_file};
use cmsprl::skills::{Method, PretrainConfig, PretrainedModule};
use cmsprl::task::{Course, MAX_OBSTACLES, RobotSim, SimConfig, TaskSpec};

/// Numbers a mutation puts in place of one in the file.
const WILD_NUMBERS: [&str; 12] =
    ["1e308", "-1e308", "1e999", "nan", "NaN", "inf", "-inf", "18446744073709551616", "0", "-1", "1e-320", "-0"];

#[derive(Debug)]
enum Mutation {
    Truncate(usize),
    FlipBit(usize, u8),
    Delete(usize, usize),
    Duplicate(usize, usize),
    Number(usize, usize, &'static str),
}

/// Byte ranges of the numbers in `bytes` (a digit run with its sign, point and exponent).
fn numbers(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric());
        if starts {
            let start = if i > 0 && bytes[i - 1] == b'-' { i - 1 } else { i };
            let mut end = i;
            while end < bytes.len() && (bytes[end].is_ascii_digit() || b".eE+-".contains(&bytes[end])) {
                end += 1;
            }
            out.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

fn mutation(rng: &mut ChaCha8Rng, bytes: &[u8]) -> Mutation {
    let n = bytes.len().max(1);
    let span = |rng: &mut ChaCha8Rng| {
        let start = rng.random_range(0..n);
        (start, (start + rng.random_range(1..=64)).min(bytes.len()))
    };
    match rng.random_range(0..5) {
        0 => Mutation::Truncate(rng.random_range(0..n)),
        1 => Mutation::FlipBit(rng.random_range(0..n), 1 << rng.random_range(0..8)),
        2 => {
            let (a, b) = span(rng);
            Mutation::Delete(a, b)
        }
        3 => {
            let (a, b) = span(rng);
            Mutation::Duplicate(a, b)
        }
        _ => {
            let found = numbers(bytes);
            if found.is_empty() {
                return Mutation::Truncate(rng.random_range(0..n));
            }
            let (a, b) = found[rng.random_range(0..found.len())];
            Mutation::Number(a, b, WILD_NUMBERS[rng.random_range(0..WILD_NUMBERS.len())])
        }
    }
}

fn apply(bytes: &[u8], m: &Mutation) -> Vec<u8> {
    let mut out = bytes.to_vec();
    match *m {
        Mutation::Truncate(at) => out.truncate(at.min(bytes.len())),
        Mutation::FlipBit(at, bit) => {
            if at < out.len() {
                out[at] ^= bit;
            }
        }
        Mutation::Delete(a, b) => {
            out.drain(a.min(out.len())..b.min(out.len()));
        }
        Mutation::Duplicate(a, b) => {
            let copy = bytes[a.min(bytes.len())..b.min(bytes.len())].to_vec();
            out.splice(b.min(out.len())..b.min(out.len()), copy);
        }
        Mutation::Number(a, b, with) => {
            out.splice(a..b, with.bytes());
        }
    }
    out
}

/// What a case found wrong, if anything: `Err` names the problem.
type Verdict = Result<(), String>;

/// An error passes when it names the file (`name`: its file name) it was given.
fn names_file(err: &dyn std::fmt::Display, name: &str) -> Verdict {
    let message = err.to_string();
    if message.contains(name) { Ok(()) } else { Err(format!("the error does not name {name}: {message}")) }
}

/// Runs `cases` mutations of `file` (restored after each), judging each load with `judge`, and
/// returns the failures, each with its case.
fn fuzz(label: &str, seed: u64, file: &Path, cases: usize, judge: &mut dyn FnMut() -> Verdict) -> Vec<String> {
    let original = fs::read(file).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut failures = Vec::new();
    let mut unchanged = 0;
    for case in 0..cases {
        let m = mutation(&mut rng, &original);
        let mutated = apply(&original, &m);
        unchanged += usize::from(mutated == original);
        fs::write(file, mutated).unwrap();
        let verdict = catch_unwind(AssertUnwindSafe(&mut *judge)).unwrap_or_else(|p| {
            let what = p.downcast_ref::<String>().cloned().or(p.downcast_ref::<&str>().map(|s| s.to_string()));
            Err(format!("panicked: {}", what.unwrap_or_default()))
        });
        if let Err(why) = verdict {
            failures.push(format!("{label} case {case} ({m:?}): {why}"));
        }
    }
    fs::write(file, original).unwrap();
    // Not a fuzz of the file if most mutations leave it as it was.
    assert!(unchanged * 4 < cases, "{label}: {unchanged} of {cases} mutations changed nothing");
    failures
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-fuzz-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn report(failures: Vec<String>, cases: usize) {
    let shown: Vec<&String> = failures.iter().take(12).collect();
    assert!(failures.is_empty(), "{} of {cases} cases failed:\n{shown:#?}", failures.len());
}

/// A loaded robot is usable: it resets and takes 10 control steps of random actions (a blow-up is
/// reported, as the physics reports it, not a failure of the loader).
fn robot_steps(model: RobotModel) -> Verdict {
    let model = Arc::new(model);
    let mut sim = RobotSim::new(model.clone(), Terrain::flat(), SimConfig::default());
    if let Err(e) = sim.reset(0) {
        return Err(format!("a robot that loads does not reset: {e}"));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..10 {
        let action: Vec<f32> = (0..model.action_dim()).map(|_| rng.random_range(-1.0..1.0)).collect();
        if sim.control_step(&action).unwrap().blowup {
            break;
        }
    }
    Ok(())
}

#[test]
fn mutated_robot_files_load_or_name_the_file() {
    let dir = scratch("robots");
    let mut failures = Vec::new();
    let mut cases = 0;
    for (i, robot) in ["cheetah", "walker", "quadruped", "humanoid"].into_iter().enumerate() {
        let (urdf, companion) = (dir.join(format!("{robot}.urdf")), dir.join(format!("{robot}.toml")));
        fs::copy(format!("models/{robot}.urdf"), &urdf).unwrap();
        fs::copy(format!("models/{robot}.toml"), &companion).unwrap();
        let mut load = || match RobotModel::from_toml_file(&companion) {
            Ok(model) => robot_steps(model),
            Err(e) => names_file(&e, &format!("{robot}.")),
        };
        failures.extend(fuzz(&format!("{robot}.urdf"), 10 + i as u64, &urdf, 250, &mut load));
        failures.extend(fuzz(&format!("{robot}.toml"), 20 + i as u64, &companion, 80, &mut load));
        cases += 330;
    }
    report(failures, cases);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mutated_task_files_load_or_name_the_file() {
    let dir = scratch("tasks");
    let mut failures = Vec::new();
    let mut cases = 0;
    for (i, task) in cmsprl::task::BUILTIN_TASKS.into_iter().enumerate() {
        let path = dir.join(format!("{task}.toml"));
        fs::copy(format!("tasks/{task}.toml"), &path).unwrap();
        let robot = TaskSpec::robots_of(task).unwrap()[0].clone();
        let mut load = || match TaskSpec::load(path.to_str().unwrap(), &robot) {
            // A task that loads generates a course within the bounds, all of it finite.
            Ok(spec) => {
                let course = Course::generate(&spec, &mut ChaCha8Rng::seed_from_u64(0), true);
                let (pieces, finite) = (
                    course.terrain.pieces.len(),
                    course.terrain.pieces.iter().all(|p| p.pose.translation.vector.iter().all(|v| v.is_finite())),
                );
                let limit = 2 * MAX_OBSTACLES + 8;
                if pieces > limit || !finite {
                    Err(format!("{pieces} pieces (at most {limit}), finite: {finite}"))
                } else {
                    Ok(())
                }
            }
            // Every error names the file, a task for another robot's included.
            Err(e) => names_file(&e, &format!("{task}.toml")),
        };
        failures.extend(fuzz(task, 30 + i as u64, &path, 150, &mut load));
        cases += 150;
    }
    report(failures, cases);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mutated_config_and_grid_files_load_or_name_the_file() {
    let dir = scratch("configs");
    let mut failures = Vec::new();
    // --config files: each config written out whole, as a user would start one.
    let pretrain = PretrainConfig::preset(Preset::Default, Method::CmsPrl);
    let task = HrlConfig::preset(Preset::Default);
    let sac = TrainConfig::default();
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        fs::write(&path, text).unwrap();
        path
    };
    let p = write("pretrain.toml", toml::to_string(&pretrain).unwrap());
    failures.extend(fuzz("pretrain.toml", 40, &p, 150, &mut || {
        config_file(&pretrain, &p).map(|_| ()).or_else(|e| names_file(&e, "pretrain.toml"))
    }));
    let t = write("task.toml", toml::to_string(&task).unwrap());
    failures.extend(fuzz("task.toml", 41, &t, 150, &mut || {
        config_file(&task, &t).map(|_| ()).or_else(|e| names_file(&e, "task.toml"))
    }));
    let s = write("sac.toml", toml::to_string(&sac).unwrap());
    failures.extend(fuzz("sac.toml", 42, &s, 150, &mut || {
        config_file(&sac, &s).map(|_| ()).or_else(|e| names_file(&e, "sac.toml"))
    }));
    // Grid files: a grid that loads plans stages, each with a config that validates.
    for (i, name) in ["quick", "cheetah", "paper"].into_iter().enumerate() {
        let path = dir.join(format!("{name}.toml"));
        fs::copy(format!("grids/{name}.toml"), &path).unwrap();
        failures.extend(fuzz(name, 43 + i as u64, &path, 80, &mut || match Grid::load(
            &path,
            &dir.join("runs"),
            &dir.join("results"),
        ) {
            Ok(grid) if grid.stages.is_empty() => Err("a grid of no stages loaded".into()),
            Ok(grid) => grid.stages.iter().try_for_each(|stage| match &stage.kind {
                StageKind::Pretrain { config, .. } => config.validate().map_err(|e| format!("{}: {e}", stage.id)),
                StageKind::Task { spec, .. } => spec.config.validate().map_err(|e| format!("{}: {e}", stage.id)),
                StageKind::Eval { .. } => Ok(()),
            }),
            Err(e) => names_file(&e, &format!("{name}.toml")),
        }));
    }
    report(failures, 3 * 150 + 3 * 80);
    fs::remove_dir_all(&dir).unwrap();
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Everything a checkpoint restores: every state tensor of the agent (weights, targets, Adam
/// moments, log α) as bits, the whole manifest (counters, Adam steps, RNG state, config, replay
/// layout), the agent's counters and the replay buffer's columns.
#[derive(PartialEq)]
struct CheckpointContent {
    tensors: Vec<(String, Vec<usize>, Vec<u32>)>,
    manifest: cmsprl::rl::checkpoint::Manifest,
    agent: (u64, [u64; 4]),
    replay: Option<(usize, usize, Vec<Vec<u32>>)>,
}

fn checkpoint_content(dir: &Path) -> Result<CheckpointContent, cmsprl::rl::TrainError> {
    let (sac, _, manifest, replay): (Sac, _, _, _) = cmsprl::rl::load(dir)?;
    let tensors = sac.state_tensors().into_iter().map(|(n, s, d)| (n, s, bits(d))).collect();
    let replay = replay.map(|r| (r.capacity(), r.len(), r.columns().iter().map(|(_, _, d)| bits(d)).collect()));
    Ok(CheckpointContent { tensors, manifest, agent: (sac.updates(), sac.adam_steps()), replay })
}

#[test]
fn mutated_checkpoints_and_modules_are_refused_or_identical() {
    let mut failures = Vec::new();
    let mut cases = 0;
    // A small SAC checkpoint with its replay buffer.
    let run = scratch("checkpoint");
    let config = TrainConfig {
        sac: cmsprl::rl::SacConfig { hidden_width: 16, hidden_depth: 2, batch_size: 16, ..Default::default() },
        total_steps: 200,
        random_steps: 50,
        learning_starts: 50,
        schedule: UpdateSchedule::EverySteps { every: 4, updates: 1 },
        replay_capacity: 300,
        towers: None,
        episode_steps: None,
        run: cmsprl::run::RunSettings {
            eval_every: 0,
            eval_episodes: 1,
            checkpoint_every: 100,
            checkpoint_replay: true,
            seed: 5,
            threads: 1,
            blowups: Default::default(),
        },
    };
    let dir = run.join("checkpoint");
    cmsprl::rl::train(&mut common::PointMass::new(), &config, Some(&dir), false, &mut |_| Ok(())).unwrap();
    let clean = checkpoint_content(&dir).unwrap();
    assert!(clean.replay.is_some(), "the checkpoint holds its replay buffer");
    let manifest = cmsprl::rl::checkpoint::read_manifest(&dir).unwrap();
    let files =
        ["manifest.json".to_string(), manifest.model_file.clone(), manifest.replay.as_ref().unwrap().file.clone()];
    for (i, file) in files.iter().enumerate() {
        failures.extend(fuzz(file, 50 + i as u64, &dir.join(file), 150, &mut || match checkpoint_content(&dir) {
            Ok(content) if content == clean => Ok(()),
            Ok(_) => Err("loaded a checkpoint other than the one saved".into()),
            Err(e) => names_file(&e, &dir.join(file).display().to_string()),
        }));
        cases += 150;
    }
    // A motor primitive module from a short pre-training.
    let pre = scratch("module");
    cmsprl::skills::pretrain("cheetah", &common::tiny_pretrain(Method::CmsPrl).with_seed(3), &pre, false, &mut |_| {
        Ok(())
    })
    .unwrap();
    let module_dir = pre.join("motor_primitives");
    let module_content = |m: &PretrainedModule| {
        let mut out = bits(m.actor_params());
        out.extend(m.encoder.as_ref().map(|e| bits(e.learner().params())).unwrap_or_default());
        out.extend(m.discriminator.as_ref().map(|d| bits(d.learner().params())).unwrap_or_default());
        out.extend(m.aps_features.as_ref().map(|a| bits(a.learner().params())).unwrap_or_default());
        (out, serde_json::to_string(&m.manifest).unwrap())
    };
    let clean = module_content(&PretrainedModule::load(&module_dir).unwrap());
    for (i, file) in PretrainedModule::committed_files(&module_dir).unwrap().iter().enumerate() {
        failures.extend(fuzz(file, 60 + i as u64, &module_dir.join(file), 150, &mut || match PretrainedModule::load(
            &module_dir,
        ) {
            Ok(m) if module_content(&m) == clean => Ok(()),
            Ok(_) => Err("loaded a module other than the one saved".into()),
            Err(e) => names_file(&e, &module_dir.join(file).display().to_string()),
        }));
        cases += 150;
    }
    report(failures, cases);
    fs::remove_dir_all(&run).unwrap();
    fs::remove_dir_all(&pre).unwrap();
}
