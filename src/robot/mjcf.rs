//! MJCF, MuJoCo's XML, as a robot: a `.xml` file becomes the `RobotDescription` (links, joints,
//! inertials, collision shapes) and the companion `ModelData` (step rates, root, contact, fall rule,
//! springs and armature, actuators, couplings, home pose) that a URDF and its companion give, so
//! that `RobotModel::load("robot.xml")` simulates a MuJoCo model with the rest of the stack
//! unchanged (docs/robots.md "MJCF").
//!
//! mjcf-rs (dimforge's parser, released with the rapier3d we use) reads the XML: it inlines
//! `<include>`s, bakes `<default>` classes into every element and turns angles into radians. This
//! module owns what comes after, MuJoCo's compiler as far as the project's model can say it: bodies
//! with several joints as chains of links, inertia from geoms (`inertiafromgeom`, `settotalmass`),
//! MuJoCo's contact mixing (priority, condim, the larger friction), actuator gains and control
//! ranges as motors and servos, tendon equalities as coupling springs from their `solref` and
//! `solimp`. And a first pass over the text (`scan`) for what mjcf-rs lets through or drops:
//! numbers it reports without naming the element, nesting deep enough to overflow its recursive
//! reader, elements it skips that would change the dynamics, and what it does not read or merges
//! unlike MuJoCo: the `solref`/`solimp` of equality constraints, joints' `actuatorfrcrange`,
//! position actuators' `inheritrange` and `dampratio`, and a class's geom `pos` or orientation
//! beside the geom's own orientation or `pos` (MuJoCo takes each where it is given).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mjcf_rs::body::{Geom, GeomType, InertiaSpec, JointType};
use mjcf_rs::compiler::InertiaFromGeom;
use mjcf_rs::equality::Equality;
use mjcf_rs::extras::ActuatorKind;
use mjcf_rs::{Model, ParseError, Pose};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};

use super::RobotError;
use super::description::{Collision, Inertial, Joint, JointKind, Link, MeshSource, Mimic, RobotDescription, Shape};
use super::mesh;
use super::model_data::{
    ActuatorData, ContactData, CouplingData, FallCombine, FallRule, JointData, MeshCollision, ModelData, PhysicsData,
    RootData, RootKind, spawn_height,
};

/// A MuJoCo model read as a robot.
#[derive(Clone, Debug)]
pub struct MjcfRobot {
    pub description: RobotDescription,
    /// The companion the file amounts to (validated).
    pub data: ModelData,
    /// Every file read: the model, its `<include>`s, and the meshes the robot collides with or
    /// weighs (a run's identity digests them).
    pub files: Vec<PathBuf>,
}

/// Reads the MJCF file at `path` as a robot (docs/robots.md "MJCF"); `root` overrides the root's
/// kind (a robot with a `<freejoint>` held `fixed`, say). Every error names the file, the element
/// and the value; what was changed or left out to simulate the file is in `description.warnings`.
pub fn load_mjcf(path: &Path, root: Option<RootKind>) -> Result<MjcfRobot, RobotError> {
    let scan = scan(path)?;
    // mjcf-rs behind `catch_unwind` as a last guard, as urdf-rs is: a panic is not an answer.
    let model = std::panic::catch_unwind(|| Model::from_file(path))
        .map_err(|_| RobotError::Xml { path: path.to_path_buf(), message: "the MJCF parser panicked".into() })?
        .map_err(|e| parse_error(path, e))?;
    Converter::new(path, &model, &scan).convert(root)
}

/// dm_control's suite files, known by their model name and timestep, and the built-in robot each
/// is: their control step is in dm_control's Python tasks, not in the XML, so the built-in
/// companion's control interval and solver iterations (models/<robot>.toml) stand for it.
const DM_CONTROL_SUITE: [(&str, f64, &str); 4] = [
    ("cheetah", 0.01, "cheetah"),
    ("planar walker", 0.0025, "walker"),
    ("quadruped", 0.005, "quadruped"),
    ("humanoid", 0.005, "humanoid"),
];

/// The control rate of a MuJoCo file that is not one of dm_control's: 50 Hz, a bare URDF's
/// (`ModelData::derived`), as a whole number of physics steps.
const CONTROL_INTERVAL: f64 = 0.02;
/// rapier solver iterations for a file nobody has tuned (a bare URDF's).
const SOLVER_ITERATIONS: usize = 4;
/// MuJoCo's `<option timestep>` where the file gives none.
const MUJOCO_TIMESTEP: f64 = 0.002;
/// MuJoCo's defaults for an equality constraint's softness.
const MUJOCO_SOLREF: [f64; 2] = [0.02, 1.0];
const MUJOCO_SOLIMP: [f64; 3] = [0.9, 0.95, 0.001];
/// MuJoCo's default contact parameters, those of a floor the file does not have.
const MUJOCO_FLOOR: Surface = Surface { friction: 1.0, condim: 3, priority: 0 };

fn parse_error(path: &Path, e: ParseError) -> RobotError {
    let field = |element: String, value: String, why: String| RobotError::Field {
        path: path.to_path_buf(),
        element,
        value,
        why,
    };
    match e {
        ParseError::Xml(e) => RobotError::Xml { path: path.to_path_buf(), message: e.to_string() },
        ParseError::Io { path: file, source } => RobotError::Io { path: file, message: source.to_string() },
        ParseError::BadAttribute { tag, attr, message } => field(format!("{tag}.{attr}"), String::new(), message),
        ParseError::BadAttributeValue { tag, attr, value, message } => field(format!("{tag}.{attr}"), value, message),
        ParseError::BadInclude { file, message } => field("include.file".into(), file.display().to_string(), message),
        ParseError::UnknownClass { tag, class } => {
            field(format!("{tag}.class"), class, "names no <default class>".into())
        }
        ParseError::Unsupported { feature, hint } => {
            field(feature, String::new(), hint.unwrap_or_else(|| "is not supported".into()))
        }
        ParseError::InvalidModel(message) => RobotError::Xml { path: path.to_path_buf(), message },
    }
}

// ---------------------------------------------------------------------------------------------
// The first pass over the text.

/// Deepest element nesting accepted (the deepest Menagerie hand needs about 20; mjcf-rs recurses
/// once per body, so input nested without bound would overflow the stack, which nothing catches).
const MAX_DEPTH: usize = 200;
/// Longest chain of `<include>`s.
const MAX_INCLUDE_DEPTH: usize = 16;

/// Attributes holding numbers: name, fewest and most numbers. mjcf-rs reads them too, but its
/// error for `damping="abc"` names neither the element nor the attribute.
const NUMBERS: [(&str, usize, usize); 58] = [
    ("pos", 3, 3),
    ("quat", 4, 4),
    ("euler", 3, 3),
    ("axisangle", 4, 4),
    ("xyaxes", 6, 6),
    ("zaxis", 3, 3),
    ("axis", 3, 3),
    ("size", 1, 4),
    ("fromto", 6, 6),
    ("range", 2, 2),
    ("damping", 1, 1),
    ("stiffness", 1, 1),
    ("armature", 1, 1),
    ("frictionloss", 1, 1),
    ("springref", 1, 1),
    ("ref", 1, 1),
    ("margin", 1, 1),
    ("gap", 1, 1),
    ("mass", 1, 1),
    ("density", 1, 1),
    ("diaginertia", 3, 3),
    ("fullinertia", 6, 6),
    ("gear", 1, 6),
    ("ctrlrange", 2, 2),
    ("forcerange", 2, 2),
    ("actrange", 2, 2),
    ("kp", 1, 1),
    ("kv", 1, 1),
    ("gainprm", 1, 10),
    ("biasprm", 1, 10),
    ("dynprm", 1, 10),
    ("timestep", 1, 1),
    ("gravity", 3, 3),
    ("friction", 1, 5),
    ("coef", 1, 1),
    ("polycoef", 1, 5),
    ("solref", 2, 2),
    ("solimp", 3, 5),
    ("solreflimit", 2, 2),
    ("solimplimit", 3, 5),
    ("settotalmass", 1, 1),
    ("boundmass", 1, 1),
    ("boundinertia", 1, 1),
    ("scale", 3, 3),
    ("refpos", 3, 3),
    ("refquat", 4, 4),
    ("anchor", 3, 3),
    ("relpose", 7, 7),
    ("torquescale", 1, 1),
    ("gravcomp", 1, 1),
    ("springlength", 1, 2),
    ("qpos", 0, usize::MAX),
    ("qvel", 0, usize::MAX),
    ("ctrl", 0, usize::MAX),
    ("time", 1, 1),
    ("actuatorfrcrange", 2, 2),
    ("inheritrange", 1, 1),
    ("dampratio", 1, 1),
];
const INTEGERS: [&str; 5] = ["contype", "conaffinity", "condim", "priority", "group"];
const TRISTATES: [&str; 5] = ["limited", "ctrllimited", "forcelimited", "actlimited", "actuatorfrclimited"];
/// Orientation attributes: MuJoCo takes one of them, and a `<default>`'s only where the element
/// gives none.
const ROTATIONS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];
/// Actuator elements (in `<actuator>` and in `<default>`, where they all set the class's one
/// actuator default).
const ACTUATOR_TAGS: [&str; 9] =
    ["general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder", "muscle", "adhesion"];
const BOOLEANS: [&str; 7] =
    ["autolimits", "mocap", "discardvisual", "strippath", "convexhull", "balanceinertia", "active"];
const JOINT_TYPES: [&str; 4] = ["hinge", "slide", "ball", "free"];
const GEOM_TYPES: [&str; 9] = ["plane", "hfield", "sphere", "capsule", "ellipsoid", "cylinder", "box", "mesh", "sdf"];
/// Body-tree elements mjcf-rs skips and that would change the robot: refused, not dropped.
const UNREAD_BODY_ELEMENTS: [&str; 5] = ["replicate", "composite", "flexcomp", "flex", "plugin"];
/// Elements that change nothing in the dynamics: counted for one warning.
const INERT: [&str; 3] = ["site", "camera", "light"];

/// An equality constraint's softness, `<default>` classes applied.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Softness {
    solref: [f64; 2],
    solimp: [f64; 3],
}

/// What the first pass found.
#[derive(Default)]
struct Scan {
    /// Per `<equality>` constraint, in document order as mjcf-rs lists them: its softness.
    equality: Vec<Softness>,
    /// The model file and every file it includes.
    files: Vec<PathBuf>,
    /// How many sites, cameras, lights and sensors the files hold.
    inert: BTreeMap<&'static str, usize>,
    /// Per body that has geoms (mjcf-rs's body order: the world 0, then document order), per geom
    /// in document order: the geom's pose in its parent frame where mjcf-rs's differs from
    /// MuJoCo's. mjcf-rs keeps a `<default>`'s `pos` and orientation as one pose that an element's
    /// own `pos` or orientation replaces whole; MuJoCo takes each from the element, else from the
    /// class (Berkeley Humanoid's feet: the class gives `pos`, the geom `quat`).
    geom_poses: HashMap<(usize, usize), GeomPose>,
    /// Geoms counted per body, to check the pass and mjcf-rs agree on which geom is which.
    geom_counts: HashMap<usize, usize>,
    /// Per joint name: `actuatorfrcrange` where it is in force (mjcf-rs does not read it).
    actuator_force_range: HashMap<String, [f64; 2]>,
    /// Per actuator, in document order: `inheritrange` and `dampratio`, classes applied (mjcf-rs
    /// reads neither).
    actuators: Vec<ActuatorScan>,
}

/// What mjcf-rs made of a geom's pose and what MuJoCo makes of it, both in the frame the geom is
/// written in (inside its `<frame>`s).
#[derive(Clone, Copy, Debug)]
struct GeomPose {
    mjcf_rs: Isometry3<f64>,
    mujoco: Isometry3<f64>,
}

/// An actuator's attributes mjcf-rs does not read.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ActuatorScan {
    inherit_range: Option<f64>,
    damp_ratio: Option<f64>,
}

/// A `<default>` class: its parent and the attributes the pass reads from it.
#[derive(Clone, Debug, Default)]
struct ClassDefaults {
    parent: Option<String>,
    solref: Option<[f64; 2]>,
    solimp: Option<[f64; 3]>,
    geom_pos: Option<[f64; 3]>,
    geom_rot: Option<Rotation>,
    force_range: Option<[f64; 2]>,
    force_limited: Option<String>,
    inherit_range: Option<f64>,
    damp_ratio: Option<f64>,
}

/// An orientation as written: a quaternion, or another attribute (named) the pass does not turn
/// into one.
#[derive(Clone, Debug, PartialEq)]
enum Rotation {
    Quat([f64; 4]),
    Other(String),
}

/// A geom outside `<default>` as written: its class, own `pos` and orientation, and whether a
/// `fromto` gives its frame instead.
#[derive(Clone, Debug)]
struct GeomWritten {
    key: (usize, usize),
    element: String,
    class: String,
    pos: Option<[f64; 3]>,
    rot: Option<Rotation>,
    fromto: bool,
}

/// What the pass carries across files: the `<default>` classes and their parents, the equality
/// constraints (class, solref, solimp as written), the geoms, joints and actuators as written, the
/// open bodies and their `childclass`es, the include chain.
#[derive(Default)]
struct ScanState {
    classes: HashMap<String, ClassDefaults>,
    /// Every `class` and `childclass` outside `<default>`: file, element, class. mjcf-rs reads a
    /// class it does not know as none; MuJoCo refuses it.
    class_uses: Vec<(PathBuf, String, String)>,
    equality: Vec<(Option<String>, Option<[f64; 2]>, Option<[f64; 3]>)>,
    geoms: Vec<GeomWritten>,
    /// Joints: name, class, own `actuatorfrcrange` and `actuatorfrclimited`.
    joints: Vec<(String, String, Option<[f64; 2]>, Option<String>)>,
    /// Actuators: class, own `inheritrange` and `dampratio`.
    actuators: Vec<(String, Option<f64>, Option<f64>)>,
    /// Bodies met so far (the world is body 0).
    bodies: usize,
    /// The open `<body>`s (their number) and `<frame>`s (none), each with the `childclass` in force
    /// inside it.
    open_bodies: Vec<(Option<usize>, Option<String>)>,
    /// Geoms met so far per body.
    geoms_in: HashMap<usize, usize>,
    autolimits: bool,
    chain: Vec<PathBuf>,
    scan: Scan,
}

impl ScanState {
    /// The classes an element of `class` takes defaults from, nearest first, `main` last.
    fn class_chain(&self, class: &str) -> Vec<&ClassDefaults> {
        let mut out = Vec::new();
        let mut class = Some(class.to_string());
        let mut seen = BTreeSet::new();
        while let Some(c) = class.filter(|c| seen.insert(c.clone())) {
            let Some(d) = self.classes.get(&c) else { break };
            out.push(d);
            class = d.parent.clone().or_else(|| (c != "main").then(|| "main".to_string()));
        }
        out
    }

    /// The first value `f` finds along `class`'s chain.
    fn inherited<T>(&self, class: &str, f: impl Fn(&ClassDefaults) -> Option<T>) -> Option<T> {
        self.class_chain(class).into_iter().find_map(f)
    }
}

fn scan(path: &Path) -> Result<Scan, RobotError> {
    let mut state = ScanState { autolimits: true, ..ScanState::default() };
    state.classes.insert("main".into(), ClassDefaults::default());
    scan_file(path, &mut state)?;
    if let Some((file, element, class)) =
        state.class_uses.iter().find(|(.., c)| c != "main" && !state.classes.contains_key(c))
    {
        return Err(RobotError::Field {
            path: file.clone(),
            element: element.clone(),
            value: class.clone(),
            why: "names no <default class>".into(),
        });
    }
    let mut scan = std::mem::take(&mut state.scan);
    // A constraint's softness: its own, else its class's, else the class's parents', else MuJoCo's.
    for (class, solref, solimp) in &state.equality {
        let class = class.clone().unwrap_or_else(|| "main".into());
        scan.equality.push(Softness {
            solref: solref.or_else(|| state.inherited(&class, |d| d.solref)).unwrap_or(MUJOCO_SOLREF),
            solimp: solimp.or_else(|| state.inherited(&class, |d| d.solimp)).unwrap_or(MUJOCO_SOLIMP),
        });
    }
    // Geom poses: MuJoCo takes `pos` and the orientation each from the element, else the class;
    // mjcf-rs the element's pose (either given) whole, else the nearest class's that gives either.
    for g in &state.geoms {
        scan.geom_counts.insert(g.key.0, state.geoms_in[&g.key.0]);
        if g.fromto {
            continue;
        }
        let class_pos = state.inherited(&g.class, |d| d.geom_pos);
        let class_rot = state.inherited(&g.class, |d| d.geom_rot.clone());
        let nearest = state.class_chain(&g.class).into_iter().find(|d| d.geom_pos.is_some() || d.geom_rot.is_some());
        let (pos, rot) = (g.pos.or(class_pos), g.rot.clone().or(class_rot));
        let (rs_pos, rs_rot) = if g.pos.is_some() || g.rot.is_some() {
            (g.pos, g.rot.clone())
        } else {
            (nearest.and_then(|d| d.geom_pos), nearest.and_then(|d| d.geom_rot.clone()))
        };
        if (pos, &rot) == (rs_pos, &rs_rot) {
            continue;
        }
        let pose = |p: Option<[f64; 3]>, r: &Option<Rotation>| -> Result<Isometry3<f64>, RobotError> {
            let rotation = match r {
                None => UnitQuaternion::identity(),
                Some(Rotation::Quat(q)) => {
                    let q = Quaternion::new(q[0], q[1], q[2], q[3]);
                    if q.norm() > 1e-15 { UnitQuaternion::from_quaternion(q) } else { UnitQuaternion::identity() }
                }
                Some(Rotation::Other(name)) => {
                    return Err(RobotError::Field {
                        path: path.to_path_buf(),
                        element: format!("{}.{name}", g.element),
                        value: format!("class {}", g.class),
                        why: "a class's orientation other than quat, beside the geom's own pos or orientation, is \
                              not read (MuJoCo takes each from where it is given; give it on the geom)"
                            .into(),
                    });
                }
            };
            let [x, y, z] = p.unwrap_or([0.0; 3]);
            Ok(Isometry3::from_parts(Translation3::new(x, y, z), rotation))
        };
        scan.geom_poses.insert(g.key, GeomPose { mjcf_rs: pose(rs_pos, &rs_rot)?, mujoco: pose(pos, &rot)? });
    }
    for (name, class, range, limited) in &state.joints {
        let range = range.or_else(|| state.inherited(class, |d| d.force_range));
        let limited = limited.clone().or_else(|| state.inherited(class, |d| d.force_limited.clone()));
        let on = match limited.as_deref() {
            Some("true") | Some("1") => true,
            Some("false") | Some("0") => false,
            _ => state.autolimits && range.is_some(),
        };
        if let (true, Some(r)) = (on, range) {
            scan.actuator_force_range.insert(name.clone(), r);
        }
    }
    for (class, inherit, damp) in &state.actuators {
        scan.actuators.push(ActuatorScan {
            inherit_range: inherit.or_else(|| state.inherited(class, |d| d.inherit_range)),
            damp_ratio: damp.or_else(|| state.inherited(class, |d| d.damp_ratio)),
        });
    }
    Ok(scan)
}

/// Scans one file, recursing into its `<include>`s; an error names the file it is in.
fn scan_file(file: &Path, state: &mut ScanState) -> Result<(), RobotError> {
    use quick_xml::events::Event;
    let err = |element: String, value: String, why: String| RobotError::Field {
        path: file.to_path_buf(),
        element,
        value,
        why,
    };
    let text = std::fs::read_to_string(file)
        .map_err(|e| RobotError::Io { path: file.to_path_buf(), message: e.to_string() })?;
    let canonical = file.canonicalize().unwrap_or_else(|_| file.to_path_buf());
    if state.chain.contains(&canonical) {
        return Err(err("include.file".into(), file.display().to_string(), "includes itself (a cycle)".into()));
    }
    if state.chain.len() >= MAX_INCLUDE_DEPTH {
        let why = format!("is included more than {MAX_INCLUDE_DEPTH} levels deep");
        return Err(err("include.file".into(), file.display().to_string(), why));
    }
    state.chain.push(canonical);
    state.scan.files.push(file.to_path_buf());
    let mut reader = quick_xml::Reader::from_str(&text);
    // The open elements: tag, and how an error names it (`joint[name=knee]`, `default[class=leg]`).
    let mut open: Vec<(String, Option<String>)> = Vec::new();
    // The open <default> elements' classes.
    let mut classes: Vec<String> = Vec::new();
    loop {
        let event = reader.read_event().map_err(|e| RobotError::Xml {
            path: file.to_path_buf(),
            message: format!("at byte {}: {e}", reader.error_position()),
        })?;
        let (e, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                match open.pop().map(|(tag, _)| tag).as_deref() {
                    Some("default") => {
                        classes.pop();
                    }
                    Some("body") | Some("frame") => {
                        state.open_bodies.pop();
                    }
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let tag = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        let mut attrs: Vec<(String, String)> = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|e| RobotError::Xml { path: file.to_path_buf(), message: format!("<{tag}>: {e}") })?;
            let value = a
                .unescape_value()
                .map_err(|e| RobotError::Xml { path: file.to_path_buf(), message: format!("<{tag}>: {e}") })?;
            attrs.push((String::from_utf8_lossy(a.key.local_name().as_ref()).into_owned(), value.into_owned()));
        }
        let attr = |name: &str| attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str());
        let parent = open.last().map(|(t, _)| t.as_str()).unwrap_or("");
        let in_tag = |t: &str| open.iter().any(|(o, _)| o == t);
        // How errors name it: itself by name (or class, for a default), else inside the nearest
        // element that has one.
        let own = match (attr("name"), tag.as_str()) {
            (Some(n), _) => Some(format!("{tag}[name={n}]")),
            (None, "default") => attr("class").map(|c| format!("default[class={c}]")),
            _ => None,
        };
        let element = own.clone().unwrap_or_else(|| match open.iter().rev().find_map(|(_, l)| l.as_ref()) {
            Some(context) => format!("{context}.{tag}"),
            None => tag.clone(),
        });
        if open.len() >= MAX_DEPTH {
            let why = format!("is nested more than {MAX_DEPTH} elements deep");
            return Err(err(element, format!("<{tag}>"), why));
        }
        let checked = !(in_tag("visual") || in_tag("statistic") || in_tag("size") || tag == "flag");
        for (name, value) in attrs.iter().filter(|_| checked) {
            let at = || format!("{element}.{name}");
            if let Some((_, fewest, most)) = NUMBERS.iter().find(|(n, ..)| n == name) {
                let words: Vec<&str> = value.split_whitespace().collect();
                if let Some(bad) = words.iter().find(|w| !w.parse::<f64>().is_ok_and(f64::is_finite)) {
                    return Err(err(at(), value.clone(), format!("{bad:?} is not a finite number")));
                }
                if words.len() < *fewest || words.len() > *most {
                    let want = if fewest == most { format!("{fewest}") } else { format!("{fewest} to {most}") };
                    return Err(err(at(), value.clone(), format!("needs {want} numbers, has {}", words.len())));
                }
            } else if INTEGERS.contains(&name.as_str()) && value.trim().parse::<i64>().is_err() {
                return Err(err(at(), value.clone(), "is not a whole number".into()));
            } else if TRISTATES.contains(&name.as_str())
                && !["true", "false", "auto", "1", "0"].contains(&value.as_str())
            {
                return Err(err(at(), value.clone(), "must be true, false or auto".into()));
            } else if BOOLEANS.contains(&name.as_str()) && !["true", "false", "1", "0"].contains(&value.as_str()) {
                return Err(err(at(), value.clone(), "must be true or false".into()));
            } else if name == "type" && tag == "joint" && !JOINT_TYPES.contains(&value.as_str()) {
                return Err(err(at(), value.clone(), format!("is not a joint type ({})", JOINT_TYPES.join(", "))));
            } else if name == "type" && tag == "geom" && !GEOM_TYPES.contains(&value.as_str()) {
                return Err(err(at(), value.clone(), format!("is not a geom type ({})", GEOM_TYPES.join(", "))));
            }
        }
        if UNREAD_BODY_ELEMENTS.contains(&tag.as_str())
            && (in_tag("worldbody") || in_tag("deformable") || in_tag("actuator"))
        {
            return Err(err(element, format!("<{tag}>"), "is not read: a robot is bodies, joints and geoms".into()));
        }
        if let Some(&what) = INERT.iter().find(|t| **t == tag).filter(|_| !in_tag("default")) {
            *state.scan.inert.entry(what).or_default() += 1;
        }
        if parent == "sensor" {
            *state.scan.inert.entry("sensor").or_default() += 1;
        }
        // A tendon's own dynamics, which mjcf-rs does not read.
        if (parent == "tendon" && (tag == "fixed" || tag == "spatial")) || (tag == "tendon" && parent == "default") {
            for key in ["stiffness", "damping", "frictionloss"] {
                if let Some(v) = attr(key).filter(|v| v.parse::<f64>().is_ok_and(|x| x != 0.0)) {
                    let why = "is not read: a tendon's own spring, damper and friction are not simulated";
                    return Err(err(format!("{element}.{key}"), v.to_string(), why.into()));
                }
            }
            if let Some(v) = attr("range").filter(|_| attr("limited").is_none_or(|l| l != "false" && l != "0")) {
                let why = "is not read: a tendon's length limits are not simulated";
                return Err(err(format!("{element}.range"), v.to_string(), why.into()));
            }
        }
        if !in_tag("default") {
            for key in ["class", "childclass"] {
                if let Some(c) = attr(key) {
                    state.class_uses.push((file.to_path_buf(), format!("{element}.{key}"), c.to_string()));
                }
            }
        }
        let numbers = |key: &str| -> Option<Vec<f64>> {
            attr(key).map(|v| v.split_whitespace().filter_map(|w| w.parse().ok()).collect())
        };
        let solref = numbers("solref").filter(|v| v.len() >= 2).map(|v| [v[0], v[1]]);
        let solimp = numbers("solimp").filter(|v| v.len() >= 3).map(|v| [v[0], v[1], v[2]]);
        let pair = |key: &str| numbers(key).filter(|v| v.len() == 2).map(|v| [v[0], v[1]]);
        let single = |key: &str| numbers(key).and_then(|v| v.first().copied());
        let pos = numbers("pos").filter(|v| v.len() == 3).map(|v| [v[0], v[1], v[2]]);
        let rot = ROTATIONS.iter().find(|r| attr(r).is_some()).map(|r| match numbers(r) {
            Some(q) if *r == "quat" && q.len() == 4 => Rotation::Quat([q[0], q[1], q[2], q[3]]),
            _ => Rotation::Other(r.to_string()),
        });
        // The class an element outside `<default>` takes defaults from: its own, else the
        // `childclass` in force, else `main`.
        let class_of = |state: &ScanState| {
            attr("class")
                .map(str::to_string)
                .or_else(|| state.open_bodies.last().and_then(|(_, c)| c.clone()))
                .unwrap_or_else(|| "main".into())
        };
        let in_default = in_tag("default");
        if tag == "compiler"
            && let Some(v) = attr("autolimits")
        {
            state.autolimits = v == "true" || v == "1";
        }
        if in_default {
            if let Some(entry) = classes.last().and_then(|c| state.classes.get_mut(c)) {
                match tag.as_str() {
                    "geom" => {
                        entry.geom_pos = pos.or(entry.geom_pos);
                        entry.geom_rot = rot.clone().or(entry.geom_rot.take());
                    }
                    "joint" => {
                        entry.force_range = pair("actuatorfrcrange").or(entry.force_range);
                        entry.force_limited =
                            attr("actuatorfrclimited").map(str::to_string).or(entry.force_limited.take());
                    }
                    t if ACTUATOR_TAGS.contains(&t) => {
                        entry.inherit_range = single("inheritrange").or(entry.inherit_range);
                        entry.damp_ratio = single("dampratio").or(entry.damp_ratio);
                    }
                    _ => {}
                }
            }
        } else if in_tag("worldbody") || tag == "worldbody" {
            match tag.as_str() {
                "body" | "frame" => {
                    let number = (tag == "body").then(|| {
                        state.bodies += 1;
                        state.bodies
                    });
                    let childclass = attr("childclass")
                        .map(str::to_string)
                        .or_else(|| state.open_bodies.last().and_then(|(_, c)| c.clone()));
                    if !empty {
                        state.open_bodies.push((number, childclass));
                    }
                }
                "geom" => {
                    let body = state.open_bodies.iter().rev().find_map(|(b, _)| *b).unwrap_or(0);
                    let count = state.geoms_in.entry(body).or_default();
                    let key = (body, *count);
                    *count += 1;
                    let class = class_of(state);
                    state.geoms.push(GeomWritten {
                        key,
                        element: element.clone(),
                        class,
                        pos,
                        rot,
                        fromto: attr("fromto").is_some(),
                    });
                }
                "joint" => {
                    if let Some(name) = attr("name") {
                        let class = class_of(state);
                        let limited = attr("actuatorfrclimited").map(str::to_string);
                        state.joints.push((name.to_string(), class, pair("actuatorfrcrange"), limited));
                    }
                }
                _ => {}
            }
        } else if parent == "actuator" && ACTUATOR_TAGS.contains(&tag.as_str()) {
            let class = attr("class").unwrap_or("main").to_string();
            state.actuators.push((class, single("inheritrange"), single("dampratio")));
        }
        match tag.as_str() {
            "default" => {
                let outer = classes.last().cloned();
                let class =
                    attr("class").map(str::to_string).or_else(|| outer.clone()).unwrap_or_else(|| "main".into());
                let parent = outer.filter(|o| *o != class);
                state.classes.entry(class.clone()).or_insert_with(|| ClassDefaults { parent, ..Default::default() });
                if !empty {
                    classes.push(class);
                }
            }
            "equality" if parent == "default" => {
                if let Some(entry) = classes.last().and_then(|c| state.classes.get_mut(c)) {
                    entry.solref = solref.or(entry.solref);
                    entry.solimp = solimp.or(entry.solimp);
                }
            }
            "connect" | "weld" | "joint" | "tendon" if parent == "equality" => {
                state.equality.push((attr("class").map(str::to_string), solref, solimp));
            }
            "include" => {
                let Some(name) = attr("file") else {
                    return Err(err(element, String::new(), "names no file".into()));
                };
                let included = file.parent().unwrap_or(Path::new(".")).join(name);
                scan_file(&included, state)?;
            }
            _ => {}
        }
        if !empty {
            open.push((tag, own));
        }
    }
    state.chain.pop();
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The conversion.

/// A geom's contact parameters, for MuJoCo's mixing with the floor's.
#[derive(Clone, Copy, Debug)]
struct Surface {
    friction: f64,
    condim: u32,
    priority: i32,
}

impl Surface {
    /// The friction MuJoCo gives a contact of `self` with `floor`: the higher priority's
    /// parameters, or the larger friction and condim at equal priority; none at condim 1.
    fn against(self, floor: Surface) -> f64 {
        let (friction, condim) = match self.priority.cmp(&floor.priority) {
            std::cmp::Ordering::Greater => (self.friction, self.condim),
            std::cmp::Ordering::Less => (floor.friction, floor.condim),
            std::cmp::Ordering::Equal => (self.friction.max(floor.friction), self.condim.max(floor.condim)),
        };
        if condim == 1 { 0.0 } else { friction }
    }
}

/// A geom's shape, as it collides and as it weighs.
#[derive(Clone, Debug)]
enum Solid {
    Sphere(f64),
    /// Radius and half the length of the cylinder part, along z.
    Capsule(f64, f64),
    /// Radius and half length, along z.
    Cylinder(f64, f64),
    Box(Vector3<f64>),
    Ellipsoid(Vector3<f64>),
    /// A mesh's convex hull (its vertices).
    Hull(Arc<[Point3<f64>]>),
}

impl Solid {
    /// The collision shape: rapier has no ellipsoid, so one collides as the hull of points on it.
    fn shape(&self) -> Option<Shape> {
        Some(match self {
            Solid::Sphere(r) => Shape::Sphere { radius: *r },
            Solid::Capsule(r, h) => Shape::Capsule { radius: *r, half_length: *h },
            Solid::Cylinder(r, h) => Shape::Cylinder { radius: *r, half_length: *h },
            Solid::Box(h) => Shape::Box { half_extents: *h },
            Solid::Ellipsoid(a) => Shape::ConvexHull { points: mesh::hull_vertices(&ellipsoid_points(a))?.into() },
            Solid::Hull(points) => Shape::ConvexHull { points: points.clone() },
        })
    }

    /// Volume, centre and inertia about the centre (in the geom's axes) at unit density: MuJoCo's
    /// formulas (a capsule is a cylinder and two hemispheres); a mesh's from its hull.
    fn unit_mass(&self) -> Option<(f64, Vector3<f64>, Matrix3<f64>)> {
        use std::f64::consts::PI;
        let diag = |v: f64, x: f64, y: f64, z: f64| {
            Some((v, Vector3::zeros(), Matrix3::from_diagonal(&Vector3::new(x, y, z))))
        };
        match *self {
            Solid::Sphere(r) => {
                let v = 4.0 / 3.0 * PI * r.powi(3);
                let i = 0.4 * v * r * r;
                diag(v, i, i, i)
            }
            Solid::Capsule(r, h) => {
                let (sphere, cylinder) = (4.0 / 3.0 * PI * r.powi(3), PI * r * r * 2.0 * h);
                let height = 2.0 * h;
                let across = cylinder * (3.0 * r * r + height * height) / 12.0
                    + sphere * (0.4 * r * r + height * (3.0 * r + 2.0 * height) / 8.0);
                diag(sphere + cylinder, across, across, cylinder * r * r / 2.0 + 0.4 * sphere * r * r)
            }
            Solid::Cylinder(r, h) => {
                let v = PI * r * r * 2.0 * h;
                let across = v * (3.0 * r * r + 4.0 * h * h) / 12.0;
                diag(v, across, across, v * r * r / 2.0)
            }
            Solid::Box(a) => {
                let v = 8.0 * a.x * a.y * a.z;
                diag(
                    v,
                    v * (a.y * a.y + a.z * a.z) / 3.0,
                    v * (a.x * a.x + a.z * a.z) / 3.0,
                    v * (a.x * a.x + a.y * a.y) / 3.0,
                )
            }
            Solid::Ellipsoid(a) => {
                let v = 4.0 / 3.0 * PI * a.x * a.y * a.z;
                diag(
                    v,
                    v * (a.y * a.y + a.z * a.z) / 5.0,
                    v * (a.x * a.x + a.z * a.z) / 5.0,
                    v * (a.x * a.x + a.y * a.y) / 5.0,
                )
            }
            Solid::Hull(ref points) => hull_unit_mass(points),
        }
    }
}

/// Points on the ellipsoid of semi-axes `a`: 13 rings of 24 and the poles, so that the hull's
/// surface lies within 1.5 % of the ellipsoid's (a face's middle, 10° from its corners).
fn ellipsoid_points(a: &Vector3<f64>) -> Vec<Point3<f64>> {
    use std::f64::consts::PI;
    let (rings, around) = (13, 24);
    let mut points = vec![Point3::new(0.0, 0.0, a.z), Point3::new(0.0, 0.0, -a.z)];
    for i in 1..=rings {
        let polar = PI * i as f64 / (rings + 1) as f64;
        for k in 0..around {
            let azimuth = 2.0 * PI * k as f64 / around as f64;
            let (s, c) = (polar.sin(), polar.cos());
            points.push(Point3::new(a.x * s * azimuth.cos(), a.y * s * azimuth.sin(), a.z * c));
        }
    }
    points
}

/// A hull's volume, centre and inertia about it at unit density (parry's, in f32 as the physics).
fn hull_unit_mass(points: &[Point3<f64>]) -> Option<(f64, Vector3<f64>, Matrix3<f64>)> {
    use rapier3d::parry::math::Vector;
    let points: Vec<Vector> = points.iter().map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32)).collect();
    let hull = rapier3d::parry::shape::SharedShape::convex_hull(&points)?;
    let props = hull.mass_properties(1.0);
    let c = props.local_com;
    let i = props.reconstruct_inertia_matrix().to_cols_array().map(f64::from);
    Some((props.mass() as f64, Vector3::new(c.x as f64, c.y as f64, c.z as f64), Matrix3::from_column_slice(&i)))
}

/// A range as an error shows it: `lower upper`, or nothing where there is none.
fn shown(range: Option<[f64; 2]>) -> String {
    range.map_or(String::new(), |[lo, hi]| format!("{lo} {hi}"))
}

fn iso(p: &Pose) -> Isometry3<f64> {
    let (q, t) = (p.rotation, p.translation);
    let q = Quaternion::new(q.w, q.x, q.y, q.z);
    let rotation = if q.norm() > 1e-12 { UnitQuaternion::from_quaternion(q) } else { UnitQuaternion::identity() };
    Isometry3::from_parts(Translation3::new(t.x, t.y, t.z), rotation)
}

fn shift(v: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(v), UnitQuaternion::identity())
}

/// The frame of a `fromto` segment (centre, z along it, as MuJoCo's quatZ2Vec: a half turn about
/// x for a segment pointing down z) and half its length.
fn fromto_frame(ft: &[f64; 6]) -> (Isometry3<f64>, f64) {
    let (a, b) = (Vector3::new(ft[0], ft[1], ft[2]), Vector3::new(ft[3], ft[4], ft[5]));
    let d = b - a;
    let len = d.norm();
    let rotation = if len < 1e-12 {
        UnitQuaternion::identity()
    } else {
        UnitQuaternion::rotation_between(&Vector3::z(), &(d / len))
            .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI))
    };
    (Isometry3::from_parts(Translation3::from((a + b) / 2.0), rotation), len / 2.0)
}

/// A body's mass properties being summed: mass, first moment, and second moments about the body
/// origin (Σ I_c + m (|c|² 1 − c cᵀ)).
#[derive(Default)]
struct MassSum {
    mass: f64,
    moment: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl MassSum {
    fn add(&mut self, mass: f64, com: Vector3<f64>, inertia_about_com: Matrix3<f64>) {
        self.mass += mass;
        self.moment += mass * com;
        self.inertia += inertia_about_com + mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose());
    }

    /// The sum as an inertial about its centre of mass; `None` without mass.
    fn inertial(&self) -> Option<Inertial> {
        if self.mass <= 0.0 {
            return None;
        }
        let com = self.moment / self.mass;
        let inertia = self.inertia - self.mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose());
        Some(Inertial { mass: self.mass, com, inertia: (inertia + inertia.transpose()) / 2.0 })
    }
}

/// One degree of freedom (or the free joint) of a body, as a description joint.
struct Part {
    name: String,
    kind: JointKind,
    axis: Unit<Vector3<f64>>,
    /// Where the joint turns, in the body frame.
    anchor: Vector3<f64>,
    limits: Option<[f64; 2]>,
    damping: f64,
    friction: f64,
    stiffness: f64,
    armature: f64,
    /// The ball joint this is a third of.
    expanded_from: Option<String>,
}

struct Converter<'a> {
    path: &'a Path,
    m: &'a Model,
    scan: &'a Scan,
    /// The model file's folder: MuJoCo resolves assets against it, included files or not.
    base: PathBuf,
    links: Vec<Link>,
    joints: Vec<Joint>,
    parent_joint: Vec<Option<usize>>,
    /// Per description joint: spring stiffness toward 0 and armature.
    springs: Vec<(f64, f64)>,
    /// Per MJCF body id: its link and the anchor (body frame) of its last joint.
    body_link: HashMap<usize, (usize, Vector3<f64>)>,
    /// The joints joining the robot's top-level body to the world (the root's, where it moves).
    top_joints: Vec<usize>,
    /// Per link: the friction of its contacts with the floor (links that collide).
    link_friction: BTreeMap<usize, f64>,
    /// Collision geoms: MJCF body id, contype, conaffinity.
    colliders: Vec<(usize, u32, u32)>,
    visual: usize,
    warnings: Vec<String>,
    files: Vec<PathBuf>,
}

impl<'a> Converter<'a> {
    fn new(path: &'a Path, m: &'a Model, scan: &'a Scan) -> Self {
        Converter {
            path,
            m,
            scan,
            base: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            links: Vec::new(),
            joints: Vec::new(),
            parent_joint: Vec::new(),
            springs: Vec::new(),
            body_link: HashMap::new(),
            top_joints: Vec::new(),
            link_friction: BTreeMap::new(),
            colliders: Vec::new(),
            visual: 0,
            warnings: Vec::new(),
            files: scan.files.clone(),
        }
    }

    fn err(&self, element: impl Into<String>, value: impl ToString, why: impl Into<String>) -> RobotError {
        RobotError::Field {
            path: self.path.to_path_buf(),
            element: element.into(),
            value: value.to_string(),
            why: why.into(),
        }
    }

    fn body_name(&self, id: usize) -> String {
        self.m.bodies[id].body.name.clone().unwrap_or_else(|| format!("body{id}"))
    }

    /// Whether body `id` is `top` or below it.
    fn below(&self, mut id: usize, top: usize) -> bool {
        loop {
            if id == top {
                return true;
            }
            match self.m.bodies[id].parent {
                Some(p) => id = p,
                None => return false,
            }
        }
    }

    fn convert(mut self, root: Option<RootKind>) -> Result<MjcfRobot, RobotError> {
        let m = self.m;
        if !m.option.gravity.iter().zip([0.0, 0.0, -9.81]).all(|(a, b)| (a - b).abs() < 1e-9) {
            self.warnings.push(format!(
                "option.gravity = {:?}: the world's gravity is (0, 0, -9.81) whatever the file says",
                m.option.gravity
            ));
        }
        let top = self.robot_body()?;
        let floor = self.floor();
        self.links.push(Link { name: "world".into(), inertial: None, collisions: Vec::new() });
        self.parent_joint.push(None);
        self.body_link.insert(0, (0, Vector3::zeros()));
        let bodies: Vec<usize> = (1..m.bodies.len()).filter(|&id| self.below(id, top)).collect();
        let mut inertials: Vec<(usize, Option<Inertial>)> = Vec::new();
        for &id in &bodies {
            let inertial = self.body(id, top, floor)?;
            inertials.push((self.body_link[&id].0, inertial));
        }
        // `settotalmass` scales every body's mass and inertia alike (the Cheetah's 14 kg).
        let total: f64 = inertials.iter().filter_map(|(_, i)| i.as_ref()).map(|i| i.mass).sum();
        let scale =
            if m.compiler.set_total_mass > 0.0 && total > 0.0 { m.compiler.set_total_mass / total } else { 1.0 };
        for (link, inertial) in inertials {
            self.links[link].inertial =
                inertial.map(|i| Inertial { mass: i.mass * scale, inertia: i.inertia * scale, ..i });
        }
        if self.visual > 0 {
            self.warnings.push(format!(
                "{} visual geoms (contype = conaffinity = 0) do not collide: they count only toward a mass computed \
                 from geoms",
                self.visual
            ));
        }
        let inert: Vec<String> =
            self.scan.inert.iter().map(|(what, n)| format!("{n} {what}{}", if *n == 1 { "" } else { "s" })).collect();
        if !inert.is_empty() {
            self.warnings.push(format!("not simulated (they do not change the dynamics): {}", inert.join(", ")));
        }
        self.equalities()?;
        let mut description = RobotDescription {
            name: m.name.clone().unwrap_or_else(|| self.stem()),
            links: std::mem::take(&mut self.links),
            joints: std::mem::take(&mut self.joints),
            root: 0,
            parent_joint: std::mem::take(&mut self.parent_joint),
            warnings: Vec::new(),
        };
        let data = self.companion(&mut description, top, floor, root)?;
        description.warnings = std::mem::take(&mut self.warnings);
        data.validate(self.path).map_err(|e| match e {
            // The step is the file's: name it as the file does.
            RobotError::Field { path, element, value, why } if element == "physics.dt" => {
                RobotError::Field { path, element: "option.timestep".into(), value, why }
            }
            e => e,
        })?;
        Ok(MjcfRobot { description, data, files: self.files })
    }

    fn stem(&self) -> String {
        self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    }

    /// The robot: the first top-level body whose subtree an actuator drives (else the first), not a
    /// mocap body. The others (dm_control's fetch ball, a scene's props) are left out, named.
    fn robot_body(&mut self) -> Result<usize, RobotError> {
        let m = self.m;
        let tops: Vec<usize> =
            m.bodies_iter().filter(|(_, e)| e.parent == Some(0) && !e.body.mocap).map(|(id, _)| id).collect();
        let mut driven: Vec<&str> = m.actuators.iter().filter_map(|a| a.joint.as_deref()).collect();
        for a in &m.actuators {
            if let Some(t) = a.tendon.as_deref().and_then(|t| m.tendons.iter().find(|x| x.name.as_deref() == Some(t))) {
                driven.extend(t.joints.iter().map(|j| j.joint.as_str()));
            }
        }
        let drives =
            |top: usize| driven.iter().any(|j| m.joint_by_name(j).is_some_and(|(body, _)| self.below(body, top)));
        let Some(&top) = tops.iter().find(|&&t| drives(t)).or(tops.first()) else {
            return Err(self.err("worldbody", "", "holds no body: there is no robot to simulate"));
        };
        let others: Vec<String> = m
            .bodies_iter()
            .filter(|(id, e)| e.parent == Some(0) && *id != top)
            .map(|(id, _)| self.body_name(id))
            .collect();
        if !others.is_empty() {
            self.warnings.push(format!(
                "worldbody's bodies {} are not part of the robot (body[name={}]) and are left out",
                others.join(", "),
                self.body_name(top)
            ));
        }
        let world: Vec<String> =
            m.bodies[0].body.geoms.iter().map(|g| g.name.clone().unwrap_or_else(|| "(unnamed)".into())).collect();
        if !world.is_empty() {
            self.warnings.push(format!(
                "worldbody's geoms {} are not simulated: the task gives the terrain (a floor's friction enters \
                 the robot's, as MuJoCo mixes them)",
                world.join(", ")
            ));
        }
        Ok(top)
    }

    /// The floor's contact parameters: the first plane of the world body, else MuJoCo's defaults.
    fn floor(&self) -> Surface {
        self.m.bodies[0]
            .body
            .geoms
            .iter()
            .find(|g| g.type_ == GeomType::Plane)
            .map(|g| Surface { friction: g.friction[0], condim: g.condim, priority: g.priority })
            .unwrap_or(MUJOCO_FLOOR)
    }

    /// Turns body `id` into links (one per joint, the last the body's) and joints; returns its
    /// inertial in its link's frame.
    fn body(&mut self, id: usize, top: usize, floor: Surface) -> Result<Option<Inertial>, RobotError> {
        let m = self.m;
        let entry = &m.bodies[id];
        let body = &entry.body;
        let name = self.body_name(id);
        let at = format!("body[name={name}]");
        if body.gravcomp != 0.0 {
            return Err(self.err(format!("{at}.gravcomp"), body.gravcomp, "gravity compensation is not simulated"));
        }
        if body.mocap {
            return Err(self.err(format!("{at}.mocap"), "true", "a mocap body inside the robot is not simulated"));
        }
        let parts = self.parts(id, top, &name)?;
        let last_anchor = parts.last().map_or(Vector3::zeros(), |p| p.anchor);
        let (parent_link, parent_anchor) = self.body_link[&entry.parent.unwrap_or(0)];
        let pose = iso(&body.pose);

        // The body's link: its geoms and inertial in the frame of its last joint's anchor.
        let to_link = shift(-last_anchor);
        let from_geoms = match m.compiler.inertia_from_geom {
            InertiaFromGeom::True => true,
            InertiaFromGeom::False => false,
            InertiaFromGeom::Auto => body.inertial.is_none(),
        };
        let mut sum = MassSum::default();
        let mut collisions = Vec::new();
        let mut friction: Option<f64> = None;
        // The pass's geoms of this body are mjcf-rs's, one for one, where both count the same.
        let fixes = match self.scan.geom_counts.get(&id) {
            Some(&n) if n == body.geoms.len() => true,
            Some(&n) => {
                if (0..n).any(|k| self.scan.geom_poses.contains_key(&(id, k))) {
                    self.warnings.push(format!(
                        "{at}: {n} geoms in the text, {} read: a class's pos or orientation that the geom's own \
                         replaced is not restored",
                        body.geoms.len()
                    ));
                }
                false
            }
            None => false,
        };
        for (k, g) in body.geoms.iter().enumerate() {
            let fix = self.scan.geom_poses.get(&(id, k)).filter(|_| fixes).copied();
            let gname = g.name.clone().unwrap_or_else(|| format!("{name}_geom{k}"));
            let gat = match &g.name {
                Some(n) => format!("{at}.geom[name={n}]"),
                None => format!("{at}.geom[{k}]"),
            };
            let visual = g.contype == 0 && g.conaffinity == 0;
            if visual && m.compiler.discard_visual {
                continue;
            }
            let weighs = from_geoms && g.mass.is_none_or(|x| x > 0.0) && g.density.is_none_or(|x| x > 0.0);
            if visual && !weighs {
                self.visual += 1;
                continue;
            }
            let (frame, solid, source) = self.solid(g, fix, &gat)?;
            if weighs {
                let (volume, centre, unit) =
                    solid.unit_mass().filter(|(v, ..)| *v > 0.0 && v.is_finite()).ok_or_else(|| {
                        self.err(format!("{gat}.size"), format!("{:?}", g.size), "has no volume to weigh")
                    })?;
                let density = match g.mass {
                    Some(mass) => mass / volume,
                    None => g.density.unwrap_or(m.compiler.inertia_density),
                };
                if !(density.is_finite() && density >= 0.0) {
                    return Err(self.err(format!("{gat}.density"), density, "must be a finite number >= 0"));
                }
                let r = frame.rotation.to_rotation_matrix();
                sum.add(
                    density * volume,
                    (frame * Point3::from(centre)).coords,
                    r.matrix() * (density * unit) * r.matrix().transpose(),
                );
            }
            if visual {
                self.visual += 1;
                continue;
            }
            let shape = solid
                .shape()
                .ok_or_else(|| self.err(format!("{gat}.size"), format!("{:?}", g.size), "is too thin for a hull"))?;
            collisions.push(Collision { name: gname, origin: to_link * frame, shape, mesh: source });
            let mu = Surface { friction: g.friction[0], condim: g.condim, priority: g.priority }.against(floor);
            friction = Some(friction.map_or(mu, |f: f64| f.max(mu)));
            self.colliders.push((id, g.contype, g.conaffinity));
        }
        let inertial = if from_geoms { sum.inertial() } else { self.explicit_inertial(body, &at)? };
        let inertial = inertial.map(|i| self.bounded(i)).map(|i| Inertial { com: i.com - last_anchor, ..i });
        if let Some(i) = &inertial {
            let eigen = i.inertia.symmetric_eigenvalues();
            if !(i.mass.is_finite()
                && i.com.iter().all(|x| x.is_finite())
                && eigen.iter().all(|l| l.is_finite() && *l > 0.0))
            {
                let why = "must be a finite mass > 0 with a positive definite inertia (as MuJoCo requires)";
                return Err(self.err(
                    format!("{at}.inertial"),
                    format!("mass {} inertia {:?}", i.mass, i.inertia.as_slice()),
                    why,
                ));
            }
        }

        // The chain: a link per joint, each frame on its joint's anchor with the body's axes; the
        // last is the body's. Joint k turns about its anchor p_k in the body frame, so the link of
        // joint k sits at p_k − p_{k−1} in the link of joint k − 1, the first at the body's pose
        // from its parent's last anchor.
        let link_of = |c: &mut Self, link_name: String, collisions: Vec<Collision>| -> Result<usize, RobotError> {
            if c.links.iter().any(|l| l.name == link_name) {
                return Err(c.err(
                    at.clone(),
                    link_name,
                    "a link of this name already exists (body names must be unique)",
                ));
            }
            c.links.push(Link { name: link_name, inertial: None, collisions });
            c.parent_joint.push(None);
            Ok(c.links.len() - 1)
        };
        let joint_of = |c: &mut Self,
                        parent: usize,
                        child: usize,
                        origin: Isometry3<f64>,
                        p: Option<&Part>,
                        fixed_name: String| {
            let joint = Joint {
                name: p.map_or(fixed_name, |p| p.name.clone()),
                kind: p.map_or(JointKind::Fixed, |p| p.kind),
                parent,
                child,
                origin,
                axis: p.map_or(Vector3::x_axis(), |p| p.axis),
                limits: p.and_then(|p| p.limits),
                effort: None,
                velocity: None,
                damping: p.map_or(0.0, |p| p.damping),
                friction: p.map_or(0.0, |p| p.friction),
                mimic: None,
                expanded_from: p.and_then(|p| p.expanded_from.clone()),
            };
            c.springs.push(p.map_or((0.0, 0.0), |p| (p.stiffness, p.armature)));
            c.joints.push(joint);
            c.parent_joint[child] = Some(c.joints.len() - 1);
        };
        let first = shift(-parent_anchor) * pose;
        let first_joint = self.joints.len();
        let link = if parts.is_empty() {
            let link = link_of(self, name.clone(), collisions)?;
            joint_of(self, parent_link, link, first, None, format!("{name}_fixed"));
            link
        } else {
            let (mut previous, mut anchor) = (parent_link, None::<Vector3<f64>>);
            let mut collisions = Some(collisions);
            for (k, p) in parts.iter().enumerate() {
                let last = k + 1 == parts.len();
                let link_name = if last { name.clone() } else { format!("{name}__{}", p.name) };
                let link =
                    link_of(self, link_name, if last { collisions.take().unwrap_or_default() } else { Vec::new() })?;
                let origin = match anchor {
                    None => first * shift(p.anchor),
                    Some(a) => shift(p.anchor - a),
                };
                joint_of(self, previous, link, origin, Some(p), String::new());
                previous = link;
                anchor = Some(p.anchor);
            }
            previous
        };
        if let Some(f) = friction {
            self.link_friction.insert(link, f);
        }
        if id == top {
            self.top_joints = (first_joint..self.joints.len()).collect();
        }
        self.body_link.insert(id, (link, last_anchor));
        Ok(inertial)
    }

    /// A body's `<inertial>`, in the body frame.
    fn explicit_inertial(&self, body: &mjcf_rs::body::Body, at: &str) -> Result<Option<Inertial>, RobotError> {
        let Some(i) = &body.inertial else { return Ok(None) };
        if i.mass == 0.0 {
            return Ok(None);
        }
        let frame = iso(&i.pose);
        let local = match i.inertia {
            InertiaSpec::Diagonal(d) => Matrix3::from_diagonal(&Vector3::from(d)),
            InertiaSpec::Full([xx, yy, zz, xy, xz, yz]) => Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        };
        if !(i.mass.is_finite() && i.mass > 0.0) {
            return Err(self.err(format!("{at}.inertial.mass"), i.mass, "must be a finite number >= 0"));
        }
        let r = frame.rotation.to_rotation_matrix();
        Ok(Some(Inertial {
            mass: i.mass,
            com: frame.translation.vector,
            inertia: r.matrix() * local * r.matrix().transpose(),
        }))
    }

    /// `<compiler boundmass boundinertia>`: MuJoCo's floors on every body's mass and principal
    /// moments.
    fn bounded(&self, i: Inertial) -> Inertial {
        let c = &self.m.compiler;
        if c.bound_mass <= 0.0 && c.bound_inertia <= 0.0 {
            return i;
        }
        let eigen = i.inertia.symmetric_eigen();
        let raised = eigen.eigenvalues.map(|l| l.max(c.bound_inertia));
        let v = eigen.eigenvectors;
        Inertial { mass: i.mass.max(c.bound_mass), inertia: v * Matrix3::from_diagonal(&raised) * v.transpose(), ..i }
    }

    /// A geom's frame in its body, its solid and, for a mesh, its file.
    /// A geom's frame in its body and its solid; `fix` restores the pose mjcf-rs merged wrongly.
    fn solid(
        &mut self,
        g: &Geom,
        fix: Option<GeomPose>,
        at: &str,
    ) -> Result<(Isometry3<f64>, Solid, Option<MeshSource>), RobotError> {
        let s = g.size;
        let positive = |c: &Self, v: f64, what: &str| -> Result<f64, RobotError> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(c.err(format!("{at}.{what}"), format!("{} {} {}", s[0], s[1], s[2]), "must be finite and > 0"))
            }
        };
        let (frame, along) = match &g.fromto {
            Some(ft)
                if matches!(g.type_, GeomType::Capsule | GeomType::Cylinder | GeomType::Box | GeomType::Ellipsoid) =>
            {
                let (frame, half) = fromto_frame(ft);
                (frame, Some(half))
            }
            // mjcf-rs's pose is (frames) · P; MuJoCo's is (frames) · P', so it is pose · P⁻¹ · P'.
            _ => match fix {
                Some(f) => (iso(&g.pose) * f.mjcf_rs.inverse() * f.mujoco, None),
                None => (iso(&g.pose), None),
            },
        };
        let solid = match g.type_ {
            GeomType::Sphere => Solid::Sphere(positive(self, s[0], "size")?),
            GeomType::Capsule => {
                let h = along.unwrap_or(s[1]);
                if !(h.is_finite() && h >= 0.0) {
                    return Err(self.err(format!("{at}.size"), h, "a capsule's half length must be finite and >= 0"));
                }
                Solid::Capsule(positive(self, s[0], "size")?, h)
            }
            GeomType::Cylinder => {
                Solid::Cylinder(positive(self, s[0], "size")?, positive(self, along.unwrap_or(s[1]), "size")?)
            }
            GeomType::Box | GeomType::Ellipsoid => {
                let h = Vector3::new(
                    positive(self, s[0], "size")?,
                    positive(self, s[1], "size")?,
                    positive(self, along.unwrap_or(s[2]), "size")?,
                );
                if g.type_ == GeomType::Box { Solid::Box(h) } else { Solid::Ellipsoid(h) }
            }
            GeomType::Mesh => {
                let (points, source) = self.mesh(g, at)?;
                return Ok((frame, Solid::Hull(points), source));
            }
            GeomType::Plane | GeomType::Hfield | GeomType::Sdf => {
                let kind = format!("{:?}", g.type_).to_lowercase();
                return Err(self.err(
                    format!("{at}.type"),
                    kind,
                    "a robot body's geom must be a solid (planes, height fields and SDFs are terrain)",
                ));
            }
        };
        Ok((frame, solid, None))
    }

    /// A mesh geom's hull vertices (scaled as its asset says) and its file, read only when the
    /// robot collides with it or weighs it.
    fn mesh(&mut self, g: &Geom, at: &str) -> Result<(Arc<[Point3<f64>]>, Option<MeshSource>), RobotError> {
        let name =
            g.mesh.as_deref().ok_or_else(|| self.err(format!("{at}.mesh"), "", "a mesh geom must name a <mesh>"))?;
        let asset =
            self.m.assets.mesh(name).ok_or_else(|| self.err(format!("{at}.mesh"), name, "names no <mesh> asset"))?;
        let refpose = iso(&asset.refpose);
        if refpose.translation.vector.norm() > 0.0 || refpose.rotation.angle() > 0.0 {
            return Err(self.err(
                format!("mesh[name={name}].refpos"),
                format!("{:?}", asset.refpose),
                "a mesh's reference frame is not read",
            ));
        }
        let scale = Vector3::from(asset.scale);
        if let Some(v) = &asset.inline_vertices {
            let points: Vec<Point3<f64>> =
                v.chunks_exact(3).map(|c| Point3::from(Vector3::new(c[0], c[1], c[2]).component_mul(&scale))).collect();
            let hull = mesh::hull_vertices(&points).ok_or_else(|| {
                self.err(format!("mesh[name={name}].vertex"), points.len(), "spans no volume: no hull")
            })?;
            return Ok((hull.into(), None));
        }
        let file = self
            .m
            .resolve_mesh_file(asset, &self.base)
            .ok_or_else(|| self.err(format!("mesh[name={name}].file"), "", "a mesh needs a file or vertices"))?;
        let points = mesh::read_mesh_hull(&file, scale).map_err(|why| {
            self.err(format!("mesh[name={name}].file"), file.display(), format!("is not a usable mesh: {why}"))
        })?;
        self.files.push(file.clone());
        Ok((points.into(), Some(MeshSource { file, scale })))
    }

    /// Body `id`'s joints as one-degree-of-freedom parts (a ball joint as three hinges about the
    /// body's x, y and z, as a URDF's spherical joint), the free joint as one floating part.
    fn parts(&mut self, id: usize, top: usize, body: &str) -> Result<Vec<Part>, RobotError> {
        let m = self.m;
        let joints = &m.bodies[id].body.joints;
        let mut parts = Vec::new();
        for (k, j) in joints.iter().enumerate() {
            let name = j
                .name
                .clone()
                .unwrap_or_else(|| if j.type_ == JointType::Free { "root".into() } else { format!("{body}_joint{k}") });
            let at = format!("joint[name={name}]");
            for (key, v) in [
                ("damping", j.damping),
                ("stiffness", j.stiffness),
                ("armature", j.armature),
                ("frictionloss", j.frictionloss),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(self.err(format!("{at}.{key}"), v, "must be a finite number >= 0"));
                }
            }
            if j.ref_ != 0.0 {
                return Err(self.err(
                    format!("{at}.ref"),
                    j.ref_,
                    "a joint's reference position other than 0 is not read",
                ));
            }
            if j.stiffness > 0.0 && j.springref != 0.0 {
                return Err(self.err(format!("{at}.springref"), j.springref, "a spring is held toward 0 only"));
            }
            if let Some(sd) = j.springdamper {
                return Err(self.err(
                    format!("{at}.springdamper"),
                    format!("{} {}", sd[0], sd[1]),
                    "is not read: give stiffness and damping",
                ));
            }
            let axis = Vector3::from(j.axis);
            let limited = j.limited.resolve(m.compiler.autolimits, j.range.is_some());
            let limits = match (limited, j.range) {
                (false, _) => None,
                (true, Some([lo, hi])) if lo < hi => Some([lo, hi]),
                (true, range) => {
                    return Err(self.err(
                        format!("{at}.range"),
                        shown(range),
                        "a limited joint needs a range lower < upper (in radians for a hinge)",
                    ));
                }
            };
            let part = |name: String, kind: JointKind, axis: Unit<Vector3<f64>>, expanded_from: Option<String>| Part {
                name,
                kind,
                axis,
                anchor: if kind == JointKind::Floating { Vector3::zeros() } else { Vector3::from(j.pos) },
                limits: if kind == JointKind::Revolute || kind == JointKind::Prismatic { limits } else { None },
                damping: j.damping,
                friction: j.frictionloss,
                stiffness: j.stiffness,
                armature: j.armature,
                expanded_from,
            };
            let unit = || {
                if axis.iter().all(|x| x.is_finite()) && axis.norm() > 1e-9 {
                    Ok(Unit::new_normalize(axis))
                } else {
                    Err(self.err(
                        format!("{at}.axis"),
                        format!("{} {} {}", axis.x, axis.y, axis.z),
                        "must be a non-zero direction",
                    ))
                }
            };
            match j.type_ {
                JointType::Hinge => parts.push(part(
                    name,
                    if limits.is_some() { JointKind::Revolute } else { JointKind::Continuous },
                    unit()?,
                    None,
                )),
                JointType::Slide => parts.push(part(name, JointKind::Prismatic, unit()?, None)),
                JointType::Free => {
                    if id != top || joints.len() != 1 {
                        return Err(self.err(
                            at,
                            "free",
                            "a free joint must be the only joint of the robot's top-level body",
                        ));
                    }
                    parts.push(part(name, JointKind::Floating, Vector3::x_axis(), None));
                }
                JointType::Ball => {
                    self.warnings.push(format!(
                        "{at} (ball) is three hinges {name}_x, {name}_y, {name}_z about the body's axes (a gimbal when \
                         the middle one nears ±90°); its range is not applied"
                    ));
                    for (suffix, axis) in [("x", Vector3::x_axis()), ("y", Vector3::y_axis()), ("z", Vector3::z_axis())]
                    {
                        parts.push(part(format!("{name}_{suffix}"), JointKind::Continuous, axis, Some(name.clone())));
                    }
                }
            }
        }
        let mut seen = BTreeSet::new();
        for p in &parts {
            if self.joints.iter().any(|j| j.name == p.name) || !seen.insert(p.name.clone()) {
                return Err(self.err(
                    format!("joint[name={}]", p.name),
                    &p.name,
                    "a joint of this name already exists",
                ));
            }
        }
        Ok(parts)
    }

    /// `<equality>`: a joint equality as the follower's mimic (q₂ = p₀ + p₁ q₁, the URDF loader's
    /// mechanism); tendon equalities are couplings, made in `companion`; the rest refused.
    fn equalities(&mut self) -> Result<(), RobotError> {
        for (k, e) in self.m.equality.iter().enumerate() {
            match e {
                Equality::Joint(ej) => {
                    let at = format!("equality.joint[{k}]");
                    if !ej.common.active {
                        self.warnings.push(format!("{at} is inactive and left out"));
                        continue;
                    }
                    let Some(follower) = &ej.joint2 else {
                        return Err(self.err(format!("{at}.joint2"), "", "a joint held at a constant is not read"));
                    };
                    let p = ej.polycoef;
                    if p[2..].iter().any(|c| *c != 0.0) {
                        return Err(self.err(
                            format!("{at}.polycoef"),
                            format!("{p:?}"),
                            "only a linear coupling (p0 + p1 q1) is read",
                        ));
                    }
                    let index = |c: &Self, name: &str, key: &str| {
                        c.joints
                            .iter()
                            .position(|j| j.name == name && j.kind.dofs() == 1)
                            .ok_or_else(|| c.err(format!("{at}.{key}"), name, "names no hinge or slide of the robot"))
                    };
                    let leader = index(self, &ej.joint1, "joint1")?;
                    let f = index(self, follower, "joint2")?;
                    self.joints[f].mimic = Some(Mimic { leader, multiplier: p[1], offset: p[0] });
                    self.warnings.push(format!(
                        "{at} ({follower} = {} + {} {}) is a stiff spring at 0.3 / dt, as a URDF mimic, not its solref",
                        p[0], p[1], ej.joint1
                    ));
                }
                Equality::Tendon(_) => {}
                Equality::Connect(c) => {
                    return Err(self.err(
                        format!("equality.connect[{k}]"),
                        &c.body1,
                        "a closed kinematic loop is not simulated",
                    ));
                }
                Equality::Weld(w) => {
                    return Err(self.err(
                        format!("equality.weld[{k}]"),
                        &w.body1,
                        "a weld between bodies is not simulated",
                    ));
                }
            }
        }
        Ok(())
    }

    /// `coefs` with each joint named by its index in `d`, each one of the `moving` joints, or an
    /// error naming `at` and the joint.
    fn joint_indices(
        &self,
        d: &RobotDescription,
        moving: &[usize],
        coefs: &[(String, f64)],
        at: &str,
    ) -> Result<Vec<(usize, f64)>, RobotError> {
        coefs
            .iter()
            .map(|(j, c)| {
                let index = d.joints.iter().position(|x| x.name == *j).filter(|x| moving.contains(x));
                let index =
                    index.ok_or_else(|| self.err(at, j, "names no hinge or slide of the robot outside its root"))?;
                Ok((index, *c))
            })
            .collect()
    }

    /// The joints of a fixed tendon with their coefficients, or an error naming `at`.
    fn tendon(&self, name: &str, at: &str) -> Result<Vec<(String, f64)>, RobotError> {
        let t = self
            .m
            .tendons
            .iter()
            .find(|t| t.name.as_deref() == Some(name))
            .ok_or_else(|| self.err(at, name, "names no fixed tendon (spatial tendons are not read)"))?;
        Ok(t.joints.iter().map(|j| (j.joint.clone(), j.coef)).collect())
    }

    /// The companion: step rates, root, spawn, fall rule, contact, springs, actuators, couplings,
    /// home pose.
    fn companion(
        &mut self,
        d: &mut RobotDescription,
        top: usize,
        floor: Surface,
        root: Option<RootKind>,
    ) -> Result<ModelData, RobotError> {
        let m = self.m;
        let dt = m.option.timestep;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(self.err("option.timestep", dt, "must be a finite number > 0"));
        }
        // The root: a free joint, dm_control's planar chain (slides along x and z, then a hinge
        // about y, from the world), or welded to the world.
        let top_link = self.body_link[&top].0;
        let chain = self.top_joints.clone();
        let zero = d.zero_pose();
        let world_axis = |j: usize| zero[d.joints[j].child].rotation * d.joints[j].axis.into_inner();
        let is =
            |j: usize, kind: JointKind, v: Vector3<f64>| d.joints[j].kind == kind && (world_axis(j) - v).norm() < 1e-9;
        let free = chain.len() == 1 && d.joints[chain[0]].kind == JointKind::Floating;
        let planar = chain.len() == 3
            && is(chain[2], JointKind::Continuous, Vector3::y())
            && ((is(chain[0], JointKind::Prismatic, Vector3::x()) && is(chain[1], JointKind::Prismatic, Vector3::z()))
                || (is(chain[0], JointKind::Prismatic, Vector3::z())
                    && is(chain[1], JointKind::Prismatic, Vector3::x())));
        let kind = root.unwrap_or(if free {
            RootKind::Free
        } else if planar {
            RootKind::Planar
        } else {
            RootKind::Fixed
        });
        if kind == RootKind::Free && !free {
            return Err(self.err(
                format!("body[name={}]", d.links[top_link].name),
                "free",
                "a free root needs a <freejoint> on the robot's top-level body",
            ));
        }
        // The torso is the top body where its joints are the root's; a body welded to the world,
        // or turning on joints of its own (an arm's base, a cart), leaves the world as the torso.
        let torso = if free || planar { top_link } else { 0 };
        let root_joints: Vec<usize> = if torso == 0 { Vec::new() } else { chain.clone() };
        let moving: Vec<usize> =
            (0..d.joints.len()).filter(|j| d.joints[*j].kind.dofs() == 1 && !root_joints.contains(j)).collect();
        let name_of = |j: usize| d.joints[j].name.clone();

        // Actuators, in action order.
        let mut actuators = Vec::new();
        let mut extra_damping: Vec<(usize, f64)> = Vec::new();
        // `inheritrange` and `dampratio` from the first pass, one for one with mjcf-rs's actuators.
        let scanned = &self.scan.actuators;
        if scanned.len() != m.actuators.len() && scanned.iter().any(|a| *a != ActuatorScan::default()) {
            self.warnings.push(format!(
                "{} actuators in the text, {} read: their inheritrange and dampratio are not applied",
                scanned.len(),
                m.actuators.len()
            ));
        }
        for (i, a) in m.actuators.iter().enumerate() {
            let extra = scanned.get(i).copied().filter(|_| scanned.len() == m.actuators.len()).unwrap_or_default();
            let kind_name = match a.kind {
                ActuatorKind::Motor => "motor",
                ActuatorKind::Position => "position",
                ActuatorKind::Velocity => "velocity",
                ActuatorKind::IntVelocity => "intvelocity",
                ActuatorKind::Damper => "damper",
                ActuatorKind::General => "general",
                ActuatorKind::Other => "actuator",
            };
            let name = a.name.clone().unwrap_or_else(|| format!("actuator{i}"));
            let at = format!("actuator.{kind_name}[name={name}]");
            let (coefs, on_joint) = match (&a.joint, &a.tendon) {
                (Some(j), _) => (vec![(j.clone(), 1.0)], true),
                (None, Some(t)) => (self.tendon(t, &format!("{at}.tendon"))?, false),
                _ => {
                    return Err(self.err(
                        at,
                        "",
                        "drives no joint or fixed tendon (site, body and slider-crank transmissions are not read)",
                    ));
                }
            };
            let joints = self.joint_indices(d, &moving, &coefs, &format!("{at}.joint"))?;
            let gear = a.gear[0];
            if !(gear.is_finite() && gear != 0.0) {
                return Err(self.err(format!("{at}.gear"), gear, "must be finite and non-zero"));
            }
            // Force = gain ctrl + b0 + b1 length + b2 velocity, filtered or not: MuJoCo's affine
            // actuators, of which <motor> and <position> are shorthands.
            let (gain, bias, filter) = match a.kind {
                ActuatorKind::Motor => (1.0, [0.0; 3], None),
                ActuatorKind::Position => {
                    let kp = a.kp.unwrap_or(1.0);
                    // `dampratio` (without kv): kv = ratio · 2 √(kp m), m = 1 / (cᵀ M⁻¹ c) with M
                    // the whole joint-space inertia at the zero pose, root included (MuJoCo's).
                    let kv = match (a.kv, extra.damp_ratio) {
                        (Some(kv), _) => kv,
                        (None, Some(ratio)) if ratio > 0.0 => {
                            let coefs: Vec<(usize, f64)> = joints.iter().map(|&(j, c)| (j, c * gear)).collect();
                            let armature: Vec<f64> = self.springs.iter().map(|s| s.1).collect();
                            let mass = effective_inertia(d, &coefs, &armature, Moving::All).ok_or_else(|| {
                                self.err(format!("{at}.dampratio"), ratio, "moves no inertia to damp")
                            })?;
                            ratio * 2.0 * (kp * mass).sqrt()
                        }
                        (None, Some(ratio)) if ratio < 0.0 => {
                            return Err(self.err(format!("{at}.dampratio"), ratio, "must be >= 0"));
                        }
                        _ => 0.0,
                    };
                    (kp, [0.0, -kp, -kv], None)
                }
                ActuatorKind::General => {
                    if let Some(g) = a.gain_type.as_deref().filter(|g| *g != "fixed") {
                        return Err(self.err(format!("{at}.gaintype"), g, "only a fixed gain is read"));
                    }
                    let bias = match a.bias_type.as_deref() {
                        None | Some("none") => [0.0; 3],
                        Some("affine") => [0, 1, 2].map(|k| a.biasprm.get(k).copied().unwrap_or(0.0)),
                        Some(b) => return Err(self.err(format!("{at}.biastype"), b, "only none and affine are read")),
                    };
                    let filter = match a.dyn_type.as_deref() {
                        None | Some("none") => None,
                        Some("filter") | Some("filterexact") => Some(a.dynprm.first().copied().unwrap_or(1.0)),
                        Some(t) => {
                            return Err(self.err(
                                format!("{at}.dyntype"),
                                t,
                                "only none, filter and filterexact are read",
                            ));
                        }
                    };
                    (a.gainprm.first().copied().unwrap_or(1.0), bias, filter)
                }
                _ => return Err(self.err(at, kind_name, "only motor, position and general actuators are read")),
            };
            if !(gain.is_finite() && gain > 0.0) {
                return Err(self.err(format!("{at}.gainprm"), gain, "the gain must be > 0 (an action's sign is kept)"));
            }
            let ctrl = match a.ctrl_limited.resolve(m.compiler.autolimits, a.ctrl_range.is_some()) {
                true => match a.ctrl_range {
                    Some([lo, hi]) if lo < hi => Some([lo, hi]),
                    r => {
                        return Err(self.err(
                            format!("{at}.ctrlrange"),
                            shown(r),
                            "a limited control needs lower < upper",
                        ));
                    }
                },
                false => None,
            };
            // `inheritrange`: the control range is the joint's range scaled about its middle.
            let ctrl = match extra.inherit_range {
                Some(r) if r > 0.0 && matches!(a.kind, ActuatorKind::Position | ActuatorKind::IntVelocity) => {
                    let [(j, _)] = joints[..] else {
                        return Err(self.err(format!("{at}.inheritrange"), r, "needs a joint transmission"));
                    };
                    let Some([lo, hi]) = d.joints[j].limits else {
                        return Err(self.err(
                            format!("{at}.inheritrange"),
                            r,
                            format!("joint {} has no range to inherit", name_of(j)),
                        ));
                    };
                    let (mid, half) = (0.5 * (lo + hi), 0.5 * r * (hi - lo));
                    Some([mid - half, mid + half])
                }
                Some(r) if r < 0.0 => return Err(self.err(format!("{at}.inheritrange"), r, "must be >= 0")),
                _ => ctrl,
            };
            // The joint's `actuatorfrcrange` bounds the force the actuator puts on it (MuJoCo clamps
            // the sum of its actuators' forces; the project drives a joint with one).
            let joint_force = match joints[..] {
                [(j, c)] => self.scan.actuator_force_range.get(&name_of(j)).map(|r| (name_of(j), *r, gear * c)),
                _ => None,
            };
            let force = a
                .force_limited
                .resolve(m.compiler.autolimits, a.force_range.is_some())
                .then_some(a.force_range)
                .flatten();
            if bias == [0.0; 3] && filter.is_none() {
                // A torque motor: τ = gear · gain · ctrl, the action a ∈ [−1, 1] scaled onto a
                // symmetric control range (an unlimited control: the action is the control).
                let [(joint, _)] = joints[..] else {
                    return Err(self.err(
                        format!("{at}.tendon"),
                        a.tendon.clone().unwrap_or_default(),
                        "a motor on a tendon is not read",
                    ));
                };
                if gear < 0.0 {
                    return Err(self.err(
                        format!("{at}.gear"),
                        gear,
                        "a motor's gear must be > 0 (an action's sign is kept)",
                    ));
                }
                let c = match ctrl {
                    Some([lo, hi]) => {
                        if (lo + hi).abs() > 1e-9 * (hi - lo) {
                            self.warnings.push(format!(
                                "{at}.ctrlrange = [{lo}, {hi}] is not symmetric: the motor's range is ±{}",
                                lo.abs().max(hi.abs())
                            ));
                        }
                        lo.abs().max(hi.abs())
                    }
                    None => 1.0,
                };
                let mut full = gear * gain * c;
                if let Some([flo, fhi]) = force {
                    let limit = gear * flo.abs().min(fhi.abs());
                    if limit < full {
                        self.warnings.push(format!(
                            "{at}.forcerange = [{flo}, {fhi}] caps a control of ±{c}: the motor's full torque is \
                             {limit}, reached at a full action (the action is scaled, not clipped)"
                        ));
                        full = limit;
                    }
                }
                if let Some((jname, [flo, fhi], _)) = &joint_force {
                    let limit = flo.abs().min(fhi.abs());
                    if limit < full {
                        self.warnings.push(format!(
                            "joint[name={jname}].actuatorfrcrange = [{flo}, {fhi}] caps {at}'s ±{full}: its full \
                             torque is {limit}, reached at a full action (the action is scaled, not clipped)"
                        ));
                        full = limit;
                    }
                }
                actuators.push(ActuatorData::Motor { name, joint: name_of(joint), gear: full, velocity_limit: None });
            } else if bias[1] < 0.0 {
                // A position servo: force = kp (target − length) + b2 length', target = (gain ctrl +
                // b0) / kp, the action mapped onto the targets of the control range. The
                // project's servo filters its control; without a filter, one physics step.
                let kp = -bias[1];
                let Some([lo, hi]) = ctrl else {
                    return Err(self.err(
                        format!("{at}.ctrlrange"),
                        "",
                        "a servo needs a control range to map actions onto",
                    ));
                };
                // Exactly the control where the gain is kp (a <position>).
                let target = |u: f64| if gain == kp { u + bias[0] / kp } else { (gain * u + bias[0]) / kp };
                if bias[2] > 0.0 {
                    return Err(self.err(
                        format!("{at}.biasprm"),
                        bias[2],
                        "a velocity term > 0 (negative damping) is not read",
                    ));
                }
                if bias[2] < 0.0 {
                    match joints[..] {
                        // A servo's velocity term on one joint is that joint's damping.
                        [(j, c)] if on_joint => extra_damping.push((j, -bias[2] * (gear * c).powi(2))),
                        _ => self
                            .warnings
                            .push(format!("{at}: the velocity term {} on a tendon is not simulated", bias[2])),
                    }
                }
                let mut map = BTreeMap::new();
                for &(j, c) in &joints {
                    *map.entry(name_of(j)).or_insert(0.0) += c * gear;
                }
                let tau = filter.unwrap_or(dt);
                if !(tau.is_finite() && tau > 0.0) {
                    return Err(self.err(format!("{at}.dynprm"), tau, "a filter's time constant must be > 0"));
                }
                actuators.push(ActuatorData::Servo {
                    name,
                    joints: map,
                    gain: kp,
                    filter_time_constant: tau,
                    ctrl_range: [target(lo), target(hi)],
                    // MuJoCo clamps the actuator's scalar force, which is the servo's force here,
                    // and the joint's force, which is that times the gear.
                    force_range: match (force, &joint_force) {
                        (f, None) => f,
                        (f, Some((_, [jlo, jhi], g))) => {
                            let (a, b) = (jlo / g, jhi / g);
                            let joint = [a.min(b), a.max(b)];
                            Some(f.map_or(joint, |[lo, hi]| [lo.max(joint[0]), hi.min(joint[1])]))
                        }
                    },
                });
            } else {
                let why = "is neither a torque motor (no bias, no filter) nor a position servo (biasprm[1] < 0)";
                return Err(self.err(format!("{at}.biasprm"), format!("{bias:?}"), why));
            }
        }
        // Springs and armature of the moving joints outside the root, as the file gives them.
        let mut joints = BTreeMap::new();
        for &j in &moving {
            let (stiffness, armature) = self.springs[j];
            joints.insert(name_of(j), JointData { stiffness, armature });
        }

        // Tendon equalities Σ c q = 0 as coupling springs with MuJoCo's reference dynamics, as
        // models/quadruped.toml derives them: timeconst = max(solref₀, 2 dt) (MuJoCo's refsafe),
        // ω = dmin / (dmax timeconst dampratio), stiffness m ω², damping 2 dampratio m ω, for the
        // effective inertia m = 1 / (cᵀ M⁻¹ c) of the joint-space inertia M (armature included) at
        // the zero pose, the rest of the robot held.
        let mut couplings = Vec::new();
        let mut soft = self.scan.equality.iter();
        for (k, e) in m.equality.iter().enumerate() {
            let softness = soft.next().copied().unwrap_or(Softness { solref: MUJOCO_SOLREF, solimp: MUJOCO_SOLIMP });
            let Equality::Tendon(t) = e else { continue };
            let at = format!("equality.tendon[{k}]");
            if !t.common.active {
                self.warnings.push(format!("{at} is inactive and left out"));
                continue;
            }
            if let Some(t2) = &t.tendon2 {
                return Err(self.err(format!("{at}.tendon2"), t2, "a coupling of two tendons is not read"));
            }
            if t.polycoef[0] != 0.0 {
                return Err(self.err(
                    format!("{at}.polycoef"),
                    t.polycoef[0],
                    "a tendon held at a length other than 0 is not read",
                ));
            }
            let coefs = self.tendon(&t.tendon1, &format!("{at}.tendon1"))?;
            let resolved = self.joint_indices(d, &moving, &coefs, &format!("{at}.tendon1"))?;
            let [timeconst, dampratio] = softness.solref;
            let [dmin, dmax, _] = softness.solimp;
            if !(timeconst > 0.0 && dampratio > 0.0 && dmax > 0.0 && dmin > 0.0) {
                return Err(self.err(
                    format!("{at}.solref"),
                    format!("{:?}", softness.solref),
                    "only a positive (time constant, damping ratio) solref is read",
                ));
            }
            let armature: Vec<f64> = self.springs.iter().map(|s| s.1).collect();
            let m_eff = effective_inertia(d, &resolved, &armature, Moving::Coupled)
                .ok_or_else(|| self.err(at.clone(), &t.tendon1, "moves no inertia: no coupling spring can be sized"))?;
            let omega = dmin / (dmax * timeconst.max(2.0 * dt) * dampratio);
            couplings.push(CouplingData {
                joints: coefs.into_iter().collect(),
                stiffness: m_eff * omega * omega,
                damping: 2.0 * dampratio * m_eff * omega,
            });
        }

        // The home pose: a keyframe named "home", where there is one (Menagerie's standing poses).
        let home = self.home(d, &moving);
        let q = |j: usize| {
            if root_joints.contains(&j) {
                0.0
            } else {
                home.get(&d.joints[j].name).copied().unwrap_or_else(|| d.home_position(j))
            }
        };
        // Spawned with the lowest collision point 1 mm above the floor in the pose it starts in,
        // and fallen below half that height, as a bare URDF (ModelData::derived).
        let spawn_z = spawn_height(d, torso, q);
        let never =
            FallRule { combine: FallCombine::Any, torso_z_below: None, upright_below: None, pitch_abs_above: None };
        let fall = match kind {
            RootKind::Fixed => FallRule { torso_z_below: Some(-1e3), ..never },
            _ if spawn_z > 0.02 => FallRule { torso_z_below: Some(0.5 * spawn_z), ..never },
            _ => FallRule { upright_below: Some(0.0), ..never },
        };

        // Contact: each link's friction with the floor; the most common is the robot's.
        let mut counts: BTreeMap<u64, usize> = BTreeMap::new();
        for f in self.link_friction.values() {
            *counts.entry(f.to_bits()).or_default() += 1;
        }
        let friction =
            counts.iter().max_by_key(|(_, n)| **n).map_or(MUJOCO_FLOOR.against(floor), |(f, _)| f64::from_bits(*f));
        let friction_overrides = self
            .link_friction
            .iter()
            .filter(|(_, f)| **f != friction)
            .map(|(&l, &f)| (d.links[l].name.clone(), f))
            .collect();
        let self_collision = self.self_collision();

        let file = self.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let suite = DM_CONTROL_SUITE
            .iter()
            .find(|(model, step, _)| m.name.as_deref() == Some(model) && (dt - step).abs() < 1e-12);
        let physics = match suite {
            Some((model, _, builtin)) => {
                let p = super::RobotModel::load(builtin)?.data.physics;
                PhysicsData {
                    dt,
                    control_interval: p.control_interval,
                    solver_iterations: p.solver_iterations,
                    note: format!(
                        "dt = {file}'s <option timestep>; control_interval and solver_iterations of models/{builtin}.toml: \
                         this is dm_control's {model:?}, whose control step is in its Python task, not in the XML"
                    ),
                }
            }
            None => {
                let steps = (CONTROL_INTERVAL / dt).round().max(1.0);
                PhysicsData {
                    dt,
                    control_interval: steps * dt,
                    solver_iterations: SOLVER_ITERATIONS,
                    note: format!(
                        "dt = {file}'s <option timestep> (MuJoCo's {MUJOCO_TIMESTEP} s where it gives none); control_interval = {steps} physics steps, the 50 Hz of a \
                         bare URDF (a MuJoCo file does not say how often its controller acts); {SOLVER_ITERATIONS} solver \
                         iterations, as a bare URDF"
                    ),
                }
            }
        };
        for (j, b) in extra_damping {
            d.joints[j].damping += b;
        }
        Ok(ModelData {
            urdf: file,
            torso: d.links[torso].name.clone(),
            physics,
            root: RootData { kind, spawn_z: Some(spawn_z) },
            contact: ContactData { friction, friction_overrides, self_collision, mesh_collision: MeshCollision::Hull },
            fall,
            joints,
            actuators,
            couplings,
            home,
            actuation: None,
        })
    }

    /// Whether the robot collides with itself: some two collision geoms of bodies that are not
    /// parent and child (MuJoCo's filter) have compatible contype and conaffinity. `<exclude>`d
    /// pairs cannot be said in the companion, so a file with any collides with nothing of itself.
    fn self_collision(&mut self) -> bool {
        let m = self.m;
        let adjacent = |a: usize, b: usize| m.bodies[a].parent == Some(b) || m.bodies[b].parent == Some(a);
        let c = &self.colliders;
        let pairs = (0..c.len()).any(|i| {
            (i + 1..c.len()).any(|k| {
                let ((a, ta, aa), (b, tb, ab)) = (c[i], c[k]);
                a != b && !adjacent(a, b) && ((ta & ab) != 0 || (tb & aa) != 0)
            })
        });
        if !pairs {
            return false;
        }
        if !m.contact.excludes.is_empty() {
            let names: Vec<String> = m.contact.excludes.iter().map(|e| format!("{}–{}", e.body1, e.body2)).collect();
            self.warnings.push(format!(
                "contact.exclude ({}) cannot be said in the companion (self-collision is all or nothing, parent and \
                 child never): the robot does not collide with itself",
                names.join(", ")
            ));
            return false;
        }
        if !m.contact.pairs.is_empty() {
            self.warnings.push(format!(
                "{} contact.pair elements are not simulated (contacts come from contype and conaffinity)",
                m.contact.pairs.len()
            ));
        }
        true
    }

    /// The keyframe named "home" as positions of the moving joints outside the root (by name),
    /// clamped into their ranges; empty without one. Its root pose is not used: a robot spawns on
    /// the floor.
    fn home(&mut self, d: &RobotDescription, moving: &[usize]) -> BTreeMap<String, f64> {
        let m = self.m;
        let mut home = BTreeMap::new();
        let Some(key) = m.keyframes.iter().find(|k| k.name.as_deref() == Some("home")) else { return home };
        // qpos addresses over the whole model, bodies left out included: MuJoCo's layout.
        let mut address = HashMap::new();
        let mut n = 0;
        for e in &m.bodies {
            for j in &e.body.joints {
                if let Some(name) = &j.name {
                    address.insert(name.clone(), (n, j.type_));
                }
                n += match j.type_ {
                    JointType::Free => 7,
                    JointType::Ball => 4,
                    _ => 1,
                };
            }
        }
        if key.qpos.len() != n {
            self.warnings.push(format!(
                "keyframe.key[name=home].qpos has {} numbers for {n} coordinates: not used",
                key.qpos.len()
            ));
            return home;
        }
        for &j in moving {
            let joint = &d.joints[j];
            let Some(&(at, kind)) = address.get(&joint.name) else { continue };
            if matches!(kind, JointType::Ball | JointType::Free) {
                continue;
            }
            let q = key.qpos[at];
            let q = joint.limits.map_or(q, |[lo, hi]| q.clamp(lo, hi));
            home.insert(joint.name.clone(), q);
        }
        home
    }
}

/// Which degrees of freedom move in [`effective_inertia`]'s joint-space inertia.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Moving {
    /// Only the joints in `coefs`, every other joint held (a coupling spring's inertia).
    Coupled,
    /// Every joint, a floating root's six degrees of freedom included: the inertia MuJoCo sizes a
    /// `dampratio` by.
    All,
}

/// 1 / (cᵀ M⁻¹ c) for the joints and coefficients `coefs`: M is the joint-space inertia at the zero
/// pose of the degrees of freedom `moving` names, with `armature` (per description joint) on its
/// diagonal for every joint but a floating one. `None` where M is singular or c moves nothing.
fn effective_inertia(d: &RobotDescription, coefs: &[(usize, f64)], armature: &[f64], moving: Moving) -> Option<f64> {
    let zero = d.zero_pose();
    // Whether joint j moves link l: its child is l or above l.
    let moves = |j: usize, mut l: usize| loop {
        if l == d.joints[j].child {
            return true;
        }
        match d.parent_joint[l] {
            Some(pj) => l = d.joints[pj].parent,
            None => return false,
        }
    };
    // The degrees of freedom: (joint, k) with k the axis of a floating joint's translation (0–2)
    // or rotation (3–5), 0 for a one-degree-of-freedom joint.
    let dofs: Vec<(usize, usize)> = match moving {
        Moving::Coupled => coefs.iter().map(|&(j, _)| (j, 0)).collect(),
        Moving::All => d
            .joints
            .iter()
            .enumerate()
            .flat_map(|(j, joint)| match joint.kind {
                JointKind::Floating => (0..6).map(|k| (j, k)).collect(),
                k if k.dofs() == 1 => vec![(j, 0)],
                _ => vec![],
            })
            .collect(),
    };
    let n = dofs.len();
    let mut mass = DMatrix::<f64>::zeros(n, n);
    for (l, link) in d.links.iter().enumerate() {
        let Some(i) = &link.inertial else { continue };
        let com = zero[l] * Point3::from(i.com);
        let r = zero[l].rotation.to_rotation_matrix();
        let inertia = r.matrix() * i.inertia * r.matrix().transpose();
        // Each degree of freedom's velocity Jacobian column at this link's COM: (angular, linear).
        let columns: Vec<Option<(Vector3<f64>, Vector3<f64>)>> = dofs
            .iter()
            .map(|&(j, k)| {
                let joint = &d.joints[j];
                let frame = zero[joint.child];
                moves(j, l).then(|| match joint.kind {
                    JointKind::Floating if k < 3 => (Vector3::zeros(), Vector3::ith(k, 1.0)),
                    JointKind::Floating => {
                        let w = Vector3::ith(k - 3, 1.0);
                        (w, w.cross(&(com.coords - frame.translation.vector)))
                    }
                    JointKind::Prismatic => (Vector3::zeros(), frame.rotation * joint.axis.into_inner()),
                    _ => {
                        let axis = frame.rotation * joint.axis.into_inner();
                        (axis, axis.cross(&(com.coords - frame.translation.vector)))
                    }
                })
            })
            .collect();
        for a in 0..n {
            for b in 0..n {
                if let (Some((wa, va)), Some((wb, vb))) = (columns[a], columns[b]) {
                    mass[(a, b)] += i.mass * va.dot(&vb) + wa.dot(&(inertia * wb));
                }
            }
        }
    }
    let mut c = DVector::<f64>::zeros(n);
    for (a, &(j, _)) in dofs.iter().enumerate() {
        if d.joints[j].kind != JointKind::Floating {
            mass[(a, a)] += armature.get(j).copied().unwrap_or(0.0);
            c[a] = match moving {
                Moving::Coupled => coefs[a].1,
                Moving::All => coefs.iter().filter(|(cj, _)| *cj == j).map(|(_, v)| v).sum(),
            };
        }
    }
    let solved = mass.cholesky()?.solve(&c);
    let q = c.dot(&solved);
    (q > 0.0 && q.is_finite()).then(|| 1.0 / q)
}
