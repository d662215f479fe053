//! Pre-training end to end on the Cheetah: every method and ablation runs the `quick` preset and
//! leaves a loadable motor primitive module; runs are deterministic; damaged modules are refused
//! with typed errors; φ has the shapes docs/method.md "Feature function φ" gives; the skill report rolls a module out.

use cmsprl::run::JobConfig;
use std::path::PathBuf;
use std::sync::Arc;

use cmsprl::env::Env;
use cmsprl::rl::CheckpointError;
use cmsprl::robot::RobotModel;
use cmsprl::run::Preset;
use cmsprl::skills::{
    FeatureFn, FeatureKind, Method, PretrainConfig, PretrainedModule, SkillError, SkillReportConfig, pretrain,
    skill_report,
};
use cmsprl::task::{BasicEnv, BasicEnvConfig, RobotEnv};
use rand::SeedableRng;

fn run_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-skills-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

mod common;
use common::tiny_pretrain as tiny;

#[test]
fn every_method_runs_quick_on_the_cheetah_and_leaves_a_loadable_module() {
    for method in Method::ALL {
        let dir = run_dir(method.name());
        let config = PretrainConfig::preset(Preset::Quick, method);
        let mut rows = Vec::new();
        let t = std::time::Instant::now();
        let summary = pretrain("cheetah", &config.clone().with_seed(1), &dir, false, &mut |r| {
            rows.push(r.clone());
            Ok(())
        })
        .unwrap();
        println!(
            "{method}: {:.1} s, {} steps, {} updates",
            t.elapsed().as_secs_f64(),
            summary.env_steps,
            summary.updates
        );
        assert_eq!(summary.episodes, config.episodes);
        assert_eq!(rows.len() as u64, config.episodes);
        assert!(summary.updates > 0, "{method}: no updates ran");
        assert!(rows.iter().all(|r| r.fusion_return.is_finite() && r.critic_loss.is_finite()), "{method}");
        let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        assert_eq!(csv.lines().count() as u64, config.episodes + 1);
        assert!(dir.join("config.json").exists() && dir.join("checkpoint/manifest.json").exists());
        let mut module = PretrainedModule::load(&dir.join("motor_primitives")).unwrap();
        assert_eq!(module.manifest.method, method);
        assert_eq!(module.manifest.robot, "cheetah");
        assert_eq!(module.encoder.is_some(), method != Method::Aps);
        assert_eq!(module.discriminator.is_some(), method != Method::Aps);
        assert_eq!(module.aps_features.is_some(), method == Method::Aps);
        let mut a = vec![0.0; module.action_dim()];
        let obs = vec![0.1; module.obs_dim()];
        module
            .act(&obs, &vec![0.2; module.skill_dim()], true, &mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut a)
            .unwrap();
        assert!(a.iter().all(|v| v.abs() < 1.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let config = tiny(Method::CmsPrl);
    let strip = |dir: &PathBuf| common::deterministic_metrics(&dir.join("metrics.csv"));
    let (a, b) = (run_dir("det-a"), run_dir("det-b"));
    pretrain("cheetah", &config.clone().with_seed(7), &a, false, &mut |_| Ok(())).unwrap();
    pretrain("cheetah", &config.clone().with_seed(7), &b, false, &mut |_| Ok(())).unwrap();
    assert_eq!(strip(&a), strip(&b));
    let tensors = |d: &PathBuf| common::module_tensors(d);
    assert_eq!(tensors(&a), tensors(&b));
    let c = run_dir("det-c");
    pretrain("cheetah", &config.clone().with_seed(8), &c, false, &mut |_| Ok(())).unwrap();
    assert_ne!(tensors(&a), tensors(&c), "another seed, another run");
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn damaged_modules_and_bad_configs_are_refused_with_typed_errors() {
    let dir = run_dir("damaged");
    pretrain("cheetah", &tiny(Method::DiaynC).with_seed(2), &dir, false, &mut |_| Ok(())).unwrap();
    let module_dir = dir.join("motor_primitives");
    let manifest_path = module_dir.join("manifest.json");
    let sealed: serde_json::Value = serde_json::from_slice(&std::fs::read(&manifest_path).unwrap()).unwrap();
    let write_raw = |v: &serde_json::Value| std::fs::write(&manifest_path, serde_json::to_vec(v).unwrap()).unwrap();
    // The manifest carries its own checksum: one changed value is found, and so is a removed seal.
    let mut v = sealed.clone();
    v["episodes"] = 7.into();
    write_raw(&v);
    let err = PretrainedModule::load(&module_dir).unwrap_err().to_string();
    assert!(err.contains("manifest.json") && err.contains("checksum"), "{err}");
    let mut original = sealed.clone();
    original.as_object_mut().unwrap().remove("crc32");
    write_raw(&original);
    let err = PretrainedModule::load(&module_dir).unwrap_err().to_string();
    assert!(err.contains("manifest.json") && err.contains("no checksum"), "{err}");
    // Behind the seal, the cross-checks below stand guard over a manifest sealed anew.
    let write = |v: &serde_json::Value| std::fs::write(&manifest_path, cmsprl::run::seal_json(v.clone())).unwrap();

    let mut v = original.clone();
    v["schema_version"] = 99.into();
    write(&v);
    let err = PretrainedModule::load(&module_dir).unwrap_err();
    assert!(matches!(cause(&err), Some(CheckpointError::Version { found: 99, expected: 1 })), "{err}");
    assert!(err.to_string().contains("manifest.json"), "{err}");

    let mut v = original.clone();
    v["kind"] = "cmsprl-sac".into();
    write(&v);
    let err = PretrainedModule::load(&module_dir).unwrap_err();
    assert!(matches!(cause(&err), Some(CheckpointError::Mismatch { what: "kind", .. })), "{err}");

    // A config whose discriminator is wider than the stored one: the shapes disagree.
    let mut v = original.clone();
    v["config"]["discriminator_hidden"] = serde_json::json!([17]);
    write(&v);
    let err = PretrainedModule::load(&module_dir).unwrap_err();
    assert!(
        matches!(cause(&err), Some(CheckpointError::Shape { name, .. }) if name.starts_with("discriminator"))
            && err.to_string().contains(&sealed["tensor_file"].as_str().unwrap().to_string()),
        "{err}"
    );

    // The manifest's copies of its config's fields must agree with it (a damaged file otherwise).
    for (field, value) in [("method", serde_json::json!("aps")), ("num_skills", serde_json::json!(3))] {
        let mut v = original.clone();
        v[field] = value;
        write(&v);
        let err = PretrainedModule::load(&module_dir).unwrap_err();
        assert!(
            matches!(cause(&err), Some(CheckpointError::BadManifest(why)) if why.contains(field))
                && err.to_string().contains("manifest.json"),
            "{field}: {err}"
        );
    }

    // An APS module expects tensors this file does not hold.
    let mut v = original.clone();
    v["method"] = "aps".into();
    v["config"]["method"] = "aps".into();
    write(&v);
    let err = PretrainedModule::load(&module_dir).unwrap_err();
    assert!(
        matches!(cause(&err), Some(CheckpointError::MissingTensor(name)) if name.starts_with("aps_features")),
        "{err}"
    );

    write_raw(&sealed);
    PretrainedModule::load(&module_dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();

    let bad = PretrainConfig { skill_std: -1.0, ..tiny(Method::CmsPrl) };
    let err = pretrain("cheetah", &bad.clone().with_seed(0), &run_dir("never"), false, &mut |_| Ok(())).unwrap_err();
    assert!(matches!(err, SkillError::BadConfig { field: "skill_std", .. }), "{err}");
    let err =
        pretrain("unicorn", &tiny(Method::CmsPrl).with_seed(0), &run_dir("never"), false, &mut |_| Ok(())).unwrap_err();
    assert!(matches!(err, SkillError::Robot(_)), "{err}");
}

#[test]
fn features_have_the_shapes_method_md_gives() {
    for (robot, kind) in [
        ("cheetah", FeatureKind::Identity),
        ("walker", FeatureKind::Identity),
        ("quadruped", FeatureKind::TorsoAnglesAndToes),
        ("humanoid", FeatureKind::BodiesInPelvisFrame),
    ] {
        let model = Arc::new(RobotModel::load(robot).unwrap());
        let phi = FeatureFn::for_robot(&model).unwrap();
        assert_eq!(phi.kind(), kind, "{robot}");
        let mut env = BasicEnv::new(model.clone(), BasicEnvConfig::default()).unwrap();
        let obs = env.reset(3).unwrap().obs;
        let mut f = Vec::new();
        phi.compute(env.sim().world(), &obs, &mut f);
        assert_eq!(f.len(), phi.dim(), "{robot}");
        assert!(f.iter().all(|v| v.is_finite()));
        match kind {
            FeatureKind::Identity => assert_eq!(f, obs),
            FeatureKind::TorsoAnglesAndToes => {
                assert_eq!(f.len(), 15);
                // Standing after reset: small roll and pitch, toes below the torso in its frame.
                assert!(f[0].abs() < 0.5 && f[1].abs() < 0.5, "roll/pitch {:?}", &f[..3]);
                assert!((0..4).all(|t| f[3 + 3 * t + 2] < 0.0), "toes {:?}", &f[3..]);
            }
            FeatureKind::BodiesInPelvisFrame => {
                assert_eq!(f.len(), 3 * (model.bodies.len() - 1));
                // The head is the body farthest from the pelvis, above it.
                let head = model.description.link_index("head").unwrap();
                let i = model
                    .bodies
                    .iter()
                    .filter(|&&b| b != model.description.link_index("pelvis").unwrap())
                    .position(|&b| b == head)
                    .unwrap();
                assert!(f[3 * i + 2] > 0.3, "head in the pelvis frame {:?}", &f[3 * i..3 * i + 3]);
            }
            FeatureKind::Env => panic!("{robot}: an outside environment's kind is no robot's rule"),
        }
        let _ = env.action_dim();
    }
}

#[test]
fn the_skill_report_rolls_out_latent_and_discrete_skills() {
    let dir = run_dir("report");
    pretrain("cheetah", &tiny(Method::CmsPrl).with_seed(4), &dir, false, &mut |_| Ok(())).unwrap();
    let mut module = PretrainedModule::load(&dir.join("motor_primitives")).unwrap();
    let config =
        SkillReportConfig { latent_skills: 4, discrete_episodes: 1, steps: Some(15), ..SkillReportConfig::default() };
    let report = skill_report(&mut module, &config).unwrap();
    let c = module.manifest.num_skills;
    assert_eq!(report.rows.len(), 4 + c);
    assert!(report.rows[..4].iter().all(|r| r.kind == "latent" && r.latent.len() == 7 && r.steps <= 15));
    assert!(report.rows[4..].iter().enumerate().all(|(z, r)| r.kind == "discrete" && r.skill == z as i64));
    let acc = report.discrete_accuracy.unwrap();
    assert!((0.0..=1.0).contains(&acc));
    let path = dir.join("skills.csv");
    report.write_csv(&path).unwrap();
    let csv = std::fs::read_to_string(&path).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 + c);
    assert!(csv.starts_with("kind,index,skill"));
    // A module whose φ is not its robot's (an outside environment of the same name) is refused,
    // not fed to a discriminator of another width.
    module.manifest.feature = FeatureKind::Env;
    module.manifest.feature_dim = 3;
    let err = skill_report(&mut module, &config).unwrap_err();
    assert!(matches!(err, SkillError::Mismatch { what: "φ (feature kind/length)", .. }), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The checkpoint error under a module-loading error, without the file it names.
fn cause(err: &SkillError) -> Option<&CheckpointError> {
    match err {
        SkillError::Checkpoint(e) => Some(e.cause()),
        _ => None,
    }
}
