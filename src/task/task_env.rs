//! `TaskEnv`: a robot on a task's course with the task's sparse reward (docs/tasks.md "Common rules"):
//! +1 when progress rises above its previous maximum (at most one a step), −1 and the end on a fall
//! or a lava contact, 0 otherwise; truncated after the task's episode steps. V-track pays +1 per step
//! on the target speed, Goals +1 per target reached. `info.score` counts the +1 events and
//! `info.episode_return` is the undiscounted return (with the −1).
//!
//! Task features s^e (separate from the proprioceptive s, which the motor primitives see alone):
//! Hurdles, Limbos, Gaps, Stairs 3; V-track 2; Goals 4 (see `task_features`).

use std::f64::consts::PI;
use std::sync::Arc;

use nalgebra::{Point3, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::{TaskKind, TaskSpec};
use super::course::{Course, Layout};
use super::sim::{Episode, RobotSim, SimConfig};
use crate::env::{Env, EnvError, Reset, Step, check_action};
use crate::physics::ContactRule;
use crate::robot::{RobotModel, Root};

/// Mixed into the episode seed for the course, so course and reset noise are independent streams.
const COURSE_STREAM: u64 = 0xC0_0125E;

/// A target of the Goals task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub position: Vector2<f64>,
    pub velocity: Vector2<f64>,
}

/// Per-episode state of the tasks that are not obstacle courses.
#[derive(Clone, Debug, PartialEq)]
enum Tracker {
    Progress { max: usize },
    VTrack { target_speed: f64, steps_to_change: usize },
    Goals { target: Target, reached: usize },
}

pub struct TaskEnv {
    sim: RobotSim,
    spec: TaskSpec,
    course: Course,
    tracker: Tracker,
    rng: ChaCha8Rng,
    episode: Episode,
    obs: Vec<f32>,
    features: Vec<f32>,
    /// Index of the torso height in `s`, replaced by the height above the surface below on Stairs.
    height_index: Option<usize>,
}

impl TaskEnv {
    /// `task`: a built-in task name or a task file; `model`: the robot.
    pub fn new(model: Arc<RobotModel>, task: &str) -> Result<Self, EnvError> {
        let spec = TaskSpec::load(task, &model.name).map_err(|e| EnvError::Setup(e.to_string()))?;
        Self::from_spec(model, spec)
    }

    pub fn from_spec(model: Arc<RobotModel>, spec: TaskSpec) -> Result<Self, EnvError> {
        let height_index = match model.root {
            // s drops root x (planar) or x and y (free): z is the first root entry left.
            Root::Planar { x, z, .. } => Some(if x < z { z - 1 } else { z }),
            Root::Free { .. } => Some(0),
            Root::Fixed { .. } => None,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(COURSE_STREAM);
        let walls = matches!(model.root, Root::Free { .. });
        let course = Course::generate(&spec, &mut rng, walls);
        let lava_contact = match &spec.kind {
            TaskKind::Gaps(g) => g.lava_contact,
            _ => ContactRule::default(),
        };
        let sim = RobotSim::try_new(model, course.terrain.clone(), SimConfig { lava_contact, ..SimConfig::default() })
            .map_err(|e| EnvError::Setup(e.to_string()))?;
        Ok(TaskEnv {
            sim,
            spec,
            course,
            tracker: Tracker::Progress { max: 0 },
            rng,
            episode: Episode::default(),
            obs: Vec::new(),
            features: Vec::new(),
            height_index,
        })
    }

    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    pub fn course(&self) -> &Course {
        &self.course
    }

    /// The current Goals target, if this is the Goals task.
    pub fn goal(&self) -> Option<Target> {
        match &self.tracker {
            Tracker::Goals { target, .. } => Some(*target),
            _ => None,
        }
    }

    fn is_planar(&self) -> bool {
        matches!(self.sim.model().root, Root::Planar { .. })
    }

    /// Torso height used by the observation and the fall rule: above the surface below on Stairs
    /// (ray cast down, the robot ignored), above z = 0 elsewhere.
    fn torso_height(&self) -> f64 {
        let p = self.sim.world().torso_pose().translation.vector;
        match self.spec.kind {
            TaskKind::Stairs(_) => self.sim.world().height_above_terrain(Point3::from(p)).unwrap_or(p.z),
            _ => p.z,
        }
    }

    fn new_target(&mut self, index: usize) -> Target {
        let TaskKind::Goals(g) = &self.spec.kind else { unreachable!("goals only") };
        let (g_distance, g_half_angle, g_drift) = (g.distance, g.heading_half_angle, g.drift_speed);
        let com = self.sim.world().center_of_mass();
        let distance = if g_distance[0] == g_distance[1] {
            g_distance[0]
        } else {
            self.rng.random_range(g_distance[0]..=g_distance[1])
        };
        let (position, drift_dir) = if self.is_planar() {
            let dir = if self.rng.random_bool(0.5) { 1.0 } else { -1.0 };
            (Vector2::new(com.x + distance, 0.0), Vector2::new(dir, 0.0))
        } else {
            let heading = self.heading();
            let angle = heading + self.rng.random_range(-g_half_angle..=g_half_angle);
            let drift = self.rng.random_range(-PI..PI);
            (
                Vector2::new(com.x + distance * angle.cos(), com.y + distance * angle.sin()),
                Vector2::new(drift.cos(), drift.sin()),
            )
        };
        // Every other target moves.
        let velocity = if index % 2 == 1 { drift_dir * g_drift } else { Vector2::zeros() };
        Target { position, velocity }
    }

    /// Torso heading (yaw of its x axis in the horizontal plane).
    fn heading(&self) -> f64 {
        let x_axis = self.sim.world().torso_pose().rotation * nalgebra::Vector3::x();
        x_axis.y.atan2(x_axis.x)
    }

    fn write_observation(&mut self) {
        self.sim.observe(&mut self.obs);
        if let (TaskKind::Stairs(_), Some(i)) = (&self.spec.kind, self.height_index) {
            self.obs[i] = self.torso_height() as f32;
        }
        self.features = self.task_features();
    }

    /// s^e for the current state (docs/tasks.md "Observation and task features s^e").
    pub fn task_features(&self) -> Vec<f32> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::TaskFeatures);
        let x = self.sim.world().torso_pose().translation.x;
        let next = |marks: &[f64]| marks.iter().position(|&m| m > x);
        let v: Vec<f64> = match (&self.course.layout, &self.tracker) {
            (Layout::Hurdles { xs, heights }, _) => match next(xs) {
                Some(i) => vec![xs[i] - x, 2.0 * heights[i], 1.0],
                None => vec![10.0, 0.1, 0.0],
            },
            (Layout::Limbos { xs, bottoms }, _) => match next(xs) {
                Some(i) => vec![xs[i] - x, bottoms[i] + 0.2, 1.0],
                None => vec![1.0, 2.0, 0.0],
            },
            (Layout::Gaps { gap_starts, platform_starts }, _) => match next(platform_starts) {
                Some(i) => vec![(gap_starts[i] - x).max(0.0), platform_starts[i] - x, 1.0],
                None => vec![10.0, 10.0, 0.0],
            },
            (Layout::Stairs { centres, .. }, _) => match next(centres) {
                Some(i) => vec![centres[i] - x, centres.get(i + 1).map_or(10.0, |c| c - x), 1.0],
                None => vec![10.0, 20.0, 0.0],
            },
            (Layout::Flat, Tracker::VTrack { target_speed, steps_to_change }) => {
                let every = match &self.spec.kind {
                    TaskKind::VTrack(v) => v.change_every,
                    _ => 1,
                };
                vec![*target_speed, *steps_to_change as f64 / every as f64]
            }
            (Layout::Flat, Tracker::Goals { target, .. }) => {
                let com = self.sim.world().center_of_mass();
                let (rel, vel) = (target.position - Vector2::new(com.x, com.y), target.velocity);
                let h = if self.is_planar() { 0.0 } else { self.heading() };
                let (c, s) = (h.cos(), h.sin());
                let to_heading = |v: Vector2<f64>| Vector2::new(c * v.x + s * v.y, -s * v.x + c * v.y);
                let (rel, vel) = (to_heading(rel), to_heading(vel));
                let planar = self.is_planar();
                vec![rel.x, if planar { 0.0 } else { rel.y }, vel.x, if planar { 0.0 } else { vel.y }]
            }
            (Layout::Flat, Tracker::Progress { .. }) => vec![],
        };
        v.into_iter().map(|f| f as f32).collect()
    }
}

impl Env for TaskEnv {
    fn obs_dim(&self) -> usize {
        self.sim.model().obs_dim()
    }

    fn task_features_dim(&self) -> usize {
        match self.spec.kind {
            TaskKind::Hurdles(_) | TaskKind::Limbos(_) | TaskKind::Gaps(_) | TaskKind::Stairs(_) => 3,
            TaskKind::VTrack(_) => 2,
            TaskKind::Goals(_) => 4,
        }
    }

    fn action_dim(&self) -> usize {
        self.sim.model().action_dim()
    }

    fn horizon(&self) -> usize {
        self.spec.episode_steps
    }

    fn reset(&mut self, seed: u64) -> Result<Reset, EnvError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ COURSE_STREAM);
        let walls = matches!(self.sim.model().root, Root::Free { .. });
        self.course = Course::generate(&self.spec, &mut self.rng, walls);
        self.sim.set_terrain(self.course.terrain.clone());
        let diverged = self.sim.reset(seed)?;
        self.tracker = match &self.spec.kind {
            TaskKind::VTrack(v) => {
                let speed = v.speed;
                Tracker::VTrack {
                    target_speed: self.rng.random_range(speed[0]..=speed[1]),
                    steps_to_change: v.change_every,
                }
            }
            TaskKind::Goals(_) => {
                let target = self.new_target(0);
                Tracker::Goals { target, reached: 0 }
            }
            _ => Tracker::Progress { max: self.course.layout.progress(self.sim.world().torso_pose().translation.x) },
        };
        self.write_observation();
        if diverged.is_some() {
            // A diverged state is no observation to act on.
            self.obs.iter_mut().chain(self.features.iter_mut()).for_each(|o| *o = 0.0);
        }
        self.episode.start(diverged);
        Ok(Reset { obs: self.obs.clone(), task_features: self.features.clone() })
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        check_action(action, self.action_dim())?;
        self.episode.begin_step()?;
        if let Some(diverged) = self.episode.reset_blowup.take() {
            return Ok(self.episode.blowup(&mut self.obs, &mut self.features, diverged));
        }
        let outcome = self.sim.control_step(action)?;
        if outcome.blowup {
            let diverged = self.sim.divergence();
            return Ok(self.episode.blowup(&mut self.obs, &mut self.features, diverged));
        }
        let fell = outcome.lava || self.sim.has_fallen(self.torso_height());
        let torso_x = self.sim.world().torso_pose().translation.x;
        let dt = self.sim.model().data.physics.control_interval;
        let mut reward = 0.0;
        if fell {
            reward = -1.0;
        } else {
            let progress = self.course.layout.progress(torso_x);
            let mut replacement = None;
            match (&mut self.tracker, &self.spec.kind) {
                (Tracker::Progress { max }, _) => {
                    // At most +1 a step; a jump past several marks pays over the next steps.
                    if progress > *max {
                        *max += 1;
                        reward = 1.0;
                    }
                }
                (Tracker::VTrack { target_speed, steps_to_change }, TaskKind::VTrack(v)) => {
                    if (outcome.forward_velocity - *target_speed).abs() <= v.tolerance {
                        reward = 1.0;
                    }
                    *steps_to_change -= 1;
                    if *steps_to_change == 0 {
                        *target_speed = self.rng.random_range(v.speed[0]..=v.speed[1]);
                        *steps_to_change = v.change_every;
                    }
                }
                (Tracker::Goals { target, reached }, TaskKind::Goals(g)) => {
                    target.position += target.velocity * dt;
                    let com = self.sim.world().center_of_mass();
                    let d = if matches!(self.sim.model().root, Root::Planar { .. }) {
                        (target.position.x - com.x).abs()
                    } else {
                        (target.position - Vector2::new(com.x, com.y)).norm()
                    };
                    if d <= g.reach {
                        reward = 1.0;
                        *reached += 1;
                        replacement = Some(*reached);
                    }
                }
                _ => unreachable!("tracker matches the task kind"),
            }
            if let Some(index) = replacement {
                let next = self.new_target(index);
                if let Tracker::Goals { target, .. } = &mut self.tracker {
                    *target = next;
                }
            }
        }
        self.write_observation();
        Ok(self.episode.record(
            reward,
            true,
            fell,
            self.spec.episode_steps,
            &outcome,
            torso_x,
            &self.obs,
            &self.features,
        ))
    }
}

/// The environment named by `task` for `model`: `basic` or a task, its episodes `horizon` control
/// steps long (`None`: the environment's own: `BasicEnvConfig`'s for `basic`, the task file's
/// `episode_steps` for a task).
pub fn make_env(
    model: Arc<RobotModel>,
    task: &str,
    horizon: Option<usize>,
) -> Result<Box<dyn super::RobotEnv>, EnvError> {
    if horizon == Some(0) {
        return Err(EnvError::Setup(format!("{task}: an episode of 0 control steps")));
    }
    if task == "basic" {
        let mut config = super::BasicEnvConfig::default();
        config.horizon = horizon.unwrap_or(config.horizon);
        return Ok(Box::new(super::BasicEnv::new(model, config)?));
    }
    let mut env = TaskEnv::new(model, task)?;
    env.spec.episode_steps = horizon.unwrap_or(env.spec.episode_steps);
    Ok(Box::new(env))
}

impl super::RobotEnv for TaskEnv {
    fn sim(&self) -> &RobotSim {
        &self.sim
    }

    fn sim_mut(&mut self) -> &mut RobotSim {
        &mut self.sim
    }
}
