//! URDF → `RobotDescription`: parse with urdf-rs, then check everything urdf-rs does not (tree
//! shape, finite numbers, positive masses and definite inertias, unit axes, shapes, limits).
//!
//! The loader never panics on input: a strict first pass (`xml_scan`) bounds the nesting depth
//! before urdf-rs's recursive parser sees the text and reads every number strictly; urdf-rs runs behind
//! `catch_unwind` as a last guard; and every check returns a `RobotError` naming the file, the
//! element and the value.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::RobotError;
use super::description::{Collision, Inertial, Joint, JointKind, Link, MeshSource, Mimic, RobotDescription, Shape};
use super::mesh::{self, PackagePath};

/// Reads and validates a URDF file; `package://` meshes are looked for through `ROS_PACKAGE_PATH`.
pub fn load_urdf(path: &Path) -> Result<RobotDescription, RobotError> {
    load_urdf_with(path, &PackagePath::from_env())
}

/// [`load_urdf`] with `package://` meshes looked for through `packages`.
pub fn load_urdf_with(path: &Path, packages: &PackagePath) -> Result<RobotDescription, RobotError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| RobotError::Io { path: path.to_path_buf(), message: e.to_string() })?;
    parse_urdf_with(&text, path, packages)
}

/// Parses and validates URDF text; `path` names the source in errors (and relative mesh files are
/// looked for beside it); `package://` meshes through `ROS_PACKAGE_PATH`.
pub fn parse_urdf(text: &str, path: &Path) -> Result<RobotDescription, RobotError> {
    parse_urdf_with(text, path, &PackagePath::from_env())
}

/// [`parse_urdf`] with `package://` meshes looked for through `packages`.
pub fn parse_urdf_with(text: &str, path: &Path, packages: &PackagePath) -> Result<RobotDescription, RobotError> {
    let err = |element: String, value: String, why: &str| RobotError::Field {
        path: path.to_path_buf(),
        element,
        value,
        why: why.to_string(),
    };

    // What urdf-rs would overflow on, read leniently or report as a generic XML error, first.
    let unread = super::xml_scan::scan(text).map_err(|e| err(e.element, e.value, &e.why))?;
    // Visuals and the robot's materials go before urdf-rs reads the text: the simulation never uses
    // them, and exporters put things there urdf-rs refuses (a `<texture/>` without a file).
    let mut owned = String::with_capacity(text.len());
    let mut kept = 0;
    for r in unread {
        owned.push_str(&text[kept..r.start]);
        kept = r.end;
    }
    owned.push_str(&text[kept..]);

    let parsed = std::panic::catch_unwind(move || urdf_rs::read_from_string(&owned))
        .map_err(|_| RobotError::Xml { path: path.to_path_buf(), message: "the XML parser panicked".into() })?
        .map_err(|e| RobotError::Xml { path: path.to_path_buf(), message: e.to_string() })?;

    let mut links = Vec::with_capacity(parsed.links.len());
    let mut warnings = Vec::new();
    let mut link_index: HashMap<String, usize> = HashMap::new();
    for l in &parsed.links {
        if link_index.insert(l.name.clone(), links.len()).is_some() {
            return Err(err(format!("link[name={}]", l.name), l.name.clone(), "duplicate link name"));
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let meshes = MeshFiles { packages, base };
        let (link, floored) =
            convert_link(l, &meshes).map_err(|(e, v, w)| err(format!("link[name={}].{e}", l.name), v, w))?;
        if floored {
            let t = &l.inertial.inertia;
            warnings.push(format!(
                "link[name={}].inertial.inertia (ixx={} ixy={} ixz={} iyy={} iyz={} izz={}) is singular: its \
                 principal moments were raised to at least those of a {MIN_INERTIA_RADIUS} m solid sphere of its mass",
                l.name, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz
            ));
        }
        let t = &l.inertial.inertia;
        let inertia_given = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz].iter().any(|&x| x != 0.0);
        if l.inertial.mass.value == 0.0 && inertia_given {
            warnings.push(format!(
                "link[name={}].inertial.mass is 0: the link is taken as massless, its inertia ignored (as a \
                 link without <inertial>)",
                l.name
            ));
        }
        links.push(link);
    }
    if links.is_empty() {
        return Err(err("robot".into(), parsed.name.clone(), "has no links"));
    }

    let mut joints = Vec::with_capacity(parsed.joints.len());
    let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
    // The joint each URDF joint became (the last of an expansion's parts).
    let mut parsed_joint: Vec<usize> = Vec::with_capacity(parsed.joints.len());
    let mut joint_names = HashMap::new();
    for j in &parsed.joints {
        let at = |e: &str| format!("joint[name={}].{e}", j.name);
        if joint_names.insert(j.name.clone(), ()).is_some() {
            return Err(err(format!("joint[name={}]", j.name), j.name.clone(), "duplicate joint name"));
        }
        let parent = *link_index
            .get(&j.parent.link)
            .ok_or_else(|| err(at("parent"), j.parent.link.clone(), "names a link that does not exist"))?;
        let child = *link_index
            .get(&j.child.link)
            .ok_or_else(|| err(at("child"), j.child.link.clone(), "names a link that does not exist"))?;
        if parent == child {
            return Err(err(at("child"), j.child.link.clone(), "a joint cannot join a link to itself"));
        }
        if let Some(prev) = parent_joint[child] {
            let prev_name: &Joint = &joints[prev];
            return Err(err(
                at("child"),
                j.child.link.clone(),
                &format!("link has two parents (also the child of joint {})", prev_name.name),
            ));
        }
        if matches!(j.joint_type, urdf_rs::JointType::Spherical | urdf_rs::JointType::Planar) {
            // One hinge or slider per degree of freedom, joined by massless links (see
            // `one_dof_parts`); the last one moves the URDF's child.
            if j.mimic.is_some() {
                return Err(err(at("mimic"), j.name.clone(), "a mimic joint must have one degree of freedom"));
            }
            let parts = one_dof_parts(j).map_err(|(e, v, w)| err(at(&e), v, w))?;
            unenforced_limits(j, &mut warnings);
            for part in &parts {
                if joint_names.insert(part.name.clone(), ()).is_some() {
                    return Err(err(at("type"), part.name.clone(), "the joint this joint's expansion needs exists already"));
                }
            }
            let mut from = parent;
            for (i, part) in parts.iter().enumerate() {
                let to = if i + 1 == parts.len() {
                    child
                } else {
                    let name = format!("{}_link", part.name);
                    if link_index.insert(name.clone(), links.len()).is_some() {
                        return Err(err(at("type"), name, "the link this joint's expansion needs exists already"));
                    }
                    links.push(Link { name, inertial: None, collisions: Vec::new() });
                    parent_joint.push(None);
                    links.len() - 1
                };
                let mut joint = convert_joint(part, from, to).map_err(|(e, v, w)| err(at(&e), v, w))?;
                // The URDF's limits are of the whole joint, not of one axis.
                joint.limits = None;
                joint.expanded_from = Some(j.name.clone());
                parent_joint[to] = Some(joints.len());
                joints.push(joint);
                from = to;
            }
            parsed_joint.push(joints.len() - 1);
            continue;
        }
        let joint = convert_joint(j, parent, child).map_err(|(e, v, w)| err(at(&e), v, w))?;
        unenforced_limits(j, &mut warnings);
        parent_joint[child] = Some(joints.len());
        parsed_joint.push(joints.len());
        joints.push(joint);
    }

    // Mimics name their leader by name: resolved once every joint is known.
    for (&k, j) in parsed_joint.iter().zip(&parsed.joints) {
        let Some(m) = &j.mimic else { continue };
        let at = |e: &str| format!("joint[name={}].mimic.{e}", j.name);
        // A fixed joint has nothing to couple: other tools ignore its mimic, and so does this one.
        if j.joint_type == urdf_rs::JointType::Fixed {
            warnings.push(format!(
                "joint[name={}].mimic (joint={}): a fixed joint cannot follow another, so its <mimic> is ignored",
                j.name, m.joint
            ));
            continue;
        }
        let leader = joints
            .iter()
            .position(|l| l.name == m.joint)
            .ok_or_else(|| err(at("joint"), m.joint.clone(), "names a joint that does not exist"))?;
        let (multiplier, offset) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        for (name, v) in [("multiplier", multiplier), ("offset", offset)] {
            if !(v.is_finite() && v.abs() <= 1e3) {
                return Err(err(at(name), v.to_string(), "must be a finite number within ±1000"));
            }
        }
        let one_dof = |joint: &Joint| joint.kind.dofs() == 1;
        let leader_mimics = parsed.joints.iter().find(|l| l.name == m.joint).is_some_and(|l| l.mimic.is_some());
        if leader == k || !one_dof(&joints[k]) || !one_dof(&joints[leader]) || leader_mimics {
            return Err(err(
                at("joint"),
                m.joint.clone(),
                "a mimic joint and its leader must be two one-degree-of-freedom joints, the leader no mimic itself",
            ));
        }
        joints[k].mimic = Some(Mimic { leader, multiplier, offset });
    }

    // Exactly one root, and every link reachable from it (which also rules out cycles: with one
    // parent per link, a cycle is a set of links no root reaches).
    let roots: Vec<usize> = (0..links.len()).filter(|&i| parent_joint[i].is_none()).collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => return Err(err("robot".into(), parsed.name.clone(), "has no root link (the joints form a cycle)")),
        many => {
            let names: Vec<&str> = many.iter().map(|&i| links[i].name.as_str()).collect();
            return Err(err(
                "robot".into(),
                names.join(", "),
                "has several root links (a link without a parent joint)",
            ));
        }
    };
    // Breadth-first order from the root: every link reached (else a cycle), each visited once, so
    // the checks are linear in the link count. A joint that moves only massless links has nothing
    // to integrate (the simulation drifts or blows up): subtree masses are summed leaves-first.
    let mut children = vec![Vec::new(); links.len()];
    for j in &joints {
        children[j.parent].push(j.child);
    }
    let mut order = vec![root];
    let mut next = 0;
    while next < order.len() {
        let link = order[next];
        order.extend_from_slice(&children[link]);
        next += 1;
    }
    // Links the root does not reach hang in a cycle (each has one parent, and only the root has none).
    if order.len() < links.len() {
        let mut reached = vec![false; links.len()];
        order.iter().for_each(|&l| reached[l] = true);
        let stray = (0..links.len()).find(|&l| !reached[l]).expect("some link is not reached");
        return Err(err(
            format!("link[name={}]", links[stray].name),
            links[stray].name.clone(),
            "is part of a joint cycle",
        ));
    }
    let mut subtree_mass: Vec<f64> = links.iter().map(|l| l.inertial.as_ref().map_or(0.0, |i| i.mass)).collect();
    for &link in order.iter().rev() {
        if let Some(j) = parent_joint[link] {
            subtree_mass[joints[j].parent] += subtree_mass[link];
        }
    }
    if subtree_mass[root] == 0.0 {
        return Err(err("robot".into(), parsed.name.clone(), "has no mass (no link has an <inertial>)"));
    }
    if let Some(j) = joints.iter().find(|j| j.kind != JointKind::Fixed && subtree_mass[j.child] == 0.0) {
        return Err(err(
            format!("joint[name={}].child", j.name),
            links[j.child].name.clone(),
            "the joint moves only massless links (give one of them an <inertial>)",
        ));
    }

    Ok(RobotDescription { name: parsed.name, links, joints, root, parent_joint, warnings })
}

type Problem = (String, String, &'static str);

/// Warns of `<limit effort>` or `<limit velocity>` below 0 (Gazebo's −1, "not enforced"), which are
/// read as no limit given.
fn unenforced_limits(j: &urdf_rs::Joint, warnings: &mut Vec<String>) {
    for (name, v) in [("effort", j.limit.effort), ("velocity", j.limit.velocity)] {
        if v < 0.0 {
            warnings.push(format!(
                "joint[name={}].limit.{name} = {v}: a negative {name} is Gazebo's \"not enforced\" (-1 for \
                 unlimited), read as no {name} given",
                j.name
            ));
        }
    }
}

/// The radius (m) of the solid sphere whose principal moments a massive link's singular inertia is
/// raised to.
const MIN_INERTIA_RADIUS: f64 = 0.01;

/// `local` as the solver can take it: a positive definite tensor as it is; a positive semi-definite
/// one, or one whose smallest principal moment is below a millionth of the floor's (zero, a thin
/// rod's, the all-equal placeholder some exporters write, rounding noise of 10⁻²⁰) with its principal
/// moments raised to those of a solid sphere of `mass` and radius [`MIN_INERTIA_RADIUS`], and `true`;
/// an indefinite one is `None` (a mistake, not a placeholder).
fn usable_inertia(local: &Matrix3<f64>, mass: f64) -> Option<(Matrix3<f64>, bool)> {
    let eigen = local.symmetric_eigen();
    let floor = 0.4 * mass * MIN_INERTIA_RADIUS * MIN_INERTIA_RADIUS;
    // Positive definite by a margin a solver can use: a tensor of 10⁻²⁰ kg·m² (iCub's right ankle) is
    // positive definite in exact arithmetic and zero to the solver, which turned every velocity NaN.
    if is_positive_definite(local) && eigen.eigenvalues.min() > 1e-6 * floor {
        return Some((*local, false));
    }
    // Negative beyond rounding of the tensor's own scale, or of the floor's (an exporter's 1e-38):
    let scale = eigen.eigenvalues.abs().max().max(floor);
    if eigen.eigenvalues.iter().any(|&l| l < -1e-9 * scale) {
        return None;
    }
    let raised = eigen.eigenvalues.map(|l| l.max(floor));
    let v = eigen.eigenvectors;
    Some((v * Matrix3::from_diagonal(&raised) * v.transpose(), true))
}

fn finite3(v: &[f64; 3], element: &str) -> Result<Vector3<f64>, Problem> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::new(v[0], v[1], v[2]))
    } else {
        Err((element.to_string(), format!("{} {} {}", v[0], v[1], v[2]), "must be finite numbers"))
    }
}

/// A joint's `<axis xyz>` as a unit vector; shorter than 1e-9, it is refused as zero. Components
/// near f64::MAX overflow the plain length (1e308 1e308 0 would normalise to a zero axis), so such an
/// axis is scaled by its largest |component| first; any other is normalised as it is, bit for bit.
fn axis_direction(xyz: &[f64; 3]) -> Result<Unit<Vector3<f64>>, Problem> {
    let v = finite3(xyz, "axis.xyz")?;
    let v = if v.norm().is_finite() { v } else { v / v.amax() };
    if v.norm() < 1e-9 {
        return Err(("axis.xyz".into(), format!("{} {} {}", xyz[0], xyz[1], xyz[2]), "must be non-zero"));
    }
    Ok(Unit::new_normalize(v))
}

fn pose(p: &urdf_rs::Pose, element: &str) -> Result<Isometry3<f64>, Problem> {
    let xyz = finite3(&p.xyz, &format!("{element}.xyz"))?;
    let rpy = finite3(&p.rpy, &format!("{element}.rpy"))?;
    // URDF rpy is fixed-axis roll, pitch, yaw: R = Rz(y) Ry(p) Rx(r), which is nalgebra's from_euler_angles.
    let rotation = UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z);
    Ok(Isometry3::from_parts(Translation3::from(xyz), rotation))
}

fn positive(v: f64, element: &str) -> Result<f64, Problem> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err((element.to_string(), v.to_string(), "must be a finite number > 0"))
    }
}

/// Where a link's mesh files are found: through the package path, or beside the URDF.
struct MeshFiles<'a> {
    packages: &'a PackagePath,
    base: &'a Path,
}

/// The link, and whether its inertia had to be raised to the floor.
fn convert_link(l: &urdf_rs::Link, meshes: &MeshFiles<'_>) -> Result<(Link, bool), Problem> {
    let mut floored = false;
    let i = &l.inertial;
    let t = &i.inertia;
    let tensor = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    // urdf-rs fills a missing <inertial> with zeros: that is a massless link. A zero mass with a
    // non-zero inertia is a frame some exporters write for a foot or a sensor: massless too (the
    // caller warns), and refused later if a joint moves nothing but massless links.
    let inertial = if i.mass.value == 0.0 {
        None
    } else {
        let mass = i.mass.value;
        if !mass.is_finite() || mass <= 0.0 {
            return Err(("inertial.mass".into(), mass.to_string(), "must be a finite number > 0"));
        }
        if tensor.iter().any(|x| !x.is_finite()) {
            return Err(("inertial.inertia".into(), format!("{tensor:?}"), "must be finite numbers"));
        }
        let origin = pose(&i.origin, "inertial.origin")?;
        let given = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
        // A singular tensor (zero, a rod's, an exporter's placeholder) is a body the solver cannot
        // turn about some axis: it is raised to a floor, and a warning says so.
        let Some((local, was_floored)) = usable_inertia(&given, mass) else {
            return Err((
                "inertial.inertia".into(),
                format!("ixx={} ixy={} ixz={} iyy={} iyz={} izz={}", t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz),
                "is not positive semi-definite (a principal moment is negative)",
            ));
        };
        floored = was_floored;
        let r = origin.rotation.to_rotation_matrix();
        Some(Inertial { mass, com: origin.translation.vector, inertia: r.matrix() * local * r.matrix().transpose() })
    };
    let mut collisions = Vec::with_capacity(l.collision.len());
    for (k, c) in l.collision.iter().enumerate() {
        let name = c.name.clone().unwrap_or_else(|| format!("{}_{k}", l.name));
        let at = format!("collision[{k}]");
        let origin = pose(&c.origin, &format!("{at}.origin"))?;
        let mut mesh_source = None;
        let shape = match &c.geometry {
            urdf_rs::Geometry::Box { size } => {
                let s = finite3(size, &format!("{at}.box.size"))?;
                for v in s.iter() {
                    positive(*v, &format!("{at}.box.size"))?;
                }
                Shape::Box { half_extents: s / 2.0 }
            }
            urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                radius: positive(*radius, &format!("{at}.cylinder.radius"))?,
                half_length: positive(*length, &format!("{at}.cylinder.length"))? / 2.0,
            },
            urdf_rs::Geometry::Capsule { radius, length } => {
                let radius = positive(*radius, &format!("{at}.capsule.radius"))?;
                if !length.is_finite() || *length < 0.0 {
                    return Err((format!("{at}.capsule.length"), length.to_string(), "must be a finite number >= 0"));
                }
                Shape::Capsule { radius, half_length: length / 2.0 }
            }
            urdf_rs::Geometry::Sphere { radius } => {
                Shape::Sphere { radius: positive(*radius, &format!("{at}.sphere.radius"))? }
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = match scale {
                    Some(s) => finite3(s, &format!("{at}.mesh.scale"))?,
                    None => Vector3::repeat(1.0),
                };
                if scale.iter().any(|v| *v == 0.0) {
                    let shown = format!("{} {} {}", scale.x, scale.y, scale.z);
                    return Err((format!("{at}.mesh.scale"), shown, "must be non-zero"));
                }
                let file = meshes.packages.resolve(filename, meshes.base).map_err(|why| {
                    (format!("{at}.mesh.filename"), format!("{filename} ({why})"), "names no mesh file found")
                })?;
                let points = mesh::read_mesh_hull(&file, scale).map_err(|why| {
                    (format!("{at}.mesh.filename"), format!("{} ({why})", file.display()), "is not a usable mesh")
                })?;
                mesh_source = Some(MeshSource { file, scale });
                Shape::ConvexHull { points: points.into() }
            }
        };
        collisions.push(Collision { name, origin, shape, mesh: mesh_source });
    }
    Ok((Link { name: l.name.clone(), inertial, collisions }, floored))
}

fn convert_joint(j: &urdf_rs::Joint, parent: usize, child: usize) -> Result<Joint, Problem> {
    use urdf_rs::JointType as T;
    let kind = match j.joint_type {
        T::Fixed => JointKind::Fixed,
        T::Revolute => JointKind::Revolute,
        T::Continuous => JointKind::Continuous,
        T::Prismatic => JointKind::Prismatic,
        T::Floating => JointKind::Floating,
        // Expanded into one-degree-of-freedom parts before they get here (`one_dof_parts`).
        T::Planar | T::Spherical => return Err(("type".into(), format!("{:?}", j.joint_type), "is expanded, not converted")),
    };
    let origin = pose(&j.origin, "origin")?;
    let needs_axis = matches!(kind, JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic);
    let axis = if needs_axis { axis_direction(&j.axis.xyz)? } else { Vector3::x_axis() };
    let lim = &j.limit;
    let bounds = [
        ("limit.lower", lim.lower),
        ("limit.upper", lim.upper),
        ("limit.effort", lim.effort),
        ("limit.velocity", lim.velocity),
    ];
    for (name, v) in bounds {
        if !v.is_finite() {
            return Err((name.into(), v.to_string(), "must be a finite number"));
        }
    }
    let limits = match kind {
        JointKind::Revolute | JointKind::Prismatic => {
            if lim.lower > lim.upper {
                return Err((
                    "limit".into(),
                    format!("lower={} upper={}", lim.lower, lim.upper),
                    "lower must not exceed upper",
                ));
            }
            Some([lim.lower, lim.upper])
        }
        _ => None,
    };
    // A negative effort or velocity is Gazebo's "not enforced" (SDF writes -1 for unlimited): no
    // limit known, as 0 (the caller warns).
    let (damping, friction) = match &j.dynamics {
        Some(d) => (d.damping, d.friction),
        None => (0.0, 0.0),
    };
    for (name, v) in [("dynamics.damping", damping), ("dynamics.friction", friction)] {
        if !v.is_finite() || v < 0.0 {
            return Err((name.into(), v.to_string(), "must be a finite number >= 0"));
        }
    }
    Ok(Joint {
        name: j.name.clone(),
        kind,
        parent,
        child,
        origin,
        axis,
        limits,
        effort: (lim.effort > 0.0).then_some(lim.effort),
        velocity: (lim.velocity > 0.0).then_some(lim.velocity),
        damping,
        friction,
        mimic: None,
        expanded_from: None,
    })
}

/// A spherical or planar URDF joint as one-degree-of-freedom joints in a chain (docs/robots.md "A bare
/// URDF"): spherical, three hinges about the joint frame's x, y and z (`<name>_x`, `_y`, `_z`; the
/// gimbal of the middle one at ±90° is the price, as in dm_control's humanoid); planar, two sliders
/// spanning the plane normal to the axis and a hinge about it (`<name>_x`, `_y`, `_rot`). The first
/// part sits at the joint's origin, the others at the part before; all keep its dynamics and effort.
fn one_dof_parts(j: &urdf_rs::Joint) -> Result<Vec<urdf_rs::Joint>, Problem> {
    use urdf_rs::JointType as T;
    let axes: Vec<(&str, T, Vector3<f64>)> = if j.joint_type == T::Spherical {
        vec![("x", T::Continuous, Vector3::x()), ("y", T::Continuous, Vector3::y()), ("z", T::Continuous, Vector3::z())]
    } else {
        let n = axis_direction(&j.axis.xyz)?.into_inner();
        let e = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let u = (e - n * e.dot(&n)).normalize();
        // (u, u × n): for a plane normal to y, the x and z slides of dm_control's planar root.
        vec![("x", T::Prismatic, u), ("y", T::Prismatic, u.cross(&n)), ("rot", T::Continuous, n)]
    };
    Ok(axes
        .into_iter()
        .enumerate()
        .map(|(i, (suffix, joint_type, axis))| {
            let mut part = j.clone();
            part.name = format!("{}_{suffix}", j.name);
            part.joint_type = joint_type;
            part.axis.xyz = urdf_rs::Vec3([axis.x, axis.y, axis.z]);
            part.mimic = None;
            if i > 0 {
                part.origin = urdf_rs::Pose::default();
            }
            part
        })
        .collect())
}

/// A symmetric 3×3 matrix is positive definite iff its leading principal minors are positive.
fn is_positive_definite(m: &Matrix3<f64>) -> bool {
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    let a = m / scale;
    let m1 = a[(0, 0)];
    let m2 = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    let m3 = a.determinant();
    m1 > 0.0 && m2 > 0.0 && m3 > 1e-12
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_types_are_read_in_any_attribute_order() {
        let t = r#"<robot name="r"><joint type='hinge'  name="a"><x/></joint><joint_state type="x"/></robot>"#;
        let e = parse_urdf(t, Path::new("r.urdf")).unwrap_err().to_string();
        assert!(e.contains("joint[name=a].type") && e.contains("hinge"), "{e}");
    }

    #[test]
    fn positive_definite_check() {
        assert!(is_positive_definite(&Matrix3::identity()));
        assert!(!is_positive_definite(&Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))));
        assert!(!is_positive_definite(&Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0)));
    }

    #[test]
    fn inertia_the_solver_cannot_use_is_raised_to_the_floor() {
        let floor = 0.4 * 0.746 * MIN_INERTIA_RADIUS * MIN_INERTIA_RADIUS;
        // iCub's right ankle: positive definite, moments of 10⁻²⁰ kg·m².
        let noise = Matrix3::new(2.71e-20, -1.69e-21, 1.36e-20, -1.69e-21, 5.42e-20, 3.39e-21, 1.36e-20, 3.39e-21, 1.36e-20);
        assert!(is_positive_definite(&noise));
        let (raised, floored) = usable_inertia(&noise, 0.746).unwrap();
        assert!(floored && raised.symmetric_eigen().eigenvalues.min() >= floor * (1.0 - 1e-12), "{raised}");
        // Its left ankle, a real tensor, stands as given.
        let real = Matrix3::new(6.33e-4, -7.08e-6, 4.14e-5, -7.08e-6, 6.88e-4, 2.08e-5, 4.14e-5, 2.08e-5, 3.14e-4);
        assert_eq!(usable_inertia(&real, 0.746), Some((real, false)));
        // A negative moment beyond rounding is a mistake.
        assert_eq!(usable_inertia(&Matrix3::from_diagonal(&Vector3::new(1e-3, 1e-3, -1e-4)), 0.746), None);
    }
}
