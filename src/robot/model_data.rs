//! The companion file `models/<robot>.toml`: what a URDF cannot say (gears, armature, springs, servo
//! data, the fall rule, physics step and control interval, contact rules).
//!
//! Every field is validated at load; an error names the file, the key and the value.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use super::RobotError;
use super::description::{JointKind, RobotDescription};

/// The parsed companion file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelData {
    /// The URDF this file completes, relative to this file.
    pub urdf: String,
    /// The torso link: its pose is the robot's pose (fall rule, forward velocity, observations).
    pub torso: String,
    pub physics: PhysicsData,
    pub root: RootData,
    pub contact: ContactData,
    pub fall: FallRule,
    /// Per-joint data beyond URDF's `<dynamics damping>`: stiffness (spring to 0) and armature.
    #[serde(default)]
    pub joints: BTreeMap<String, JointData>,
    /// Actuators in action order.
    #[serde(rename = "actuator", default)]
    pub actuators: Vec<ActuatorData>,
    /// Stiff joint-space couplings Σ c_i q_i = 0 (the quadruped's pitch + knee + ankle = 0).
    #[serde(rename = "coupling", default)]
    pub couplings: Vec<CouplingData>,
    /// The home pose, rad or m by joint name: where an episode starts (before reset noise) and what
    /// PD servos hold at a zero action. A joint not named starts at 0, or its nearer limit where its
    /// range excludes 0.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub home: BTreeMap<String, f64>,
    /// How the motors are driven: torque (the default) or PD servos around the home pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuation: Option<ActuationData>,
}

/// `[actuation]`: what an action means for the companion's motors (docs/robots.md "PD servos").
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuationData {
    pub kind: ActuationKind,
    /// k_p, N·m/rad (N/m on a slider), for every motor's joint; absent: the motor's gear (its torque
    /// limit) per radian, so a one-radian error asks for the full torque (legged_gym's Go2: 20 at a
    /// 23.7 N·m limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// k_d, N·m·s/rad; absent: k_p / 40 (legged_gym's Go2: 0.5 at k_p = 20).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Target offset per unit of action, rad or m: the target is home + scale · a, a ∈ [−1, 1]
    /// (legged_gym's 0.25).
    #[serde(default = "default_action_scale")]
    pub action_scale: f64,
}

fn default_action_scale() -> f64 {
    ActuationData::PD_ACTION_SCALE
}

impl ActuationData {
    /// legged_gym's action scale for Unitree robots, rad per unit action.
    pub const PD_ACTION_SCALE: f64 = 0.25;
    /// k_p / k_d where the file gives no damping (legged_gym's Go2: 20 / 0.5), s⁻¹.
    pub const PD_STIFFNESS_PER_DAMPING: f64 = 40.0;

    /// PD servos with gains from each motor's torque limit and legged_gym's action scale.
    pub fn pd() -> Self {
        ActuationData { kind: ActuationKind::Pd, stiffness: None, damping: None, action_scale: Self::PD_ACTION_SCALE }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ActuationKind {
    /// An action is a torque: τ = gear · a (each `[[actuator]]` as written).
    Torque,
    /// An action is a target angle: every motor becomes a PD servo on its joint,
    /// τ = clamp(k_p (home + scale · a − q) − k_d q̇, ±gear), as legged_gym and Isaac Lab drive
    /// Unitree robots.
    Pd,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsData {
    /// Physics timestep, s.
    pub dt: f64,
    /// Control interval, s: each control step is `control_interval / dt` physics steps.
    pub control_interval: f64,
    /// rapier solver iterations per physics step (they act as substeps).
    pub solver_iterations: usize,
    /// Why these were chosen (documentation only).
    #[serde(default)]
    pub note: String,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RootKind {
    /// The URDF's root chain `world -slide x-> -slide z-> -hinge y-> torso` (any order of the two
    /// slides) becomes one rapier joint free in x, z and pitch, kept exactly planar.
    Planar,
    /// A `floating` joint from `world`: six degrees of freedom.
    Free,
    /// The torso welded to the world.
    Fixed,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RootData {
    pub kind: RootKind,
    /// Height of the torso's origin at the zero pose, m, where it differs from the URDF's (a bare
    /// URDF's derived companion lifts the robot until its lowest collision point is on the floor).
    /// Absent with a `[home]` table: computed the same way from the home pose, since a URDF's own
    /// height is for its zero pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spawn_z: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ContactData {
    /// Friction coefficient of robot–floor contacts (MuJoCo's max rule already applied).
    pub friction: f64,
    /// Per-link friction where it differs (the quadruped's toes).
    #[serde(default)]
    pub friction_overrides: BTreeMap<String, f64>,
    /// Whether the robot's bodies collide with each other (never parent with child).
    pub self_collision: bool,
    /// How a collision mesh collides: as its convex hull (MuJoCo's choice, the default) or as the
    /// convex parts of a decomposition, for concave bodies (`robot::mesh::read_mesh_parts`).
    #[serde(default)]
    pub mesh_collision: MeshCollision,
}

/// [`ContactData::mesh_collision`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshCollision {
    #[default]
    Hull,
    Decomposition,
}

/// The fall rule: the episode ends when the conditions hold (`all` of them, or `any`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FallRule {
    pub combine: FallCombine,
    /// Torso height (m) below which the condition holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torso_z_below: Option<f64>,
    /// Torso up-axis z component (R_zz) below which the condition holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upright_below: Option<f64>,
    /// |torso pitch| (rad) above which the condition holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_abs_above: Option<f64>,
}

impl FallRule {
    /// No condition (a base for the derived rules; a rule needs at least one to validate).
    fn never() -> Self {
        FallRule { combine: FallCombine::Any, torso_z_below: None, upright_below: None, pitch_abs_above: None }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FallCombine {
    All,
    Any,
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointData {
    /// Spring stiffness toward q = 0, N·m/rad (applied explicitly, as MuJoCo's passive force).
    #[serde(default)]
    pub stiffness: f64,
    /// Armature: rotor inertia added to the joint-space mass diagonal, kg·m².
    #[serde(default)]
    pub armature: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum ActuatorData {
    /// Torque motor τ = gear · clamp(a, −1, 1) on one joint.
    Motor {
        name: String,
        joint: String,
        gear: f64,
        /// The motor's no-load speed (rad/s or m/s): the torque it gives along the joint's motion
        /// falls linearly from the full τ at rest to 0 at this speed, a DC motor's torque-speed line
        /// (braking against the motion is not limited). Absent: no limit, as dm_control's motors. A
        /// bare URDF's motors take it from `<limit velocity>` (docs/robots.md "A bare URDF").
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_limit: Option<f64>,
    },
    /// Filtered position servo (dm_control's quadruped): the action a ∈ [−1, 1] is mapped linearly
    /// onto `ctrl_range`, filtered (time constant `filter_time_constant`) into an activation, and the
    /// force `gain · (activation − length)` acts along `length = Σ coef_i q_i`, i.e. joint i gets
    /// `coef_i · force`.
    Servo {
        name: String,
        joints: BTreeMap<String, f64>,
        gain: f64,
        filter_time_constant: f64,
        ctrl_range: [f64; 2],
        /// The force is clamped to this range (MuJoCo's `forcerange`); absent: not limited, as
        /// dm_control's quadruped.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        force_range: Option<[f64; 2]>,
    },
}

impl ActuatorData {
    pub fn name(&self) -> &str {
        match self {
            ActuatorData::Motor { name, .. } | ActuatorData::Servo { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingData {
    /// Coefficients c_i of the constraint Σ c_i q_i = 0.
    pub joints: BTreeMap<String, f64>,
    /// Spring stiffness on the violation, N·m/rad.
    pub stiffness: f64,
    /// Damping on the violation rate, N·m·s/rad.
    pub damping: f64,
}

impl ModelData {
    /// Reads and validates a companion file. Joint and link names are checked against the URDF later
    /// (see `RobotModel::load`), since this file alone does not know them.
    pub fn from_file(path: &Path) -> Result<Self, RobotError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| RobotError::Io { path: path.to_path_buf(), message: e.to_string() })?;
        Self::from_str(&text, path)
    }

    /// Parses and validates companion-file text; `path` is only used in error messages.
    pub fn from_str(text: &str, path: &Path) -> Result<Self, RobotError> {
        let data: ModelData =
            toml::from_str(text).map_err(|e| RobotError::Toml { path: path.to_path_buf(), message: e.to_string() })?;
        data.validate(path)?;
        Ok(data)
    }

    /// The companion a bare URDF gets (docs/robots.md "A bare URDF"), without the warnings of
    /// [`Self::derived_with_warnings`].
    pub fn derived(d: &RobotDescription, urdf_file: &str, root: Option<RootKind>) -> ModelData {
        Self::derived_with_warnings(d, urdf_file, root).0
    }

    /// The companion a bare URDF gets (docs/robots.md "A bare URDF"), and a warning, naming the
    /// joint, for every motor it had to guess or leave out. The torso is the child of a floating
    /// joint from the root link when there is one (held `free` unless `root` says otherwise), else
    /// the root link (held `fixed` unless asked); every moving joint gets an armature of
    /// [`DEFAULT_ARMATURE`]; one motor per moving joint with the URDF's `<limit effort>` as its gear
    /// and `<limit velocity>` as its no-load speed: where the file gives no effort (no `<limit>`, 0,
    /// or Gazebo's −1) the gear is a guess, the robot's weight at the reach of what the joint moves;
    /// a joint locked to a zero range (`[0, 0]`) gets none, nor do the parts of a spherical or planar
    /// joint without an effort. The robot is lifted until its lowest collision point, in the pose it
    /// starts in (each joint at 0 or its nearer limit), is 1 mm above the floor; a free robot has
    /// fallen when its torso is below half its standing height (or upside down, for a torso frame
    /// under 2 cm); 200 Hz physics, 50 Hz control. A planar root is the URDF's own chain of two
    /// slides and a hinge from its root link.
    pub fn derived_with_warnings(
        d: &RobotDescription,
        urdf_file: &str,
        root: Option<RootKind>,
    ) -> (ModelData, Vec<String>) {
        let root_link = d.root;
        let floating = d.joints.iter().find(|j| j.parent == root_link && j.kind == JointKind::Floating);
        let (mut torso, default_root) = match floating {
            Some(j) => (j.child, RootKind::Free),
            None => (root_link, RootKind::Fixed),
        };
        let kind = root.unwrap_or(default_root);
        // A planar root is the URDF's own chain of three joints from its root link (two slides and a
        // hinge, as dm_control's rootx, rootz, rooty): the torso is the link after them, and they get
        // no motors.
        let mut root_chain = Vec::new();
        if kind == RootKind::Planar && floating.is_none() {
            let mut link = root_link;
            while root_chain.len() < 3 {
                let mut below = d.joints.iter().enumerate().filter(|(_, j)| j.parent == link);
                match (below.next(), below.next()) {
                    (Some((k, j)), None) => {
                        if j.kind != JointKind::Fixed {
                            root_chain.push(k);
                        }
                        link = j.child;
                    }
                    _ => break,
                }
            }
            torso = link;
        }
        // The pose a reset starts from: the root's joints at 0, every other joint at its home
        // position (`RobotDescription::home_position`).
        let spawn_z = spawn_height(d, torso, |j| if root_chain.contains(&j) { 0.0 } else { d.home_position(j) });
        let fall = match kind {
            RootKind::Fixed => FallRule { combine: FallCombine::Any, torso_z_below: Some(-1e3), ..FallRule::never() },
            // Half its standing height; a torso whose frame stands that low has fallen when upside down.
            _ if spawn_z > 0.02 => {
                FallRule { combine: FallCombine::Any, torso_z_below: Some(0.5 * spawn_z), ..FallRule::never() }
            }
            _ => FallRule { combine: FallCombine::Any, upright_below: Some(0.0), ..FallRule::never() },
        };
        let mut warnings = Vec::new();
        // The weight a guessed motor is sized for: the whole robot's where its root moves (a leg
        // carries the body), what the joint moves where the root is fixed (an arm carries itself).
        let zero = d.zero_pose();
        let mut actuators = Vec::new();
        let mut warned_whole = Vec::new();
        for (k, j) in d.joints.iter().enumerate() {
            if j.kind.dofs() != 1 || root_chain.contains(&k) {
                continue;
            }
            // A `<mimic>` follower moves with its leader (a coupling spring, `RobotModel::resolve`),
            // not on an action of its own: said, so that an action dimension one short is explained.
            if let Some(m) = &j.mimic {
                warnings.push(format!(
                    "joint[name={}] mimics joint {} (q = {} q_leader + {}): it gets no motor of its own and follows \
                     its leader through a coupling spring",
                    j.name, d.joints[m.leader].name, m.multiplier, m.offset
                ));
                continue;
            }
            if let Some(whole) = &j.expanded_from {
                if j.effort.is_none() && !warned_whole.contains(whole) {
                    let parts: Vec<&str> = d
                        .joints
                        .iter()
                        .filter(|p| p.expanded_from.as_ref() == Some(whole))
                        .map(|p| p.name.as_str())
                        .collect();
                    warnings.push(format!(
                        "joint[name={whole}] (a spherical or planar joint) has no <limit effort>: its parts {} get no \
                         motor and move passively (give the joint an effort, or motors in a companion)",
                        parts.join(", ")
                    ));
                    warned_whole.push(whole.clone());
                }
                if j.effort.is_none() {
                    continue;
                }
            }
            if let Some([lo, hi]) = j.limits
                && hi - lo <= LOCKED_RANGE
            {
                warnings.push(format!(
                    "joint[name={}] is locked to [{lo}, {hi}] by its <limit>: it gets no motor (one could only \
                     push against its limits)",
                    j.name
                ));
                continue;
            }
            let gear = match j.effort {
                Some(effort) => effort,
                None => {
                    let (mass, reach) = guess_lever(d, k, &zero, kind != RootKind::Fixed);
                    let unit = if j.kind == JointKind::Prismatic { "N" } else { "N·m" };
                    let gear = guessed_gear(mass, reach, j.kind == JointKind::Prismatic);
                    let why = if j.kind == JointKind::Prismatic {
                        format!("the weight of {mass:.4} kg")
                    } else {
                        format!(
                            "the weight of {mass:.4} kg at the {reach:.4} m that what it moves reaches from its axis"
                        )
                    };
                    warnings.push(format!(
                        "joint[name={}] has no <limit effort> (no <limit>, an effort of 0, or Gazebo's -1 for \
                         unlimited): its motor's gear is a guess, {gear} {unit} ({why}); give the real effort in the \
                         URDF or the motors in a companion",
                        j.name
                    ));
                    gear
                }
            };
            actuators.push(ActuatorData::Motor {
                name: format!("{}_motor", j.name),
                joint: j.name.clone(),
                gear,
                velocity_limit: j.velocity,
            });
        }
        // Every moving joint gets DEFAULT_ARMATURE (rotor inertia, as a companion's `armature`): a
        // light link under its motor's full torque otherwise passes any speed bound within a step. A
        // spherical or planar joint's parts get at least 1 % of what they move (of the moved link's
        // smallest principal moment for a hinge, of its mass for a slider): the three hinges of a
        // ball joint lose a direction when the middle one nears ±90°, and the armature keeps the
        // joint-space mass matrix invertible there.
        let mut joint_data = BTreeMap::new();
        for (k, j) in d.joints.iter().enumerate() {
            if j.kind.dofs() != 1 || root_chain.contains(&k) {
                continue;
            }
            let mut armature = DEFAULT_ARMATURE;
            if let Some(whole) = &j.expanded_from {
                let last =
                    d.joints[k..].iter().take_while(|p| p.expanded_from.as_ref() == Some(whole)).last().unwrap_or(j);
                let moved = d.links[last.child].inertial.as_ref();
                let scale = match j.kind {
                    JointKind::Prismatic => moved.map_or(0.0, |i| i.mass),
                    _ => moved.map_or(0.0, |i| i.inertia.symmetric_eigenvalues().min()),
                };
                armature = armature.max(0.01 * scale);
            }
            joint_data.insert(j.name.clone(), JointData { stiffness: 0.0, armature });
        }
        let data = ModelData {
            urdf: urdf_file.to_string(),
            torso: d.links[torso].name.clone(),
            physics: PhysicsData {
                dt: 0.005,
                control_interval: 0.02,
                solver_iterations: 4,
                note: "derived from a bare URDF: 200 Hz physics, 50 Hz control, 4 solver iterations".into(),
            },
            root: RootData { kind, spawn_z: Some(spawn_z) },
            contact: ContactData {
                friction: 1.0,
                friction_overrides: BTreeMap::new(),
                self_collision: false,
                mesh_collision: MeshCollision::Hull,
            },
            fall,
            joints: joint_data,
            actuators,
            couplings: Vec::new(),
            home: BTreeMap::new(),
            actuation: None,
        };
        (data, warnings)
    }

    /// The companion as TOML text (`inspect --write-companion`), a starting point to edit.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("companion data serialises")
    }

    /// Path of the URDF this file names, resolved against the file's folder.
    pub fn urdf_path(&self, toml_path: &Path) -> PathBuf {
        toml_path.parent().unwrap_or(Path::new(".")).join(&self.urdf)
    }

    /// Physics steps per control step.
    pub fn frame_skip(&self) -> usize {
        (self.physics.control_interval / self.physics.dt).round() as usize
    }

    pub(crate) fn validate(&self, path: &Path) -> Result<(), RobotError> {
        let bad = |key: &str, value: String, why: &str| RobotError::Field {
            path: path.to_path_buf(),
            element: key.to_string(),
            value,
            why: why.to_string(),
        };
        let p = &self.physics;
        positive(p.dt, "physics.dt").map_err(|(k, v, w)| bad(k, v, w))?;
        positive(p.control_interval, "physics.control_interval").map_err(|(k, v, w)| bad(k, v, w))?;
        if !(MIN_DT..=MAX_DT).contains(&p.dt) {
            let why = format!("must be between {MIN_DT} and {MAX_DT} s");
            return Err(bad("physics.dt", p.dt.to_string(), &why));
        }
        let ratio = p.control_interval / p.dt;
        if ratio.round() > MAX_FRAME_SKIP as f64 {
            let why = format!("is more than {MAX_FRAME_SKIP} physics steps of dt = {} per control step", p.dt);
            return Err(bad("physics.control_interval", p.control_interval.to_string(), &why));
        }
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) || ratio.round() < 1.0 {
            return Err(bad(
                "physics.control_interval",
                p.control_interval.to_string(),
                &format!("must be a whole multiple of physics.dt = {}", p.dt),
            ));
        }
        if let Some(z) = self.root.spawn_z
            && !(z.is_finite() && z.abs() <= 1e4)
        {
            return Err(bad("root.spawn_z", z.to_string(), "must be a finite height within ±10000 m"));
        }
        if p.solver_iterations == 0 || p.solver_iterations > 64 {
            return Err(bad("physics.solver_iterations", p.solver_iterations.to_string(), "must be in 1..=64"));
        }
        nonneg(self.contact.friction, "contact.friction").map_err(|(k, v, w)| bad(k, v, w))?;
        for (link, mu) in &self.contact.friction_overrides {
            nonneg(*mu, &format!("contact.friction_overrides.{link}")).map_err(|(k, v, w)| bad(k, v, w))?;
        }
        let f = &self.fall;
        if f.torso_z_below.is_none() && f.upright_below.is_none() && f.pitch_abs_above.is_none() {
            return Err(bad("fall", "{}".into(), "needs at least one condition"));
        }
        for (key, v) in [
            ("fall.torso_z_below", f.torso_z_below),
            ("fall.upright_below", f.upright_below),
            ("fall.pitch_abs_above", f.pitch_abs_above),
        ] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(bad(key, v.to_string(), "must be finite"));
            }
        }
        for (joint, j) in &self.joints {
            nonneg(j.stiffness, &format!("joints.{joint}.stiffness")).map_err(|(k, v, w)| bad(k, v, w))?;
            nonneg(j.armature, &format!("joints.{joint}.armature")).map_err(|(k, v, w)| bad(k, v, w))?;
        }
        let mut names = std::collections::BTreeSet::new();
        for (i, a) in self.actuators.iter().enumerate() {
            if !names.insert(a.name().to_string()) {
                return Err(bad(&format!("actuator[{i}].name"), a.name().into(), "duplicate name"));
            }
            match a {
                ActuatorData::Motor { gear, velocity_limit, .. } => {
                    positive(*gear, &format!("actuator[{i}].gear")).map_err(|(k, v, w)| bad(k, v, w))?;
                    if let Some(v) = velocity_limit {
                        positive(*v, &format!("actuator[{i}].velocity_limit")).map_err(|(k, v, w)| bad(k, v, w))?;
                    }
                }
                ActuatorData::Servo { joints, gain, filter_time_constant, ctrl_range, force_range, .. } => {
                    if let Some([lo, hi]) = force_range
                        && !(lo.is_finite() && hi.is_finite() && lo <= hi)
                    {
                        return Err(bad(
                            &format!("actuator[{i}].force_range"),
                            format!("{force_range:?}"),
                            "must be finite with lower <= upper",
                        ));
                    }
                    positive(*gain, &format!("actuator[{i}].gain")).map_err(|(k, v, w)| bad(k, v, w))?;
                    positive(*filter_time_constant, &format!("actuator[{i}].filter_time_constant"))
                        .map_err(|(k, v, w)| bad(k, v, w))?;
                    if !(ctrl_range[0].is_finite() && ctrl_range[1].is_finite() && ctrl_range[0] < ctrl_range[1]) {
                        return Err(bad(
                            &format!("actuator[{i}].ctrl_range"),
                            format!("{ctrl_range:?}"),
                            "must be finite with lower < upper",
                        ));
                    }
                    check_coefficients(joints, &format!("actuator[{i}].joints")).map_err(|(k, v, w)| bad(&k, v, w))?;
                }
            }
        }
        for (joint, q) in &self.home {
            if !q.is_finite() {
                return Err(bad(&format!("home.{joint}"), q.to_string(), "must be finite"));
            }
        }
        if let Some(a) = &self.actuation {
            if let Some(k) = a.stiffness {
                positive(k, "actuation.stiffness").map_err(|(k, v, w)| bad(k, v, w))?;
            }
            if let Some(k) = a.damping {
                nonneg(k, "actuation.damping").map_err(|(k, v, w)| bad(k, v, w))?;
            }
            positive(a.action_scale, "actuation.action_scale").map_err(|(k, v, w)| bad(k, v, w))?;
            if a.kind == ActuationKind::Torque {
                for (key, gain) in [("actuation.stiffness", a.stiffness), ("actuation.damping", a.damping)] {
                    if let Some(g) = gain {
                        return Err(bad(key, g.to_string(), "is for kind = \"pd\"; a torque actuation has no gains"));
                    }
                }
            }
        }
        for (i, c) in self.couplings.iter().enumerate() {
            check_coefficients(&c.joints, &format!("coupling[{i}].joints")).map_err(|(k, v, w)| bad(&k, v, w))?;
            positive(c.stiffness, &format!("coupling[{i}].stiffness")).map_err(|(k, v, w)| bad(k, v, w))?;
            nonneg(c.damping, &format!("coupling[{i}].damping")).map_err(|(k, v, w)| bad(k, v, w))?;
        }
        Ok(())
    }
}

/// The height of the torso's origin (m) that puts the robot's lowest collision point 1 mm above the
/// floor with each one-degree-of-freedom joint `j` at `q(j)` and the root at the identity; to the
/// micrometre, so that a written companion reads as the number it is.
pub(crate) fn spawn_height(d: &RobotDescription, torso: usize, q: impl Fn(usize) -> f64) -> f64 {
    let pose = d.pose_at(q);
    let lowest = d
        .links
        .iter()
        .enumerate()
        .flat_map(|(l, link)| link.collisions.iter().map(move |c| (l, c)))
        .map(|(l, c)| c.shape.lowest_z(&(pose[l] * c.origin)))
        .fold(f64::INFINITY, f64::min);
    let lift = if lowest.is_finite() { 0.001 - lowest } else { 0.0 };
    ((pose[torso].translation.z + lift) * 1e6).round() / 1e6
}

/// The armature (kg·m², or kg for a slider) every moving joint of a bare URDF's derived companion
/// gets: with it the Unitree G1's random-torque rollouts had no blow-up where they had 10 without.
pub const DEFAULT_ARMATURE: f64 = 0.01;

/// A joint range no wider than this (rad or m) is a joint locked in place: it gets no motor.
const LOCKED_RANGE: f64 = 1e-9;

/// Standard gravity, m/s², for guessed motors.
const G: f64 = 9.81;

/// The weight (kg) a guessed motor on joint `j` is sized for, and the lever (m): the largest distance
/// from the joint's axis, at the zero pose, of a centre of mass or a collision shape's centre in what
/// the joint moves. `whole`: the whole robot's mass (a moving root), else the moved links' mass.
fn guess_lever(d: &RobotDescription, j: usize, zero: &[Isometry3<f64>], whole: bool) -> (f64, f64) {
    let joint = &d.joints[j];
    let frame = zero[joint.child];
    let axis = frame.rotation * joint.axis.into_inner();
    let moved = |mut l: usize| loop {
        if l == joint.child {
            return true;
        }
        match d.parent_joint[l] {
            Some(pj) => l = d.joints[pj].parent,
            None => return false,
        }
    };
    let (mut mass, mut reach) = (0.0, 0.0_f64);
    for (l, link) in d.links.iter().enumerate().filter(|(l, _)| moved(*l)) {
        let mut points: Vec<Point3<f64>> =
            link.collisions.iter().map(|c| zero[l] * Point3::from(c.origin.translation.vector)).collect();
        if let Some(i) = &link.inertial {
            mass += i.mass;
            points.push(zero[l] * Point3::from(i.com));
        }
        for p in points {
            let r = p.coords - frame.translation.vector;
            reach = reach.max((r - axis * r.dot(&axis)).norm());
        }
    }
    if whole {
        mass = d.total_mass();
    }
    (mass, reach)
}

/// A guessed motor's gear: the weight `mass` at the lever `reach` (a slider: the weight), to three
/// significant digits, at least 0.001.
fn guessed_gear(mass: f64, reach: f64, slider: bool) -> f64 {
    let gear = if slider { mass * G } else { mass * G * reach };
    if !(gear.is_finite() && gear > 1e-3) {
        return 1e-3;
    }
    format!("{gear:.2e}").parse().unwrap_or(gear)
}

/// The physics step's range, s: below it a second of simulation takes hours, above it rapier's
/// contacts are no longer resolved.
const MIN_DT: f64 = 1e-5;
const MAX_DT: f64 = 0.1;
/// The most physics steps one control step may take.
const MAX_FRAME_SKIP: usize = 1000;

type FieldProblem<K> = (K, String, &'static str);

fn positive<K>(v: f64, key: K) -> Result<(), FieldProblem<K>> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err((key, v.to_string(), "must be a finite number > 0")) }
}

fn nonneg<K>(v: f64, key: K) -> Result<(), FieldProblem<K>> {
    if v.is_finite() && v >= 0.0 { Ok(()) } else { Err((key, v.to_string(), "must be a finite number >= 0")) }
}

fn check_coefficients(joints: &BTreeMap<String, f64>, key: &str) -> Result<(), FieldProblem<String>> {
    if joints.is_empty() {
        return Err((key.to_string(), "{}".into(), "needs at least one joint"));
    }
    for (j, c) in joints {
        if !c.is_finite() || *c == 0.0 {
            return Err((format!("{key}.{j}"), c.to_string(), "must be finite and non-zero"));
        }
    }
    Ok(())
}

impl FallRule {
    /// Whether a torso at height `torso_z` (above the surface below it), with up-axis z component
    /// `upright` (R_zz) and pitch `pitch`, has fallen.
    pub fn has_fallen(&self, torso_z: f64, upright: f64, pitch: f64) -> bool {
        let conditions = [
            self.torso_z_below.map(|t| torso_z < t),
            self.upright_below.map(|t| upright < t),
            self.pitch_abs_above.map(|t| pitch.abs() > t),
        ];
        let mut set = conditions.iter().flatten();
        match self.combine {
            FallCombine::All => set.all(|&c| c),
            FallCombine::Any => set.any(|&c| c),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::robot::RobotModel;

    /// A palm with two fingers, the thumb a `<mimic>` of the index finger.
    const HAND: &str = r#"<robot name="hand">
  <link name="palm"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="index"><inertial><mass value="0.05"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="thumb"><inertial><mass value="0.05"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="index_joint" type="revolute"><parent link="palm"/><child link="index"/><origin xyz="0.05 0.03 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0.5" velocity="3"/></joint>
  <joint name="thumb_joint" type="revolute"><parent link="palm"/><child link="thumb"/><origin xyz="0.05 -0.03 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0.5" velocity="3"/>
    <mimic joint="index_joint" multiplier="-0.5" offset="0.2"/></joint>
</robot>"#;

    #[test]
    fn a_mimic_follower_gets_no_motor_and_a_warning_naming_it() {
        let model = RobotModel::from_urdf_text(HAND, "hand", None).unwrap();
        assert_eq!(model.action_dim(), 1, "only the leader has a motor");
        let said: Vec<&String> = model.warnings.iter().filter(|w| w.contains("thumb_joint")).collect();
        assert_eq!(said.len(), 1, "{:?}", model.warnings);
        assert!(said[0].contains("mimics joint index_joint") && said[0].contains("no motor"), "{}", said[0]);
        assert!(!model.warnings.iter().any(|w| w.contains("index_joint]")), "the leader is not warned about");
    }
}
