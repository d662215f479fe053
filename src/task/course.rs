//! Courses: a task's obstacles generated from the episode's seed for the whole course, as terrain
//! pieces (fixed colliders), plus what the reward and the task features need to know about them
//! (the x positions that count as progress, the next obstacle's size). What a piece means to the
//! task (`TerrainKind`: solid, lava, wall) is defined here and travels through physics as the
//! piece's opaque tag.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::config::{MAX_OBSTACLES, Range, Spacing, TaskKind, TaskSpec};
use crate::physics::{Terrain, TerrainPiece, TerrainShape, TerrainTag};
use crate::robot::Shape;

/// Where the course extends along x (docs/tasks.md "The course": x ∈ [−8, 192]; the floor is a half-space).
const FLOOR_START: f64 = -8.0;
const FLOOR_END: f64 = 192.0;
const WALL_HEIGHT: f64 = 2.0;
const WALL_HALF_THICKNESS: f64 = 0.1;

/// What a terrain piece means to a task. Physics only stores and reports its tag (`tag`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TerrainKind {
    /// Ground and obstacles (and what an untagged piece, like `Terrain::flat`'s floor, is).
    Solid,
    /// Solid, and touching it ends a task episode (`RobotSim::control_step` reports it).
    Lava,
    /// Solid, bounding the course (not drawn: a side wall would hide the side view).
    Wall,
}

impl TerrainKind {
    /// The tag a piece of this kind carries.
    pub const fn tag(self) -> TerrainTag {
        match self {
            TerrainKind::Solid => TerrainTag::UNTAGGED,
            TerrainKind::Lava => TerrainTag(1),
            TerrainKind::Wall => TerrainTag(2),
        }
    }

    /// The kind a tag stands for; tags the tasks never use are solid ground.
    pub fn from_tag(tag: TerrainTag) -> TerrainKind {
        [TerrainKind::Lava, TerrainKind::Wall].into_iter().find(|k| k.tag() == tag).unwrap_or(TerrainKind::Solid)
    }

    /// The kind of a terrain piece.
    pub fn of(piece: &TerrainPiece) -> TerrainKind {
        TerrainKind::from_tag(piece.tag)
    }
}

/// A generated course.
#[derive(Clone, Debug, PartialEq)]
pub struct Course {
    pub terrain: Terrain,
    pub layout: Layout,
}

/// What the reward and features need of the obstacles.
#[derive(Clone, Debug, PartialEq)]
pub enum Layout {
    /// Hurdles at `xs` with box half-heights `heights`.
    Hurdles { xs: Vec<f64>, heights: Vec<f64> },
    /// Bars at `xs` with their bottoms at `bottoms`.
    Limbos { xs: Vec<f64>, bottoms: Vec<f64> },
    /// Gaps start at `gap_starts[i]`; the platform after each starts at `platform_starts[i]`.
    Gaps { gap_starts: Vec<f64>, platform_starts: Vec<f64> },
    /// Step centres, in the order they are passed (up, then down), and each step's [x0, x1, top].
    Stairs { centres: Vec<f64>, steps: Vec<[f64; 3]> },
    /// Flat ground: the task lives in its targets (V-track, Goals).
    Flat,
}

impl Layout {
    /// The x positions whose passing counts as progress (sorted).
    pub fn progress_marks(&self) -> &[f64] {
        match self {
            Layout::Hurdles { xs, .. } | Layout::Limbos { xs, .. } => xs,
            Layout::Gaps { platform_starts, .. } => platform_starts,
            Layout::Stairs { centres, .. } => centres,
            Layout::Flat => &[],
        }
    }

    /// Number of marks behind `x` (docs/tasks.md "Progress": the obstacle x-positions behind the torso).
    pub fn progress(&self, x: f64) -> usize {
        self.progress_marks().partition_point(|&m| m < x)
    }
}

fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    if r[0] == r[1] { r[0] } else { rng.random_range(r[0]..=r[1]) }
}

fn spaced_marks(rng: &mut ChaCha8Rng, s: &Spacing) -> Vec<f64> {
    let mut xs = Vec::new();
    let mut x = s.first_base + uniform(rng, s.spacing);
    // The file's check bounds the count; the loop's own bound keeps that promise by construction.
    while x <= s.course_end && xs.len() < MAX_OBSTACLES {
        xs.push(x);
        x += uniform(rng, s.spacing);
    }
    xs
}

fn piece(shape: Shape, x: f64, y: f64, z: f64, kind: TerrainKind) -> TerrainPiece {
    TerrainPiece { shape: TerrainShape::Primitive(shape), pose: Isometry3::translation(x, y, z), tag: kind.tag() }
}

fn slab(x0: f64, x1: f64, top: f64, thickness: f64, half_y: f64, kind: TerrainKind) -> TerrainPiece {
    let shape = Shape::Box { half_extents: Vector3::new((x1 - x0) / 2.0, half_y, thickness / 2.0) };
    TerrainPiece {
        shape: TerrainShape::Primitive(shape),
        pose: Isometry3::translation((x0 + x1) / 2.0, 0.0, top - thickness / 2.0),
        tag: kind.tag(),
    }
}

impl Course {
    /// Generates the course of `spec` from `rng`; `walls` adds the corridor walls (3D robots).
    pub fn generate(spec: &TaskSpec, rng: &mut ChaCha8Rng, walls: bool) -> Course {
        let floor =
            TerrainPiece { shape: TerrainShape::HalfSpace, pose: Isometry3::identity(), tag: TerrainKind::Solid.tag() };
        let mut pieces = Vec::new();
        let layout = match &spec.kind {
            TaskKind::Hurdles(h) => {
                pieces.push(floor);
                let xs = spaced_marks(rng, &h.layout);
                let heights: Vec<f64> = xs.iter().map(|_| uniform(rng, h.height)).collect();
                for (&x, &hh) in xs.iter().zip(&heights) {
                    let shape = Shape::Box { half_extents: Vector3::new(h.half_size_x, h.half_size_y, hh) };
                    pieces.push(piece(shape, x, 0.0, hh / 2.0 + 0.01, TerrainKind::Solid));
                }
                Layout::Hurdles { xs, heights }
            }
            TaskKind::Limbos(l) => {
                pieces.push(floor);
                let xs = spaced_marks(rng, &l.layout);
                let bottoms: Vec<f64> = xs.iter().map(|_| uniform(rng, l.bottom)).collect();
                for (&x, &b) in xs.iter().zip(&bottoms) {
                    let bar = Shape::Capsule { radius: l.radius, half_length: l.half_length_y };
                    // Capsules run along local z: turn the bar to lie along y.
                    let rotation = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
                    let pose = Isometry3::from_parts(Vector3::new(x, 0.0, b + l.radius).into(), rotation);
                    pieces.push(TerrainPiece {
                        shape: TerrainShape::Primitive(bar),
                        pose,
                        tag: TerrainKind::Solid.tag(),
                    });
                }
                Layout::Limbos { xs, bottoms }
            }
            TaskKind::Gaps(g) => {
                let half_y = spec.wall_y;
                let [s0, s1] = g.start_platform;
                pieces.push(slab(s0, s1, 0.0, g.thickness, half_y, TerrainKind::Solid));
                let (mut gap_starts, mut platform_starts) = (Vec::new(), Vec::new());
                let mut x = s1;
                while x < g.course_end && gap_starts.len() < MAX_OBSTACLES {
                    let gap = uniform(rng, g.gap);
                    let platform = uniform(rng, g.platform);
                    pieces.push(slab(x, x + gap, g.lava_top, g.thickness, half_y, TerrainKind::Lava));
                    pieces.push(slab(x + gap, x + gap + platform, 0.0, g.thickness, half_y, TerrainKind::Solid));
                    gap_starts.push(x);
                    platform_starts.push(x + gap);
                    x += gap + platform;
                }
                Layout::Gaps { gap_starts, platform_starts }
            }
            TaskKind::Stairs(s) => {
                pieces.push(floor);
                let mut steps = Vec::new();
                let mut x = s.start;
                for i in 0..s.steps {
                    let len = uniform(rng, s.step_length);
                    steps.push([x, x + len, s.rise * (i + 1) as f64]);
                    x += len;
                }
                let landing_top = s.rise * s.steps as f64;
                let landing = [x, x + s.landing_length, landing_top];
                x += s.landing_length;
                for i in 0..s.steps {
                    let len = uniform(rng, s.step_length);
                    steps.push([x, x + len, landing_top - s.rise * i as f64]);
                    x += len;
                }
                for &[x0, x1, top] in steps.iter().chain(std::iter::once(&landing)) {
                    // Each step is a block from the floor up to its top.
                    pieces.push(slab(x0, x1, top, top, spec.wall_y, TerrainKind::Solid));
                }
                let centres = steps.iter().map(|s| (s[0] + s[1]) / 2.0).collect();
                Layout::Stairs { centres, steps }
            }
            TaskKind::VTrack(_) | TaskKind::Goals(_) => {
                pieces.push(floor);
                Layout::Flat
            }
        };
        if walls {
            let length = FLOOR_END - FLOOR_START;
            let centre_x = (FLOOR_START + FLOOR_END) / 2.0;
            let side = Shape::Box { half_extents: Vector3::new(length / 2.0, WALL_HALF_THICKNESS, WALL_HEIGHT / 2.0) };
            let y = spec.wall_y + WALL_HALF_THICKNESS;
            pieces.push(piece(side.clone(), centre_x, y, WALL_HEIGHT / 2.0, TerrainKind::Wall));
            pieces.push(piece(side, centre_x, -y, WALL_HEIGHT / 2.0, TerrainKind::Wall));
            let back = Shape::Box { half_extents: Vector3::new(WALL_HALF_THICKNESS, spec.wall_y, WALL_HEIGHT / 2.0) };
            pieces.push(piece(back, spec.wall_x_back - WALL_HALF_THICKNESS, 0.0, WALL_HEIGHT / 2.0, TerrainKind::Wall));
        }
        Course { terrain: Terrain { pieces }, layout }
    }
}
