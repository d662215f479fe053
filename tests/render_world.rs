//! Rendering a physics world: the robot's pixels are where its bodies are.

use std::sync::Arc;

use cmsprl::physics::{Terrain, World, WorldOptions};
use cmsprl::report::{Camera, Overlay, render_frame, world_scene};
use cmsprl::robot::RobotModel;

#[test]
fn the_cheetahs_torso_is_drawn_where_the_multibody_has_it() {
    let model = Arc::new(RobotModel::load("cheetah").unwrap());
    let world = World::new(model, Terrain::flat(), WorldOptions::default());
    let camera = Camera::following(0.0);
    let image = render_frame(&world_scene(&world), &camera, &Overlay::none()).unwrap();
    let torso = world.torso_pose().translation.vector;
    // The torso capsule runs along x from -0.5 to 0.5 at z = 0.7.
    for x in [-0.4, 0.0, 0.4] {
        let (px, py) = camera.world_to_pixel(torso.x + x, torso.z);
        let [r, g, b, _] = image.pixel(px as u32, py as u32).unwrap();
        assert!(r > g && r > b, "no robot colour at torso x {x}: {:?}", [r, g, b]);
    }
    // Above the torso there is sky (off the metre grid lines).
    let (px, py) = camera.world_to_pixel(torso.x + 0.25, torso.z + 0.3);
    let [r, g, b, _] = image.pixel(px as u32, py as u32).unwrap();
    assert_eq!([r, g, b], camera.sky, "robot colour above the torso");
}
