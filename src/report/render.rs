//! The side-view software renderer: a scene of 3D primitives, drawn as a camera on the robot's right
//! sees it.
//!
//! # Conventions
//! - **World axes** are the physics ones: x forward (the direction of travel), y to the robot's left,
//!   z up.
//! - **The camera** stands at y = −∞ and looks along +y (as dm_control's side cameras do), projecting
//!   orthographically onto the x–z plane: image x grows with world x (right), image y grows as world z
//!   falls (pixel rows are counted from the top). [`Camera::world_to_pixel`] is the exact mapping.
//! - **Depth**: smaller y is *nearer* the camera. Shapes are drawn with the painter's algorithm on the
//!   y of each shape's centre, farthest (largest y) first, so a near leg covers a far one. Far shapes
//!   are darkened and near ones lightened a little ([`Camera::depth_shade`]) so that both legs of a 3D
//!   robot stay distinguishable when they overlap.
//! - **Layers** come before depth: floors, then lava, obstacles, targets, and the robot last. A hurdle
//!   spans the whole track width, so by depth alone it would hide a robot standing behind its centre;
//!   drawing the robot over the course keeps the robot always visible, which is what a rollout video
//!   is for.
//! - **Primitive axes**: capsules and cylinders run along their *local z* axis. rapier's run along
//!   local y, so a converter appends a −90° turn about x, which carries our z onto rapier's y:
//!   `pose * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -FRAC_PI_2)`. A capsule given by
//!   two world endpoints (rapier's general `Capsule { segment, radius }`) is simplest built with
//!   [`SceneShape::capsule_between`].
//!
//! Each primitive projects to a convex 2D shape (see [`Primitive`]), which the rasteriser fills with
//! anti-aliased edges and a thin darker outline.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use thiserror::Error;

use super::font;
use super::raster::{Canvas, Rgb, Shape2, darken, lighten, rgb};

/// Largest image side accepted, in pixels: far beyond any video frame, small enough that a typo in
/// a size cannot ask for gigabytes.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// Points per end circle when a cylinder's outline is approximated by a polygon.
const CYLINDER_RIM_POINTS: usize = 32;

/// What a shape is in the scene; decides draw order (declaration order = drawing order) and is
/// reported in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Layer {
    Floor,
    Lava,
    Obstacle,
    Target,
    Robot,
}

impl Layer {
    /// A colour for the layer, for callers with no reason to choose their own.
    pub fn default_color(self) -> [u8; 4] {
        match self {
            Layer::Floor => [122, 112, 96, 255],
            Layer::Lava => [235, 84, 24, 255],
            Layer::Obstacle => [128, 134, 150, 255],
            Layer::Target => [40, 180, 70, 255],
            Layer::Robot => [214, 130, 58, 255],
        }
    }
}

/// A 3D shape in its own frame. Lengths are metres and must be finite and ≥ 0.
#[derive(Clone, Debug, PartialEq)]
pub enum Primitive {
    /// The points within `radius` of the segment from (0, 0, −half_length) to (0, 0, +half_length):
    /// the axis is local **z**. Projects exactly to a 2D stadium of the same radius.
    Capsule { half_length: f64, radius: f64 },
    /// A solid cylinder along local **z** from −half_length to +half_length. Projects to the convex
    /// hull of its two end ellipses (drawn as a polygon).
    Cylinder { half_length: f64, radius: f64 },
    /// A sphere at the origin. Projects to a circle.
    Ball { radius: f64 },
    /// A box centred at the origin. Projects to the convex hull of its eight corners.
    Cuboid { half_extents: [f64; 3] },
    /// The convex hull of these points (a mesh). Projects to the 2D hull of their projections.
    ConvexHull { points: std::sync::Arc<[Point3<f64>]> },
    /// The solid on the side of the plane through the origin opposite the local outward `normal`
    /// (rapier's `HalfSpace`): a floor is `normal = [0, 0, 1]` with the pose at the floor height.
    /// Drawn as the ground below its surface line, with metre ticks along that line. A plane that
    /// faces the camera (normal along y) has no side view and is skipped.
    HalfSpace { normal: [f64; 3] },
}

/// One shape placed in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneShape {
    pub shape: Primitive,
    /// Where the shape's own frame sits in the world.
    pub pose: Isometry3<f64>,
    /// sRGB colour and opacity (255 = opaque).
    pub color: [u8; 4],
    pub layer: Layer,
}

impl SceneShape {
    pub fn new(shape: Primitive, pose: Isometry3<f64>, color: [u8; 4], layer: Layer) -> Self {
        SceneShape { shape, pose, color, layer }
    }

    /// A capsule of `radius` around the world segment `a`–`b` (rapier's `Capsule { segment, radius }`
    /// with the collider pose applied to both endpoints).
    pub fn capsule_between(a: Point3<f64>, b: Point3<f64>, radius: f64, color: [u8; 4], layer: Layer) -> Self {
        let axis = b - a;
        // Turn local z onto the segment. A capsule is symmetric end to end, so a segment along −z
        // (where no unique shortest turn exists) and a zero-length one can both keep the identity.
        let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &axis).unwrap_or_else(UnitQuaternion::identity);
        let pose = Isometry3::from_parts(Translation3::from(nalgebra::center(&a, &b).coords), rotation);
        SceneShape { shape: Primitive::Capsule { half_length: axis.norm() / 2.0, radius }, pose, color, layer }
    }

    /// A flat floor whose surface is at world height `z`.
    pub fn floor(z: f64, color: [u8; 4]) -> Self {
        SceneShape {
            shape: Primitive::HalfSpace { normal: [0.0, 0.0, 1.0] },
            pose: Isometry3::translation(0.0, 0.0, z),
            color,
            layer: Layer::Floor,
        }
    }
}

/// Everything to draw in one frame. Plain data: build it from whatever simulator you have.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub shapes: Vec<SceneShape>,
}

impl Scene {
    pub fn new() -> Self {
        Scene::default()
    }

    pub fn push(&mut self, shape: SceneShape) {
        self.shapes.push(shape);
    }
}

/// Where the camera looks and how the picture is laid out.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// World x at the image's horizontal centre: set it to the torso's x each frame to follow it.
    pub center_x: f64,
    /// World z at the image's vertical centre.
    pub center_z: f64,
    /// Depth (world y) drawn unshaded: the plane the robot moves in.
    pub center_y: f64,
    /// Scale of the picture, pixels per metre (> 0).
    pub pixels_per_metre: f64,
    /// Image size in pixels, each side 1..=[`MAX_IMAGE_SIDE`].
    pub width: u32,
    pub height: u32,
    /// Background colour; the ground is drawn by the scene's `HalfSpace` shapes in their own colour.
    pub sky: [u8; 3],
    /// Spacing in metres of the grid that makes motion visible: faint vertical lines over the
    /// background and labelled ticks along each floor. `None` for no grid. Lines that would fall
    /// closer than 4 pixels apart are not drawn.
    pub grid_spacing: Option<f64>,
    /// Shading per metre of depth from `center_y` (≥ 0): a shape this many metres farther is darkened
    /// by that fraction, one nearer lightened by half of it, capped at ±0.5.
    pub depth_shade: f64,
    /// Width of the darker outline around each shape, pixels (≥ 0).
    pub outline_px: f64,
}

impl Default for Camera {
    /// 640 × 360 at 150 px/m (4.3 m × 2.4 m of world), with a floor at z = 0 three quarters down.
    fn default() -> Self {
        Camera {
            center_x: 0.0,
            center_z: 0.6,
            center_y: 0.0,
            pixels_per_metre: 150.0,
            width: 640,
            height: 360,
            sky: [206, 226, 242],
            grid_spacing: Some(1.0),
            depth_shade: 2.0,
            outline_px: 1.0,
        }
    }
}

impl Camera {
    /// The default camera centred on world x = `x` (e.g. the torso's).
    pub fn following(x: f64) -> Self {
        Camera { center_x: x, ..Camera::default() }
    }

    /// The pixel position (x right, y down; pixel (i, j) spans [i, i+1) × [j, j+1)) of the world
    /// point (x, ·, z).
    pub fn world_to_pixel(&self, x: f64, z: f64) -> (f64, f64) {
        let px = (x - self.center_x) * self.pixels_per_metre + self.width as f64 / 2.0;
        let py = self.height as f64 / 2.0 - (z - self.center_z) * self.pixels_per_metre;
        (px, py)
    }

    fn to_pixel(&self, p: &Point3<f64>) -> Vector2<f64> {
        let (x, y) = self.world_to_pixel(p.x, p.z);
        Vector2::new(x, y)
    }

    fn validate(&self) -> Result<(), RenderError> {
        let (width, height) = (self.width, self.height);
        if width == 0 || height == 0 {
            return Err(RenderError::EmptyImage { width, height });
        }
        if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(RenderError::ImageTooLarge { width, height });
        }
        let bad = |field: &'static str, value: f64| Err(RenderError::BadCamera { field, value });
        for (field, value) in [("center_x", self.center_x), ("center_y", self.center_y), ("center_z", self.center_z)] {
            if !value.is_finite() {
                return bad(field, value);
            }
        }
        let spacing = self.grid_spacing.unwrap_or(1.0);
        for (field, value) in [("pixels_per_metre", self.pixels_per_metre), ("grid_spacing", spacing)] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value);
            }
        }
        for (field, value) in [("depth_shade", self.depth_shade), ("outline_px", self.outline_px)] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value);
            }
        }
        Ok(())
    }
}

/// Text drawn in the top-left corner over a translucent panel (e.g. `step 120  score 3  v 1.52 m/s`).
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// Lines separated by '\n'; printable ASCII (anything else draws as '?'). Empty: no overlay.
    pub text: String,
    /// Size of one font pixel in image pixels (≥ 1); glyphs are 5 × 8 font pixels.
    pub scale: u32,
}

impl Default for Overlay {
    fn default() -> Self {
        Overlay { text: String::new(), scale: 2 }
    }
}

impl Overlay {
    /// No overlay.
    pub fn none() -> Self {
        Overlay::default()
    }

    /// `text` at the default size.
    pub fn text(text: impl Into<String>) -> Self {
        Overlay { text: text.into(), ..Overlay::default() }
    }
}

/// An 8-bit RGBA image, row-major with the top row first, 4 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbaImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

impl RgbaImage {
    /// The pixel at column x, row y (0 = top), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 4;
        Some([self.pixels[i], self.pixels[i + 1], self.pixels[i + 2], self.pixels[i + 3]])
    }
}

/// Input the renderer cannot draw.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RenderError {
    #[error("image size {width}x{height} is empty: both sides must be at least 1 pixel")]
    EmptyImage { width: u32, height: u32 },
    #[error("image size {width}x{height} is over the limit of {MAX_IMAGE_SIDE} pixels a side")]
    ImageTooLarge { width: u32, height: u32 },
    #[error("camera {field} = {value} is out of range (must be finite; sizes positive; shading and outline >= 0)")]
    BadCamera { field: &'static str, value: f64 },
    #[error("overlay scale must be at least 1")]
    BadOverlayScale,
    #[error("scene shape {index} ({layer:?}): {problem}")]
    BadShape { index: usize, layer: Layer, problem: String },
}

/// Render one frame of `scene` as `camera` sees it, with `overlay` text on top.
///
/// Cost is proportional to the pixels the shapes cover; a 640 × 360 frame of ~30 shapes takes a
/// few milliseconds.
pub fn render_frame(scene: &Scene, camera: &Camera, overlay: &Overlay) -> Result<RgbaImage, RenderError> {
    camera.validate()?;
    if overlay.scale == 0 {
        return Err(RenderError::BadOverlayScale);
    }

    // Project everything first, so that bad input fails before any drawing work.
    let mut items = Vec::with_capacity(scene.shapes.len());
    for (index, s) in scene.shapes.iter().enumerate() {
        validate_shape(s).map_err(|problem| RenderError::BadShape { index, layer: s.layer, problem })?;
        if let Some(shape2) = project(s, camera) {
            items.push((s, shape2));
        }
    }
    // Layer first, then farthest first. A stable sort keeps the scene's order among equal depths,
    // so planar robots (all at y = 0) draw in the order their shapes were listed.
    items.sort_by(|(a, _), (b, _)| a.layer.cmp(&b.layer).then(b.pose.translation.y.total_cmp(&a.pose.translation.y)));

    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut canvas = Canvas::new(w, h, rgb(camera.sky));
    draw_background_grid(&mut canvas, camera);
    for (s, shape2) in &items {
        let fill = shade_by_depth(rgb([s.color[0], s.color[1], s.color[2]]), s.pose.translation.y, camera);
        let alpha = s.color[3] as f32 / 255.0;
        canvas.fill_shape(shape2, fill, darken(fill, 0.55), alpha, camera.outline_px);
        if let Shape2::HalfPlane { .. } = shape2 {
            draw_floor_ticks(&mut canvas, s, fill, camera);
        }
    }
    draw_overlay(&mut canvas, overlay);

    Ok(RgbaImage { width: camera.width, height: camera.height, pixels: canvas.into_rgba() })
}

/// Why a shape cannot be drawn, as a sentence for [`RenderError::BadShape`].
fn validate_shape(s: &SceneShape) -> Result<(), String> {
    let t = s.pose.translation.vector;
    let q = s.pose.rotation.coords;
    if !(t.iter().all(|v| v.is_finite()) && q.iter().all(|v| v.is_finite())) {
        return Err(format!("pose is not finite (translation {t:?}, rotation {q:?})"));
    }
    let lengths: Vec<(&str, f64)> = match s.shape {
        Primitive::ConvexHull { ref points } => {
            if let Some(p) = points.iter().find(|p| !p.iter().all(|v| v.is_finite())) {
                return Err(format!("hull point {p:?} is not finite"));
            }
            vec![]
        }
        Primitive::Capsule { half_length, radius } | Primitive::Cylinder { half_length, radius } => {
            vec![("half_length", half_length), ("radius", radius)]
        }
        Primitive::Ball { radius } => vec![("radius", radius)],
        Primitive::Cuboid { half_extents: [x, y, z] } => {
            vec![("half_extents.x", x), ("half_extents.y", y), ("half_extents.z", z)]
        }
        Primitive::HalfSpace { normal } => {
            let n = Vector3::from(normal);
            if !(n.iter().all(|v| v.is_finite()) && n.norm() > 1e-12) {
                return Err(format!("half-space normal {normal:?} must be finite and non-zero"));
            }
            vec![]
        }
    };
    for (name, v) in lengths {
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("{name} = {v} must be finite and >= 0"));
        }
    }
    Ok(())
}

/// The shape's side view in pixel coordinates; `None` when it has none (a plane facing the camera).
fn project(s: &SceneShape, camera: &Camera) -> Option<Shape2> {
    let ppm = camera.pixels_per_metre;
    let world = |x: f64, y: f64, z: f64| camera.to_pixel(&(s.pose * Point3::new(x, y, z)));
    let shape = match s.shape {
        Primitive::ConvexHull { ref points } => {
            let projected: Vec<_> = points.iter().map(|p| world(p.x, p.y, p.z)).collect();
            Shape2::convex_hull(&projected)
        }
        Primitive::Ball { radius } => {
            let c = world(0.0, 0.0, 0.0);
            Shape2::Stadium { a: c, b: c, radius: radius * ppm }
        }
        Primitive::Capsule { half_length, radius } => {
            Shape2::Stadium { a: world(0.0, 0.0, -half_length), b: world(0.0, 0.0, half_length), radius: radius * ppm }
        }
        Primitive::Cylinder { half_length, radius } => {
            // Both end circles, sampled; their convex hull is the cylinder's outline from any side.
            let mut rim = Vec::with_capacity(2 * CYLINDER_RIM_POINTS);
            for i in 0..CYLINDER_RIM_POINTS {
                let theta = i as f64 * std::f64::consts::TAU / CYLINDER_RIM_POINTS as f64;
                let (x, y) = (radius * theta.cos(), radius * theta.sin());
                rim.push(world(x, y, -half_length));
                rim.push(world(x, y, half_length));
            }
            Shape2::convex_hull(&rim)
        }
        Primitive::Cuboid { half_extents: [hx, hy, hz] } => {
            let mut corners = Vec::with_capacity(8);
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        corners.push(world(sx * hx, sy * hy, sz * hz));
                    }
                }
            }
            Shape2::convex_hull(&corners)
        }
        Primitive::HalfSpace { normal } => {
            let n = s.pose.rotation * Vector3::from(normal);
            // In pixels the x axis keeps its direction and z flips (rows count downwards).
            let n_px = Vector2::new(n.x, -n.z);
            if n_px.norm() < 1e-9 {
                return None;
            }
            Shape2::HalfPlane { point: world(0.0, 0.0, 0.0), normal: n_px.normalize() }
        }
    };
    Some(shape)
}

/// Darken far shapes and lighten near ones, by their centre's depth from the camera's focus plane.
fn shade_by_depth(color: Rgb, y: f64, camera: &Camera) -> Rgb {
    let t = ((y - camera.center_y) * camera.depth_shade).clamp(-0.5, 0.5) as f32;
    if t >= 0.0 { darken(color, 1.0 - t) } else { lighten(color, -t * 0.5) }
}

/// The grid lines' world x positions in view, or none when they would crowd closer than 4 px.
fn grid_lines_in_view(camera: &Camera) -> Vec<f64> {
    let Some(spacing) = camera.grid_spacing else {
        return Vec::new();
    };
    if spacing * camera.pixels_per_metre < 4.0 {
        return Vec::new();
    }
    let half_width_m = camera.width as f64 / 2.0 / camera.pixels_per_metre;
    // One spacing of margin on each side, so a label centred just off-screen still shows its edge.
    // Counted in f64: a camera far down the track must not overflow an integer.
    let first = ((camera.center_x - half_width_m) / spacing).floor() - 1.0;
    let last = ((camera.center_x + half_width_m) / spacing).ceil() + 1.0;
    let count = (last - first + 1.0) as usize;
    (0..count).map(|i| (first + i as f64) * spacing).collect()
}

/// Faint vertical lines every grid spacing, so motion shows even where there is no floor (Gaps).
fn draw_background_grid(canvas: &mut Canvas, camera: &Camera) {
    let line = darken(rgb(camera.sky), 0.6);
    for x in grid_lines_in_view(camera) {
        let (px, _) = camera.world_to_pixel(x, 0.0);
        canvas.vline(px, 1.0, 0, canvas.height as i64, line, 0.25);
    }
}

/// Ticks hanging below a floor's surface line at each grid line, labelled with the metre they mark.
/// Only for floors that face up (normal within 60° of +z): walls and ceilings get no ticks.
fn draw_floor_ticks(canvas: &mut Canvas, floor: &SceneShape, ground: Rgb, camera: &Camera) {
    let Primitive::HalfSpace { normal } = floor.shape else {
        return;
    };
    let n = floor.pose.rotation * Vector3::from(normal).normalize();
    if n.z < 0.5 {
        return;
    }
    let p = floor.pose.translation.vector;
    let ink = darken(ground, 0.5);
    let spacing = camera.grid_spacing.unwrap_or(0.0);
    let labelled = spacing * camera.pixels_per_metre >= 30.0;
    let whole_metres = spacing.fract() == 0.0;
    for x in grid_lines_in_view(camera) {
        // The surface line n·(q − p) = 0 at this x, solved for z.
        let z = p.z - n.x / n.z * (x - p.x);
        let (px, py) = camera.world_to_pixel(x, z);
        let top = py.round() as i64;
        canvas.vline(px, 2.0, top, top + 8, ink, 0.9);
        if labelled {
            let label = if whole_metres { format!("{x:.0}") } else { format!("{x:.1}") };
            let (tw, _) = font::text_size(&label, 1);
            font::draw_text(canvas, px.round() as i64 - tw as i64 / 2, top + 11, &label, 1, ink);
        }
    }
}

/// The overlay's text in white on a translucent dark panel, top-left.
fn draw_overlay(canvas: &mut Canvas, overlay: &Overlay) {
    if overlay.text.is_empty() {
        return;
    }
    let scale = overlay.scale as usize;
    let (tw, th) = font::text_size(&overlay.text, scale);
    let (margin, pad) = (6_i64, 2 * scale as i64);
    let (x1, y1) = (margin + 2 * pad + tw as i64, margin + 2 * pad + th as i64);
    canvas.fill_rect(margin, margin, x1, y1, [0.0; 3], 0.45);
    font::draw_text(canvas, margin + pad, margin + pad, &overlay.text, scale, [1.0; 3]);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball_at(x: f64, y: f64, z: f64, radius: f64, color: [u8; 4]) -> SceneShape {
        SceneShape::new(Primitive::Ball { radius }, Isometry3::translation(x, y, z), color, Layer::Robot)
    }

    #[test]
    fn world_to_pixel_puts_the_centre_mid_image_and_z_up() {
        let cam = Camera { center_x: 2.0, center_z: 1.0, ..Camera::default() };
        assert_eq!(cam.world_to_pixel(2.0, 1.0), (320.0, 180.0));
        let (px, py) = cam.world_to_pixel(3.0, 2.0);
        assert_eq!((px, py), (320.0 + 150.0, 180.0 - 150.0));
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let scene = Scene::new();
        let zero = Camera { width: 0, ..Camera::default() };
        assert!(matches!(render_frame(&scene, &zero, &Overlay::none()), Err(RenderError::EmptyImage { .. })));
        let huge = Camera { height: MAX_IMAGE_SIDE + 1, ..Camera::default() };
        assert!(matches!(render_frame(&scene, &huge, &Overlay::none()), Err(RenderError::ImageTooLarge { .. })));
        for cam in [
            Camera { pixels_per_metre: 0.0, ..Camera::default() },
            Camera { center_x: f64::NAN, ..Camera::default() },
            Camera { grid_spacing: Some(-1.0), ..Camera::default() },
            Camera { outline_px: -1.0, ..Camera::default() },
        ] {
            assert!(matches!(render_frame(&scene, &cam, &Overlay::none()), Err(RenderError::BadCamera { .. })));
        }
        let zero_scale = Overlay { text: "x".into(), scale: 0 };
        assert_eq!(render_frame(&scene, &Camera::default(), &zero_scale), Err(RenderError::BadOverlayScale));

        let mut bad = Scene::new();
        bad.push(ball_at(0.0, 0.0, 0.0, 0.1, [255; 4]));
        bad.push(ball_at(0.0, 0.0, 0.0, -0.1, [255; 4]));
        let err = render_frame(&bad, &Camera::default(), &Overlay::none()).unwrap_err();
        assert!(matches!(err, RenderError::BadShape { index: 1, .. }), "{err}");
        let mut nan = Scene::new();
        nan.push(ball_at(f64::NAN, 0.0, 0.0, 0.1, [255; 4]));
        assert!(render_frame(&nan, &Camera::default(), &Overlay::none()).is_err());
    }

    #[test]
    fn zero_outline_and_zero_shading_are_allowed() {
        let cam = Camera { outline_px: 0.0, depth_shade: 0.0, grid_spacing: None, ..Camera::default() };
        assert!(render_frame(&Scene::new(), &cam, &Overlay::none()).is_ok());
    }

    #[test]
    fn near_shapes_are_lighter_than_far_ones() {
        let cam = Camera::default();
        let base = [0.5, 0.5, 0.5];
        let near = shade_by_depth(base, -0.1, &cam);
        let far = shade_by_depth(base, 0.1, &cam);
        assert!(near[0] > base[0] && far[0] < base[0], "near {near:?} far {far:?}");
    }

    #[test]
    fn capsule_between_puts_its_ends_on_the_given_points() {
        let (a, b) = (Point3::new(0.2, -0.1, 0.3), Point3::new(-0.4, 0.5, 1.1));
        let s = SceneShape::capsule_between(a, b, 0.05, [0; 4], Layer::Robot);
        let Primitive::Capsule { half_length, radius } = s.shape else { panic!("not a capsule") };
        assert_eq!(radius, 0.05);
        let ends = [s.pose * Point3::new(0.0, 0.0, -half_length), s.pose * Point3::new(0.0, 0.0, half_length)];
        assert!((ends[0] - a).norm() < 1e-12 && (ends[1] - b).norm() < 1e-12, "{ends:?}");
        // Degenerate directions do not fail: straight down, and a single point.
        let down = SceneShape::capsule_between(b, b - Vector3::z(), 0.05, [0; 4], Layer::Robot);
        assert!(down.pose.rotation.coords.iter().all(|v| v.is_finite()));
        let point = SceneShape::capsule_between(a, a, 0.05, [0; 4], Layer::Robot);
        assert!(matches!(point.shape, Primitive::Capsule { half_length: 0.0, .. }));
    }

    #[test]
    fn a_plane_facing_the_camera_is_skipped() {
        let s = SceneShape::new(
            Primitive::HalfSpace { normal: [0.0, 1.0, 0.0] },
            Isometry3::identity(),
            [0, 0, 0, 255],
            Layer::Floor,
        );
        assert!(project(&s, &Camera::default()).is_none());
    }
}
