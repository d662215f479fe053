//! A synthetic rollout through the renderer: a walking stick figure of capsules passes hurdles, a
//! limbo bar and a lava strip over 60 frames. No physics: the poses come from a made-up gait.
//!
//! Run with `cargo run --release --example render_demo`; writes `runs/render_demo/demo.gif` and one
//! still, `runs/render_demo/frame_030.png`, and prints the time per frame.

use std::error::Error;
use std::f64::consts::{FRAC_PI_2, TAU};
use std::time::Instant;

use cmsprl::report::gif::{GifOptions, GifWriter, write_png};
use cmsprl::report::{Camera, Layer, Overlay, Primitive, Scene, SceneShape, render_frame};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

const FRAMES: usize = 60;
const DT: f64 = 0.05; // seconds between frames
const SPEED: f64 = 1.5; // m/s
const START_X: f64 = -0.5;
const HURDLES_X: [f64; 2] = [1.2, 5.0];

/// Two-segment limb hanging from `root` at depth `y`: upper angle from straight down, then the
/// lower segment bent back by `bend`. Returns the two capsules.
fn limb(root: Point3<f64>, y: f64, angle: f64, bend: f64, len: f64, radius: f64, color: [u8; 4]) -> [SceneShape; 2] {
    let root = Point3::new(root.x, y, root.z);
    let joint = root + Vector3::new(angle.sin(), 0.0, -angle.cos()) * len;
    let lower = angle - bend;
    let end = joint + Vector3::new(lower.sin(), 0.0, -lower.cos()) * len;
    [
        SceneShape::capsule_between(root, joint, radius, color, Layer::Robot),
        SceneShape::capsule_between(joint, end, radius * 0.85, color, Layer::Robot),
    ]
}

/// The stick figure at time t: torso, head, two legs and two arms, swinging in opposite phase.
fn figure(t: f64) -> Vec<SceneShape> {
    let x = START_X + SPEED * t;
    let body = [214, 130, 58, 255];
    let hip = Point3::new(x, 0.0, 0.95);
    let shoulder = Point3::new(x + 0.06, 0.0, 1.45);
    let mut shapes = vec![
        SceneShape::capsule_between(hip, shoulder, 0.07, body, Layer::Robot),
        SceneShape::new(
            Primitive::Ball { radius: 0.1 },
            Isometry3::translation(shoulder.x + 0.03, 0.0, shoulder.z + 0.18),
            body,
            Layer::Robot,
        ),
    ];
    let phase = TAU * 1.4 * t;
    // Far side (y > 0) with phase 0, near side (y < 0) half a cycle later.
    for (y, offset) in [(0.1, 0.0), (-0.1, std::f64::consts::PI)] {
        let s = (phase + offset).sin();
        let knee_bend = 0.7 * (phase + offset + FRAC_PI_2).sin().max(0.0);
        shapes.extend(limb(hip, y, 0.45 * s, knee_bend, 0.45, 0.05, body));
        // Arms swing against the leg on the same side; elbows bend forward (negative bend).
        shapes.extend(limb(shoulder, 1.8 * y, -0.4 * s, -0.4, 0.3, 0.035, body));
    }
    shapes
}

/// The fixed course: floor, hurdles, a limbo bar, a lava strip and a target.
fn course() -> Vec<SceneShape> {
    let mut shapes = vec![SceneShape::floor(0.0, Layer::Floor.default_color())];
    for hx in HURDLES_X {
        shapes.push(SceneShape::new(
            Primitive::Cuboid { half_extents: [0.05, 1.0, 0.15] },
            Isometry3::translation(hx, 0.0, 0.15),
            Layer::Obstacle.default_color(),
            Layer::Obstacle,
        ));
    }
    // A limbo bar across the track: a capsule along y (our capsules run along local z, so turn it).
    let across = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    shapes.push(SceneShape::new(
        Primitive::Capsule { half_length: 1.0, radius: 0.04 },
        Isometry3::from_parts(Translation3::new(2.4, 0.0, 1.75), across),
        Layer::Obstacle.default_color(),
        Layer::Obstacle,
    ));
    // Lava with its top 5 cm below the floor surface, as in the Gaps task.
    shapes.push(SceneShape::new(
        Primitive::Cuboid { half_extents: [0.4, 1.0, 0.1] },
        Isometry3::translation(3.4, 0.0, -0.15),
        Layer::Lava.default_color(),
        Layer::Lava,
    ));
    let mut target = Layer::Target.default_color();
    target[3] = 180; // a little see-through: it marks a place, it is not a body
    shapes.push(SceneShape::new(
        Primitive::Ball { radius: 0.08 },
        Isometry3::translation(6.2, 0.0, 0.4),
        target,
        Layer::Target,
    ));
    shapes
}

fn main() -> Result<(), Box<dyn Error>> {
    let out_dir = std::path::Path::new("runs/render_demo");
    let course = course();
    let options = GifOptions { frame_delay_s: DT, ..GifOptions::default() };
    let camera = Camera::default();
    let mut gif = GifWriter::create(out_dir.join("demo.gif"), camera.width, camera.height, &options)?;

    let (mut render_s, mut encode_s) = (0.0, 0.0);
    for step in 0..FRAMES {
        let t = step as f64 * DT;
        let torso_x = START_X + SPEED * t;
        let scene = Scene { shapes: course.iter().cloned().chain(figure(t)).collect() };
        let score = HURDLES_X.iter().filter(|&&hx| torso_x > hx).count();
        let overlay = Overlay::text(format!("step {step}  score {score}  v {SPEED:.2} m/s"));

        let start = Instant::now();
        let frame = render_frame(&scene, &Camera { center_x: torso_x, ..camera.clone() }, &overlay)?;
        render_s += start.elapsed().as_secs_f64();
        let start = Instant::now();
        gif.add_frame(&frame)?;
        encode_s += start.elapsed().as_secs_f64();
        if step == 30 {
            write_png(out_dir.join("frame_030.png"), &frame)?;
        }
    }
    let path = gif.finish()?;
    let per = |s: f64| s * 1000.0 / FRAMES as f64;
    println!("wrote {} and {}", path.display(), out_dir.join("frame_030.png").display());
    println!(
        "{} shapes, {}x{}: render {:.2} ms/frame, GIF encode {:.2} ms/frame",
        course.len() + figure(0.0).len(),
        camera.width,
        camera.height,
        per(render_s),
        per(encode_s)
    );
    Ok(())
}
