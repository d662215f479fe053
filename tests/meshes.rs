//! Collision meshes: a robot whose body is a mesh file (a binary STL and an OBJ, written here) loads
//! through a `package://` URI and a relative path, falls onto the floor and comes to rest on its
//! hull; without the package path the URI fails, naming the link, the element and the variable.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::robot::{PackagePath, RobotModel, Shape};

/// A wedge: a 0.4 × 0.2 m base at z = −0.05 and a ridge along x at z = +0.05 (not a box, so a
/// bounding box or sphere would rest at another height than its hull).
const WEDGE: [[f32; 3]; 6] = [
    [-0.2, -0.1, -0.05],
    [0.2, -0.1, -0.05],
    [0.2, 0.1, -0.05],
    [-0.2, 0.1, -0.05],
    [-0.2, 0.0, 0.05],
    [0.2, 0.0, 0.05],
];
const WEDGE_TRIANGLES: [[usize; 3]; 8] =
    [[0, 1, 2], [0, 2, 3], [0, 1, 5], [0, 5, 4], [3, 2, 5], [3, 5, 4], [0, 3, 4], [1, 2, 5]];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cmsprl-meshes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_stl(path: &Path) {
    let mut b = vec![0u8; 80];
    b.extend((WEDGE_TRIANGLES.len() as u32).to_le_bytes());
    for t in WEDGE_TRIANGLES {
        b.extend([0u8; 12]);
        for i in t {
            WEDGE[i].iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        b.extend([0u8; 2]);
    }
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, b).unwrap();
}

fn write_obj(path: &Path) {
    let mut text: String = WEDGE.iter().map(|[x, y, z]| format!("v {x} {y} {z}\n")).collect();
    for [a, b, c] in WEDGE_TRIANGLES {
        text.push_str(&format!("f {} {} {}\n", a + 1, b + 1, c + 1));
    }
    std::fs::write(path, text).unwrap();
}

/// A free `block` dropped from 0.5 m, its collision the mesh at `uri`, with a small flap hinged on
/// top (rapier makes a multibody only of a robot with a joint that moves; the flap's sphere stays
/// clear of the floor).
fn write_robot(dir: &Path, name: &str, uri: &str) -> PathBuf {
    write_robot_rolled(dir, name, uri, 0.0)
}

/// [`write_robot`] dropped rolled by `roll` rad about x.
fn write_robot_rolled(dir: &Path, name: &str, uri: &str, roll: f64) -> PathBuf {
    let urdf = format!(
        r#"<robot name="{name}">
  <link name="world"/>
  <link name="block">
    <inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial>
    <collision><geometry><mesh filename="{uri}" scale="1 1 1"/></geometry></collision>
  </link>
  <link name="flap">
    <inertial><mass value="0.01"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="root" type="floating"><origin xyz="0 0 0.5" rpy="{roll} 0 0"/><parent link="world"/><child link="block"/></joint>
  <joint name="hinge" type="revolute"><origin xyz="0 0 0.05"/><parent link="block"/><child link="flap"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.1" effort="1" velocity="1"/></joint>
</robot>
"#
    );
    std::fs::write(dir.join(format!("{name}.urdf")), urdf).unwrap();
    let companion = format!(
        r#"urdf = "{name}.urdf"
torso = "block"
[physics]
dt = 0.005
control_interval = 0.02
solver_iterations = 1
note = "test robot"
[root]
kind = "free"
[contact]
friction = 1.0
self_collision = false
[fall]
combine = "any"
torso_z_below = -1.0
[[actuator]]
kind = "motor"
name = "hinge_motor"
joint = "hinge"
gear = 1.0
"#
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, companion).unwrap();
    path
}

#[test]
fn a_mesh_robot_falls_onto_the_floor_and_rests_on_its_hull() {
    let dir = scratch("fall");
    write_stl(&dir.join("share/blocks/meshes/wedge.stl"));
    write_obj(&dir.join("wedge.obj"));
    let packages = PackagePath { folders: vec![dir.join("share")] };
    let robots = [
        write_robot(&dir, "stl_block", "package://blocks/meshes/wedge.stl"),
        write_robot(&dir, "obj_block", "wedge.obj"),
    ];
    for companion in robots {
        let model = RobotModel::from_toml_file_with(&companion, &packages).unwrap();
        let Shape::ConvexHull { points } = &model.description.links[model.torso].collisions[0].shape else {
            panic!("the mesh is a convex hull")
        };
        assert!(points.len() >= 6);
        let mut world = World::new(Arc::new(model), Terrain::flat(), WorldOptions::default());
        for _ in 0..400 {
            world.step_physics();
        }
        // Two seconds later it lies on its flat base: the centre 5 cm up, level, and still.
        let pose = world.torso_pose();
        let z = pose.translation.z;
        let level = (pose.rotation * nalgebra::Vector3::z()).z;
        assert!((z - 0.05).abs() < 0.01, "{}: rests at z = {z}", companion.display());
        assert!(level > 0.999, "{}: tilted ({level})", companion.display());
        assert!(world.max_speed() < 0.05, "{}: still moving", companion.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_rolled_wedge_settles_on_a_sloped_face_as_a_hull_does() {
    // Dropped rolled by 2.2 rad, it comes to rest on its 45° face, local z at 135° from the vertical, its centre
    // 0.05/√2 m up. A box around it (or a sphere) would come to rest level or on its side.
    let dir = scratch("rolled");
    write_obj(&dir.join("wedge.obj"));
    let companion = write_robot_rolled(&dir, "rolled", "wedge.obj", 2.2);
    let model = RobotModel::from_toml_file_with(&companion, &PackagePath::default()).unwrap();
    let mut world = World::new(Arc::new(model), Terrain::flat(), WorldOptions::default());
    for _ in 0..600 {
        world.step_physics();
    }
    let pose = world.torso_pose();
    let level = (pose.rotation * nalgebra::Vector3::z()).z;
    let z = pose.translation.z;
    assert!((level + std::f64::consts::FRAC_1_SQRT_2).abs() < 0.02, "tilt cos {level}");
    assert!((z - 0.05 * std::f64::consts::FRAC_1_SQRT_2).abs() < 0.005, "centre at {z}");
    assert!(world.max_speed() < 0.05, "still moving");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_package_uri_without_a_package_path_names_the_link_and_the_variable() {
    let dir = scratch("unresolved");
    let companion = write_robot(&dir, "lost_block", "package://blocks/meshes/wedge.stl");
    let err = RobotModel::from_toml_file_with(&companion, &PackagePath::default()).unwrap_err().to_string();
    assert!(err.contains("lost_block.urdf") && err.contains("link[name=block].collision[0].mesh.filename"), "{err}");
    assert!(err.contains(PackagePath::ENV), "{err}");
    // A path that exists but holds no such package says where it looked.
    let elsewhere = PackagePath { folders: vec![dir.clone()] };
    let err = RobotModel::from_toml_file_with(&companion, &elsewhere).unwrap_err().to_string();
    assert!(err.contains("meshes/wedge.stl") && err.contains(&dir.display().to_string()), "{err}");
    // A mesh file that is not one: the file and what is wrong with it.
    std::fs::write(dir.join("flat.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
    let companion = write_robot(&dir, "flat_block", "flat.obj");
    let err = RobotModel::from_toml_file_with(&companion, &elsewhere).unwrap_err().to_string();
    assert!(err.contains("flat.obj") && err.contains("span no volume"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An L-shaped block, 1 m thick: [0, 2] × [0, 1] joined with [0, 1] × [0, 2] in x-y, as an OBJ with
/// polygon faces (the L-shaped top and bottom are six-cornered faces).
fn write_l_block(path: &Path) {
    let outline = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)];
    let mut obj = String::new();
    for z in [0.0, 1.0] {
        for (x, y) in outline {
            obj.push_str(&format!("v {x} {y} {z}\n"));
        }
    }
    obj.push_str("f 6 5 4 3 2 1\nf 7 8 9 10 11 12\n");
    for i in 0..6 {
        let j = (i + 1) % 6;
        obj.push_str(&format!("f {} {} {} {}\n", i + 1, j + 1, j + 7, i + 7));
    }
    std::fs::write(path, obj).unwrap();
}

#[test]
fn a_concave_mesh_collides_as_its_parts_on_request() {
    use rapier3d::parry::math::{Pose, Vector};
    use rapier3d::parry::query::PointQuery;
    use rapier3d::parry::shape::ConvexPolyhedron;
    let dir = scratch("concave");
    write_l_block(&dir.join("l.obj"));
    let companion = write_robot(&dir, "ell", "l.obj");
    let hull = RobotModel::from_toml_file_with(&companion, &PackagePath::default()).unwrap();
    let block = hull.description.link_index("block").unwrap();
    assert_eq!(hull.description.links[block].collisions.len(), 1, "one hull by default");
    // The notch's corner region (x, y > 1) is inside the hull but outside the L.
    let notch = Vector::new(1.4, 1.4, 0.5);
    let contains = |points: &[nalgebra::Point3<f64>], p: Vector| {
        let v: Vec<Vector> = points.iter().map(|q| Vector::new(q.x as f32, q.y as f32, q.z as f32)).collect();
        ConvexPolyhedron::from_convex_hull(&v).unwrap().contains_point(&Pose::IDENTITY, p)
    };
    let Shape::ConvexHull { points } = &hull.description.links[block].collisions[0].shape else { panic!() };
    assert!(contains(points, notch));
    let parts = hull.clone().with_mesh_collision(cmsprl::robot::MeshCollision::Decomposition).unwrap();
    let pieces = &parts.description.links[block].collisions;
    assert!(pieces.len() >= 2, "an L is two boxes at least, got {} part(s)", pieces.len());
    assert!(pieces.iter().all(|c| c.name.starts_with("block_0_part")), "{:?}", pieces.iter().map(|c| &c.name).collect::<Vec<_>>());
    for c in pieces {
        let Shape::ConvexHull { points } = &c.shape else { panic!() };
        assert!(!contains(points, notch), "{} covers the notch", c.name);
    }
    // Both arms are still covered by some part.
    for inside in [Vector::new(1.8, 0.5, 0.5), Vector::new(0.5, 1.8, 0.5)] {
        assert!(pieces.iter().any(|c| matches!(&c.shape, Shape::ConvexHull { points } if contains(points, inside))));
    }
    // The companion's [contact] mesh_collision says the same, and back to hulls gives the hull again.
    let text = std::fs::read_to_string(&companion).unwrap().replace("self_collision = false", "self_collision = false\nmesh_collision = \"decomposition\"");
    std::fs::write(&companion, text).unwrap();
    let from_file = RobotModel::from_toml_file_with(&companion, &PackagePath::default()).unwrap();
    assert_eq!(from_file.description.links[block].collisions.len(), pieces.len());
    let back = from_file.with_mesh_collision(cmsprl::robot::MeshCollision::Hull).unwrap();
    assert_eq!(back.description.links[block].collisions, hull.description.links[block].collisions);
    // A mesh without faces cannot be decomposed, and the error names the link's collision.
    std::fs::write(dir.join("l.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n").unwrap();
    let err = RobotModel::from_toml_file_with(&companion, &PackagePath::default()).unwrap_err().to_string();
    assert!(err.contains("link[name=block].collision[0].mesh.filename") && err.contains("no faces"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_mesh_edited_in_place_changes_the_robots_content_digest() {
    let dir = scratch("digest");
    write_obj(&dir.join("wedge.obj"));
    let companion = write_robot(&dir, "obj_block", "wedge.obj");
    let path = companion.to_str().unwrap();
    let before = RobotModel::content_digest(path).unwrap();
    assert!(before.contains("wedge.obj crc32"), "{before}");
    // The same hull, another file: a resume would otherwise continue over another body unawares.
    let text = std::fs::read_to_string(dir.join("wedge.obj")).unwrap();
    std::fs::write(dir.join("wedge.obj"), format!("# edited\n{text}")).unwrap();
    let after = RobotModel::content_digest(path).unwrap();
    assert_ne!(before, after);
    assert_eq!(before.split(", ").take(2).collect::<Vec<_>>(), after.split(", ").take(2).collect::<Vec<_>>());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A ball of radius 0.05 m as a fine UV sphere: `rings` × `segments` vertices and the two poles.
fn write_ball_obj(path: &Path, rings: usize, segments: usize) -> Vec<[f64; 3]> {
    let r = 0.05;
    let mut vertices = vec![[0.0, 0.0, r], [0.0, 0.0, -r]];
    for i in 1..=rings {
        let polar = std::f64::consts::PI * i as f64 / (rings + 1) as f64;
        for j in 0..segments {
            let azimuth = std::f64::consts::TAU * j as f64 / segments as f64;
            vertices.push([r * polar.sin() * azimuth.cos(), r * polar.sin() * azimuth.sin(), r * polar.cos()]);
        }
    }
    let text: String = vertices.iter().map(|[x, y, z]| format!("v {x} {y} {z}\n")).collect();
    std::fs::write(path, text).unwrap();
    vertices
}

#[test]
fn a_hull_of_thousands_of_vertices_is_cut_to_the_budget_and_still_stands_on_its_lowest_point() {
    let dir = scratch("ball");
    let vertices = write_ball_obj(&dir.join("ball.obj"), 30, 60);
    let points: Vec<nalgebra::Point3<f64>> = vertices.iter().map(|&[x, y, z]| nalgebra::Point3::new(x, y, z)).collect();
    let full = cmsprl::robot::mesh::hull_vertices(&points).unwrap();
    assert!(full.len() > 1000, "the ball's own hull keeps its {} vertices", full.len());
    let companion = write_robot(&dir, "ball", "ball.obj");
    let model = RobotModel::from_toml_file_with(&companion, &PackagePath { folders: vec![] }).unwrap();
    let Shape::ConvexHull { points: hull } = &model.description.links[model.torso].collisions[0].shape else {
        panic!("the mesh is a convex hull")
    };
    assert!(hull.len() <= cmsprl::robot::mesh::MAX_HULL_VERTICES, "{} vertices", hull.len());
    let lowest = hull.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    assert!((lowest + 0.05).abs() < 1e-6, "the bottom pole stays: lowest at {lowest}");
    // Dropped from 0.5 m it lands on the smaller hull and rolls on it (a ball), its centre within
    // 3 mm of the ball's radius above the floor (the hull's faces lie inside the sphere, at most
    // that deep) and never in the floor.
    let mut world = World::new(Arc::new(model), Terrain::flat(), WorldOptions::default());
    for step in 0..600 {
        world.step_physics();
        assert!(world.lowest_point() > -0.002, "step {step}: {} m into the floor", world.lowest_point());
    }
    let z = world.torso_pose().translation.z;
    assert!((z - 0.05).abs() < 0.003, "its centre at z = {z}");
    std::fs::remove_dir_all(&dir).unwrap();
}
