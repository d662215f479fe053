//! Checkpoints: a bit-exact round trip, a resumed run equal to the uninterrupted one bit for bit,
//! and a typed error for each kind of damaged or mismatched checkpoint.

mod common;

use std::fs;
use std::path::{Path, PathBuf};

use cmsprl::rl::checkpoint::{self, CheckpointError};
use cmsprl::rl::{EpisodeRow, ReplayBuffer, Sac, SacConfig, TrainConfig, Transition, UpdateSchedule, train};
use cmsprl::run::TensorFileError;
use common::PointMass;

fn tiny_config(total_steps: u64) -> TrainConfig {
    TrainConfig {
        sac: SacConfig { hidden_width: 16, hidden_depth: 2, batch_size: 32, ..SacConfig::default() },
        total_steps,
        random_steps: 100,
        learning_starts: 100,
        schedule: UpdateSchedule::EverySteps { every: 2, updates: 1 },
        replay_capacity: 500, // smaller than the run: the ring wraps before the checkpoint
        towers: None,
        episode_steps: None,
        run: cmsprl::run::RunSettings {
            eval_every: 400,
            eval_episodes: 2,
            checkpoint_every: 5,
            checkpoint_replay: true,
            seed: 3,
            threads: 1,
            blowups: Default::default(),
        },
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-test-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    dir
}

/// Trains and returns the agent and the rows (with the wall-clock column blanked).
fn run(config: &TrainConfig, dir: &Path, resume: bool) -> (Sac, Vec<EpisodeRow>) {
    let mut rows = Vec::new();
    let (sac, _) = train(&mut PointMass::new(), config, Some(dir), resume, &mut |r| {
        rows.push(EpisodeRow { updates_per_s: 0.0, episode_seconds: 0.0, ..r.clone() });
        Ok(())
    })
    .unwrap();
    (sac, rows)
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_same_agent(a: &Sac, b: &Sac) {
    assert_eq!(bits(a.actor_params()), bits(b.actor_params()), "actor");
    for i in 0..2 {
        assert_eq!(bits(a.critic_params(i)), bits(b.critic_params(i)), "critic {i}");
        assert_eq!(bits(a.critic_target_params(i)), bits(b.critic_target_params(i)), "target {i}");
    }
    assert_eq!(a.log_alpha().to_bits(), b.log_alpha().to_bits());
    assert_eq!(a.updates(), b.updates());
}

fn load(dir: &Path) -> Result<Sac, CheckpointError> {
    let m = checkpoint::read_manifest(dir)?;
    let cfg: TrainConfig = serde_json::from_value(m.config.clone()).unwrap();
    let mut sac = Sac::new(m.obs_dim, m.action_dim, cfg.sac, cfg.run.seed).unwrap();
    checkpoint::restore(dir, &m, &mut sac)?;
    Ok(sac)
}

#[test]
fn a_replay_buffer_the_load_would_refuse_is_not_saved_over_the_last_checkpoint() {
    let dir = scratch("nonfinite-replay");
    let (trained, _) = run(&tiny_config(600), &dir, false);
    let before = checkpoint::read_manifest(&dir).unwrap();
    let mut replay = ReplayBuffer::new(10, 2, 1, 0).unwrap();
    let (obs, next) = ([0.1f32, 0.2], [0.2f32, 0.3]);
    let step = Transition { obs: &obs, action: &[0.5], reward: 1.0, next_obs: &next, terminated: false, extra: &[] };
    replay.push(&step).unwrap();
    replay.push(&Transition { reward: f32::INFINITY, ..step }).unwrap();
    let err = checkpoint::save(&dir, &trained, Some(&replay), before.progress, serde_json::json!({}));
    let err = err.unwrap_err();
    assert!(
        matches!(&err, CheckpointError::NonFinite { tensor, index: 1, .. } if tensor == "replay.reward"),
        "{err}"
    );
    assert_eq!(checkpoint::read_manifest(&dir).unwrap(), before, "the last checkpoint stands");
    load(&dir).unwrap();
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn round_trip_is_bit_exact() {
    let dir = scratch("roundtrip");
    let (mut trained, _) = run(&tiny_config(600), &dir, false);
    let mut loaded = load(&dir).unwrap();
    assert_same_agent(&trained, &loaded);
    // The RNG comes back too: the next stochastic actions agree.
    let (mut a, mut b) = ([0.0f32], [0.0f32]);
    for _ in 0..3 {
        trained.act(&[0.3, -0.1], false, &mut a).unwrap();
        loaded.act(&[0.3, -0.1], false, &mut b).unwrap();
        assert_eq!(a[0].to_bits(), b[0].to_bits());
    }
    let m = checkpoint::read_manifest(&dir).unwrap();
    assert!(m.exact_resume && m.replay.as_ref().unwrap().len == 500);
    let files: Vec<_> = fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(files.len(), 3, "old checkpoint files are cleaned up: {files:?}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resumed_training_equals_uninterrupted_training() {
    let (whole_dir, part_dir) = (scratch("whole"), scratch("part"));
    let (whole, whole_rows) = run(&tiny_config(1200), &whole_dir, false);
    let (_, first_rows) = run(&tiny_config(600), &part_dir, false);
    let (resumed, rest_rows) = run(&tiny_config(1200), &part_dir, true);
    assert_same_agent(&whole, &resumed);
    // Rows agree too, except that a run also evaluates when it ends (the split run at step 600):
    // evaluation is deterministic and leaves the training state alone.
    let no_eval = |r: EpisodeRow| {
        if r.step == 600 {
            EpisodeRow {
                eval_mean_return: None,
                eval_std_return: None,
                eval_forward_velocity: None,
                eval_mean_score: None,
                eval_std_score: None,
                ..r
            }
        } else {
            r
        }
    };
    let joined: Vec<_> = first_rows.into_iter().chain(rest_rows).map(no_eval).collect();
    let whole_rows: Vec<_> = whole_rows.into_iter().map(no_eval).collect();
    assert_eq!(joined.len(), whole_rows.len());
    for (a, b) in joined.iter().zip(&whole_rows) {
        assert_eq!(a, b, "metrics row at step {}", b.step);
    }
    fs::remove_dir_all(&whole_dir).unwrap();
    fs::remove_dir_all(&part_dir).unwrap();
}

#[test]
fn damaged_or_mismatched_checkpoints_give_their_errors() {
    let dir = scratch("damage");
    run(&tiny_config(200), &dir, false);
    let m = checkpoint::read_manifest(&dir).unwrap();
    let model = dir.join(&m.model_file);
    let good = fs::read(&model).unwrap();

    // Tensor-file damage names the file.
    let damaged = |expect: fn(&TensorFileError) -> bool, what: &str| match load(&dir) {
        Err(CheckpointError::TensorFile { path, source }) => {
            assert!(expect(&source), "{what}: {source}");
            assert_eq!(path, model, "{what}");
        }
        other => panic!("{what}: {other:?}"),
    };
    fs::write(&model, &good[..good.len() - 10]).unwrap();
    damaged(|e| matches!(e, TensorFileError::Truncated(_)), "truncated data");
    fs::write(&model, &good[..5]).unwrap();
    damaged(|e| matches!(e, TensorFileError::Truncated(_)), "truncated length");
    let mut bad = good.clone();
    bad[8] = b'[';
    fs::write(&model, &bad).unwrap();
    damaged(|e| matches!(e, TensorFileError::Malformed(_)), "corrupt header");
    // One flipped bit in the data (here, in the last tensor's last value) fails its checksum.
    let mut flipped = good.clone();
    let at = flipped.len() - 3;
    flipped[at] ^= 0x10;
    fs::write(&model, &flipped).unwrap();
    damaged(|e| matches!(e, TensorFileError::Checksum { .. }), "flipped byte");
    fs::write(&model, &good).unwrap();
    load(&dir).unwrap();

    // Resuming on an environment of other dimensions (a walker, not the point mass) is refused.
    let walker = std::sync::Arc::new(cmsprl::robot::RobotModel::load("walker").unwrap());
    let mut env = cmsprl::task::BasicEnv::new(walker, Default::default()).unwrap();
    let err = train(&mut env, &tiny_config(400), Some(&dir), true, &mut |_| Ok(())).err().unwrap().to_string();
    assert!(err.contains("environment dimensions"), "{err}");

    // Another agent shape: the critics' first layer differs.
    let mut cfg: TrainConfig = serde_json::from_value(m.config.clone()).unwrap();
    cfg.sac.hidden_width = 8;
    let mut other = Sac::new(m.obs_dim, m.action_dim, cfg.sac.clone(), 0).unwrap();
    let err = checkpoint::restore(&dir, &m, &mut other).unwrap_err();
    assert!(matches!(err.cause(), CheckpointError::Shape { .. }) && err.to_string().contains(&m.model_file), "{err}");
    let mut wrong_dims = Sac::new(m.obs_dim + 1, m.action_dim, SacConfig::default(), 0).unwrap();
    let err = checkpoint::restore(&dir, &m, &mut wrong_dims).unwrap_err();
    assert!(
        matches!(err.cause(), CheckpointError::Mismatch { .. }) && err.to_string().contains("manifest.json"),
        "{err}"
    );

    // A file from another checkpoint under this manifest's name.
    let other_dir = scratch("damage-other");
    run(&tiny_config(400), &other_dir, false);
    let om = checkpoint::read_manifest(&other_dir).unwrap();
    fs::copy(other_dir.join(&om.model_file), &model).unwrap();
    let err = load(&dir).unwrap_err();
    assert!(
        matches!(err.cause(), CheckpointError::Inconsistent { .. }) && err.to_string().contains(&m.model_file),
        "{err}"
    );
    fs::write(&model, &good).unwrap();

    // Manifest: one changed number (its checksum finds it), a future schema version, garbage, gone.
    let manifest_path = dir.join(checkpoint::MANIFEST);
    let text = fs::read_to_string(&manifest_path).unwrap();
    let updates = format!("\"updates\": {}", m.updates);
    assert!(text.contains(&updates));
    fs::write(&manifest_path, text.replace(&updates, &format!("\"updates\": {}", m.updates + 1))).unwrap();
    let err = load(&dir).unwrap_err();
    assert!(matches!(err.cause(), CheckpointError::BadManifest(why) if why.contains("checksum")), "{err}");
    assert!(err.to_string().contains("manifest.json"), "{err}");
    fs::write(&manifest_path, text.replace("\"schema_version\": 1", "\"schema_version\": 99")).unwrap();
    let err = load(&dir).unwrap_err();
    assert!(matches!(err.cause(), CheckpointError::Version { found: 99, expected: 1 }), "{err}");
    assert!(err.to_string().contains("manifest.json"), "{err}");
    fs::write(&manifest_path, "{ not json").unwrap();
    let err = load(&dir).unwrap_err();
    assert!(
        matches!(err.cause(), CheckpointError::BadManifest(_)) && err.to_string().contains("manifest.json"),
        "{err}"
    );
    fs::remove_file(&manifest_path).unwrap();
    assert!(matches!(load(&dir), Err(CheckpointError::Io { .. })));
    fs::remove_dir_all(&dir).unwrap();
    fs::remove_dir_all(&other_dir).unwrap();
}

/// `from`'s checkpoint in place of `to`'s, as a user copying folders around would leave it.
fn copy_checkpoint(from: &Path, to: &Path) {
    let target = to.join("checkpoint");
    fs::remove_dir_all(&target).unwrap();
    fs::create_dir_all(&target).unwrap();
    for e in fs::read_dir(from.join("checkpoint")).unwrap().flatten() {
        fs::copy(e.path(), target.join(e.file_name())).unwrap();
    }
}

#[test]
fn another_run_folders_checkpoint_is_refused_naming_the_field_or_the_run_id() {
    use cmsprl::run::{RunFolder, RunIdentity, RunKind};
    let identity =
        |c: &TrainConfig| RunIdentity::of(RunKind::TrainSac).fixed_fields(c, &["total_steps", "run.threads"]);
    let start = |name: &str, c: &TrainConfig| {
        let dir = scratch(name);
        let folder = RunFolder::claim(&dir, &identity(c), false, "trained run").unwrap();
        run(c, &folder.checkpoint_dir(), false);
        dir
    };
    let ours_config = tiny_config(200);
    let ours = start("folder-ours", &ours_config);
    let m = checkpoint::read_manifest(&ours.join("checkpoint")).unwrap();
    let run_id = cmsprl::run::folder::RunStamp::of_folder(&ours).unwrap().unwrap().run_id;
    assert_eq!(m.run_id.as_deref(), Some(run_id.as_str()));
    assert!(m.model_file.contains(&run_id) && m.run.is_some(), "{m:?}");
    let resume = |c: &TrainConfig| RunFolder::claim(&ours, &identity(c), true, "trained run").map(drop);
    resume(&ours_config).unwrap();
    // Another learning rate's checkpoint dropped in: this run's flags and run.json agree, the
    // checkpoint names the field.
    let fast_sac = SacConfig { actor_lr: 1e-3, ..ours_config.sac.clone() };
    let fast_config = TrainConfig { sac: fast_sac, ..ours_config.clone() };
    let fast = start("folder-lr", &fast_config);
    copy_checkpoint(&fast, &ours);
    let err = resume(&ours_config).unwrap_err().to_string();
    assert!(err.contains("checkpoint/manifest.json: sac.actor_lr is 0.001, not 0.0003"), "{err}");
    // The same flags in another folder: another run, both ids named.
    let twin = start("folder-twin", &ours_config);
    copy_checkpoint(&twin, &ours);
    let twin_id = cmsprl::run::folder::RunStamp::of_folder(&twin).unwrap().unwrap().run_id;
    let err = resume(&ours_config).unwrap_err().to_string();
    assert!(err.contains(&twin_id) && err.contains(&run_id), "{err}");
    for d in [ours, fast, twin] {
        fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn every_jobs_resume_takes_exactly_its_budget_and_threads_and_its_identity_leaves_them_out() {
    use cmsprl::hrl::HrlConfig;
    use cmsprl::run::{JobConfig, RunIdentity, RunKind, resumed};
    use cmsprl::skills::{Method, PretrainConfig};
    // Every other setting is the checkpoint's; the given run changes all of them.
    fn check<C: JobConfig + Clone + PartialEq + std::fmt::Debug>(saved: C, given: C, expected: C) {
        assert_eq!(resumed(&saved, &given, Path::new("ckpt")).unwrap(), expected);
        let identity = RunIdentity::of(RunKind::Task).fixed_config(&given, &[]);
        for field in C::MAY_CHANGE {
            let name = cmsprl::run::settings::identity_name(field);
            assert!(!identity.fixed.contains_key(name), "{field} is in the identity as {name}");
        }
        // The settings the block holds and a resume may not change are recorded under their names.
        assert!(identity.fixed.contains_key("seed") && identity.fixed.contains_key("blowups.window"));
    }
    let saved = tiny_config(100);
    let mut given = TrainConfig {
        total_steps: 900,
        run: cmsprl::run::RunSettings { threads: 2, seed: 8, eval_episodes: 5, ..saved.clone().run },
        ..saved.clone()
    };
    given.sac.actor_lr = 0.5;
    check(
        saved.clone(),
        given,
        TrainConfig { total_steps: 900, run: cmsprl::run::RunSettings { threads: 2, ..saved.run.clone() }, ..saved },
    );
    let saved = HrlConfig {
        episodes: 4,
        total_steps: None,
        run: cmsprl::run::RunSettings { threads: 1, ..HrlConfig::default().run },
        ..HrlConfig::default()
    };
    let given = HrlConfig {
        episodes: 9,
        total_steps: Some(70),
        k: 3,
        run: cmsprl::run::RunSettings { threads: 2, seed: 5, ..saved.clone().run },
        ..saved.clone()
    };
    check(
        saved.clone(),
        given,
        HrlConfig {
            episodes: 9,
            total_steps: Some(70),
            run: cmsprl::run::RunSettings { threads: 2, ..saved.run.clone() },
            ..saved
        },
    );
    let saved = PretrainConfig {
        episodes: 3,
        run: cmsprl::run::RunSettings { threads: 1, ..PretrainConfig::default().run },
        ..PretrainConfig::default()
    };
    let given = PretrainConfig {
        episodes: 6,
        method: Method::Aps,
        beta: 0.9,
        run: cmsprl::run::RunSettings { threads: 2, ..saved.clone().run },
        ..saved.clone()
    };
    check(
        saved.clone(),
        given,
        PretrainConfig { episodes: 6, run: cmsprl::run::RunSettings { threads: 2, ..saved.run.clone() }, ..saved },
    );
}
