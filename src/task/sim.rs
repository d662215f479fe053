//! `RobotSim`: what every environment does with its robot, in one place: the seeded reset with
//! the noise of docs/tasks.md "Reset noise", a control step of `frame_skip` physics steps, the fall
//! rule, blow-up
//! detection, and the proprioceptive observation.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::course::TerrainKind;
use crate::env::{EnvError, RobotStep, Step, StepInfo};
use crate::physics::{
    ActionError, ContactRule, InsertError, ObservationBuffers, State, StateError, Terrain, World, WorldOptions,
};
use crate::robot::{RobotModel, Root};

/// Reset noise and blow-up bound (docs/tasks.md "Reset noise" and "Physics blow-up").
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Joint positions get U(−q, q) noise at reset (a free root: its position and quaternion).
    pub position_noise: f64,
    /// Joint velocities get `velocity_noise` · N(0, 1) at reset.
    pub velocity_noise: f64,
    /// A generalized speed above this (rad/s or m/s) is treated as a physics blow-up.
    pub max_speed: f64,
    /// Which contacts with a piece tagged lava count as touching it (the task file's `lava_contact`).
    pub lava_contact: ContactRule,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig { position_noise: 0.1, velocity_noise: 0.1, max_speed: 500.0, lava_contact: ContactRule::Touching }
    }
}

/// What one control step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutcome {
    /// Torso x displacement over the step, m.
    pub dx: f64,
    /// Torso forward velocity averaged over the step, m/s.
    pub forward_velocity: f64,
    /// Non-finite state or a speed above `max_speed`.
    pub blowup: bool,
    /// A robot body touched lava in one of the step's physics steps.
    pub lava: bool,
}

pub struct RobotSim {
    world: World,
    config: SimConfig,
    buffers: ObservationBuffers,
    rng: ChaCha8Rng,
}

impl RobotSim {
    /// The robot on `terrain`.
    ///
    /// # Panics
    /// If rapier refuses one of the model's joints; [`Self::try_new`] says so instead.
    pub fn new(model: Arc<RobotModel>, terrain: Terrain, config: SimConfig) -> Self {
        Self::try_new(model, terrain, config).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The robot on `terrain`, or why rapier cannot take it.
    pub fn try_new(model: Arc<RobotModel>, terrain: Terrain, config: SimConfig) -> Result<Self, InsertError> {
        Ok(RobotSim {
            world: World::try_new(model, terrain, WorldOptions::default())?,
            config,
            buffers: ObservationBuffers::default(),
            rng: ChaCha8Rng::seed_from_u64(0),
        })
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    pub fn model(&self) -> &RobotModel {
        self.world.model()
    }

    /// Replaces the terrain (the next `reset` places the robot on it).
    pub fn set_terrain(&mut self, terrain: Terrain) {
        self.world.set_terrain(terrain);
    }

    /// The episode's random stream (reset noise; tasks draw their courses from their own seed).
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Puts the robot at its noisy initial state for `seed`, lifted so no shape is below z = 0, then
    /// takes one control step with zero action (docs/tasks.md "Reset noise"). When that step blows
    /// up, what diverged ([`RobotSim::divergence`]): the episode then ends at its first step.
    pub fn reset(&mut self, seed: u64) -> Result<Option<String>, StateError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let mut state = State { qpos: zero_qpos(&self.world), qvel: vec![0.0; self.world.nv()] };
        let q = self.config.position_noise;
        for v in state.qpos.iter_mut() {
            *v += self.rng.random_range(-q..=q);
        }
        if let Root::Free { .. } = self.model().root {
            let n = state.qpos[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
            state.qpos[3..7].iter_mut().for_each(|x| *x /= n);
        }
        for v in state.qvel.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            *v = self.config.velocity_noise * z;
        }
        self.world.set_state(&state)?;
        let lowest = self.world.lowest_point();
        if lowest < 0.0
            && let Some(z) = root_z_index(self.model())
        {
            state.qpos[z] -= lowest;
            self.world.set_state(&state)?;
        }
        let zeros = vec![0.0; self.model().action_dim()];
        let settle = self.control_step(&zeros).expect("zeros of the action dimension are a valid action");
        Ok(settle.blowup.then(|| self.divergence()))
    }

    /// What diverged in a blow-up, naming the robot: the coordinate that went first in the physics
    /// step that crossed the bound, its joint and the body that joint moves (`World::divergence`).
    pub fn divergence(&self) -> String {
        let bound = self.config.max_speed;
        let first = self.world.divergence(bound);
        format!("robot `{}`: {first} (blow-up bound {bound} rad/s or m/s)", self.model().name)
    }

    /// Applies `action` for one control interval; one of the wrong length or with a non-finite
    /// entry is refused before any physics step.
    pub fn control_step(&mut self, action: &[f32]) -> Result<ControlOutcome, ActionError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Physics);
        let x0 = self.world.torso_pose().translation.x;
        self.world.set_action(action)?;
        let mut out = ControlOutcome::default();
        // The lava rule: touching a piece tagged lava in any physics step of the control step.
        let lava = TerrainKind::Lava.tag();
        let has_lava = self.world.terrain().pieces.iter().any(|p| p.tag == lava);
        for _ in 0..self.model().frame_skip() {
            self.world.step_physics();
            if !self.world.is_finite() || self.world.max_speed() > self.config.max_speed {
                out.blowup = true;
                return Ok(out);
            }
            if has_lava && self.world.touches_tag(lava, self.config.lava_contact) {
                out.lava = true;
            }
        }
        let x1 = self.world.torso_pose().translation.x;
        out.dx = x1 - x0;
        out.forward_velocity = out.dx / self.model().data.physics.control_interval;
        Ok(out)
    }

    /// Whether the robot meets its fall rule, with the torso height measured as `torso_height`
    /// (height above z = 0 on flat ground, above the surface below on stairs).
    pub fn has_fallen(&self, torso_height: f64) -> bool {
        let pose = self.world.torso_pose();
        let r = pose.rotation.to_rotation_matrix();
        self.model().data.fall.has_fallen(torso_height, r[(2, 2)], self.world.torso_pitch())
    }

    /// Writes `s` into `out`.
    pub fn observe(&mut self, out: &mut Vec<f32>) {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Sensing);
        self.buffers.proprioception(&self.world, out)
    }
}

/// Generalized positions of the zero pose (root at its model origin, identity rotation; joints at
/// `RobotModel::home_joint_positions`).
fn zero_qpos(world: &World) -> Vec<f64> {
    let model = world.model();
    let mut q = Vec::with_capacity(world.nq());
    match &model.root {
        Root::Planar { x, z, .. } => {
            let o = model.root.origin().translation.vector;
            for k in 0..3 {
                q.push(if k == *x {
                    o.x
                } else if k == *z {
                    o.z
                } else {
                    0.0
                });
            }
        }
        Root::Free { origin, .. } => {
            let t = origin.translation.vector;
            let r = origin.rotation;
            q.extend_from_slice(&[t.x, t.y, t.z, r.w, r.i, r.j, r.k]);
        }
        Root::Fixed { .. } => {}
    }
    q.extend(model.home_joint_positions());
    q
}

fn root_z_index(model: &RobotModel) -> Option<usize> {
    match model.root {
        Root::Planar { z, .. } => Some(z),
        Root::Free { .. } => Some(2),
        Root::Fixed { .. } => None,
    }
}

/// Episode bookkeeping every environment shares: steps taken, score (+1 events), undiscounted
/// return, whether the episode has ended, and the `Step` record built from them.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    pub step: usize,
    pub score: u32,
    pub episode_return: f64,
    pub ended: bool,
    /// The reset blew up (what diverged): the first step ends the episode as a blow-up, without
    /// stepping a diverged state.
    pub reset_blowup: Option<String>,
}

impl Default for Episode {
    /// Not started: `step` is refused until `start`.
    fn default() -> Self {
        Episode { step: 0, score: 0, episode_return: 0.0, ended: true, reset_blowup: None }
    }
}

impl Episode {
    /// Starts an episode after a reset; `reset_blowup`: what diverged if the reset blew up.
    pub fn start(&mut self, reset_blowup: Option<String>) {
        *self = Episode { ended: false, reset_blowup, ..Episode::default() };
    }

    /// Counts a step about to be taken; refuses one after the episode ended (or before a reset).
    pub fn begin_step(&mut self) -> Result<(), EnvError> {
        if self.ended {
            return Err(EnvError::NeedsReset);
        }
        self.step += 1;
        Ok(())
    }

    /// The step that ends an episode on a physics blow-up (`diverged`: what diverged): zeroed
    /// observations, terminated.
    pub fn blowup(&mut self, obs: &mut [f32], task_features: &mut [f32], diverged: String) -> Step {
        self.ended = true;
        obs.iter_mut().for_each(|o| *o = 0.0);
        task_features.iter_mut().for_each(|f| *f = 0.0);
        let info = StepInfo {
            robot: Some(RobotStep { physics_blowup: true, ..RobotStep::default() }),
            episode_step: self.step,
            score: self.score,
            episode_return: self.episode_return,
            diverged: Some(diverged),
        };
        Step {
            obs: obs.to_vec(),
            task_features: task_features.to_vec(),
            reward: 0.0,
            terminated: true,
            truncated: false,
            info,
        }
    }

    /// Records a step's reward (`scored`: whether a positive reward counts as a +1 event) and
    /// builds its `Step`: terminated on a fall, truncated at `horizon`.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        reward: f64,
        scored: bool,
        fell: bool,
        horizon: usize,
        outcome: &ControlOutcome,
        torso_x: f64,
        obs: &[f32],
        task_features: &[f32],
    ) -> Step {
        if scored && reward > 0.0 {
            self.score += 1;
        }
        self.episode_return += reward;
        let truncated = !fell && self.step >= horizon;
        self.ended = fell || truncated;
        Step {
            obs: obs.to_vec(),
            task_features: task_features.to_vec(),
            reward,
            terminated: fell,
            truncated,
            info: StepInfo {
                robot: Some(RobotStep {
                    fell,
                    physics_blowup: false,
                    forward_velocity: outcome.forward_velocity,
                    torso_x,
                }),
                episode_step: self.step,
                score: self.score,
                episode_return: self.episode_return,
                diverged: None,
            },
        }
    }
}
