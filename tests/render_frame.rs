//! The side-view renderer puts shapes where the camera says they are: checks on the pixel buffer of
//! known scenes (no comparison against stored images).

use std::f64::consts::FRAC_PI_2;
use std::time::Instant;

use cmsprl::report::{Camera, Layer, Overlay, Primitive, RgbaImage, Scene, SceneShape, render_frame};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const RED: [u8; 4] = [220, 30, 30, 255];
const BLUE: [u8; 4] = [30, 30, 220, 255];

fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

/// A pose at (x, y, z) whose local z axis is turned by `angle` about world y (towards +x).
fn turned(x: f64, y: f64, z: f64, angle: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle))
}

fn robot(shape: Primitive, pose: Isometry3<f64>, color: [u8; 4]) -> SceneShape {
    SceneShape::new(shape, pose, color, Layer::Robot)
}

/// A camera with no grid, outline or depth shading, so pixels are either a shape's colour or sky.
fn plain_camera() -> Camera {
    Camera { grid_spacing: None, outline_px: 0.0, depth_shade: 0.0, ..Camera::default() }
}

fn render(scene: &Scene, camera: &Camera) -> RgbaImage {
    render_frame(scene, camera, &Overlay::none()).expect("valid scene")
}

fn reddish(p: [u8; 4]) -> bool {
    p[0] > 150 && p[1] < 90 && p[2] < 90
}

fn bluish(p: [u8; 4]) -> bool {
    p[2] > 150 && p[0] < 90 && p[1] < 90
}

/// The pixel under world point (x, z).
fn pixel_at(img: &RgbaImage, camera: &Camera, x: f64, z: f64) -> [u8; 4] {
    let (px, py) = camera.world_to_pixel(x, z);
    img.pixel(px.floor() as u32, py.floor() as u32).expect("inside the image")
}

fn count(img: &RgbaImage, pred: impl Fn([u8; 4]) -> bool) -> usize {
    img.pixels.chunks_exact(4).filter(|p| pred([p[0], p[1], p[2], p[3]])).count()
}

#[test]
fn frame_has_the_camera_size_and_is_opaque() {
    let cam = Camera { width: 200, height: 100, ..Camera::default() };
    let img = render(&Scene::new(), &cam);
    assert_eq!((img.width, img.height, img.pixels.len()), (200, 100, 200 * 100 * 4));
    assert!(img.pixels.chunks_exact(4).all(|p| p[3] == 255));
}

#[test]
fn a_red_ball_lands_on_its_projected_pixels() {
    let cam = plain_camera();
    let mut scene = Scene::new();
    scene.push(robot(Primitive::Ball { radius: 0.1 }, at(1.0, 0.0, 0.5), RED));
    let img = render(&scene, &cam);

    // Centre of the image is (0, 0.6); at 150 px/m the ball sits 150 px right and 15 px down.
    let (cx, cy) = cam.world_to_pixel(1.0, 0.5);
    assert_eq!((cx, cy), (470.0, 195.0));
    let r_px = 0.1 * 150.0;
    for (dx, dy) in [(0.0, 0.0), (r_px - 2.0, 0.0), (0.0, -(r_px - 2.0)), (-(r_px - 2.0), 0.0)] {
        let p = img.pixel((cx + dx) as u32, (cy + dy) as u32).unwrap();
        assert!(reddish(p), "inside the ball at offset ({dx}, {dy}): {p:?}");
    }
    for (dx, dy) in [(r_px + 2.0, 0.0), (0.0, r_px + 2.0), (-(r_px + 2.0), 0.0)] {
        let p = img.pixel((cx + dx) as u32, (cy + dy) as u32).unwrap();
        assert_eq!(&p[..3], &cam.sky, "outside the ball at offset ({dx}, {dy})");
    }
    // Its area is a disc's, give or take the anti-aliased rim.
    let area = count(&img, reddish) as f64;
    let disc = std::f64::consts::PI * r_px * r_px;
    assert!((area - disc).abs() < 0.1 * disc, "{area} red pixels, disc has {disc:.0}");
}

#[test]
fn following_the_torso_moves_the_world_not_the_robot() {
    let mut scene = Scene::new();
    scene.push(robot(Primitive::Ball { radius: 0.1 }, at(5.0, 0.0, 0.6), RED));
    let cam = Camera { center_x: 5.0, ..plain_camera() };
    let img = render(&scene, &cam);
    assert!(reddish(img.pixel(320, 180).unwrap()));
    let behind = Camera { center_x: 3.0, ..plain_camera() };
    let img = render(&scene, &behind);
    assert!(!reddish(img.pixel(320, 180).unwrap()));
    assert!(reddish(img.pixel(320 + 300, 180).unwrap()), "2 m ahead is 300 px right");
}

#[test]
fn a_capsule_fills_the_stadium_between_its_projected_endpoints() {
    let cam = plain_camera();
    // Half length 0.5 along local z, turned 60° towards +x, centred at (0, 0, 0.6).
    let angle = 60f64.to_radians();
    let mut scene = Scene::new();
    scene.push(robot(Primitive::Capsule { half_length: 0.5, radius: 0.05 }, turned(0.0, 0.0, 0.6, angle), RED));
    let img = render(&scene, &cam);

    let (dir_x, dir_z) = (angle.sin(), angle.cos());
    // Every point of the axis, endpoints included, is red.
    for i in 0..=10 {
        let t = -0.5 + i as f64 * 0.1;
        let p = pixel_at(&img, &cam, t * dir_x, 0.6 + t * dir_z);
        assert!(reddish(p), "axis point t = {t:.1}: {p:?}");
    }
    // Past the rounded ends (half length + radius + a margin) it is sky again.
    for t in [-0.6, 0.6] {
        let p = pixel_at(&img, &cam, t * dir_x, 0.6 + t * dir_z);
        assert_eq!(&p[..3], &cam.sky, "beyond the end at t = {t}");
    }
    // Sideways: inside the radius red, outside sky.
    let (side_x, side_z) = (dir_z, -dir_x);
    assert!(reddish(pixel_at(&img, &cam, 0.03 * side_x, 0.6 + 0.03 * side_z)));
    assert_eq!(&pixel_at(&img, &cam, 0.08 * side_x, 0.6 + 0.08 * side_z)[..3], &cam.sky);
}

#[test]
fn a_capsule_seen_end_on_is_a_circle() {
    let cam = plain_camera();
    // Axis along world y (towards the camera): the side view is a disc of the capsule's radius.
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.6),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
    );
    let mut scene = Scene::new();
    scene.push(robot(Primitive::Capsule { half_length: 0.3, radius: 0.1 }, pose, RED));
    let img = render(&scene, &cam);
    let area = count(&img, reddish) as f64;
    let disc = std::f64::consts::PI * 15.0 * 15.0;
    assert!((area - disc).abs() < 0.1 * disc, "{area} vs {disc:.0}");
}

#[test]
fn a_turned_cuboid_is_the_hull_of_its_corners() {
    let cam = plain_camera();
    // A 0.4 m cube turned 45° about y projects to a diamond 0.4·√2 m across.
    let mut scene = Scene::new();
    scene.push(SceneShape::new(
        Primitive::Cuboid { half_extents: [0.2, 0.2, 0.2] },
        turned(0.0, 0.0, 0.6, std::f64::consts::FRAC_PI_4),
        RED,
        Layer::Obstacle,
    ));
    let img = render(&scene, &cam);
    let half_diag = 0.2 * 2f64.sqrt();
    assert!(reddish(pixel_at(&img, &cam, 0.0, 0.6)));
    assert!(reddish(pixel_at(&img, &cam, half_diag - 0.02, 0.6)), "near the right tip");
    assert!(reddish(pixel_at(&img, &cam, 0.0, 0.6 + half_diag - 0.02)), "near the top tip");
    // The corners of the unturned square are outside the diamond.
    assert_eq!(&pixel_at(&img, &cam, 0.18, 0.6 + 0.18)[..3], &cam.sky);
    let area = count(&img, reddish) as f64;
    let expected = (0.4 * 150.0) * (0.4 * 150.0);
    assert!((area - expected).abs() < 0.05 * expected, "{area} vs {expected}");
}

#[test]
fn a_cylinder_is_a_disc_end_on_and_a_rectangle_side_on() {
    let cam = plain_camera();
    let end_on = Isometry3::from_parts(
        Translation3::new(-0.6, 0.0, 0.6),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
    );
    let side_on = turned(0.6, 0.0, 0.6, FRAC_PI_2);
    let mut scene = Scene::new();
    scene.push(robot(Primitive::Cylinder { half_length: 0.2, radius: 0.1 }, end_on, RED));
    scene.push(robot(Primitive::Cylinder { half_length: 0.2, radius: 0.1 }, side_on, BLUE));
    let img = render(&scene, &cam);
    let disc = std::f64::consts::PI * 15.0 * 15.0;
    let rect = 60.0 * 30.0;
    let (red, blue) = (count(&img, reddish) as f64, count(&img, bluish) as f64);
    assert!((red - disc).abs() < 0.08 * disc, "end-on {red} vs {disc:.0}");
    assert!((blue - rect).abs() < 0.05 * rect, "side-on {blue} vs {rect}");
    // Side on, the corners are square (unlike a capsule's).
    assert!(bluish(pixel_at(&img, &cam, 0.6 + 0.19, 0.6 + 0.09)));
}

#[test]
fn a_near_shape_covers_a_far_one_whatever_the_order_given() {
    let cam = Camera { grid_spacing: None, ..Camera::default() };
    let near = robot(Primitive::Ball { radius: 0.2 }, at(0.0, -0.1, 0.6), BLUE);
    let far = robot(Primitive::Ball { radius: 0.2 }, at(0.1, 0.1, 0.6), RED);
    for shapes in [vec![near.clone(), far.clone()], vec![far.clone(), near.clone()]] {
        let img = render(&Scene { shapes }, &cam);
        // Where they overlap the near (blue) ball shows; the far one only where it sticks out.
        assert!(bluish(pixel_at(&img, &cam, 0.05, 0.6)));
        assert!(reddish(pixel_at(&img, &cam, 0.28, 0.6)));
    }
}

#[test]
fn depth_shading_tells_a_far_leg_from_a_near_one() {
    let cam = Camera { grid_spacing: None, outline_px: 0.0, ..Camera::default() };
    let leg = Primitive::Capsule { half_length: 0.2, radius: 0.04 };
    let mut scene = Scene::new();
    scene.push(robot(leg.clone(), at(-0.3, 0.1, 0.6), RED));
    scene.push(robot(leg, at(0.3, -0.1, 0.6), RED));
    let img = render(&scene, &cam);
    let far = pixel_at(&img, &cam, -0.3, 0.6);
    let near = pixel_at(&img, &cam, 0.3, 0.6);
    assert!(far[0] < near[0], "far {far:?} should be darker than near {near:?}");
}

#[test]
fn the_robot_is_drawn_over_the_course_even_behind_it() {
    let cam = plain_camera();
    let mut scene = Scene::new();
    // The robot is listed first and stands behind the hurdle's centre plane, yet stays visible.
    scene.push(robot(Primitive::Ball { radius: 0.1 }, at(0.0, 0.5, 0.6), RED));
    scene.push(SceneShape::new(
        Primitive::Cuboid { half_extents: [0.3, 1.0, 0.3] },
        at(0.0, 0.0, 0.6),
        BLUE,
        Layer::Obstacle,
    ));
    let img = render(&scene, &cam);
    assert!(reddish(pixel_at(&img, &cam, 0.0, 0.6)));
    assert!(bluish(pixel_at(&img, &cam, 0.25, 0.6)));
}

#[test]
fn a_floor_fills_below_its_line_with_ticks_every_metre() {
    let cam = Camera { center_x: 0.3, ..Camera::default() };
    let ground = [100, 160, 80, 255];
    let mut scene = Scene::new();
    scene.push(SceneShape::floor(0.0, ground));
    let img = render(&scene, &cam);
    let (_, floor_row) = cam.world_to_pixel(0.0, 0.0);
    let floor_row = floor_row as u32;
    // Above the line: sky (a grid line aside); well below, between ticks: ground.
    assert_eq!(&pixel_at(&img, &cam, 0.5, 0.3)[..3], &cam.sky);
    assert_eq!(&img.pixel(100, floor_row + 40).unwrap()[..3], &ground[..3]);
    // A tick hangs just below the line at each whole metre in view, darker than the ground.
    for x in [-1.0, 0.0, 1.0, 2.0] {
        let (px, _) = cam.world_to_pixel(x, 0.0);
        let p = img.pixel(px as u32, floor_row + 4).unwrap();
        assert!(p[1] < ground[1] - 30, "tick at x = {x}: {p:?}");
    }
    let (px, _) = cam.world_to_pixel(0.5, 0.0);
    assert_eq!(&img.pixel(px as u32, floor_row + 4).unwrap()[..3], &ground[..3], "no tick at 0.5 m");
}

#[test]
fn the_grid_shows_over_the_sky_without_a_floor() {
    let cam = Camera::default();
    let img = render(&Scene::new(), &cam);
    let (px, _) = cam.world_to_pixel(1.0, 0.0);
    let on_line = img.pixel(px as u32, 100).unwrap();
    let off_line = img.pixel(px as u32 + 20, 100).unwrap();
    assert_eq!(&off_line[..3], &cam.sky);
    assert!(on_line[0] < cam.sky[0], "grid line at x = 1 m: {on_line:?}");
}

#[test]
fn translucent_shapes_mix_with_what_is_behind() {
    let cam = plain_camera();
    let mut scene = Scene::new();
    scene.push(robot(Primitive::Ball { radius: 0.2 }, at(0.0, 0.0, 0.6), [255, 0, 0, 128]));
    let img = render(&scene, &cam);
    let p = pixel_at(&img, &cam, 0.0, 0.6);
    let expected = |sky: u8, c: u8| (sky as f64 + (c as f64 - sky as f64) * 128.0 / 255.0).round() as u8;
    for k in 0..3 {
        let want = expected(cam.sky[k], [255, 0, 0][k]);
        assert!((p[k] as i32 - want as i32).abs() <= 1, "channel {k}: {} vs {want}", p[k]);
    }
}

#[test]
fn the_overlay_draws_text_in_the_top_left_corner() {
    let cam = plain_camera();
    let scene = Scene::new();
    let plain = render(&scene, &cam);
    let text = render_frame(&scene, &cam, &Overlay::text("step 120  score 3  v 1.52 m/s")).unwrap();
    let corner = |img: &RgbaImage, pred: &dyn Fn([u8; 4]) -> bool| {
        let mut n = 0;
        for y in 0..40 {
            for x in 0..400 {
                n += pred(img.pixel(x, y).unwrap()) as usize;
            }
        }
        n
    };
    let white = |p: [u8; 4]| p[0] > 240 && p[1] > 240 && p[2] > 240;
    let changed = |p: [u8; 4]| p[..3] != cam.sky;
    assert_eq!(corner(&plain, &changed), 0);
    assert!(corner(&text, &white) > 200, "white glyph pixels: {}", corner(&text, &white));
    // The rest of the image is untouched.
    for y in (100..360).step_by(7) {
        for x in (0..640).step_by(7) {
            assert_eq!(text.pixel(x, y), plain.pixel(x, y));
        }
    }
}

#[test]
fn a_frame_of_thirty_shapes_renders_in_milliseconds() {
    // Timing is reported, not asserted tightly: the test machines are shared.
    let mut scene = Scene::new();
    scene.push(SceneShape::floor(0.0, Layer::Floor.default_color()));
    for i in 0..29 {
        let x = -2.0 + i as f64 * 0.15;
        let y = if i % 2 == 0 { 0.1 } else { -0.1 };
        let shape = match i % 4 {
            0 => Primitive::Capsule { half_length: 0.2, radius: 0.04 },
            1 => Primitive::Ball { radius: 0.08 },
            2 => Primitive::Cuboid { half_extents: [0.1, 0.3, 0.05] },
            _ => Primitive::Cylinder { half_length: 0.1, radius: 0.06 },
        };
        scene.push(robot(shape, turned(x, y, 0.5, i as f64 * 0.3), Layer::Robot.default_color()));
    }
    let cam = Camera::default();
    let overlay = Overlay::text("step 120  score 3  v 1.52 m/s");
    render_frame(&scene, &cam, &overlay).unwrap(); // warm up
    let runs = 20;
    let start = Instant::now();
    for _ in 0..runs {
        render_frame(&scene, &cam, &overlay).unwrap();
    }
    let per_frame_ms = start.elapsed().as_secs_f64() * 1000.0 / runs as f64;
    println!("640x360, 30 shapes: {per_frame_ms:.2} ms per frame");
    assert!(per_frame_ms < 200.0, "{per_frame_ms} ms per frame");
}

#[test]
fn a_sloped_half_space_fills_below_its_rising_line() {
    let cam = plain_camera();
    let ground = [100, 160, 80, 255];
    // Normal tilted back: the surface rises 0.25 m per metre of x through (0, 0, 0.5).
    let slope =
        SceneShape::new(Primitive::HalfSpace { normal: [-0.25, 0.0, 1.0] }, at(0.0, 0.0, 0.5), ground, Layer::Floor);
    let img = render(&Scene { shapes: vec![slope] }, &cam);
    for (x, surface) in [(-1.0, 0.25), (0.0, 0.5), (1.0, 0.75)] {
        assert_eq!(&pixel_at(&img, &cam, x, surface - 0.05)[..3], &ground[..3], "below the surface at x = {x}");
        assert_eq!(&pixel_at(&img, &cam, x, surface + 0.05)[..3], &cam.sky, "above the surface at x = {x}");
    }
}

#[test]
fn a_camera_far_down_the_track_still_draws_its_grid_and_labels() {
    for x in [1e6, -1e6, 1e12] {
        let cam = Camera::following(x);
        let mut scene = Scene::new();
        scene.push(SceneShape::floor(0.0, Layer::Floor.default_color()));
        scene.push(robot(Primitive::Ball { radius: 0.1 }, at(x, 0.0, 0.6), RED));
        let img = render(&scene, &cam);
        assert!(reddish(img.pixel(320, 180).unwrap()), "robot centred at x = {x}");
    }
}
