//! `RobotModel`: a URDF description and its companion file, checked against each other and resolved
//! into indices (torso link, root structure, actuators, couplings, per-joint springs and armature).
//! The four built-in robots are embedded in the library, so an embedding program needs no files.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector3};

use super::description::{Collision, JointKind, RobotDescription, Shape};
use super::mesh::PackagePath;
use super::model_data::{ActuationData, ActuationKind, ActuatorData, MeshCollision, ModelData, RootKind, spawn_height};
use super::{RobotError, urdf};

/// The built-in robots: (name, companion TOML, URDF), embedded at compile time.
const BUILTIN: [(&str, &str, &str); 4] = [
    ("cheetah", include_str!("../../models/cheetah.toml"), include_str!("../../models/cheetah.urdf")),
    ("walker", include_str!("../../models/walker.toml"), include_str!("../../models/walker.urdf")),
    ("quadruped", include_str!("../../models/quadruped.toml"), include_str!("../../models/quadruped.urdf")),
    ("humanoid", include_str!("../../models/humanoid.toml"), include_str!("../../models/humanoid.urdf")),
];

/// Names of the built-in robots.
pub const BUILTIN_ROBOTS: [&str; 4] = ["cheetah", "walker", "quadruped", "humanoid"];

/// How the torso is attached to the world.
#[derive(Clone, Debug, PartialEq)]
pub enum Root {
    /// Free in x, z and pitch (about y), nothing else. `chain` holds the URDF's three root joints in
    /// file (= qpos) order; `x`, `z`, `pitch` index into it.
    Planar { chain: [usize; 3], x: usize, z: usize, pitch: usize, origin: Isometry3<f64> },
    /// Six degrees of freedom; `joint` is the URDF's floating joint, if the file has one.
    Free { joint: Option<usize>, origin: Isometry3<f64> },
    /// Welded to the world at `origin`; `chain` lists the URDF root joints that were welded (empty
    /// when the torso is the URDF's root link).
    Fixed { chain: Vec<usize>, origin: Isometry3<f64> },
}

impl Root {
    /// Torso pose at q = 0 (the root coordinates' reference).
    pub fn origin(&self) -> &Isometry3<f64> {
        match self {
            Root::Planar { origin, .. } | Root::Free { origin, .. } | Root::Fixed { origin, .. } => origin,
        }
    }

    /// The same root with the torso's zero-pose origin at height `z` (`[root] spawn_z`).
    fn lifted_to(mut self, z: f64) -> Self {
        match &mut self {
            Root::Planar { origin, .. } | Root::Free { origin, .. } | Root::Fixed { origin, .. } => {
                origin.translation.z = z;
            }
        }
        self
    }

    /// URDF joints that make up the root (they are not part of `RobotModel::joints`).
    pub fn urdf_joints(&self) -> Vec<usize> {
        match self {
            Root::Planar { chain, .. } => chain.to_vec(),
            Root::Free { joint, .. } => joint.iter().copied().collect(),
            Root::Fixed { chain, .. } => chain.clone(),
        }
    }
}

/// An actuator, resolved to joint indices (into `RobotDescription::joints`).
#[derive(Clone, Debug, PartialEq)]
pub enum Actuator {
    /// τ = gear · clamp(a, −1, 1), along the motion scaled by (1 − |q̇| / velocity_limit)⁺
    /// (`model_data::ActuatorData::Motor`).
    Motor { name: String, joint: usize, gear: f64, velocity_limit: Option<f64> },
    /// Filtered position servo along `length = Σ coef · q` (see `model_data::ActuatorData::Servo`).
    Servo {
        name: String,
        joints: Vec<(usize, f64)>,
        gain: f64,
        filter_time_constant: f64,
        ctrl_range: [f64; 2],
        force_range: Option<[f64; 2]>,
    },
    /// PD servo on one joint (a motor under `[actuation] kind = "pd"`): τ = k_p (home + scale · a − q)
    /// − k_d q̇, clamped to ±`effort_limit` and then to the motor's torque–speed line.
    Pd {
        name: String,
        joint: usize,
        stiffness: f64,
        damping: f64,
        home: f64,
        action_scale: f64,
        effort_limit: f64,
        velocity_limit: Option<f64>,
    },
}

impl Actuator {
    pub fn name(&self) -> &str {
        match self {
            Actuator::Motor { name, .. } | Actuator::Servo { name, .. } | Actuator::Pd { name, .. } => name,
        }
    }
}

/// A resolved joint-space coupling spring Σ c_i q_i = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    pub joints: Vec<(usize, f64)>,
    /// The spring holds Σ c_i q_i at this value (0 for the companion's couplings; a mimic's offset).
    pub offset: f64,
    pub stiffness: f64,
    pub damping: f64,
}

#[derive(Clone, Debug)]
pub struct RobotModel {
    pub name: String,
    pub description: RobotDescription,
    pub data: ModelData,
    /// Where the model came from (a file, or `builtin:<name>`), for messages.
    pub source: PathBuf,
    /// Index of the torso link.
    pub torso: usize,
    pub root: Root,
    /// The moving joints outside the root (revolute, continuous, prismatic), in file order: the
    /// order of joint positions and velocities in the observation.
    pub joints: Vec<usize>,
    /// Per description joint: spring stiffness toward 0 and armature (0 where the file gives none).
    pub stiffness: Vec<f64>,
    pub armature: Vec<f64>,
    /// Per description joint: its home position (`[home]`, else 0 or its nearer limit; 0 for a joint
    /// that does not move).
    pub home: Vec<f64>,
    pub actuators: Vec<Actuator>,
    pub couplings: Vec<Coupling>,
    /// Links with mass, in file order: the bodies whose contact wrenches the observation carries.
    pub bodies: Vec<usize>,
    /// What a bare URDF's derived companion guessed or left out, one sentence each naming the joint
    /// ([`ModelData::derived_with_warnings`]); empty for a companion file. What the URDF loader
    /// changed is in `description.warnings`; [`Self::all_warnings`] gives both.
    pub warnings: Vec<String>,
}

impl RobotModel {
    /// A built-in robot (`cheetah`, `walker`, `quadruped`, `humanoid`), or a path to a companion
    /// `.toml` file, a bare `.urdf` or a MuJoCo `.xml` (MJCF).
    pub fn load(name_or_path: &str) -> Result<Self, RobotError> {
        if let Some((name, toml_text, urdf_text)) = BUILTIN.iter().find(|(n, ..)| *n == name_or_path) {
            let toml_path = PathBuf::from(format!("models/{name}.toml"));
            let data = ModelData::from_str(toml_text, &toml_path)?;
            let description = urdf::parse_urdf(urdf_text, &PathBuf::from(format!("models/{name}.urdf")))?;
            return Self::resolve(name.to_string(), description, data, toml_path);
        }
        let path = Path::new(name_or_path);
        if path.extension().is_some_and(|e| e == "toml") && path.exists() {
            return Self::from_toml_file(path);
        }
        if path.extension().is_some_and(|e| e == "urdf") && path.exists() {
            return Self::from_urdf(path, None, &PackagePath::from_env());
        }
        if path.extension().is_some_and(|e| e == "xml") && path.exists() {
            return Self::from_mjcf(path, None);
        }
        Err(RobotError::UnknownRobot(name_or_path.to_string()))
    }

    /// The content of the files `name_or_path` (as [`Self::load`] takes it) is read from, as a run's
    /// identity records it ([`crate::run::files_digest`]): a built-in robot's `models/` files as
    /// this build carries them; an MJCF file, its includes and the meshes it reads; or the
    /// companion file and the URDF (or MJCF) it names, and each mesh file the
    /// URDF's collisions read (where they resolve through the package path in the environment). A
    /// robot edited in place, or one of its meshes, is then another robot to a resume.
    pub fn content_digest(name_or_path: &str) -> Result<String, RobotError> {
        if let Some((name, toml_text, urdf_text)) = BUILTIN.iter().find(|(n, ..)| *n == name_or_path) {
            return Ok(crate::run::files_digest([
                (format!("models/{name}.toml"), toml_text.as_bytes()),
                (format!("models/{name}.urdf"), urdf_text.as_bytes()),
            ]));
        }
        let read = |path: &Path| {
            std::fs::read(path).map_err(|e| RobotError::Io { path: path.to_path_buf(), message: e.to_string() })
        };
        let path = Path::new(name_or_path);
        let named = |p: &Path| p.display().to_string();
        // An MJCF robot is its files, its includes and the meshes it reads (a file that does not load
        // says so when the robot is built; its digest is its text).
        let mjcf_files = |xml: &Path| -> Result<Vec<(String, Vec<u8>)>, RobotError> {
            let files =
                super::mjcf::load_mjcf(xml, None).map(|r| r.files).unwrap_or_else(|_| vec![xml.to_path_buf()]);
            files.iter().map(|f| Ok((named(f), read(f)?))).collect()
        };
        let is_xml = |p: &Path| p.extension().is_some_and(|e| e == "xml");
        if is_xml(path) {
            let files = mjcf_files(path)?;
            return Ok(crate::run::files_digest(files.iter().map(|(name, bytes)| (name.clone(), &bytes[..]))));
        }
        let (mut files, urdf_path) = if path.extension().is_some_and(|e| e == "toml") {
            let urdf_path = ModelData::from_file(path)?.urdf_path(path);
            if is_xml(&urdf_path) {
                let mut files = vec![(named(path), read(path)?)];
                files.extend(mjcf_files(&urdf_path)?);
                return Ok(crate::run::files_digest(files.iter().map(|(name, bytes)| (name.clone(), &bytes[..]))));
            }
            (vec![(named(path), read(path)?), (named(&urdf_path), read(&urdf_path)?)], urdf_path)
        } else if path.extension().is_some_and(|e| e == "urdf") {
            (vec![(named(path), read(path)?)], path.to_path_buf())
        } else {
            return Err(RobotError::UnknownRobot(name_or_path.to_string()));
        };
        // A URDF that does not load here says so when the robot is built; its digest is its text.
        if let Ok(description) = urdf::load_urdf_with(&urdf_path, &PackagePath::from_env()) {
            let mut meshes: Vec<PathBuf> =
                description.links.iter().flat_map(|l| &l.collisions).filter_map(|c| c.mesh.as_ref().map(|m| m.file.clone())).collect();
            meshes.sort();
            meshes.dedup();
            for mesh in meshes {
                let bytes = read(&mesh)?;
                files.push((named(&mesh), bytes));
            }
        }
        Ok(crate::run::files_digest(files.iter().map(|(name, bytes)| (name.clone(), &bytes[..]))))
    }

    /// A bare URDF with its derived companion ([`ModelData::derived`]); `root` overrides the root's
    /// kind (free, fixed, planar).
    pub fn from_urdf(path: &Path, root: Option<RootKind>, packages: &PackagePath) -> Result<Self, RobotError> {
        let description = urdf::load_urdf_with(path, packages)?;
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::from_description(description, &name, path, root)
    }

    /// A bare URDF given as text (a program's own, or one read from elsewhere), named `name`, with
    /// its derived companion; `root` as in [`Self::from_urdf`]. Meshes resolve relative to the working
    /// directory and through the package path in the environment; errors name the robot as
    /// `<name>.urdf`.
    pub fn from_urdf_text(text: &str, name: &str, root: Option<RootKind>) -> Result<Self, RobotError> {
        let path = PathBuf::from(format!("{name}.urdf"));
        let description = urdf::parse_urdf(text, &path)?;
        Self::from_description(description, name, &path, root)
    }

    fn from_description(
        description: super::RobotDescription,
        name: &str,
        path: &Path,
        root: Option<RootKind>,
    ) -> Result<Self, RobotError> {
        let file = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let (data, warnings) = ModelData::derived_with_warnings(&description, &file, root);
        data.validate(path)?;
        let mut model = Self::resolve(name.to_string(), description, data, path.to_path_buf())?;
        model.warnings = warnings;
        Ok(model)
    }

    /// A MuJoCo model (MJCF `.xml`) with the companion it amounts to (docs/robots.md "MJCF"); `root`
    /// overrides the root's kind as for a bare URDF. What the conversion changed or left out is in
    /// `description.warnings`.
    pub fn from_mjcf(path: &Path, root: Option<RootKind>) -> Result<Self, RobotError> {
        let robot = super::mjcf::load_mjcf(path, root)?;
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::resolve(name, robot.description, robot.data, path.to_path_buf())
    }

    /// Every warning of loading this robot: the URDF loader's (`description.warnings`), then the
    /// derived companion's (`warnings`).
    pub fn all_warnings(&self) -> impl Iterator<Item = &String> {
        self.description.warnings.iter().chain(&self.warnings)
    }

    /// Loads a companion file and the URDF it names.
    pub fn from_toml_file(path: &Path) -> Result<Self, RobotError> {
        Self::from_toml_file_with(path, &PackagePath::from_env())
    }

    /// [`Self::from_toml_file`] with the URDF's `package://` meshes looked for through `packages`.
    pub fn from_toml_file_with(path: &Path, packages: &PackagePath) -> Result<Self, RobotError> {
        let data = ModelData::from_file(path)?;
        let urdf_path = data.urdf_path(path);
        // A companion may complete an MJCF file (one written out from an MJCF robot, then edited):
        // the file's bodies, joints and geoms, the companion's everything else.
        let description = if urdf_path.extension().is_some_and(|e| e == "xml") {
            super::mjcf::load_mjcf(&urdf_path, None)?.description
        } else {
            urdf::load_urdf_with(&urdf_path, packages)?
        };
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::resolve(name, description, data, path.to_path_buf())
    }

    /// The same robot with its collision meshes as `mode` says (`[contact] mesh_collision`): convex
    /// hulls, or the convex parts of a decomposition.
    pub fn with_mesh_collision(mut self, mode: MeshCollision) -> Result<Self, RobotError> {
        if mode == self.data.contact.mesh_collision {
            return Ok(self);
        }
        self.data.contact.mesh_collision = mode;
        if mode == MeshCollision::Hull {
            hull_meshes(&mut self.description)
                .map_err(|(element, value, why)| RobotError::Field { path: self.source.clone(), element, value, why })?;
        }
        self.resolved_again()
    }

    /// The same robot with its torso welded where it stands at q = 0 (for fixed-base replays).
    pub fn with_fixed_root(mut self) -> Self {
        let origin = *self.root.origin();
        let chain = self.root.urdf_joints();
        self.root = Root::Fixed { chain, origin };
        self.data.root.kind = RootKind::Fixed;
        self
    }

    /// The moving joints' positions an episode starts from (before reset noise), in `joints` order:
    /// the companion's `[home]`, else 0 or the nearer limit where 0 lies outside a joint's range (a
    /// knee that cannot straighten), so a robot never starts with a limit violated. 0 for every joint
    /// of the four built-in robots.
    pub fn home_joint_positions(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|&j| self.home[j])
    }

    /// The same robot with its motors driven as `actuation` says (`--actuation pd` beside a bare
    /// URDF; `None`: torque motors); the companion data carries it, so a companion written from the
    /// model says it too.
    pub fn with_actuation(mut self, actuation: Option<ActuationData>) -> Result<Self, RobotError> {
        if actuation == self.data.actuation {
            return Ok(self);
        }
        self.data.actuation = actuation;
        self.data.validate(&self.source)?;
        self.resolved_again()
    }

    /// The model resolved again from its (changed) description and companion data, keeping the
    /// derived companion's warnings, which resolving does not make.
    fn resolved_again(mut self) -> Result<Self, RobotError> {
        let warnings = std::mem::take(&mut self.warnings);
        let mut model = Self::resolve(self.name, self.description, self.data, self.source)?;
        model.warnings = warnings;
        Ok(model)
    }

    /// Physics steps per control step.
    pub fn frame_skip(&self) -> usize {
        self.data.frame_skip()
    }

    pub fn action_dim(&self) -> usize {
        self.actuators.len()
    }

    /// Length of the root's part of the observed positions (root x, and y for 3D, removed).
    pub fn root_qpos_obs_dim(&self) -> usize {
        match self.root {
            Root::Planar { .. } => 2,
            Root::Free { .. } => 5,
            Root::Fixed { .. } => 0,
        }
    }

    pub fn root_qvel_dim(&self) -> usize {
        match self.root {
            Root::Planar { .. } => 3,
            Root::Free { .. } => 6,
            Root::Fixed { .. } => 0,
        }
    }

    /// Dimension of the proprioceptive observation: positions, velocities, a 6-D contact wrench per body.
    pub fn obs_dim(&self) -> usize {
        self.root_qpos_obs_dim() + self.root_qvel_dim() + 2 * self.joints.len() + 6 * self.bodies.len()
    }

    pub fn joint_name(&self, j: usize) -> &str {
        &self.description.joints[j].name
    }

    fn resolve(
        name: String,
        mut description: RobotDescription,
        data: ModelData,
        source: PathBuf,
    ) -> Result<Self, RobotError> {
        let err = |element: String, value: String, why: &str| RobotError::Field {
            path: source.clone(),
            element,
            value,
            why: why.to_string(),
        };
        if data.contact.mesh_collision == MeshCollision::Decomposition {
            decompose_meshes(&mut description)
                .map_err(|(element, value, why)| err(element, value, &format!("cannot be decomposed: {why}")))?;
        }
        let d = &description;
        let torso = d
            .link_index(&data.torso)
            .ok_or_else(|| err("torso".into(), data.torso.clone(), "names a link that is not in the URDF"))?;
        let joint_of = |key: String, joint: &str| -> Result<usize, RobotError> {
            d.joint_index(joint).ok_or_else(|| err(key, joint.to_string(), "names a joint that is not in the URDF"))
        };

        let zero = d.zero_pose();
        let root_chain = chain_to(d, torso);
        let root = match data.root.kind {
            RootKind::Planar => planar_root(d, &root_chain, zero[torso])
                .map_err(|why| err("root.kind".into(), "planar".into(), &why))?,
            RootKind::Free => {
                if root_chain.is_empty() {
                    Root::Free { joint: None, origin: Isometry3::identity() }
                } else if root_chain.len() == 1 && d.joints[root_chain[0]].kind == JointKind::Floating {
                    Root::Free { joint: Some(root_chain[0]), origin: zero[torso] }
                } else {
                    return Err(err(
                        "root.kind".into(),
                        "free".into(),
                        "needs the torso to be the URDF's root link or the child of one floating joint from it",
                    ));
                }
            }
            RootKind::Fixed => Root::Fixed { chain: root_chain.clone(), origin: zero[torso] },
        };
        let root_joints = root.urdf_joints();
        for (j, joint) in d.joints.iter().enumerate() {
            if joint.kind == JointKind::Floating && !root_joints.contains(&j) {
                return Err(err(
                    format!("joint[name={}].type", joint.name),
                    "floating".into(),
                    "a floating joint is only allowed as the root joint of the torso",
                ));
            }
        }
        // Links above the torso (the world and root dummies) must carry nothing.
        for &j in &root_joints {
            let parent = &d.links[d.joints[j].parent];
            if parent.inertial.is_some() || !parent.collisions.is_empty() {
                return Err(err(
                    format!("link[name={}]", parent.name),
                    parent.name.clone(),
                    "is above the torso in the root chain, so it must have no mass and no collision",
                ));
            }
        }
        // Nor may anything with mass or a collision hang from them off the chain: they have no
        // body in the simulation, so such a link would silently not be simulated.
        let above: Vec<usize> = root_joints.iter().map(|&j| d.joints[j].parent).collect();
        let carries = |link: usize| d.links[link].inertial.is_some() || !d.links[link].collisions.is_empty();
        let hangs_from = |mut link: usize, from: usize| {
            while let Some(j) = d.parent_joint[link] {
                if d.joints[j].parent == from {
                    return !root_joints.contains(&j);
                }
                link = d.joints[j].parent;
            }
            false
        };
        for &from in &above {
            if let Some(link) = (0..d.links.len()).find(|&l| carries(l) && hangs_from(l, from)) {
                return Err(err(
                    format!("link[name={}]", d.links[link].name),
                    d.links[link].name.clone(),
                    &format!(
                        "hangs from link {}, which is above the torso in the root chain and has no body: \
                         attach it to the torso or a link below it",
                        d.links[from].name
                    ),
                ));
            }
        }

        let joints: Vec<usize> = d
            .joints_topological()
            .into_iter()
            .filter(|j| !root_joints.contains(j) && d.joints[*j].kind.dofs() == 1)
            .collect();
        let mut joints_in_file_order = joints.clone();
        joints_in_file_order.sort();

        let mut home: Vec<f64> = (0..d.joints.len()).map(|j| if joints.contains(&j) { d.home_position(j) } else { 0.0 }).collect();
        for (joint, &q) in &data.home {
            let j = joint_of(format!("home.{joint}"), joint)?;
            if !joints.contains(&j) {
                return Err(err(format!("home.{joint}"), q.to_string(), "names a joint that does not move (or is the root's)"));
            }
            if let Some([lo, hi]) = d.joints[j].limits
                && !(lo..=hi).contains(&q)
            {
                return Err(err(format!("home.{joint}"), q.to_string(), &format!("is outside the joint's range [{lo}, {hi}]")));
            }
            home[j] = q;
        }
        // A URDF's own height is for its zero pose; a home pose of its own gets the derived
        // companion's rule (lowest point 1 mm above the floor) unless `spawn_z` says otherwise.
        let spawn_z = match data.root.spawn_z {
            None if !data.home.is_empty() && data.root.kind != RootKind::Fixed => {
                Some(spawn_height(d, torso, |j| if root_joints.contains(&j) { 0.0 } else { home[j] }))
            }
            z => z,
        };
        let root = match spawn_z {
            Some(z) => root.lifted_to(z),
            None => root,
        };

        let mut stiffness = vec![0.0; d.joints.len()];
        let mut armature = vec![0.0; d.joints.len()];
        for (joint, jd) in &data.joints {
            let j = joint_of(format!("joints.{joint}"), joint)?;
            if !joints.contains(&j) {
                return Err(err(format!("joints.{joint}"), joint.clone(), "is not a moving joint outside the root"));
            }
            stiffness[j] = jd.stiffness;
            armature[j] = jd.armature;
        }
        let moving = |key: String, joint: &str| -> Result<usize, RobotError> {
            let j = joint_of(key.clone(), joint)?;
            if joints.contains(&j) {
                Ok(j)
            } else {
                Err(err(key, joint.to_string(), "is not a moving joint outside the root"))
            }
        };
        let mut actuators = Vec::with_capacity(data.actuators.len());
        for (i, a) in data.actuators.iter().enumerate() {
            actuators.push(match a {
                ActuatorData::Motor { name, joint, gear, velocity_limit } => {
                    let joint = moving(format!("actuator[{i}].joint"), joint)?;
                    match &data.actuation {
                        Some(a) if a.kind == ActuationKind::Pd => {
                            let stiffness = a.stiffness.unwrap_or(*gear);
                            Actuator::Pd {
                                name: name.clone(),
                                joint,
                                stiffness,
                                damping: a.damping.unwrap_or(stiffness / ActuationData::PD_STIFFNESS_PER_DAMPING),
                                home: home[joint],
                                action_scale: a.action_scale,
                                effort_limit: *gear,
                                velocity_limit: *velocity_limit,
                            }
                        }
                        _ => Actuator::Motor { name: name.clone(), joint, gear: *gear, velocity_limit: *velocity_limit },
                    }
                }
                ActuatorData::Servo { name, joints: coefs, gain, filter_time_constant, ctrl_range, force_range } => {
                    // PD actuation converts torque motors; left alone, a servo would run as it is.
                    if data.actuation.as_ref().is_some_and(|a| a.kind == ActuationKind::Pd) {
                        let why = "is a position servo; [actuation] kind = \"pd\" converts torque motors only \
                                   (make it a motor, or keep the servos without [actuation])";
                        return Err(err(format!("actuator[{i}]"), name.clone(), why));
                    }
                    let mut resolved = Vec::new();
                    for (joint, c) in coefs {
                        resolved.push((moving(format!("actuator[{i}].joints.{joint}"), joint)?, *c));
                    }
                    resolved.sort_by_key(|(j, _)| *j);
                    Actuator::Servo {
                        name: name.clone(),
                        joints: resolved,
                        gain: *gain,
                        filter_time_constant: *filter_time_constant,
                        ctrl_range: *ctrl_range,
                        force_range: *force_range,
                    }
                }
            });
        }
        let mut couplings = Vec::new();
        for (i, c) in data.couplings.iter().enumerate() {
            let mut resolved = Vec::new();
            for (joint, coef) in &c.joints {
                resolved.push((moving(format!("coupling[{i}].joints.{joint}"), joint)?, *coef));
            }
            resolved.sort_by_key(|(j, _)| *j);
            couplings.push(Coupling { joints: resolved, offset: 0.0, stiffness: c.stiffness, damping: c.damping });
        }
        // A URDF mimic, q_f = m q_l + b, as the coupling q_f − m q_l = b: a critically damped spring
        // whose frequency, 0.3 / dt, the explicit integration keeps stable (docs/robots.md "Mimic").
        for (f, joint) in d.joints.iter().enumerate() {
            let Some(m) = &joint.mimic else { continue };
            let key = format!("joint[name={}].mimic", joint.name);
            moving(key.clone(), &joint.name)?;
            moving(key, &d.joints[m.leader].name)?;
            // The spring moves the joint's links and its rotor: ω and the damping hold for both.
            let inertia = axis_inertia(d, f, &zero) + armature[f];
            let omega = 0.3 / data.physics.dt;
            couplings.push(Coupling {
                joints: vec![(f, 1.0), (m.leader, -m.multiplier)],
                offset: m.offset,
                stiffness: inertia * omega * omega,
                damping: 2.0 * inertia * omega,
            });
        }
        for link in data.contact.friction_overrides.keys() {
            if d.link_index(link).is_none() {
                return Err(err(
                    format!("contact.friction_overrides.{link}"),
                    link.clone(),
                    "names a link that is not in the URDF",
                ));
            }
        }
        let bodies: Vec<usize> = (0..d.links.len()).filter(|&l| d.links[l].inertial.is_some()).collect();
        Ok(RobotModel {
            name,
            torso,
            root,
            joints: joints_in_file_order,
            stiffness,
            armature,
            home,
            actuators,
            couplings,
            bodies,
            source,
            description,
            data,
            warnings: Vec::new(),
        })
    }
}

/// The inertia (kg·m², or kg for a prismatic joint) that joint `j` moves at the zero pose: its
/// child's subtree about (or along) its axis.
fn axis_inertia(d: &RobotDescription, j: usize, zero: &[Isometry3<f64>]) -> f64 {
    let joint = &d.joints[j];
    let frame = zero[joint.child];
    let axis = frame.rotation * joint.axis.into_inner();
    let in_subtree = |mut l: usize| loop {
        if l == joint.child {
            return true;
        }
        match d.parent_joint[l] {
            Some(pj) => l = d.joints[pj].parent,
            None => return false,
        }
    };
    let mut total = 0.0;
    for (l, link) in d.links.iter().enumerate() {
        let Some(i) = &link.inertial else { continue };
        if !in_subtree(l) {
            continue;
        }
        if joint.kind == JointKind::Prismatic {
            total += i.mass;
            continue;
        }
        let rotation = zero[l].rotation.to_rotation_matrix();
        let about_com = axis.dot(&(rotation.matrix() * i.inertia * rotation.matrix().transpose() * axis));
        let r = zero[l] * nalgebra::Point3::from(i.com) - frame.translation.vector;
        let r_perp = r.coords - axis * r.coords.dot(&axis);
        total += about_com + i.mass * r_perp.norm_squared();
    }
    total
}

/// The joints from the URDF's root link down to `link`, root first.
fn chain_to(d: &RobotDescription, link: usize) -> Vec<usize> {
    let mut chain = Vec::new();
    let mut l = link;
    while let Some(j) = d.parent_joint[l] {
        chain.push(j);
        l = d.joints[j].parent;
    }
    chain.reverse();
    chain
}

fn planar_root(d: &RobotDescription, chain: &[usize], torso_origin: Isometry3<f64>) -> Result<Root, String> {
    let [a, b, c] = chain else {
        return Err(format!(
            "needs exactly three joints from the URDF's root link to the torso (two slides, one hinge), found {}",
            chain.len()
        ));
    };
    let chain = [*a, *b, *c];
    let zero = d.zero_pose();
    let (mut x, mut z, mut pitch) = (None, None, None);
    for (k, &j) in chain.iter().enumerate() {
        let joint = &d.joints[j];
        // The axis in world coordinates at q = 0.
        let world_axis = zero[joint.child].rotation * joint.axis.into_inner();
        let is = |v: Vector3<f64>| (world_axis - v).norm() < 1e-9;
        match joint.kind {
            JointKind::Prismatic if is(Vector3::x()) => x = Some(k),
            JointKind::Prismatic if is(Vector3::z()) => z = Some(k),
            JointKind::Revolute | JointKind::Continuous if is(Vector3::y()) => pitch = Some(k),
            _ => {
                return Err(format!(
                    "joint {} ({:?}, axis {:?}) is not a slide along +x or +z or a hinge about +y",
                    joint.name, joint.kind, world_axis
                ));
            }
        }
    }
    match (x, z, pitch) {
        (Some(x), Some(z), Some(pitch)) => {
            // The root joint locks and the state read x, z and pitch along the world's axes from
            // the torso's frame, so that frame must be the world's at the zero pose.
            if torso_origin.rotation.angle() > 1e-9 {
                let (r, p, y) = torso_origin.rotation.euler_angles();
                return Err(format!(
                    "the torso's frame at the zero pose is turned from the world's (rpy {r:.4} {p:.4} {y:.4}); \
                     a planar root needs them aligned: give the root joints' origins rpy 0 and the hinge axis 0 1 0"
                ));
            }
            if pitch != 2 {
                return Err("the hinge must be the last of the three root joints".into());
            }
            if d.joints[chain[pitch]].limits.is_some_and(|l| l[1] - l[0] < 2.0 * std::f64::consts::PI) {
                return Err("the root hinge must be continuous (unlimited)".into());
            }
            Ok(Root::Planar { chain, x, z, pitch, origin: torso_origin })
        }
        _ => Err("needs one slide along +x, one along +z and one hinge about +y".into()),
    }
}

/// Replaces every collision read from a mesh by its convex parts (`mesh::read_mesh_parts`), each a
/// collision of its own named `<name>_part<k>`; a problem as (element, value, why).
fn decompose_meshes(d: &mut RobotDescription) -> Result<(), (String, String, String)> {
    for link in &mut d.links {
        let mut parts = Vec::with_capacity(link.collisions.len());
        for (k, c) in link.collisions.drain(..).enumerate() {
            let Some(source) = &c.mesh else {
                parts.push(c);
                continue;
            };
            let hulls = super::mesh::read_mesh_parts(&source.file, source.scale).map_err(|why| {
                (format!("link[name={}].collision[{k}].mesh.filename", link.name), source.file.display().to_string(), why)
            })?;
            for (p, points) in hulls.into_iter().enumerate() {
                let shape = Shape::ConvexHull { points: points.into() };
                parts.push(Collision { name: format!("{}_part{p}", c.name), shape, ..c.clone() });
            }
        }
        link.collisions = parts;
    }
    Ok(())
}

/// Undoes [`decompose_meshes`]: each run of parts `<name>_part0, _part1, …` read from one mesh becomes
/// one collision `<name>` again, the mesh's hull.
fn hull_meshes(d: &mut RobotDescription) -> Result<(), (String, String, String)> {
    for link in &mut d.links {
        let mut merged: Vec<Collision> = Vec::with_capacity(link.collisions.len());
        for (k, c) in link.collisions.drain(..).enumerate() {
            let part_of = c.name.rsplit_once("_part").filter(|(_, k)| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()));
            let (Some(source), Some(base)) = (&c.mesh, part_of.map(|(b, _)| b.to_string())) else {
                merged.push(c);
                continue;
            };
            if merged.last().is_some_and(|m| m.name == base && m.mesh.as_ref() == Some(source) && m.origin == c.origin) {
                continue;
            }
            let points = super::mesh::read_mesh_hull(&source.file, source.scale).map_err(|why| {
                (format!("link[name={}].collision[{k}].mesh.filename", link.name), source.file.display().to_string(), why)
            })?;
            merged.push(Collision { name: base, shape: Shape::ConvexHull { points: points.into() }, ..c });
        }
        link.collisions = merged;
    }
    Ok(())
}
