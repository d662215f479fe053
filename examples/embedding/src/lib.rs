//! A two-link reacher of the user's own, written against cmsprl's public API only: the arm is a URDF
//! in this file (`RobotModel::from_urdf_text`), simulated by cmsprl's `World`, and the task (bring the
//! fingertip to a target) is the user's [`Env`], which cmsprl's SAC trains like any other.

use std::sync::Arc;

use cmsprl::nalgebra::Point3;
use cmsprl::physics::Terrain;
use cmsprl::prelude::*;
use cmsprl::rand::{RngExt, SeedableRng};
use cmsprl::rand_chacha::ChaCha8Rng;

/// Two 0.1 m links on hinges about z above a fixed base, 0.5 N·m motors; the fingertip is `tip`.
pub const REACHER_URDF: &str = r#"<robot name="reacher">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><geometry><box size="0.05 0.05 0.02"/></geometry></collision></link>
  <link name="upper"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="tip"/>
  <joint name="shoulder" type="continuous"><origin xyz="0 0 0.02"/><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit effort="0.5" velocity="20"/><dynamics damping="0.05"/></joint>
  <joint name="elbow" type="revolute"><origin xyz="0.1 0 0"/><parent link="upper"/><child link="lower"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="0.5" velocity="20"/><dynamics damping="0.05"/></joint>
  <joint name="fingertip" type="fixed"><origin xyz="0.1 0 0"/><parent link="lower"/><child link="tip"/></joint>
</robot>"#;

/// Reach: the reward each control step is minus the fingertip's distance to the target (m); an
/// episode is 50 control steps; the target is drawn in the arm's reach at every reset.
pub struct Reacher {
    world: World,
    target: Point3<f64>,
    t: usize,
}

impl Reacher {
    pub fn new() -> Result<Self, Box<dyn std::error::Error>> {
        let model = RobotModel::from_urdf_text(REACHER_URDF, "reacher", Some(RootKind::Fixed))?;
        let world = World::new(Arc::new(model), Terrain::flat(), WorldOptions::default());
        Ok(Reacher { world, target: Point3::origin(), t: 0 })
    }

    /// The fingertip's distance to the target, m.
    pub fn distance(&self) -> f64 {
        let tip = self.world.link_pose_by_name("tip").expect("the reacher has a tip").translation.vector;
        let d = Point3::from(tip) - self.target;
        (d.x * d.x + d.y * d.y).sqrt()
    }

    fn obs(&self) -> Vec<f32> {
        let q = self.world.qpos();
        let v = self.world.qvel();
        let mut obs: Vec<f32> = q.iter().flat_map(|a| [a.cos() as f32, a.sin() as f32]).collect();
        obs.extend(v.iter().map(|&x| x as f32));
        obs.extend([self.target.x as f32, self.target.y as f32]);
        obs
    }
}

impl Env for Reacher {
    fn obs_dim(&self) -> usize {
        8
    }
    fn task_features_dim(&self) -> usize {
        0
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn horizon(&self) -> usize {
        50
    }
    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (r, angle) = (rng.random_range(0.05..0.19), rng.random_range(-3.1..3.1f64));
        self.target = Point3::new(r * angle.cos(), r * angle.sin(), 0.02);
        let state = cmsprl::physics::State { qpos: vec![0.0; 2], qvel: vec![0.0; 2] };
        self.world.set_state(&state).map_err(|e| EnvError::Failed(e.to_string()))?;
        self.t = 0;
        Ok(Reset { obs: self.obs(), ..Reset::default() })
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        self.world.set_action(action)?;
        for _ in 0..self.world.model().frame_skip() {
            self.world.step_physics();
        }
        if !self.world.is_finite() {
            return Err(EnvError::Failed("the reacher's state is not finite".into()));
        }
        self.t += 1;
        let info = StepInfo { episode_step: self.t, ..StepInfo::default() };
        Ok(Step { obs: self.obs(), reward: -self.distance(), truncated: self.t >= 50, info, ..Step::default() })
    }
}

/// Trains SAC on the reacher for `steps` control steps from `seed` and evaluates it and a random
/// policy over the same 10 targets: (trained, random) mean returns.
pub fn train_reacher(steps: u64, seed: u64) -> Result<(EvalReport, EvalReport), Box<dyn std::error::Error>> {
    let mut env = Reacher::new()?;
    let config = TrainConfig {
        sac: SacConfig { hidden_width: 64, hidden_depth: 2, d2rl: false, batch_size: 128, ..SacConfig::default() },
        total_steps: steps,
        random_steps: 500,
        learning_starts: 500,
        run: RunSettings { eval_every: 0, seed, threads: 1, ..TrainConfig::default().run },
        ..TrainConfig::default()
    };
    let (mut sac, _) = train(&mut env, &config, None, false, &mut |_| Ok(()))?;
    let seeds = |i| 1_000 + i as u64;
    let trained = evaluate(&mut env, 10, seeds, &mut SacPolicy { sac: &mut sac, deterministic: true })?;
    let random = evaluate(&mut env, 10, seeds, &mut cmsprl::env::RandomPolicy::new(seed))?;
    Ok((trained, random))
}
