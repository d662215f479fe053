//! Pre-training resumes exactly: a run stopped after a checkpoint and resumed (in a new
//! `Pretrainer`, as a new process would) ends with the same module, checkpoint and metrics rows, bit
//! for bit, as the run that never stopped; for a discriminator method and for APS, in Algorithm 1's
//! order and collecting ahead (whose checkpoints hold the episode rolled out ahead). A resume is
//! refused for another robot, method or seed, and a second process is refused while one owns the run.

use cmsprl::run::JobConfig;
use std::path::{Path, PathBuf};

use cmsprl::skills::{Method, PretrainConfig, SkillError, pretrain};

fn run_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-pretrain-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

mod common;

fn config(method: Method, episodes: u64) -> PretrainConfig {
    PretrainConfig {
        episodes,
        run: cmsprl::run::RunSettings { checkpoint_every: 2, ..common::tiny_pretrain(method).run },
        ..common::tiny_pretrain(method)
    }
}

fn ahead(method: Method, episodes: u64) -> PretrainConfig {
    PretrainConfig { collect_ahead: true, ..config(method, episodes) }
}

fn rows(dir: &Path) -> Vec<String> {
    common::deterministic_metrics(&dir.join("metrics.csv"))
}

fn file(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap()
}

/// The checkpoint's model and replay files (names carry the run id and the counters), with the run's
/// id (`run.json`'s, in names and headers) replaced by a placeholder of its length: two runs differ in
/// their ids, and in no other bit.
fn checkpoint_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let id = run_id(dir);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("checkpoint"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".safetensors"))
        .map(|n| (n.replace(&id, "RUN"), common::without(&file(&dir.join("checkpoint"), &n), &id)))
        .collect();
    out.sort();
    out
}

/// Stops a run of `config(7)` after its fourth episode's checkpoint, resumes it, and compares it with
/// the run that never stopped; then extends the finished run to `config(9)` and compares it with a
/// run that had 9 episodes from the start.
fn resumes_exactly(name: &str, config: impl Fn(u64) -> PretrainConfig) {
    let (whole, parts) = (run_dir(&format!("whole-{name}")), run_dir(&format!("parts-{name}")));
    pretrain("cheetah", &config(7).with_seed(3), &whole, false, &mut |_| Ok(())).unwrap();
    // Stopped while its fifth episode's row is handed on: the last checkpoint is at 4 episodes,
    // and metrics.csv already holds the fifth row, which the resumed run writes again.
    let err = pretrain("cheetah", &config(7).with_seed(3), &parts, false, &mut |r| {
        if r.episode == 4 { Err(SkillError::Stopped("test".into())) } else { Ok(()) }
    })
    .unwrap_err();
    assert!(matches!(err, SkillError::Stopped(_)), "{err}");
    assert_eq!(rows(&parts).len(), 1 + 5);
    let summary = pretrain("cheetah", &config(7).with_seed(3), &parts, true, &mut |_| Ok(())).unwrap();
    assert_eq!(summary.episodes, 7);
    assert_eq!(rows(&parts), rows(&whole), "{name}: metrics rows");
    let module = common::module_tensors;
    assert_eq!(module(&parts), module(&whole), "{name}: module tensors");
    assert_eq!(checkpoint_files(&parts), checkpoint_files(&whole), "{name}: checkpoint tensors and replay");
    // Extending a finished run: 2 more episodes from its checkpoint equal a 9-episode run.
    let longer = run_dir(&format!("longer-{name}"));
    pretrain("cheetah", &config(9).with_seed(3), &longer, false, &mut |_| Ok(())).unwrap();
    pretrain("cheetah", &config(9).with_seed(3), &parts, true, &mut |_| Ok(())).unwrap();
    assert_eq!(module(&parts), module(&longer), "{name}: extended run");
    for d in [whole, parts, longer] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn a_stopped_and_resumed_pretraining_is_the_uninterrupted_one_bit_for_bit() {
    for method in [Method::CmsPrl, Method::Aps] {
        resumes_exactly(&method.to_string(), |episodes| config(method, episodes));
    }
}

#[test]
fn collecting_ahead_resumes_exactly_and_gives_the_same_bits_on_one_thread_or_two() {
    for method in [Method::CmsPrl, Method::Aps] {
        resumes_exactly(&format!("{method}-ahead"), |episodes| ahead(method, episodes));
    }
    let dirs = ["in-order", "ahead-1", "ahead-2"].map(run_dir);
    pretrain("cheetah", &config(Method::CmsPrl, 5).with_seed(3), &dirs[0], false, &mut |_| Ok(())).unwrap();
    for (dir, threads) in dirs[1..].iter().zip([1, 2]) {
        let c = PretrainConfig {
            run: cmsprl::run::RunSettings { threads, ..ahead(Method::CmsPrl, 5).run },
            ..ahead(Method::CmsPrl, 5)
        };
        pretrain("cheetah", &c.clone().with_seed(3), dir, false, &mut |_| Ok(())).unwrap();
    }
    assert_eq!(common::module_tensors(&dirs[1]), common::module_tensors(&dirs[2]), "one thread or two");
    assert_eq!(rows(&dirs[1]), rows(&dirs[2]));
    // Another run: the policy that rolls out each episode is one episode older, and z comes from
    // the collector's own stream.
    assert_ne!(rows(&dirs[0]), rows(&dirs[1]));
    for d in dirs {
        std::fs::remove_dir_all(d).unwrap();
    }
}

fn run_id(dir: &Path) -> String {
    cmsprl::run::folder::RunStamp::of_folder(dir).unwrap().expect("run.json records a run id").run_id
}

/// `from`'s checkpoint in place of `to`'s, as a user copying folders around would leave it.
fn copy_checkpoint(from: &Path, to: &Path) {
    let target = to.join("checkpoint");
    std::fs::remove_dir_all(&target).unwrap();
    std::fs::create_dir_all(&target).unwrap();
    for e in std::fs::read_dir(from.join("checkpoint")).unwrap().flatten() {
        std::fs::copy(e.path(), target.join(e.file_name())).unwrap();
    }
}

#[test]
fn another_runs_checkpoint_is_refused_naming_the_field_or_the_run_id() {
    let ran = |robot: &str, c: PretrainConfig, seed, name: &str| {
        let dir = run_dir(name);
        pretrain(robot, &c.clone().with_seed(seed), &dir, false, &mut |_| Ok(())).unwrap();
        dir
    };
    let ours = ran("cheetah", config(Method::CmsPrl, 2), 0, "ours");
    // Another robot's, another seed's, another learning rate's checkpoint: the checkpoint's own
    // identity names the field, though `run.json` (this run's) agrees with the flags.
    let walker = ran("walker", config(Method::CmsPrl, 2), 0, "walker");
    copy_checkpoint(&ours, &walker);
    let err = pretrain("walker", &config(Method::CmsPrl, 3).with_seed(0), &walker, true, &mut |_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(err.contains("checkpoint/manifest.json: robot is cheetah, not walker"), "{err}");
    let seed = ran("cheetah", config(Method::CmsPrl, 2), 4, "seed4");
    copy_checkpoint(&seed, &ours);
    let err = pretrain("cheetah", &config(Method::CmsPrl, 3).with_seed(0), &ours, true, &mut |_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(err.contains("manifest.json: seed is 4, not 0"), "{err}");
    let mut fast = config(Method::CmsPrl, 2);
    fast.sac.actor_lr = 1e-3;
    let lr = ran("cheetah", fast, 0, "lr");
    copy_checkpoint(&lr, &ours);
    let err = pretrain("cheetah", &config(Method::CmsPrl, 3).with_seed(0), &ours, true, &mut |_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(err.contains("manifest.json: sac.actor_lr is 0.001, not 0.0003"), "{err}");
    // The same flags, another run: the run ids differ, and both are named.
    let twin = ran("cheetah", config(Method::CmsPrl, 2), 0, "twin");
    copy_checkpoint(&twin, &ours);
    let err = pretrain("cheetah", &config(Method::CmsPrl, 3).with_seed(0), &ours, true, &mut |_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&run_id(&twin)) && err.contains(&run_id(&ours)) && err.contains("another run"), "{err}");
    // Another run's tensor file of the same step under this checkpoint's name: refused on load.
    let own = ran("cheetah", config(Method::CmsPrl, 2), 0, "own");
    let manifest = |d: &Path| cmsprl::rl::checkpoint::read_manifest(&d.join("checkpoint")).unwrap();
    let (m, s) = (manifest(&own), manifest(&seed));
    assert_eq!(m.progress, s.progress, "the same step");
    assert_ne!(m.model_file, s.model_file, "file names carry the run id");
    std::fs::copy(seed.join("checkpoint").join(&s.model_file), own.join("checkpoint").join(&m.model_file)).unwrap();
    let err = pretrain("cheetah", &config(Method::CmsPrl, 3).with_seed(0), &own, true, &mut |_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&m.model_file) && err.contains("belongs to checkpoint"), "{err}");
    for d in [ours, walker, seed, lr, twin, own] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_robot_file_edited_between_start_and_resume_is_refused_naming_the_file() {
    let dir = run_dir("edited-robot");
    let robot = run_dir("edited-robot-files");
    std::fs::create_dir_all(&robot).unwrap();
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    for f in ["cheetah.toml", "cheetah.urdf"] {
        std::fs::copy(models.join(f), robot.join(f)).unwrap();
    }
    let toml = robot.join("cheetah.toml");
    let name = toml.display().to_string();
    pretrain(&name, &config(Method::CmsPrl, 2).with_seed(0), &dir, false, &mut |_| Ok(())).unwrap();
    // Unchanged, it resumes; its files edited in place, it is another robot.
    pretrain(&name, &config(Method::CmsPrl, 3).with_seed(0), &dir, true, &mut |_| Ok(())).unwrap();
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, format!("{text}\n# edited\n")).unwrap();
    let err =
        pretrain(&name, &config(Method::CmsPrl, 4).with_seed(0), &dir, true, &mut |_| Ok(())).unwrap_err().to_string();
    assert!(err.contains("run.json: robot_digest") && err.contains("cheetah.toml crc32"), "{err}");
    std::fs::write(&toml, &text).unwrap();
    let urdf = robot.join("cheetah.urdf");
    let original = std::fs::read_to_string(&urdf).unwrap();
    std::fs::write(&urdf, format!("{original}\n<!-- edited -->\n")).unwrap();
    let err =
        pretrain(&name, &config(Method::CmsPrl, 4).with_seed(0), &dir, true, &mut |_| Ok(())).unwrap_err().to_string();
    assert!(err.contains("robot_digest") && err.contains("cheetah.urdf crc32"), "{err}");
    for d in [dir, robot] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_resume_is_the_same_run_or_refused() {
    let dir = run_dir("identity");
    pretrain("cheetah", &config(Method::CmsPrl, 2).with_seed(0), &dir, false, &mut |_| Ok(())).unwrap();
    let again = pretrain("cheetah", &config(Method::CmsPrl, 2).with_seed(0), &dir, false, &mut |_| Ok(())).unwrap_err();
    assert!(again.to_string().contains("already holds a pre-training run"), "{again}");
    let seed = pretrain("cheetah", &config(Method::CmsPrl, 3).with_seed(1), &dir, true, &mut |_| Ok(())).unwrap_err();
    assert!(seed.to_string().contains("run.json: seed is 0, not 1"), "{seed}");
    let method = pretrain("cheetah", &config(Method::DiaynC, 3).with_seed(0), &dir, true, &mut |_| Ok(())).unwrap_err();
    assert!(method.to_string().contains("method is cms-prl, not diayn-c"), "{method}");
    let robot = pretrain("walker", &config(Method::CmsPrl, 3).with_seed(0), &dir, true, &mut |_| Ok(())).unwrap_err();
    assert!(robot.to_string().contains("robot is cheetah, not walker"), "{robot}");
    let fresh = run_dir("no-checkpoint");
    let err = pretrain("cheetah", &config(Method::CmsPrl, 2).with_seed(0), &fresh, true, &mut |_| Ok(())).unwrap_err();
    assert!(err.to_string().contains("no checkpoint"), "{err}");
    assert!(!fresh.exists(), "a refused resume leaves no folder");
    // While a run is in progress its folder is locked against a second owner.
    let busy = run_dir("busy");
    let err = pretrain("cheetah", &config(Method::CmsPrl, 2).with_seed(0), &busy, false, &mut |_| {
        let second =
            pretrain("cheetah", &config(Method::CmsPrl, 2).with_seed(0), &run_dir("other"), false, &mut |_| Ok(()));
        assert!(second.is_ok(), "another folder is free");
        let clash =
            pretrain("cheetah", &config(Method::CmsPrl, 2).with_seed(0), &busy, false, &mut |_| Ok(())).unwrap_err();
        Err(SkillError::Stopped(clash.to_string()))
    })
    .unwrap_err();
    assert!(err.to_string().contains("another process is running this run"), "{err}");
    for d in [dir, busy, run_dir("other")] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Rewrites the checkpoint manifest's JSON through `edit` and seals it again, as a deliberate edit
/// (not damage, which the seal finds) would leave it.
fn edit_manifest(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join("checkpoint").join("manifest.json");
    let mut value: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    cmsprl::run::unseal_json(&mut value).unwrap();
    edit(&mut value);
    std::fs::write(&path, cmsprl::run::seal_json(value)).unwrap();
}

#[test]
fn a_checkpoint_whose_skills_or_sizes_are_out_of_range_is_refused_before_anything_is_built() {
    // A run stopped after the checkpoint at 2 episodes, collecting ahead: the checkpoint holds the
    // episode rolled out during the second episode's updates.
    let stopped = |name: &str| {
        let dir = run_dir(name);
        let err = pretrain("cheetah", &ahead(Method::CmsPrl, 4).with_seed(0), &dir, false, &mut |r| {
            if r.episode == 2 { Err(SkillError::Stopped("test".into())) } else { Ok(()) }
        })
        .unwrap_err();
        assert!(matches!(err, SkillError::Stopped(_)), "{err}");
        dir
    };
    // Resumed with a larger budget: a refused resume must leave run.json as the run left it.
    let resume = |dir: &Path| {
        let record = file(dir, "run.json");
        let err = pretrain("cheetah", &ahead(Method::CmsPrl, 6).with_seed(0), dir, true, &mut |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert_eq!(file(dir, "run.json"), record, "a failed resume rewrote run.json");
        err
    };
    let num_skills = ahead(Method::CmsPrl, 4).num_skills;
    let cases: [(&str, Box<dyn Fn(&mut serde_json::Value)>, String); 3] = [
        (
            "z",
            Box::new(|m| m["job"]["collector"]["pending"]["z"] = 999.into()),
            format!("not below num_skills = {num_skills}"),
        ),
        ("steps", Box::new(|m| m["job"]["collector"]["pending"]["steps"] = 0.into()), "not in 1..=20".into()),
        (
            "skill",
            Box::new(|m| m["job"]["collector"]["pending"]["skill"] = serde_json::json!([0.5])),
            "values long".into(),
        ),
    ];
    for (field, edit, why) in cases {
        let dir = stopped(&format!("bad-pending-{field}"));
        edit_manifest(&dir, edit);
        let err = resume(&dir);
        assert!(err.contains(&format!("job.collector.pending.{field} is")) && err.contains(&why), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }
    // A replay row whose skill is no skill, in a replay file re-encoded with fresh checksums.
    let dir = stopped("bad-replay-z");
    let manifest = cmsprl::rl::checkpoint::read_manifest(&dir.join("checkpoint")).unwrap();
    let replay = dir.join("checkpoint").join(&manifest.replay.as_ref().expect("a pre-training keeps its replay").file);
    let (mut tensors, metadata) = cmsprl::run::tensor_file::decode(&std::fs::read(&replay).unwrap()).unwrap();
    tensors.get_mut("replay.extra").expect("the replay's extra columns").data[0] = num_skills as f32;
    let refs: Vec<_> = tensors
        .iter()
        .map(|(name, t)| cmsprl::run::tensor_file::TensorRef {
            name: name.clone(),
            shape: t.shape.clone(),
            data: &t.data,
        })
        .collect();
    let mut bytes = Vec::new();
    cmsprl::run::tensor_file::write(&mut bytes, &refs, &metadata).unwrap();
    std::fs::write(&replay, bytes).unwrap();
    let err = resume(&dir);
    assert!(err.contains(&format!("replay.extra row 0 holds skill {num_skills}")), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}
