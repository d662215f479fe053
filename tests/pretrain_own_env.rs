//! Pre-training over an environment written outside the crate (`examples/pretrain_own_env.rs`: its
//! own rapier scene, a robot from a bare URDF, its own motor reward and φ): the module records the
//! environment, a resume continues it bit for bit and only in an environment of the same name, and a
//! controller trains on the skills in a task of the same scene.

#[path = "../examples/pretrain_own_env.rs"]
mod own_env;

use cmsprl::env::{Env, EnvError, Reset, Step};
use cmsprl::run::JobConfig;
use cmsprl::run::Preset;
use cmsprl::skills::{FeatureKind, Method, PretrainConfig, PretrainEnv, PretrainedModule, pretrain_in};
use own_env::{Flat, OwnScene, own_robot};

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-own-env-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn config(episodes: u64) -> PretrainConfig {
    PretrainConfig {
        episodes,
        run: cmsprl::run::RunSettings { threads: 1, ..PretrainConfig::preset(Preset::Quick, Method::CmsPrl).run },
        ..PretrainConfig::preset(Preset::Quick, Method::CmsPrl)
    }
}

fn flat() -> Box<Flat> {
    Box::new(Flat(OwnScene::new(own_robot().unwrap(), config(1).horizon).unwrap()))
}

/// The same environment under another name.
struct Renamed(Box<Flat>);

impl Env for Renamed {
    fn obs_dim(&self) -> usize {
        self.0.obs_dim()
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        self.0.action_dim()
    }
    fn horizon(&self) -> usize {
        self.0.horizon()
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        self.0.reset(seed)
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        self.0.step(action)
    }
}

impl PretrainEnv for Renamed {
    fn name(&self) -> String {
        "someone-else".into()
    }
    fn feature_kind(&self) -> FeatureKind {
        self.0.feature_kind()
    }
    fn feature_dim(&self) -> usize {
        self.0.feature_dim()
    }
    fn features(&self, obs: &[f32], out: &mut Vec<f32>) {
        self.0.features(obs, out)
    }
    fn fork(&self) -> Result<Box<dyn PretrainEnv>, EnvError> {
        Ok(Box::new(Renamed(flat())))
    }
}

fn tensors(run: &std::path::Path) -> String {
    PretrainedModule::load(&run.join("motor_primitives")).unwrap().manifest.tensor_file
}

#[test]
fn skills_pretrain_in_an_outside_environment_and_resume_only_there() {
    let (whole, parts) = (scratch("whole"), scratch("parts"));
    pretrain_in(flat(), &config(6).with_seed(0), &whole, false, &mut |_| Ok(())).unwrap();
    let module = PretrainedModule::load(&whole.join("motor_primitives")).unwrap();
    assert_eq!(module.manifest.robot, "own-cheetah");
    assert_eq!((module.manifest.feature, module.manifest.feature_dim), (FeatureKind::Env, 5));
    assert_eq!(module.manifest.episodes, 6);
    // Stopped after 4 episodes and resumed to 6: the same module, bit for bit (its file is named by
    // its content), also collecting ahead on a forked environment.
    pretrain_in(flat(), &config(4).with_seed(0), &parts, false, &mut |_| Ok(())).unwrap();
    let err =
        pretrain_in(Box::new(Renamed(flat())), &config(6).with_seed(0), &parts, true, &mut |_| Ok(())).unwrap_err();
    assert!(err.to_string().contains("someone-else") && err.to_string().contains("own-cheetah"), "{err}");
    pretrain_in(flat(), &config(6).with_seed(0), &parts, true, &mut |_| Ok(())).unwrap();
    assert_eq!(tensors(&parts), tensors(&whole));
    let ahead = scratch("ahead");
    let collecting = PretrainConfig { collect_ahead: true, ..config(3) };
    pretrain_in(flat(), &collecting.clone().with_seed(0), &ahead, false, &mut |_| Ok(())).unwrap();
    assert_eq!(PretrainedModule::load(&ahead.join("motor_primitives")).unwrap().manifest.episodes, 3);
    for d in [whole, parts, ahead] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn a_controller_trains_on_the_outside_skills_in_a_task_of_the_same_scene() {
    let run = scratch("task");
    let (module, score, speed) = own_env::skills_then_task(&run, Preset::Quick, 4, 3).unwrap();
    assert_eq!(module.manifest.robot, "own-cheetah");
    assert!((0.0..=1.0).contains(&score) && speed.is_finite(), "score {score}, speed {speed}");
    std::fs::remove_dir_all(&run).unwrap();
}
