//! Skills for your own simulator: CMS-PRL pre-trained in an environment written outside the crate,
//! then a high-level controller trained on those skills for a sparse task in the same scene.
//!
//! The environment is this file's: its own rapier pipeline and floor, a robot built from a bare URDF
//! (`models/cheetah.urdf` with a derived companion) and inserted through `physics::Robot`, its own
//! observation (the joint state without the torso's x), its own motor reward (forward speed / 10,
//! minus a small torque cost) and its own φ (torso height, pitch and velocities), given to
//! pre-training through `skills::PretrainEnv`. The task ("reach the flag 3 m ahead", +1 once) is an
//! `env::Env` over the same scene, and `hrl::train_controller` drives the frozen module there.
//!
//! `cargo run --release --example pretrain_own_env [episodes] [controller-episodes]` (default 300, 40;
//! the run folder is `runs/own-env-skills`, started afresh).

use std::path::Path;
use std::sync::Arc;

use cmsprl::env::{Env, EnvError, Reset, RobotStep, Step, StepInfo};
use cmsprl::hrl::{HrlConfig, evaluate_controller, train_controller};
use cmsprl::physics::{GRAVITY, Robot, RobotOptions, TERRAIN_GROUPS, integration_parameters};
use cmsprl::robot::{PackagePath, RobotModel, RootKind};
use cmsprl::run::Preset;
use cmsprl::skills::{FeatureKind, Method, PretrainConfig, PretrainEnv, PretrainedModule, pretrain_in};
// The rapier the crate builds with, as it re-exports it (no second version to match by hand).
use cmsprl::rapier3d::prelude::*;

/// The scene: a rapier world of its own with a floor and the robot, rebuilt at every reset.
pub struct OwnScene {
    model: Arc<RobotModel>,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    robot: Robot,
    horizon: usize,
    t: usize,
}

impl OwnScene {
    pub fn new(model: Arc<RobotModel>, horizon: usize) -> Result<Self, EnvError> {
        let (mut bodies, mut colliders, mut multibody_joints) =
            (RigidBodySet::new(), ColliderSet::new(), MultibodyJointSet::new());
        let floor = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.05)));
        let slab = ColliderBuilder::cuboid(500.0, 5.0, 0.05)
            .friction(model.data.contact.friction as f32)
            .collision_groups(TERRAIN_GROUPS);
        colliders.insert_with_parent(slab, floor, &mut bodies);
        let robot =
            Robot::insert(model.clone(), RobotOptions::default(), &mut bodies, &mut colliders, &mut multibody_joints)
                .map_err(|e| EnvError::Setup(e.to_string()))?;
        Ok(Self {
            params: integration_parameters(&model),
            model,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            robot,
            horizon,
            t: 0,
        })
    }

    fn reset(&mut self) -> Result<Vec<f32>, EnvError> {
        *self = Self::new(self.model.clone(), self.horizon)?;
        self.observe()
    }

    /// One control step: the model's physics steps with `action` held. Returns the torso's
    /// forward speed over it, or `None` when the state left the finite numbers (a blow-up).
    fn advance(&mut self, action: &[f32]) -> Result<Option<f64>, EnvError> {
        let setup = |e: cmsprl::physics::HandleError| EnvError::Failed(e.to_string());
        let x0 = self.robot.view(&self.multibody_joints).map_err(setup)?.torso_pose().translation.x;
        // Refuses an action of the wrong length or with a NaN before any step (EnvError::from).
        self.robot.set_action(action)?;
        for _ in 0..self.model.frame_skip() {
            self.robot.before_step(&mut self.bodies, &self.multibody_joints).map_err(setup)?;
            self.pipeline.step(
                GRAVITY,
                &self.params,
                &mut self.islands,
                &mut self.broad_phase,
                &mut self.narrow_phase,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                &mut self.ccd,
                &(),
                &(),
            );
            self.robot
                .after_step(&mut self.bodies, &mut self.multibody_joints, self.model.data.physics.dt)
                .map_err(setup)?;
        }
        self.t += 1;
        let view = self.robot.view(&self.multibody_joints).map_err(setup)?;
        let dt = self.model.data.physics.dt * self.model.frame_skip() as f64;
        Ok(view.is_finite().then(|| (view.torso_pose().translation.x - x0) / dt))
    }

    /// The joint state without the torso's x (so the policy does not depend on where it is).
    fn observe(&self) -> Result<Vec<f32>, EnvError> {
        let view = self.robot.view(&self.multibody_joints).map_err(|e| EnvError::Failed(e.to_string()))?;
        Ok(view.qpos()[1..].iter().chain(&view.qvel()).map(|&v| v as f32).collect())
    }

    fn torso_x(&self) -> f64 {
        self.robot.view(&self.multibody_joints).map_or(0.0, |v| v.torso_pose().translation.x)
    }

    fn obs_dim(&self) -> usize {
        cmsprl::physics::state::nq(&self.model) - 1 + cmsprl::physics::state::nv(&self.model)
    }

    /// The step record for `reward`; `speed` None is a blow-up, which ends the episode.
    fn step_record(&self, obs: Vec<f32>, task_features: Vec<f32>, reward: f64, speed: Option<f64>, done: bool) -> Step {
        let robot = RobotStep {
            physics_blowup: speed.is_none(),
            forward_velocity: speed.unwrap_or(0.0),
            torso_x: self.torso_x(),
            ..RobotStep::default()
        };
        let diverged = speed.is_none().then(|| format!("robot `{}`: non-finite state", self.model.name));
        let info = StepInfo { episode_step: self.t, robot: Some(robot), diverged, ..StepInfo::default() };
        let terminated = done || speed.is_none();
        let obs = if speed.is_some() { obs } else { vec![0.0; obs.len()] };
        Step { obs, task_features, reward, terminated, truncated: !terminated && self.t >= self.horizon, info }
    }
}

/// Pre-training's environment: flat ground, reward r^m = forward speed / 10 − 0.05 · mean(a²).
pub struct Flat(pub OwnScene);

impl Env for Flat {
    fn obs_dim(&self) -> usize {
        self.0.obs_dim()
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        self.0.model.action_dim()
    }
    fn horizon(&self) -> usize {
        self.0.horizon
    }
    fn reset(&mut self, _seed: u64) -> Result<Reset, EnvError> {
        Ok(Reset { obs: self.0.reset()?, task_features: Vec::new() })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let speed = self.0.advance(action)?;
        let effort = action.iter().map(|a| (a * a) as f64).sum::<f64>() / action.len() as f64;
        let reward = speed.map_or(0.0, |v| v.clamp(-10.0, 10.0) / 10.0 - 0.05 * effort);
        let obs = self.0.observe()?;
        Ok(self.0.step_record(obs, Vec::new(), reward, speed, false))
    }
}

impl PretrainEnv for Flat {
    fn name(&self) -> String {
        "own-cheetah".into()
    }
    fn feature_kind(&self) -> FeatureKind {
        FeatureKind::Env
    }
    fn feature_dim(&self) -> usize {
        5
    }
    /// How the torso moves: height, pitch, and the x, z and pitch rates (qpos[1..3], qvel[0..3]).
    fn features(&self, obs: &[f32], out: &mut Vec<f32>) {
        let nq = cmsprl::physics::state::nq(&self.0.model) - 1;
        out.clear();
        out.extend_from_slice(&obs[..2]);
        out.extend_from_slice(&obs[nq..nq + 3]);
    }
    fn fork(&self) -> Result<Box<dyn PretrainEnv>, EnvError> {
        Ok(Box::new(Flat(OwnScene::new(self.0.model.clone(), self.0.horizon)?)))
    }
}

/// The task: reach the flag `FLAG` m ahead (+1, the episode ends); s^e is the distance left.
pub struct ReachFlag(pub OwnScene);

const FLAG: f64 = 3.0;

impl Env for ReachFlag {
    fn obs_dim(&self) -> usize {
        self.0.obs_dim()
    }
    fn task_features_dim(&self) -> usize {
        1
    }
    fn action_dim(&self) -> usize {
        self.0.model.action_dim()
    }
    fn horizon(&self) -> usize {
        self.0.horizon
    }
    fn reset(&mut self, _seed: u64) -> Result<Reset, EnvError> {
        let obs = self.0.reset()?;
        Ok(Reset { obs, task_features: vec![(FLAG - self.0.torso_x()) as f32] })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let speed = self.0.advance(action)?;
        let reached = speed.is_some() && self.0.torso_x() >= FLAG;
        let obs = self.0.observe()?;
        let mut step =
            self.0.step_record(obs, vec![(FLAG - self.0.torso_x()) as f32], reached as u8 as f64, speed, reached);
        step.info.score = reached as u32;
        step.info.episode_return = step.reward;
        Ok(step)
    }
}

/// The robot: dm_control's cheetah as a bare URDF (the derived companion gives its motors), planar.
pub fn own_robot() -> Result<Arc<RobotModel>, Box<dyn std::error::Error>> {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/cheetah.urdf");
    Ok(Arc::new(RobotModel::from_urdf(&urdf, Some(RootKind::Planar), &PackagePath::default())?))
}

/// Pre-trains skills in [`Flat`] into `run_dir` (`episodes` episodes of `preset`'s sizes), then
/// trains a controller on [`ReachFlag`] for `controller_episodes` and evaluates it on 10 episodes.
/// Returns the module and the evaluation's mean score and forward speed.
pub fn skills_then_task(
    run_dir: &Path,
    preset: Preset,
    episodes: u64,
    controller_episodes: u64,
) -> Result<(PretrainedModule, f64, f64), Box<dyn std::error::Error>> {
    let model = own_robot()?;
    let config = PretrainConfig {
        episodes,
        run: cmsprl::run::RunSettings { threads: 1, ..PretrainConfig::preset(preset, Method::CmsPrl).run },
        ..PretrainConfig::preset(preset, Method::CmsPrl)
    };
    let env = Box::new(Flat(OwnScene::new(model.clone(), config.horizon)?));
    let summary = pretrain_in(env, &config, run_dir, false, &mut |row| {
        if (row.episode + 1) % 50 == 0 {
            println!(
                "pre-training episode {}: r^m {:.2}, speed {:.2} m/s, discriminator accuracy {:.2}",
                row.episode + 1,
                row.motor_return,
                row.forward_velocity,
                row.discriminator_accuracy
            );
        }
        Ok(())
    })?;
    println!(
        "pre-trained {} episodes ({} updates) in {:.0} s; module in {}",
        summary.episodes,
        summary.updates,
        summary.wall_seconds,
        run_dir.join("motor_primitives").display()
    );
    let mut module = PretrainedModule::load(&run_dir.join("motor_primitives"))?;
    let hrl = HrlConfig {
        episodes: controller_episodes,
        run: cmsprl::run::RunSettings { threads: 1, ..HrlConfig::preset(preset).run },
        ..HrlConfig::preset(preset)
    };
    let mut task = ReachFlag(OwnScene::new(model, hrl.horizon)?);
    let (mut agent, _) = train_controller(&mut task, &mut module, &hrl, None, false, &mut |_| Ok(()))?;
    let report = evaluate_controller(&mut task, &mut module, &mut agent, &hrl, 10)?;
    Ok((module, report.mean_score, report.mean_forward_velocity))
}

#[allow(dead_code)] // a test includes this file for `skills_then_task`
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<u64>());
    let episodes = args.next().transpose()?.unwrap_or(300);
    let controller_episodes = args.next().transpose()?.unwrap_or(40);
    let run_dir = Path::new("runs/own-env-skills");
    let _ = std::fs::remove_dir_all(run_dir);
    let (module, score, speed) = skills_then_task(run_dir, Preset::Default, episodes, controller_episodes)?;
    println!(
        "module: robot {}, φ {:?} ({} values); controller on ReachFlag after {controller_episodes} episodes: \
         mean score {score:.2} of 1, forward speed {speed:.2} m/s (10 evaluation episodes)",
        module.manifest.robot, module.manifest.feature, module.manifest.feature_dim
    );
    Ok(())
}
