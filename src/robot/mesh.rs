//! Collision meshes: the files a URDF's `<mesh filename=…>` names, found through ROS's `package://`
//! convention or relative to the URDF, and read by small pure-Rust readers of their vertices (STL
//! binary and ASCII, Wavefront OBJ, COLLADA's position arrays). A mesh collides as the convex hull of
//! its vertices, as MuJoCo's meshes do (docs/robots.md "Meshes"). The hull is built here, with parry
//! (rapier's geometry crate, the one place this layer uses it), so that a mesh the physics could not
//! hull is an error at load naming the file, and only the hull's vertices are kept.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix4, Point3, Vector3};

/// The most vertices one mesh may bring (a hull of more is slow to build and no more accurate).
pub const MAX_MESH_VERTICES: usize = 1_000_000;

/// Where `package://<name>/…` URIs are looked for: each folder either is the package (its last
/// component is `<name>`) or holds it (`<folder>/<name>`), as `ROS_PACKAGE_PATH` entries do.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackagePath {
    pub folders: Vec<PathBuf>,
}

impl PackagePath {
    /// The environment variable read by [`Self::from_env`] (ROS's own).
    pub const ENV: &'static str = "ROS_PACKAGE_PATH";

    /// The folders of `ROS_PACKAGE_PATH` (`:`-separated), if set.
    pub fn from_env() -> Self {
        let folders = std::env::var_os(Self::ENV)
            .map(|v| std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()).collect())
            .unwrap_or_default();
        Self { folders }
    }

    /// These folders, then `more`.
    pub fn with(mut self, more: impl IntoIterator<Item = PathBuf>) -> Self {
        self.folders.extend(more);
        self
    }

    /// The file `uri` names: `package://name/rest` through the search path, `file:///abs` as it
    /// says, anything else relative to `base` (the URDF's folder). The error says where it looked.
    pub fn resolve(&self, uri: &str, base: &Path) -> Result<PathBuf, String> {
        if let Some(rest) = uri.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            if package.is_empty() || inner.is_empty() {
                return Err("a package URI is package://<package>/<path>".into());
            }
            let candidates = self.folders.iter().flat_map(|f| {
                let is_package = f.file_name().is_some_and(|n| n == package);
                [is_package.then(|| f.join(inner)), Some(f.join(package).join(inner))].into_iter().flatten()
            });
            for candidate in candidates {
                if candidate.is_file() {
                    return Ok(candidate);
                }
            }
            return Err(if self.folders.is_empty() {
                format!(
                    "package {package:?} cannot be found: no package path is set (set {} or pass --package-path)",
                    Self::ENV
                )
            } else {
                let looked: Vec<String> = self.folders.iter().map(|f| f.display().to_string()).collect();
                format!("package {package:?} has no {inner} under any of {}", looked.join(", "))
            });
        }
        let path = match uri.strip_prefix("file://") {
            Some(abs) => PathBuf::from(abs),
            None => base.join(uri),
        };
        if path.is_file() { Ok(path) } else { Err(format!("{} does not exist", path.display())) }
    }
}

/// A mesh as read from a file: vertex positions and the triangles over them (empty where a format
/// or file gives only points).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub points: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    /// The first face the reader could not use (faces matter only to a decomposition: a hull reads
    /// the vertices alone, so a stray face never stops a mesh that loaded before faces were read).
    pub face_problem: Option<String>,
}

/// The mesh file at `path` scaled by `scale`, checked: finite, at most [`MAX_MESH_VERTICES`]
/// vertices within [`MAX_MESH_EXTENT`], spanning a volume, triangles naming vertices that exist. The
/// file's extension picks the reader (`.stl`, `.obj`, `.dae`; any case).
pub fn read_mesh(path: &Path, scale: Vector3<f64>) -> Result<Mesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    let mesh = match ext.as_str() {
        "stl" => {
            let points = stl_vertices(&bytes)?;
            // Every three vertices are a facet.
            let triangles = (0..points.len() as u32 / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
            Mesh { points, triangles, face_problem: None }
        }
        "obj" => obj_mesh(&text(&bytes)?)?,
        "dae" => collada_mesh(&text(&bytes)?)?,
        other => return Err(format!("mesh format {other:?} is not read (STL, OBJ, COLLADA .dae are)")),
    };
    if mesh.points.len() > MAX_MESH_VERTICES {
        return Err(format!("{} vertices, more than {MAX_MESH_VERTICES}", mesh.points.len()));
    }
    if let Some(v) = mesh.points.iter().find(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(format!("vertex ({}, {}, {}) is not finite", v.x, v.y, v.z));
    }
    let points: Vec<Point3<f64>> = mesh.points.iter().map(|v| Point3::from(v.coords.component_mul(&scale))).collect();
    if let Some(v) = points.iter().find(|v| v.iter().any(|x| x.abs() > MAX_MESH_EXTENT)) {
        return Err(format!("vertex ({}, {}, {}) (scaled) lies beyond {MAX_MESH_EXTENT} m", v.x, v.y, v.z));
    }
    if !spans_volume(&points) {
        return Err(format!("its {} vertices (scaled) span no volume: no hull to collide with", points.len()));
    }
    Ok(Mesh { points, ..mesh })
}

/// The vertices of the convex hull of the mesh file at `path`, scaled by `scale` ([`read_mesh`]'s
/// checks, and a hull that exists: a flat or degenerate mesh has none to collide with).
pub fn read_mesh_hull(path: &Path, scale: Vector3<f64>) -> Result<Vec<Point3<f64>>, String> {
    let mesh = read_mesh(path, scale)?;
    hull_vertices(&mesh.points)
        .map(|hull| within_vertex_budget(hull, MAX_HULL_VERTICES))
        .ok_or_else(|| format!("its {} vertices (scaled) are too flat or thin for a hull (in f32)", mesh.points.len()))
}

/// The most vertices a mesh's collision hull keeps: a contact test against a hull costs in
/// proportion to its vertices, and published robots' meshes give hulls of hundreds to thousands
/// (docs/robots.md "Meshes").
pub const MAX_HULL_VERTICES: usize = 64;

/// `hull` (a convex hull's vertices) cut to at most `budget` vertices by farthest-point sampling
/// from its lowest vertex, and the hull of those: the lowest point, where a foot meets the floor,
/// stays exactly, and each further vertex is the one farthest from those kept, so the extremes
/// go first and the smaller hull lies within the original, close to it. Deterministic.
pub fn within_vertex_budget(hull: Vec<Point3<f64>>, budget: usize) -> Vec<Point3<f64>> {
    if hull.len() <= budget || budget < 4 {
        return hull;
    }
    let lowest = (0..hull.len()).min_by(|&a, &b| hull[a].z.total_cmp(&hull[b].z)).unwrap_or(0);
    let mut kept = vec![lowest];
    let mut distance: Vec<f64> = hull.iter().map(|p| (p - hull[lowest]).norm_squared()).collect();
    while kept.len() < budget {
        let far = (0..hull.len()).max_by(|&a, &b| distance[a].total_cmp(&distance[b])).unwrap_or(0);
        if distance[far] == 0.0 {
            break;
        }
        kept.push(far);
        for (d, p) in distance.iter_mut().zip(&hull) {
            *d = d.min((p - hull[far]).norm_squared());
        }
    }
    let subset: Vec<Point3<f64>> = kept.iter().map(|&i| hull[i]).collect();
    // Four of the extremes span the hull's volume whenever the hull has one, so this hull exists.
    hull_vertices(&subset).unwrap_or(hull)
}

/// The most convex parts a decomposition may make of one mesh.
pub const MAX_DECOMPOSITION_PARTS: u32 = 32;

/// The mesh file at `path` (scaled) as convex parts, for a concave body: parry's V-HACD (voxels at
/// resolution 64, concavity 0.01, at most [`MAX_DECOMPOSITION_PARTS`] parts), each part the hull of the
/// mesh vertices it holds. Needs the file's faces (an STL, an OBJ with `f` lines, a COLLADA file with
/// `<triangles>`, `<polylist>` or `<polygons>`).
pub fn read_mesh_parts(path: &Path, scale: Vector3<f64>) -> Result<Vec<Vec<Point3<f64>>>, String> {
    use rapier3d::parry::math::Vector;
    use rapier3d::parry::transformation::vhacd::{VHACD, VHACDParameters};
    let mesh = read_mesh(path, scale)?;
    if let Some(problem) = &mesh.face_problem {
        return Err(format!("its faces cannot be decomposed: {problem}"));
    }
    if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= mesh.points.len())) {
        let worst = t.iter().map(|&i| u64::from(i) + 1).max().unwrap_or(0);
        return Err(format!("a face names vertex {worst} of {}", mesh.points.len()));
    }
    if mesh.triangles.is_empty() {
        return Err("has no faces to decompose (only vertices); a hull needs none".into());
    }
    let points: Vec<Vector> = mesh.points.iter().map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32)).collect();
    let params = VHACDParameters { max_convex_hulls: MAX_DECOMPOSITION_PARTS, ..VHACDParameters::default() };
    // parry's decomposition has assertions of its own inside; behind `catch_unwind` as a last guard,
    // as the XML parsers are: a panic is not an answer.
    let hulls = std::panic::catch_unwind(|| {
        VHACD::decompose(&params, &points, &mesh.triangles, true).compute_exact_convex_hulls(&points, &mesh.triangles)
    })
    .map_err(|_| "parry's decomposition panicked on it (mesh_collision = \"hull\", the default, may do)")?;
    let parts: Vec<Vec<Point3<f64>>> = hulls
        .into_iter()
        .filter_map(|(part, _)| {
            let part: Vec<Point3<f64>> = part.iter().map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64)).collect();
            hull_vertices(&part).map(|hull| within_vertex_budget(hull, MAX_HULL_VERTICES))
        })
        .collect();
    if parts.is_empty() {
        return Err("decomposes into no part with a volume".into());
    }
    Ok(parts)
}

/// The farthest a mesh vertex may lie from its link's frame, m.
const MAX_MESH_EXTENT: f64 = 1e3;

/// The vertices of the convex hull of `points`, built as the physics builds it (f32), or `None`
/// when it has none.
pub fn hull_vertices(points: &[Point3<f64>]) -> Option<Vec<Point3<f64>>> {
    use rapier3d::parry::math::Vector;
    let points: Vec<Vector> = points.iter().map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32)).collect();
    let hull = rapier3d::parry::shape::SharedShape::convex_hull(&points)?;
    let polyhedron = hull.as_convex_polyhedron()?;
    Some(polyhedron.points().iter().map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64)).collect())
}

fn text(bytes: &[u8]) -> Result<String, String> {
    String::from_utf8(bytes.to_vec()).map_err(|e| format!("not UTF-8 text: {e}"))
}

/// Whether four of `points` are not coplanar (relative to the points' extent): the plain-words
/// check before parry's, which also refuses meshes too thin for f32.
fn spans_volume(points: &[Point3<f64>]) -> bool {
    let Some(&p0) = points.first() else { return false };
    let farthest = |score: &dyn Fn(&Point3<f64>) -> f64| {
        points.iter().copied().map(|p| (score(&p), p)).fold((0.0, p0), |a, b| if b.0 > a.0 { b } else { a })
    };
    let (d1, p1) = farthest(&|p| (p - p0).norm());
    if d1 <= 0.0 {
        return false;
    }
    let axis = (p1 - p0) / d1;
    let (d2, p2) = farthest(&|p| (p - p0).cross(&axis).norm());
    if d2 <= 1e-9 * d1 {
        return false;
    }
    let normal = (p1 - p0).cross(&(p2 - p0)).normalize();
    let (d3, _) = farthest(&|p| (p - p0).dot(&normal).abs());
    d3 > 1e-9 * d1
}

fn stl_vertices(bytes: &[u8]) -> Result<Vec<Point3<f64>>, String> {
    // A binary STL is an 80-byte header, a triangle count and 50 bytes per triangle; an ASCII one
    // starts with "solid" (and some binary files do too, so the size decides).
    if bytes.len() >= 84 {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        // Some exporters pad the file: trailing bytes after the triangles are allowed.
        if count > 0 && bytes.len() >= 84 + 50 * count && bytes.len() < 84 + 50 * count + 50 {
            let mut out = Vec::with_capacity(3 * count);
            for t in 0..count {
                let at = 84 + 50 * t + 12; // after the facet normal
                for v in 0..3 {
                    let f = |k: usize| {
                        let o = at + 12 * v + 4 * k;
                        f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as f64
                    };
                    out.push(Point3::new(f(0), f(1), f(2)));
                }
            }
            return Ok(out);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "neither a binary STL (its size disagrees with its triangle count) nor ASCII STL text".to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err("not an STL file (no binary triangle count matches its size, and no `solid` line)".into());
    }
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() == Some("vertex") {
            out.push(point(&mut words).map_err(|why| format!("line {}: {why}", n + 1))?);
        }
    }
    if out.is_empty() {
        return Err("an ASCII STL without a vertex".into());
    }
    Ok(out)
}

/// Three numbers from `words`, strictly (no fewer, no more, nothing that is not a number).
fn point<'a>(words: &mut impl Iterator<Item = &'a str>) -> Result<Point3<f64>, String> {
    let mut xyz = [0.0; 3];
    for v in &mut xyz {
        let w = words.next().ok_or("a vertex needs three numbers")?;
        *v = w.parse().map_err(|_| format!("{w:?} is not a number"))?;
    }
    if let Some(extra) = words.next() {
        return Err(format!("unexpected {extra:?} after a vertex's three numbers"));
    }
    Ok(Point3::from(xyz))
}

/// An OBJ file's `v` lines and its `f` faces (polygons split into fans of triangles; `f 1/2/3 …`
/// takes the vertex index, negative indices count back from the last vertex).
fn obj_mesh(text: &str) -> Result<Mesh, String> {
    let mut mesh = Mesh::default();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                // `v x y z [w]`: the optional weight (and some exporters' vertex colours) follow.
                let words: Vec<&str> = words.collect();
                let take = words.len().min(3);
                let p = point(&mut words[..take].iter().copied()).map_err(|why| format!("line {}: {why}", n + 1))?;
                mesh.points.push(p);
            }
            Some("f") => {
                let count = mesh.points.len() as i64;
                let corners = words
                    .map(|w| {
                        let index: i64 = w.split('/').next().unwrap_or("").parse().map_err(|_| {
                            format!("line {}: face corner {w:?} does not start with a vertex number", n + 1)
                        })?;
                        let zero_based = if index < 0 { count + index } else { index - 1 };
                        if !(0..count).contains(&zero_based) {
                            return Err(format!("line {}: face corner {w:?} names no vertex read so far", n + 1));
                        }
                        Ok(zero_based as u32)
                    })
                    .collect::<Result<Vec<u32>, String>>();
                match corners {
                    Ok(corners) => mesh.triangles.extend(fan(&corners)),
                    Err(why) => {
                        mesh.face_problem.get_or_insert(why);
                    }
                }
            }
            _ => {}
        }
    }
    if mesh.points.is_empty() {
        return Err("an OBJ file without a `v` line".into());
    }
    Ok(mesh)
}

/// The whole numbers a COLLADA `<p>` or `<vcount>` lists.
fn indices(body: &str) -> Result<Vec<u32>, String> {
    body.split_whitespace().map(|w| w.parse::<u32>().map_err(|_| format!("{w:?} is not a whole number"))).collect()
}

/// A polygon's corners as a fan of triangles from its first corner.
fn fan(corners: &[u32]) -> impl Iterator<Item = [u32; 3]> + '_ {
    (2..corners.len()).map(move |i| [corners[0], corners[i - 1], corners[i]])
}

/// The vertex positions of a COLLADA file, in metres: each `<geometry>`'s position arrays (the
/// `<float_array>`s whose id names positions, as exporters name them), placed by the `<visual_scene>`
/// nodes that instance it (their `<matrix>`, `<translate>`, `<rotate>` and `<scale>`, parent to child,
/// as a viewer places them: exporters often keep a mesh in millimetres under a node scaled by 10⁻³),
/// and scaled by the file's `<unit meter="…">`. A file whose scene instances no geometry gives every
/// geometry as it stands. `<up_axis>` is not applied (ROS tools disagree on it; docs/robots.md "Meshes").
/// Faces come from `<triangles>`, `<polylist>` and `<polygons>` (their `VERTEX` input's indices).
fn collada_mesh(text: &str) -> Result<Mesh, String> {
    use quick_xml::events::{BytesStart, Event};
    let attr = |e: &BytesStart<'_>, name: &str| -> Option<String> {
        e.try_get_attribute(name).ok().flatten().and_then(|a| a.unescape_value().ok()).map(|v| v.into_owned())
    };
    let numbers = |what: &str, body: &str| -> Result<Vec<f64>, String> {
        body.split_whitespace().map(|w| w.parse().map_err(|_| format!("{what}: {w:?} is not a number"))).collect()
    };
    let mut reader = quick_xml::Reader::from_str(text);
    let mut meter = 1.0;
    // Element names from the root down to the current one; the text of the element being read.
    let mut path: Vec<String> = Vec::new();
    let mut body = String::new();
    let mut geometry: Option<String> = None;
    let mut positions: Option<String> = None;
    let mut geometries: Vec<(String, Mesh)> = Vec::new();
    let mut face_problem: Option<String> = None;
    // The face list being read: its element, the stride of its index tuples, the VERTEX index's
    // place in them, and a polylist's corner counts.
    let mut faces: Option<(String, usize, Option<usize>, Vec<usize>)> = None;
    // The transform of each open <node> (a scene graph's parent first), and the instances placed.
    let mut nodes: Vec<Matrix4<f64>> = Vec::new();
    let mut instances: Vec<(String, Matrix4<f64>)> = Vec::new();
    let mut indirect = false;
    loop {
        let event = reader.read_event().map_err(|e| format!("not readable XML at byte {}: {e}", reader.error_position()))?;
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e), false),
            Event::Empty(e) => (Some(e), true),
            _ => (None, false),
        };
        if let Some(e) = start {
            let name = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
            match name.as_str() {
                "unit" => {
                    if let Some(m) = attr(e, "meter") {
                        meter = m
                            .parse::<f64>()
                            .ok()
                            .filter(|m| m.is_finite() && *m > 0.0)
                            .ok_or_else(|| format!("<unit meter={m:?}> is not a positive number"))?;
                    }
                }
                "geometry" => {
                    let id = attr(e, "id").unwrap_or_default();
                    geometries.push((id.clone(), Mesh::default()));
                    geometry = Some(id);
                }
                "triangles" | "polylist" | "polygons" if geometry.is_some() => {
                    faces = Some((name.clone(), 1, None, Vec::new()));
                }
                "input" if faces.is_some() && path.last() == faces.as_ref().map(|f| &f.0) => {
                    let offset: usize = attr(e, "offset").and_then(|o| o.parse().ok()).unwrap_or(0);
                    let f = faces.as_mut().expect("checked");
                    f.1 = f.1.max(offset.saturating_add(1));
                    if attr(e, "semantic").as_deref() == Some("VERTEX") {
                        f.2 = Some(offset);
                    }
                }
                "float_array" if geometry.is_some() => {
                    positions = attr(e, "id").filter(|id| id.to_ascii_lowercase().contains("position"));
                }
                "node" if !empty => nodes.push(nodes.last().copied().unwrap_or_else(Matrix4::identity)),
                "instance_node" | "instance_controller" => indirect = true,
                "instance_geometry" if !nodes.is_empty() => {
                    let url = attr(e, "url").unwrap_or_default();
                    instances.push((url.trim_start_matches('#').to_string(), *nodes.last().expect("inside a node")));
                }
                _ => {}
            }
            if !empty {
                path.push(name);
                body.clear();
            }
            continue;
        }
        match event {
            Event::Text(t) => body.push_str(&t.decode().map_err(|e| format!("text not readable: {e}"))?),
            Event::End(_) => {
                let name = path.pop().unwrap_or_default();
                let in_node = path.last().is_some_and(|p| p == "node");
                match name.as_str() {
                    "geometry" => geometry = None,
                    "float_array" => {
                        if let (Some(id), Some((_, mesh))) = (positions.take(), geometries.last_mut()) {
                            let values = numbers(&format!("<float_array id={id:?}>"), &body)?;
                            if !values.len().is_multiple_of(3) {
                                return Err(format!(
                                    "<float_array id={id:?}> of {} numbers is not a list of 3D points",
                                    values.len()
                                ));
                            }
                            mesh.points.extend(values.chunks(3).map(|c| Point3::new(c[0], c[1], c[2])));
                        }
                    }
                    "node" => {
                        nodes.pop();
                    }
                    "triangles" | "polylist" | "polygons" => faces = None,
                    "vcount" => {
                        if let Some(f) = faces.as_mut() {
                            match indices(&body) {
                                Ok(counts) => f.3 = counts.into_iter().map(|c| c as usize).collect(),
                                Err(why) => {
                                    face_problem.get_or_insert(format!("<vcount>: {why}"));
                                    f.3.clear();
                                }
                            }
                        }
                    }
                    "p" => {
                        if let (Some((kind, stride, Some(at))), Some((_, mesh))) =
                            (faces.as_ref().map(|f| (&f.0, f.1, f.2)), geometries.last_mut())
                        {
                            // Indices into this geometry's own positions, whole numbers within them.
                            let count = mesh.points.len();
                            let corners = indices(&body).and_then(|all| {
                                let corners: Vec<u32> = all.into_iter().skip(at).step_by(stride).collect();
                                match corners.iter().find(|&&i| i as usize >= count) {
                                    Some(i) => Err(format!("index {i} names no vertex of the {count} its geometry has")),
                                    None => Ok(corners),
                                }
                            });
                            let counts = &faces.as_ref().expect("inside").3;
                            let faces_read = corners.and_then(|corners| match kind.as_str() {
                                "triangles" => Ok(corners.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()),
                                "polygons" => Ok(fan(&corners).collect()),
                                _ => {
                                    let mut out = Vec::new();
                                    let mut start = 0usize;
                                    for &n in counts {
                                        let end = start.checked_add(n).filter(|&e| e <= corners.len());
                                        let end = end.ok_or("<vcount> counts more corners than <p> holds")?;
                                        out.extend(fan(&corners[start..end]));
                                        start = end;
                                    }
                                    Ok(out)
                                }
                            });
                            match faces_read {
                                Ok(t) => mesh.triangles.extend(t),
                                Err(why) => {
                                    face_problem.get_or_insert(format!("<p>: {why}"));
                                }
                            }
                        }
                    }
                    "matrix" | "translate" | "rotate" | "scale" if in_node => {
                        let v = numbers(&format!("<{name}>"), &body)?;
                        let wanted = match name.as_str() {
                            "matrix" => 16,
                            "rotate" => 4,
                            _ => 3,
                        };
                        if v.len() != wanted || v.iter().any(|x| !x.is_finite()) {
                            return Err(format!("<{name}> needs {wanted} finite numbers, not {:?}", body.trim()));
                        }
                        let local = match name.as_str() {
                            "matrix" => Matrix4::from_row_slice(&v),
                            "translate" => Matrix4::new_translation(&Vector3::new(v[0], v[1], v[2])),
                            "rotate" => {
                                let axis = Vector3::new(v[0], v[1], v[2]);
                                let axis = nalgebra::Unit::try_new(axis, 1e-12)
                                    .ok_or_else(|| format!("<rotate> about a zero axis: {:?}", body.trim()))?;
                                nalgebra::Rotation3::from_axis_angle(&axis, v[3].to_radians()).to_homogeneous()
                            }
                            _ => Matrix4::new_nonuniform_scaling(&Vector3::new(v[0], v[1], v[2])),
                        };
                        if let Some(top) = nodes.last_mut() {
                            *top *= local;
                        }
                    }
                    _ => {}
                }
                body.clear();
            }
            Event::Eof => match path.last() {
                Some(open) => return Err(format!("the file ends inside <{open}> (a tag without its end tag)")),
                None => break,
            },
            _ => {}
        }
    }
    // Each instance's points placed, its faces renumbered after the points before it.
    let mut out = Mesh { face_problem, ..Mesh::default() };
    let mut add = |mesh: &Mesh, at: &Matrix4<f64>| -> Result<(), String> {
        let base = u32::try_from(out.points.len()).ok().filter(|&b| (b as usize) <= MAX_MESH_VERTICES);
        let base = base.ok_or_else(|| format!("its instances place more than {MAX_MESH_VERTICES} vertices"))?;
        out.points.extend(mesh.points.iter().map(|p| Point3::from(at.transform_point(p).coords * meter)));
        out.triangles.extend(mesh.triangles.iter().map(|t| t.map(|i| i + base)));
        Ok(())
    };
    // A node or controller instance (library nodes, skins) is not followed: such a file keeps every
    // geometry as it stands, as if it had no scene.
    if instances.is_empty() || indirect {
        for (_, mesh) in &geometries {
            add(mesh, &Matrix4::identity())?;
        }
    } else {
        for (id, at) in &instances {
            let (_, mesh) = geometries
                .iter()
                .find(|(g, _)| g == id)
                .ok_or_else(|| format!("<instance_geometry url=\"#{id}\"> names no <geometry>"))?;
            add(mesh, at)?;
        }
    }
    if out.points.is_empty() {
        return Err("a COLLADA file without a position array (<float_array id=\"…positions…\">)".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE: [[f64; 3]; 8] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [0.0, 1.0, 1.0],
        [1.0, 1.0, 1.0],
    ];

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("cmsprl-mesh-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// A binary STL of triangles over the cube's corners (a fan: enough to carry every vertex).
    fn binary_stl() -> Vec<u8> {
        let tris = [[0, 1, 3], [0, 3, 2], [4, 5, 7], [4, 7, 6]];
        let mut b = vec![0u8; 80];
        b.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend([0u8; 12]);
            for i in t {
                for x in CUBE[i] {
                    b.extend((x as f32).to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        b
    }

    #[test]
    fn stl_obj_and_collada_give_the_same_scaled_vertices() {
        let dir = scratch("formats");
        let scale = Vector3::new(2.0, 1.0, 0.5);
        std::fs::write(dir.join("a.stl"), binary_stl()).unwrap();
        let mut ascii = String::from("solid cube\n");
        for [x, y, z] in CUBE {
            ascii.push_str(&format!("facet normal 0 0 0\nouter loop\nvertex {x} {y} {z}\nendloop\nendfacet\n"));
        }
        std::fs::write(dir.join("b.STL"), ascii + "endsolid cube\n").unwrap();
        let obj: String = CUBE.iter().map(|[x, y, z]| format!("v {x} {y} {z}\n")).collect::<String>() + "f 1 2 3\n";
        std::fs::write(dir.join("c.obj"), obj).unwrap();
        let numbers: Vec<String> = CUBE.iter().flatten().map(|x| x.to_string()).collect();
        let dae = format!(
            "<COLLADA><library_geometries><geometry><mesh><source id=\"cube-positions\">\
             <float_array id=\"cube-positions-array\" count=\"24\">{}</float_array></source>\
             <source id=\"cube-normals\"><float_array id=\"cube-normals-array\" count=\"3\">0 0 1</float_array>\
             </source></mesh></geometry></library_geometries></COLLADA>",
            numbers.join(" ")
        );
        std::fs::write(dir.join("d.dae"), dae).unwrap();
        let expect: Vec<Point3<f64>> = CUBE.iter().map(|c| Point3::new(c[0] * 2.0, c[1], c[2] * 0.5)).collect();
        for file in ["b.STL", "c.obj", "d.dae"] {
            assert_eq!(read_mesh_hull(&dir.join(file), scale).unwrap(), expect, "{file}");
        }
        let stl = read_mesh_hull(&dir.join("a.stl"), scale).unwrap();
        assert!(expect.iter().all(|e| stl.contains(e)) && stl.iter().all(|v| expect.contains(v)));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn collada_scene_nodes_place_their_geometry_in_metres() {
        // The cube in millimetres in a file whose unit is 1 cm (numbers × 1000, unit 10⁻²), instanced
        // twice: under a node scaled by 10⁻¹ (metres again) and shifted 300 units (3 m) in x, and under
        // a parent turning it 90° about z with a child of the same scale as a matrix; a geometry no
        // node instances adds nothing.
        let dir = scratch("scene");
        let numbers: Vec<String> = CUBE.iter().flatten().map(|x| (x * 1000.0).to_string()).collect();
        let geometry = |id: &str| {
            format!(
                "<geometry id=\"{id}\"><mesh><source><float_array id=\"{id}-positions-array\">{}</float_array>\
                 </source></mesh></geometry>",
                numbers.join(" ")
            )
        };
        let dae = format!(
            "<COLLADA><asset><unit meter=\"0.01\"/></asset><library_geometries>{}{}</library_geometries>\
             <library_visual_scenes><visual_scene>\
             <node><translate>300 0 0</translate><scale>0.1 0.1 0.1</scale><instance_geometry url=\"#cube\"/></node>\
             <node><rotate>0 0 1 90</rotate><node><matrix>0.1 0 0 0 0 0.1 0 0 0 0 0.1 0 0 0 0 1</matrix>\
             <instance_geometry url=\"#cube\"></instance_geometry></node></node>\
             </visual_scene></library_visual_scenes></COLLADA>",
            geometry("cube"),
            geometry("unused"),
        );
        std::fs::write(dir.join("scene.dae"), dae).unwrap();
        let got = collada_mesh(&std::fs::read_to_string(dir.join("scene.dae")).unwrap()).unwrap().points;
        assert_eq!(got.len(), 16, "two instances of 8 corners");
        let shifted = CUBE.iter().map(|c| Point3::new(c[0] + 3.0, c[1], c[2]));
        let turned = CUBE.iter().map(|c| Point3::new(-c[1], c[0], c[2]));
        for (g, e) in got.iter().zip(shifted.chain(turned)) {
            assert!((g - e).norm() < 1e-12, "{g} != {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn collada_and_obj_faces_are_read_as_triangles() {
        // Four corners of the cube; a <triangles> with a second (normal) input interleaved, and a
        // <polylist> quad split into a fan; the second instance's faces renumbered after the first's.
        let positions: Vec<String> = CUBE[..4].iter().flatten().map(|x| x.to_string()).collect();
        let dae = format!(
            "<COLLADA><library_geometries><geometry id=\"g\"><mesh><source><float_array id=\"g-positions\">{}</float_array>\
             </source><triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/>\
             <input semantic=\"NORMAL\" source=\"#n\" offset=\"1\"/><p>0 9 1 9 2 9</p></triangles>\
             <polylist count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/><vcount>4</vcount>\
             <p>0 1 3 2</p></polylist></mesh></geometry></library_geometries><library_visual_scenes><visual_scene>\
             <node><instance_geometry url=\"#g\"/></node><node><instance_geometry url=\"#g\"/></node>\
             </visual_scene></library_visual_scenes></COLLADA>",
            positions.join(" ")
        );
        let mesh = collada_mesh(&dae).unwrap();
        assert_eq!(mesh.points.len(), 8);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 1, 3], [0, 3, 2], [4, 5, 6], [4, 5, 7], [4, 7, 6]]);
        // OBJ: `f v/vt/vn` corners, a negative index, a quad fanned.
        let obj = obj_mesh("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1/1 2/2/2 3/3/3 -1\n").unwrap();
        assert_eq!(obj.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        // A face naming no vertex is kept as the mesh's face problem: its hull still loads.
        let stray = obj_mesh("v 0 0 0\nf 1 2 3\n").unwrap();
        assert!(stray.triangles.is_empty() && stray.face_problem.unwrap().contains("names no vertex"));
        let bad_p = collada_mesh(&dae.replace("<p>0 1 3 2</p>", "<p>0 1 3 -2</p>")).unwrap();
        assert!(bad_p.face_problem.unwrap().contains("\"-2\" is not a whole number"));
        let far = collada_mesh(&dae.replace("<p>0 1 3 2</p>", "<p>0 1 3 9</p>")).unwrap();
        assert!(far.face_problem.unwrap().contains("index 9 names no vertex of the 4"));
    }

    #[test]
    fn bad_meshes_say_what_is_wrong() {
        let dir = scratch("bad");
        let cases: [(&str, &[u8], &str); 11] = [
            ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n", "span no volume"),
            ("junk.obj", b"v 0 0 zero\n", "\"zero\" is not a number"),
            ("short.stl", b"solid x\nvertex 1 2\n", "three numbers"),
            ("torn.stl", &[1u8; 90], "not"),
            ("nan.obj", b"v NaN 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n", "not finite"),
            ("cube.ply", b"ply\n", "not read"),
            ("backwards.dae", b"<float_array</float_array>", "without its end tag"),
            ("lost.dae", b"<COLLADA><library_visual_scenes><node><instance_geometry url=\"#gone\"/></node>\
              </library_visual_scenes></COLLADA>", "url=\"#gone\"> names no <geometry>"),
            ("twisted.dae", b"<COLLADA><node><rotate>0 0 0 90</rotate></node></COLLADA>", "zero axis"),
            ("normals.dae", b"<float_array id=\"n-normals\">0 0 1</float_array>", "without a position array"),
            ("needle.obj", b"v 0 0 0\nv 1 0 0\nv 1 0.0000001 0\nv 1 0 0.0000001\n", "too flat or thin"),
        ];
        for (file, bytes, why) in cases {
            std::fs::write(dir.join(file), bytes).unwrap();
            let err = read_mesh_hull(&dir.join(file), Vector3::repeat(1.0)).unwrap_err();
            assert!(err.contains(why), "{file}: {err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn package_uris_resolve_through_the_search_path_or_say_where_they_looked() {
        let dir = scratch("packages");
        let mesh = dir.join("share/my_robot/meshes/leg.stl");
        std::fs::create_dir_all(mesh.parent().unwrap()).unwrap();
        std::fs::write(&mesh, binary_stl()).unwrap();
        let uri = "package://my_robot/meshes/leg.stl";
        let empty = PackagePath::default();
        assert!(empty.resolve(uri, &dir).unwrap_err().contains(PackagePath::ENV));
        // A folder holding the package, or the package folder itself.
        let holding = PackagePath { folders: vec![dir.join("elsewhere"), dir.join("share")] };
        assert_eq!(holding.resolve(uri, &dir).unwrap(), mesh);
        let itself = PackagePath { folders: vec![dir.join("share/my_robot")] };
        assert_eq!(itself.resolve(uri, &dir).unwrap(), mesh);
        let err = holding.resolve("package://my_robot/meshes/arm.stl", &dir).unwrap_err();
        assert!(err.contains("meshes/arm.stl") && err.contains("share"), "{err}");
        // Relative to the URDF's folder, and file:// URIs.
        assert_eq!(empty.resolve("share/my_robot/meshes/leg.stl", &dir).unwrap(), mesh);
        assert_eq!(empty.resolve(&format!("file://{}", mesh.display()), &dir).unwrap(), mesh);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
