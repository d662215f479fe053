//! Pre-training resumes exactly: a run stopped after a checkpoint and resumed (in a new
//! `Pretrainer`, as a new process would) ends with the same module, checkpoint and metrics rows, bit
//! for bit, as the run that never stopped; for a discriminator method and for APS, in Algorithm 1's
//! order and collecting ahead (whose checkpoints hold the episode rolled out ahead). A resume is
//! refused for another robot, method or seed, and a second process is refused while one owns the run.

use std::path::{Path, PathBuf};

use cmsprl::skills::{Method, PretrainConfig, SkillError, pretrain};

fn run_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-pretrain-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

mod common;

fn config(method: Method, episodes: u64) -> PretrainConfig {
    PretrainConfig { episodes, checkpoint_every: 2, ..common::tiny_pretrain(method) }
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

/// The checkpoint's model and replay files (names carry the counters).
fn checkpoint_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("checkpoint"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".safetensors"))
        .map(|n| (n.clone(), file(&dir.join("checkpoint"), &n)))
        .collect();
    out.sort();
    out
}

/// Stops a run of `config(7)` after its fourth episode's checkpoint, resumes it, and compares it with
/// the run that never stopped; then extends the finished run to `config(9)` and compares it with a
/// run that had 9 episodes from the start.
fn resumes_exactly(name: &str, config: impl Fn(u64) -> PretrainConfig) {
    let (whole, parts) = (run_dir(&format!("whole-{name}")), run_dir(&format!("parts-{name}")));
    pretrain("cheetah", &config(7), 3, &whole, false, &mut |_| Ok(())).unwrap();
    // Stopped while its fifth episode's row is handed on: the last checkpoint is at 4 episodes,
    // and metrics.csv already holds the fifth row, which the resumed run writes again.
    let err = pretrain("cheetah", &config(7), 3, &parts, false, &mut |r| {
        if r.episode == 4 { Err(SkillError::Stopped("test".into())) } else { Ok(()) }
    })
    .unwrap_err();
    assert!(matches!(err, SkillError::Stopped(_)), "{err}");
    assert_eq!(rows(&parts).len(), 1 + 5);
    let summary = pretrain("cheetah", &config(7), 3, &parts, true, &mut |_| Ok(())).unwrap();
    assert_eq!(summary.episodes, 7);
    assert_eq!(rows(&parts), rows(&whole), "{name}: metrics rows");
    let module = "motor_primitives/motor_primitives.safetensors";
    assert_eq!(file(&parts, module), file(&whole, module), "{name}: module tensors");
    assert_eq!(checkpoint_files(&parts), checkpoint_files(&whole), "{name}: checkpoint tensors and replay");
    // Extending a finished run: 2 more episodes from its checkpoint equal a 9-episode run.
    let longer = run_dir(&format!("longer-{name}"));
    pretrain("cheetah", &config(9), 3, &longer, false, &mut |_| Ok(())).unwrap();
    pretrain("cheetah", &config(9), 3, &parts, true, &mut |_| Ok(())).unwrap();
    assert_eq!(file(&parts, module), file(&longer, module), "{name}: extended run");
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
    let module = "motor_primitives/motor_primitives.safetensors";
    pretrain("cheetah", &config(Method::CmsPrl, 5), 3, &dirs[0], false, &mut |_| Ok(())).unwrap();
    for (dir, threads) in dirs[1..].iter().zip([1, 2]) {
        let c = PretrainConfig { threads, ..ahead(Method::CmsPrl, 5) };
        pretrain("cheetah", &c, 3, dir, false, &mut |_| Ok(())).unwrap();
    }
    assert_eq!(file(&dirs[1], module), file(&dirs[2], module), "one thread or two");
    assert_eq!(rows(&dirs[1]), rows(&dirs[2]));
    // Another run: the policy that rolls out each episode is one episode older, and z comes from
    // the collector's own stream.
    assert_ne!(rows(&dirs[0]), rows(&dirs[1]));
    for d in dirs {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn a_resume_is_the_same_run_or_refused() {
    let dir = run_dir("identity");
    pretrain("cheetah", &config(Method::CmsPrl, 2), 0, &dir, false, &mut |_| Ok(())).unwrap();
    let again = pretrain("cheetah", &config(Method::CmsPrl, 2), 0, &dir, false, &mut |_| Ok(())).unwrap_err();
    assert!(again.to_string().contains("already holds a pre-training run"), "{again}");
    let seed = pretrain("cheetah", &config(Method::CmsPrl, 3), 1, &dir, true, &mut |_| Ok(())).unwrap_err();
    assert!(seed.to_string().contains("run.json: seed is 0, not 1"), "{seed}");
    let method = pretrain("cheetah", &config(Method::DiaynC, 3), 0, &dir, true, &mut |_| Ok(())).unwrap_err();
    assert!(method.to_string().contains("method is cms-prl, not diayn-c"), "{method}");
    let robot = pretrain("walker", &config(Method::CmsPrl, 3), 0, &dir, true, &mut |_| Ok(())).unwrap_err();
    assert!(robot.to_string().contains("robot is cheetah, not walker"), "{robot}");
    let fresh = run_dir("no-checkpoint");
    let err = pretrain("cheetah", &config(Method::CmsPrl, 2), 0, &fresh, true, &mut |_| Ok(())).unwrap_err();
    assert!(err.to_string().contains("no checkpoint"), "{err}");
    assert!(!fresh.exists(), "a refused resume leaves no folder");
    // While a run is in progress its folder is locked against a second owner.
    let busy = run_dir("busy");
    let err = pretrain("cheetah", &config(Method::CmsPrl, 2), 0, &busy, false, &mut |_| {
        let second = pretrain("cheetah", &config(Method::CmsPrl, 2), 0, &run_dir("other"), false, &mut |_| Ok(()));
        assert!(second.is_ok(), "another folder is free");
        let clash = pretrain("cheetah", &config(Method::CmsPrl, 2), 0, &busy, false, &mut |_| Ok(())).unwrap_err();
        Err(SkillError::Stopped(clash.to_string()))
    })
    .unwrap_err();
    assert!(err.to_string().contains("another process is running this run"), "{err}");
    for d in [dir, busy, run_dir("other")] {
        let _ = std::fs::remove_dir_all(d);
    }
}
