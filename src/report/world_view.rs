//! A `physics::World` as a renderable `Scene`: the robot's collision shapes where the multibody has
//! them, and the terrain pieces the task draws (solid ground, lava; walls are not drawn), as the
//! task layer's `TerrainKind` reads their tags. This is the one bridge from physics to the
//! renderer; the renderer itself knows nothing of rapier.

use crate::physics::{TerrainShape, World};
use crate::robot::Shape;
use crate::task::TerrainKind;

use super::render::{Layer, Primitive, Scene, SceneShape};

/// Robot links are tinted by depth in the renderer; one colour keeps the silhouette readable.
const ROBOT_COLOR: [u8; 4] = [214, 120, 52, 255];
const TORSO_COLOR: [u8; 4] = [176, 78, 36, 255];

fn primitive(shape: &Shape) -> Primitive {
    match *shape {
        Shape::ConvexHull { ref points } => Primitive::ConvexHull { points: points.clone() },
        Shape::Box { half_extents: h } => Primitive::Cuboid { half_extents: [h.x, h.y, h.z] },
        Shape::Cylinder { radius, half_length } => Primitive::Cylinder { half_length, radius },
        Shape::Capsule { radius, half_length } => Primitive::Capsule { half_length, radius },
        Shape::Sphere { radius } => Primitive::Ball { radius },
    }
}

/// The scene of `world` as it stands now.
pub fn world_scene(world: &World) -> Scene {
    let mut scene = Scene::new();
    for piece in &world.terrain().pieces {
        let (layer, shape) = match (TerrainKind::of(piece), &piece.shape) {
            // Walls bound the course but would hide the side view.
            (TerrainKind::Wall, _) => continue,
            (TerrainKind::Lava, TerrainShape::Primitive(s)) => (Layer::Lava, primitive(s)),
            (TerrainKind::Lava, TerrainShape::HalfSpace) => {
                (Layer::Lava, Primitive::HalfSpace { normal: [0.0, 0.0, 1.0] })
            }
            (TerrainKind::Solid, TerrainShape::HalfSpace) => {
                (Layer::Floor, Primitive::HalfSpace { normal: [0.0, 0.0, 1.0] })
            }
            (TerrainKind::Solid, TerrainShape::Primitive(s)) => (Layer::Obstacle, primitive(s)),
        };
        scene.push(SceneShape::new(shape, piece.pose, layer.default_color(), layer));
    }
    let torso = world.model().torso;
    for (link, shape, pose) in world.robot_shapes() {
        let color = if link == torso { TORSO_COLOR } else { ROBOT_COLOR };
        scene.push(SceneShape::new(primitive(&shape), pose, color, Layer::Robot));
    }
    scene
}
